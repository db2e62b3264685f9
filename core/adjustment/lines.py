# SPDX-License-Identifier: GPL-3.0-or-later
"""Line segments and camera priors as observations of one photo, beside its control points.

Glossary and conventions: the solver's scaled frames (fit.Context, selfcal.py): world points centred
and divided by a spread, photo coordinates (x right, y up) relative to a starting principal point
pp0 and divided by a starting principal distance c0; the state is a selfcal.State (station, local
rotation, f = c / c0, p = (pp - pp0) / c0). Every row of the model is whitened (divided by its
standard deviation), so its cost is the chi-square sum of squares and points, lines and priors weigh
together: a point of weight w has the standard deviation 1 / sqrt(w) image units, a segment its sigma.

Residual models (image units):

- a segment along a world direction d: the signed distances of both endpoints from the image line
  through the segment's midpoint m and the direction's vanishing point v = K M d (H&Z, "Multiple View
  Geometry", 2nd ed., sec. 8.6.1, eq. 8.15; the midpoint-to-vanishing-point residual of Förstner &
  Wrobel, "Photogrammetric Computer Vision", 2016, sec. 12.3.4, and of vanishing.fit_vanishing_point).
  The line l = m x v (H&Z sec. 2.2.1) passes through the midpoint, so the two distances are exactly
  opposite: with independent endpoint noise sigma they carry one observation of variance sigma^2 / 2,
  one row r_1 sqrt(2) / sigma (the same cost as two rows of sigma, the right redundancy).
- a segment on the 3D line through control points A and B: the signed distances of both endpoints
  from the projected line l = (K M (A - X0)) x (K M (B - X0)), two independent rows of sigma.

The sign: positive when an endpoint lies to the left of the predicted line, walking from the first
endpoint towards the second as seen on the photo (y up). The homogeneous projection of a camera-frame
vector q is (f q_x - p_x q_z, f q_y - p_y q_z, -q_z), the collinearity equations x = p - f q_xy / q_z
(collinearity.py) with the vanishing point as their limit.

The model (:class:`Model`) stacks the collinearity rows of the points (selfcal.py, analytic
derivatives), the line rows and the priors' rows (priors.py) for the one Levenberg-Marquardt driver
(refine.run). The line and prior rows are differentiated by central differences in the scaled
parameters (step DIFF_STEP, all of order one: truncation and rounding errors below 1e-10 relative).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import rotation
from . import refine, selfcal

DIFF_STEP = 1e-6


@dataclass
class Lines:
    """Segments in the scaled frames: (n, 2, 2) endpoints, sigma (n,) image units, and per kind either
    a unit world direction (n, 3) or the two scaled world points (n, 2, 3) of the 3D line."""

    names: list
    ends: np.ndarray
    sigma: np.ndarray
    directions: np.ndarray  # direction lines: unit world vectors; NaN rows for the others
    through: np.ndarray  # through lines: (n, 2, 3) scaled world points; NaN for the others
    is_through: np.ndarray  # bool (n,)

    @property
    def rows(self):
        """The number of rows: one per direction segment, two per through segment."""
        return int(len(self.names) + np.count_nonzero(self.is_through))

    def subset(self, mask):
        """The segments selected by a boolean mask."""
        names = [n for n, m in zip(self.names, mask) if m]
        return Lines(
            names,
            self.ends[mask],
            self.sigma[mask],
            self.directions[mask],
            self.through[mask],
            self.is_through[mask],
        )


def homogeneous(q, state):
    """The homogeneous scaled photo point of camera-frame vectors q (n, 3) (module docstring)."""
    f, p = state.f, state.p
    return np.stack([f * q[:, 0] - p[0] * q[:, 2], f * q[:, 1] - p[1] * q[:, 2], -q[:, 2]], axis=1)


def signed_distances(ends, line):
    """Signed distances (n, 2) of both endpoints from the homogeneous lines (n, 3), left positive."""
    norm = np.hypot(line[:, 0], line[:, 1])
    norm = np.where(norm > 0.0, norm, 1.0)  # a line at infinity (never for a fitted camera)
    dist = (ends[:, :, 0] * line[:, None, 0] + ends[:, :, 1] * line[:, None, 1] + line[:, None, 2]) / norm[
        :, None
    ]
    # The line's direction (-l_y, l_x) is the normal turned left; against e2 - e1 it orients the sign.
    along = -line[:, 1] * (ends[:, 1, 0] - ends[:, 0, 0]) + line[:, 0] * (ends[:, 1, 1] - ends[:, 0, 1])
    sign = np.where(along >= 0.0, -1.0, 1.0)
    return dist * sign[:, None]


def line_residuals(lines, state):
    """(n, 2) signed distances of every segment's endpoints from its predicted line (scaled units)."""
    n = len(lines.names)
    out = np.zeros((n, 2))
    d = ~lines.is_through
    if d.any():
        vp = homogeneous(lines.directions[d] @ state.cam_to_world, state)
        mid = lines.ends[d].mean(axis=1)
        out[d] = signed_distances(lines.ends[d], np.cross(np.c_[mid, np.ones(len(mid))], vp))
    t = lines.is_through
    if t.any():
        a = homogeneous((lines.through[t, 0] - state.station) @ state.cam_to_world, state)
        b = homogeneous((lines.through[t, 1] - state.station) @ state.cam_to_world, state)
        out[t] = signed_distances(lines.ends[t], np.cross(a, b))
    return out


