# SPDX-License-Identifier: GPL-3.0-or-later
"""Priors between two points of a block: a known distance, or a line parallel to a world axis.

Each is a pseudo-observation with its standard deviation (the treatment of prior information as
extra observations, Förstner & Wrobel, "Photogrammetric Computer Vision", 2016, sec. 4.2.7; Mikhail,
"Observations and Least Squares", 1976, ch. 7), whitened like the camera priors (priors.py):

- distance A-B: one row (d - |X_B - X_A|) / sigma, sigma in world units (fixed: priors.FIXED_SIGMA
  of d);
- axis A-B along axis k: two rows (0 - e_i) / sigma for the two components i != k of the unit vector
  e = (X_B - X_A) / |X_B - X_A| (the sine of the angle to the axis, in its two planes; the sign of the
  direction does not matter), sigma in degrees converted to radians (fixed, the default: FIXED_SIGMA
  of 1 degree, as a fixed roll).

They act on point unknowns only. Their derivatives are analytic: d|D|/dX_B = e, and
de/dX_B = (I - e e^T) / |D| (D = X_B - X_A), with the opposite sign for X_A. World units here are the
adjustment's scaled frame (lm.Frame: world = centroid + scale * scaled).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..adjustment import priors
from ..errors import ResectionError
from ..geometry import rotation
from ..validation import name_list

AXES = "xyz"


@dataclass
class PointPrior:
    kind: str  # "distance" or "axis"
    a: int  # block point indices
    b: int
    value: float  # the distance (world units), or the axis index 0-2
    sigma: float  # world units (distance) or radians (axis), > 0
    fixed: bool
    names: tuple  # (from, to) point names
    photo: str  # the photo whose priors gave it

    @property
    def rows(self):
        return 1 if self.kind == "distance" else 2


def from_specs(distances, axes, point_index):
    """PointPriors from the parsed (photo, (from, to, value, sigma)), (photo, (from, to, axis, sigma))."""
    out, given = [], {}
    for photo, (a, b, value, sigma) in distances:
        ia, ib = _indices(a, b, point_index, photo, "distances")
        _once(given, ("distances", frozenset((a, b))), photo, f"priors.distances {a}-{b}")
        p = priors.soft("distance", value, sigma, value)
        out.append(PointPrior("distance", ia, ib, value, p.sigma, p.fixed, (a, b), photo))
    for photo, spec in axes:
        a, b, axis = spec[:3]
        sigma = spec[3] if len(spec) > 3 else 0.0
        ia, ib = _indices(a, b, point_index, photo, "axes")
        _once(given, ("axes", frozenset((a, b)), axis), photo, f"priors.axes {a}-{b} along {axis}")
        p = priors.soft("axis", 0.0, math.radians(sigma), math.radians(1.0))
        out.append(PointPrior("axis", ia, ib, AXES.index(axis), p.sigma, p.fixed, (a, b), photo))
    return out


def _once(given, key, photo, what):
    """A distance (or an axis) between one pair of points given twice would be two rows pulling the
    same points to two values (a fixed pair of them took 96 iterations, its residuals blamed on the
    picks): refused, naming both photos."""
    if key in given:
        where = "in its priors" if given[key] == photo else f"(also in photo {given[key]}'s priors)"
        raise ResectionError(f"photo {photo}: {what} is given twice {where}: give it once")
    given[key] = photo


def _indices(a, b, point_index, photo, key):
    missing = [n for n in (a, b) if n not in point_index]
    if missing:
        raise ResectionError(
            f"photo {photo}: priors.{key} {a}-{b}: no point named {name_list(missing)} in the block "
            "(a control point, or a tie point picked in the photos)"
        )
    return point_index[a], point_index[b]


def residuals(items, xa, xb, scale):
    """The whitened rows (value - computed) / sigma of the priors for point positions xa, xb (m, 3),
    scaled frame; and the Jacobian (rows, 2, 3) of computed / sigma with respect to X_A and X_B."""
    v, jac = [], []
    for p, a, b in zip(items, xa, xb):
        d = b - a
        length = float(np.linalg.norm(d))
        e = d / length if length > 0.0 else np.zeros(3)
        if p.kind == "distance":
            v.append((p.value - scale * length) / p.sigma)
            g = scale * e / p.sigma
            jac.append(np.stack([-g, g]))
        else:
            proj = (np.eye(3) - np.outer(e, e)) / (length if length > 0.0 else 1.0)
            for i in range(3):
                if i != p.value:
                    v.append(-e[i] / p.sigma)
                    jac.append(np.stack([-proj[i], proj[i]]) / p.sigma)
    return np.array(v, dtype=float), np.array(jac, dtype=float).reshape(-1, 2, 3)


def output(items, points_world):
    """The block's "priors" output entries: residual value - computed (world units for a distance,
    degrees for the two components of an axis), normalised by sigma (null when fixed)."""
    out = []
    for p in items:
        entry = {"name": p.kind, "from": p.names[0], "to": p.names[1], "photo": p.photo}
        xa, xb = points_world[p.a], points_world[p.b]
        if xa is None or xb is None:
            entry.update({"residual": None, "normalised": None})
        else:
            v, _ = residuals([p], np.array([xa]), np.array([xb]), 1.0)
            r = v * p.sigma
            if p.kind == "distance":
                entry["residual"], norm = float(r[0]), float(v[0])
            else:
                entry["axis"] = AXES[int(p.value)]
                entry["residual"], norm = [math.degrees(x) for x in r], [float(x) for x in v]
            entry["normalised"] = None if p.fixed else norm
        out.append(entry)
    return out


UNMET = 10.0  # a prior's residual beyond this many of its sigmas (fixed: FIXED_SIGMA) is not met


def unmet(items, points_world):
    """Warnings for the priors the adjusted block leaves more than UNMET sigmas from their values: they
    contradict the control, or each other (fixed control points with a distance that is not theirs:
    the prior cannot move them, and nothing else said so)."""
    out = []
    for p in items:
        xa, xb = points_world[p.a], points_world[p.b]
        if xa is None or xb is None:
            continue
        v, _ = residuals([p], np.array([xa]), np.array([xb]), 1.0)
        if not np.max(np.abs(v)) > UNMET:
            continue
        a, b = p.names
        if p.kind == "distance":
            computed = p.value - float(v[0] * p.sigma)
            what = f"priors.distances {a}-{b} (photo {p.photo}): the block gives {computed:.6g} for "
            what += f"{p.value:.6g}"
        else:
            off = math.degrees(math.asin(min(1.0, float(np.hypot(*(v * p.sigma))))))
            what = (
                f"priors.axes {a}-{b} (photo {p.photo}): the line is {off:.3g} deg from {AXES[int(p.value)]}"
            )
        out.append(
            f"{what}, {np.max(np.abs(v)):.3g} times its {'fixed ' if p.fixed else ''}sigma: the prior "
            "contradicts the control points or the other priors; check its value and its points"
        )
    return out


# Placement of a relatively oriented block (bootstrap._place) when its control alone does not fix the
# 7 parameters of a similarity: the control and these priors together, by Gauss-Newton on
# x' = s R x + t (log s, a local rotation, t) from several starting rotations.
PLACE_CONTROL_SIGMA = 1e-3  # scaled units: the weight of a control point's coordinates
PLACE_RANK = 1e-8  # singular values below this fraction of the largest: the datum is not fixed
PLACE_ITERATIONS = 30
PLACE_MAX_LOG_SCALE = 50.0  # |log s| of a placement: beyond it a start has run away


def _rotation(axis_angle):
    return rotation.expm_so3(np.asarray(axis_angle, dtype=float))


def _place_rows(params, x, control, target, items, pa, pb, scale):
    s, r, t = math.exp(params[0]), _rotation(params[1:4]), params[4:7]
    rows = [((s * x[control] @ r.T + t) - target).ravel() / PLACE_CONTROL_SIGMA]
    if items:
        v, _ = residuals(items, s * pa @ r.T, s * pb @ r.T, scale)
        rows.append(v)
    return np.concatenate(rows)


def place(points, known, control, target, items, scale, ups):
    """(s, R, t) placing the block's `points` (scaled, relative frame) so that the control points
    `control` (indices, known) fall on `target` and the priors between known points hold; None when
    these do not fix all 7 parameters (rank of the Jacobian below 7). Where placements fit equally
    (an axis says nothing of its sign: with one control point and two axes the block and its half turn
    about either axis fit alike; with two control points on a horizontal line and an axis across it,
    the block and its half turn about that line), the one in which most axes point from `from` to
    `to` along +axis, then whose cameras' y axes `ups` (n, 3, relative frame) rise most in +Z (the
    contract's convention for mirror cameras)."""
    use = [p for p in items if known[p.a] and known[p.b]]
    if not use and len(control) < 3:
        return None
    pa = np.array([points[p.a] for p in use]).reshape(-1, 3)
    pb = np.array([points[p.b] for p in use]).reshape(-1, 3)
    if len(control) >= 2:
        s0 = float(
            np.linalg.norm(target[1] - target[0]) / np.linalg.norm(points[control[1]] - points[control[0]])
        )
    else:
        ratios = [
            p.value / scale / np.linalg.norm(b - a) for p, a, b in zip(use, pa, pb) if p.kind == "distance"
        ]
        s0 = float(np.median(ratios)) if ratios else 1.0
    if not (math.isfinite(s0) and s0 > 0.0):
        return None
    starts = _start_rotations(points, control, target) + _axis_rotations(use, pa, pb)
    found = []
    for r0 in starts:
        params = np.zeros(7)
        params[0] = math.log(s0)
        params[1:4] = _log_rotation(r0)
        if len(control):
            params[4:7] = target.mean(axis=0) - s0 * points[control].mean(axis=0) @ r0.T
        for _ in range(PLACE_ITERATIONS):
            step = _place_step(params, points, control, target, use, pa, pb, scale)
            if step is None:
                break
            params = params + step
            if np.max(np.abs(step)) < 1e-12:
                break
        v = _place_rows(params, points, control, target, use, pa, pb, scale)
        cost = float(v @ v)
        if math.isfinite(cost):
            found.append((cost, params))
    if not found:
        return None
    low = min(c for c, _ in found)
    equal = [p for c, p in found if c <= low * (1.0 + 1e-6) + 1e-12]
    axes = [k for k, p in enumerate(use) if p.kind == "axis"]

    def preference(params):
        r = _rotation(params[1:4])
        along = sum(float(np.sign((pb[k] - pa[k]) @ r[use[k].value])) for k in axes)
        return along, float(np.sum(ups @ r[2]))

    params = max(equal, key=preference)
    sv = np.linalg.svd(_place_jacobian(params, points, control, target, use, pa, pb, scale), compute_uv=False)
    if len(sv) < 7 or sv[-1] <= PLACE_RANK * sv[0]:
        return None
    return math.exp(params[0]), _rotation(params[1:4]), params[4:7]


