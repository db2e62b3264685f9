# SPDX-License-Identifier: GPL-3.0-or-later
"""Least squares with interior orientation: Boge's iteration extended by self-calibration.

The unknowns are the exterior orientation (station and a local rotation, as in refine.py) and any of
the focal length, the principal point and the radial distortion k1, k2, k3 (distortion.py), solved by
the one Levenberg-Marquardt driver (refine.run) with the model here. Photo
coordinates are expressed relative to a starting principal point pp0 and divided by a starting
principal distance c0, so every parameter is of order one:

    obs = p + f * distort(x_u, k),   x_u = -q_xy / q_z,   q = M (P - X0),

with f = c / c0 and p = (pp - pp0) / c0. The derivatives are taken in full (chain rule through the
distortion); parameters not being solved are held at their values.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import collinearity, distortion, rotation
from . import refine

# Parameter layout: station (3), local rotation (3), f, px, py, k1, k2, k3 (names: parameters.NAMES).
POSE = (0, 1, 2, 3, 4, 5)
FOCAL, PPX, PPY, K1, K2, K3 = 6, 7, 8, 9, 10, 11


@dataclass
class State:
    station: np.ndarray
    cam_to_world: np.ndarray
    f: float = 1.0
    p: np.ndarray = None
    k: np.ndarray = None

    def __post_init__(self):
        self.p = np.zeros(2) if self.p is None else np.asarray(self.p, dtype=float)
        self.k = np.zeros(3) if self.k is None else np.asarray(self.k, dtype=float)

    def copy(self):
        return State(self.station.copy(), self.cam_to_world.copy(), self.f, self.p.copy(), self.k.copy())


def _image(world, state):
    """(x_u, x_d, q): ideal and distorted reduced coordinates and camera coordinates; x_u and x_d are
    None if a point is behind the camera."""
    q = collinearity.camera_coordinates(world, state.station, state.cam_to_world)
    if not (q[:, 2] < 0.0).all():
        return None, None, q
    xu = collinearity.project(q)
    return xu, distortion.distort(xu, state.k), q


def _observed(state, xd):
    """obs = p + f x_d: the model's scaled photo coordinates from the distorted reduced ones."""
    return state.p + state.f * xd


def predict(world, state):
    """Predicted scaled photo coordinates and camera coordinates; (None, q) if a point is behind."""
    xu, xd, q = _image(world, state)
    return (None, q) if xu is None else (_observed(state, xd), q)


def residuals(world, obs, state):
    """(v, q): observed - predicted scaled photo coordinates and camera coordinates; v is None if a
    point is behind the camera."""
    pred, q = predict(world, state)
    return (None, q) if pred is None else (obs - pred, q)


def cost(world, obs, weights, state):
    v, _ = residuals(world, obs, state)
    return math.inf if v is None else refine.weighted_cost(v, weights)


def jacobian(world, state, free):
    """d(predicted)/d(free parameters), shape (2N, len(free))."""
    q = collinearity.camera_coordinates(world, state.station, state.cam_to_world)
    return jacobian_from(q, state, free)


def jacobian_from(q, state, free, xu=None, xd=None):
    """The same from the camera coordinates q of the points (and x_u, x_d if known, see _image)."""
    free = list(free)
    if xu is None:
        xu = collinearity.project(q)
        xd = distortion.distort(xu, state.k)
    n = len(q)
    if max(free) < K1 and not np.any(state.k):
        return _jacobian_undistorted(q, state, free, xd)
    full = np.empty((n, 2, 12))
    pose = collinearity.jacobian(q, state.cam_to_world)
    if np.any(state.k):
        d_xu, d_k = distortion.distort_jacobian(xu, state.k)
        full[:, :, :6] = state.f * (d_xu @ pose)
        full[:, :, K1:] = state.f * d_k
    else:
        # Without distortion d(x_d)/d(x_u) is exactly the identity: the same numbers without it.
        full[:, :, :6] = state.f * pose
        if max(free) >= K1:
            full[:, :, K1:] = state.f * distortion.distort_jacobian(xu, state.k)[1]
    full[:, :, FOCAL] = xd
    full[:, :, PPX] = (1.0, 0.0)
    full[:, :, PPY] = (0.0, 1.0)
    return full.reshape(2 * n, 12)[:, free]