def line_rows(lines, state, c0):
    """The whitened rows of the segments (module docstring): direction ones first, then through."""
    r = line_residuals(lines, state) * c0
    d = ~lines.is_through
    first = r[d, 0] * math.sqrt(2.0) / lines.sigma[d]
    t = lines.is_through
    second = (r[t] / lines.sigma[t, None]).reshape(-1)
    return np.concatenate([first, second])


def _skew(v):
    """[v]x for every row of v (n, 3): [v]x w = v x w."""
    z = np.zeros(len(v))
    return np.stack(
        [
            np.stack([z, -v[:, 2], v[:, 1]], 1),
            np.stack([v[:, 2], z, -v[:, 0]], 1),
            np.stack([-v[:, 1], v[:, 0], z], 1),
        ],
        axis=1,
    )


def direction_jacobian(lines, state):
    """d(r_1)/d(the 12 selfcal parameters) of every direction segment (scaled units), analytically.

    r_1 = -s (e_1 . l_xy + l_3) / |l_xy| with l = m x v (the sign s fixed by the drawing order), v = K q
    for q = M d: dr/dl = -s (e / |l_xy| - (e . l) (l_x, l_y, 0) / |l_xy|^3) with e = (e_1, 1);
    dl/dv = [m]x; dv/dq = [[f, 0, -p_x], [0, f, -p_y], [0, 0, -1]], dv/df = (q_x, q_y, 0),
    dv/dp = (-q_z, 0, 0), (0, -q_z, 0); and q turns with the local rotation w as q + q x w, so
    dq/dw = [q]x (collinearity.py). The station does not enter.
    """
    d = ~lines.is_through
    ends = lines.ends[d]
    q = lines.directions[d] @ state.cam_to_world
    v = homogeneous(q, state)
    mid = np.c_[ends.mean(axis=1), np.ones(len(q))]
    line = np.cross(mid, v)
    norm = np.hypot(line[:, 0], line[:, 1])
    norm = np.where(norm > 0.0, norm, 1.0)
    e = np.c_[ends[:, 0], np.ones(len(q))]
    along = -line[:, 1] * (ends[:, 1, 0] - ends[:, 0, 0]) + line[:, 0] * (ends[:, 1, 1] - ends[:, 0, 1])
    sign = np.where(along >= 0.0, -1.0, 1.0)
    el = np.sum(e * line, axis=1)
    lxy = np.c_[line[:, :2], np.zeros(len(q))]
    dr_dl = sign[:, None] * (e / norm[:, None] - (el / norm**3)[:, None] * lxy)
    dr_dv = np.einsum("ni,nij->nj", dr_dl, _skew(mid))
    f, p = state.f, state.p
    dv_dq = np.array([[f, 0.0, -p[0]], [0.0, f, -p[1]], [0.0, 0.0, -1.0]])
    dr_dq = dr_dv @ dv_dq
    out = np.zeros((len(q), 12))
    out[:, 3:6] = np.einsum("ni,nij->nj", dr_dq, _skew(q))
    out[:, selfcal.FOCAL] = dr_dv[:, 0] * q[:, 0] + dr_dv[:, 1] * q[:, 1]
    out[:, selfcal.PPX] = -dr_dv[:, 0] * q[:, 2]
    out[:, selfcal.PPY] = -dr_dv[:, 1] * q[:, 2]
    return out