def _place_step(params, *args):
    """A Gauss-Newton step of the placement, halved until it lowers the cost (Armijo backtracking,
    Nocedal & Wright 2006, sec. 3.1), so that a start far from the solution cannot run away (a scale
    beyond e^50 is never tried); None when no step lowers it."""
    v = _place_rows(params, *args)
    cost = float(v @ v)
    jac = _place_jacobian(params, *args)
    dx = np.linalg.lstsq(jac, -v, rcond=None)[0]
    t = 1.0
    while t > 1e-6:
        trial = params + t * dx
        if np.all(np.isfinite(trial)) and abs(trial[0]) < PLACE_MAX_LOG_SCALE:
            vt = _place_rows(trial, *args)
            if float(vt @ vt) < cost:
                return t * dx
        t *= 0.5
    return None


def _place_jacobian(params, *args):
    h = 1e-7
    cols = []
    for k in range(7):
        step = np.zeros(7)
        step[k] = h
        cols.append((_place_rows(params + step, *args) - _place_rows(params - step, *args)) / (2.0 * h))
    return np.stack(cols, axis=1)


def _log_rotation(r):
    """The axis-angle vector of a rotation (angle below pi; the starts are never at pi exactly)."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.zeros(3)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    norm = np.linalg.norm(w)
    if norm < 1e-9:  # near pi: from the symmetric part
        axis = np.sqrt(np.maximum((np.diag(r) + 1.0) / 2.0, 0.0))
        return angle * axis
    return angle * w / norm


def _axis_rotations(use, pa, pb):
    """The rotations turning the first two axis priors on different axes onto their axes, for each
    choice of their signs (Wahba's problem by the SVD: Markley 1988)."""
    axes = [k for k, p in enumerate(use) if p.kind == "axis"]
    pair = next(((i, j) for i in axes for j in axes if use[i].value < use[j].value), None)
    if pair is None:
        return []
    out = []
    for signs in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        b = np.zeros((3, 3))
        for sign, k in zip(signs, pair):
            d = pb[k] - pa[k]
            b += np.outer(sign * np.eye(3)[use[k].value], d / np.linalg.norm(d))
        u, _, vt = np.linalg.svd(b)
        out.append(u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt)
    return out


def _start_rotations(points, control, target):
    """Rotations to start from: with two control points, the one turning the first onto the second
    direction, then about it every 30 degrees; otherwise 12 rotations spread over SO(3)."""
    if len(control) >= 2:
        a = points[control[1]] - points[control[0]]
        b = target[1] - target[0]
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        axis = np.cross(a, b)
        sin, cos = np.linalg.norm(axis), float(a @ b)
        turn = np.eye(3) if sin < 1e-12 else _rotation(axis / sin * math.atan2(sin, cos))
        if sin < 1e-12 and cos < 0.0:
            perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
            turn = _rotation(perp / np.linalg.norm(perp) * math.pi * 0.999999)
        return [_rotation(b * math.radians(deg)) @ turn for deg in range(0, 360, 30)]
    out = []
    for axis in np.eye(3):
        for deg in (0, 90, 179, 270):
            out.append(_rotation(axis * math.radians(deg)))
    return out