def _jacobian_undistorted(q, state, free, xd):
    """jacobian_from without distortion terms (k = 0, none free): only the columns asked for are
    formed, with the same numbers and the same (column-major) layout as the full one, so the normal
    equations are summed in the same order (d(x_d)/d(x_u) is then the identity)."""
    columns = np.empty((len(free), len(q), 2))
    d_pose = np.moveaxis(state.f * collinearity.jacobian(q, state.cam_to_world), 2, 0)
    first = 6 if free[:6] == list(POSE) else 0
    if first:
        columns[:6] = d_pose
    for col in range(first, len(free)):
        i = free[col]
        if i < FOCAL:
            columns[col] = d_pose[i]
        else:
            columns[col] = xd if i == FOCAL else ((1.0, 0.0) if i == PPX else (0.0, 1.0))
    return columns.reshape(len(free), 2 * len(q)).T


def stages(plan):
    """The free parameters of each stage of a self-calibration, by the plan (diagnostics.Plan).

    The pose with the focal length (if free), then the principal point, then the distortion terms,
    each stage starting from the last (calibrated.py); the last stage is the set solved, whose
    standard errors are reported. Without interior parameters, the pose alone.
    """
    out = [list(POSE) + ([FOCAL] if plan.focal else [])]
    if plan.principal_point:
        out.append(out[-1] + [PPX, PPY])
    if plan.distortion:
        out.append(out[-1] + [K1 + distortion.NAMES.index(k) for k in plan.distortion])
    return out


def solved_names(plan):
    """The interior parameters solved by the plan, as the contract names them."""
    names = ["focal_length"] if plan.focal else []
    return names + (["principal_point"] if plan.principal_point else []) + list(plan.distortion)


class Model:
    """The collinearity equations with the interior orientation, for the parameters in `free`."""

    def __init__(self, world, obs, weights, free):
        self.world, self.obs, self.weights = world, obs, weights
        self.free = np.asarray(sorted(free), dtype=int)
        self.columns = [int(i) for i in self.free]
        self.w2 = refine.pair_weights(weights)
        self.size = len(self.free)

    def evaluate(self, state):
        """(cost, (v, q, x_u, x_d)), or (inf, None) when a point is behind the camera."""
        xu, xd, q = _image(self.world, state)
        if xu is None:
            return math.inf, None
        v = self.obs - _observed(state, xd)
        return refine.weighted_cost(v, self.weights), (v, q, xu, xd)

    def normal_equations(self, state, evaluation):
        v, q, xu, xd = evaluation
        jac = jacobian_from(q, state, self.columns, xu, xd)
        return refine.normal_equations(jac, self.w2, v.reshape(-1))

    def update(self, state, step):
        new = state.copy()
        full = np.zeros(12)
        full[self.free] = step
        new.station = state.station + full[:3]
        new.cam_to_world = state.cam_to_world @ rotation.expm_so3(full[3:6])
        new.f = state.f + full[FOCAL]
        new.p = state.p + full[PPX : PPY + 1]
        new.k = state.k + full[K1:]
        return new

    def finish(self, state):
        new = state.copy()
        new.cam_to_world = rotation.nearest_rotation(state.cam_to_world)
        return new


def refine_state(world, obs, weights, state, free, eps_position, eps_rotation, max_iter=100):
    """Iterate from `state` to the least-squares optimum over the parameters listed in `free`."""
    model = Model(world, obs, weights, free)
    return refine.run(model, state, eps_position, eps_rotation, max_iter)