class Model:
    """Points, segments and priors of one photo, for the parameters `free` (selfcal layout).

    world (N, 3), obs (N, 2) scaled; weights (N,) of the points (1 / sigma^2 in image units); lines a
    :class:`Lines`; priors a priors.Priors (or None); c0 the starting principal distance.
    """

    def __init__(self, world, obs, weights, lines, priors, free, c0):
        self.world, self.obs, self.lines, self.priors, self.c0 = world, obs, lines, priors, c0
        self.free = np.asarray(sorted(free), dtype=int)
        self.size = len(self.free)
        self.sqrt_w2 = np.sqrt(refine.pair_weights(weights))  # (2N, 1)
        self.n_direction = int(np.count_nonzero(~lines.is_through))
        self._through = lines.subset(lines.is_through)

    def _point_rows(self, state):
        if len(self.world) == 0:
            return np.zeros(0), np.zeros((0, 3))
        pred, q = selfcal.predict(self.world, state)
        if pred is None:
            return None, q
        return (self.obs - pred).reshape(-1) * self.c0 * self.sqrt_w2[:, 0], q

    def other_rows(self, state):
        """The whitened rows of the segments and the priors."""
        rows = [line_rows(self.lines, state, self.c0)]
        if self.priors is not None:
            rows.append(self.priors.rows(state))
        return np.concatenate(rows)

    def _numeric_rows(self, state):
        """The rows differentiated numerically: segments on 3D lines and the priors."""
        rows = [line_rows(self._through, state, self.c0)]
        if self.priors is not None:
            rows.append(self.priors.rows(state))
        return np.concatenate(rows)

    def rows(self, state):
        """Every whitened row (observed - computed), or None when a point is behind the camera."""
        pts, _ = self._point_rows(state)
        return None if pts is None else np.concatenate([pts, self.other_rows(state)])

    def evaluate(self, state):
        if not state.f > 0.0:
            return math.inf, None  # no camera: a step there is refused like a point behind the camera
        pts, q = self._point_rows(state)
        if pts is None:
            return math.inf, None
        v = np.concatenate([pts, self.other_rows(state)])
        cost = float(v @ v)
        return (cost if math.isfinite(cost) else math.inf), (v, q)

    def jacobian(self, state, q=None):
        """d(computed)/d(free), whitened: analytic for the points and the direction segments, central
        differences for the rest."""
        if q is None:
            q = self._point_rows(state)[1]
        parts = []
        if len(self.world):
            jp = selfcal.jacobian_from(q, state, self.free) * self.c0 * self.sqrt_w2
            parts.append(jp)
        d = ~self.lines.is_through
        # Rows are observed - computed, r_1 sqrt(2) c0 / sigma: the computed value's derivative is minus.
        factor = -math.sqrt(2.0) * self.c0 / self.lines.sigma[d]
        parts.append(direction_jacobian(self.lines, state)[:, self.free] * factor[:, None])
        if self._through.rows or (self.priors is not None and self.priors.count):
            cols = []
            for j in range(self.size):
                step = np.zeros(self.size)
                step[j] = DIFF_STEP
                plus = self._numeric_rows(self.update(state, step))
                minus = self._numeric_rows(self.update(state, -step))
                cols.append(-(plus - minus) / (2.0 * DIFF_STEP))
            parts.append(np.stack(cols, axis=1))
        return np.concatenate(parts, axis=0)

    def normal_equations(self, state, evaluation):
        v, q = evaluation
        jac = self.jacobian(state, q)
        return jac.T @ jac, v @ jac

    def update(self, state, step):
        new = state.copy()
        full = np.zeros(12)
        full[self.free] = step
        new.station = state.station + full[:3]
        new.cam_to_world = state.cam_to_world @ rotation.expm_so3(full[3:6])
        new.f = state.f + full[selfcal.FOCAL]
        new.p = state.p + full[selfcal.PPX : selfcal.PPY + 1]
        return new

    def finish(self, state):
        new = state.copy()
        new.cam_to_world = rotation.nearest_rotation(state.cam_to_world)
        return new
