# SPDX-License-Identifier: GPL-3.0-or-later
"""Least squares with interior orientation: Boge's iteration extended by self-calibration.

The unknowns are the exterior orientation (station and a local rotation, as in refine.py) and any of
the focal length, the principal point and the radial distortion k1, k2, k3 (distortion.py). Photo
coordinates are expressed relative to a starting principal point pp0 and divided by a starting
principal distance c0, so every parameter is of order one:

    obs = p + f * distort(x_u, k),   x_u = -q_xy / q_z,   q = M (P - X0),

with f = c / c0 and p = (pp - pp0) / c0. The derivatives are taken in full (chain rule through the
distortion); parameters not being solved are held at their values. Levenberg-Marquardt damping keeps
a poor start from diverging, as in refine.py.
"""

import math
from dataclasses import dataclass

import numpy as np

from . import collinearity, distortion, rotation

# Parameter layout: station (3), local rotation (3), f, px, py, k1, k2, k3 (names: parameters.NAMES).
POSE = (0, 1, 2, 3, 4, 5)
FOCAL, PPX, PPY, K1, K2, K3 = 6, 7, 8, 9, 10, 11
# Steps below these (scaled units) count as converged for the interior parameters.
INTRINSIC_TOLERANCE = 1e-12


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


@dataclass
class Result:
    state: State
    iterations: int
    converged: bool
    cost: float


def predict(world, state):
    """Predicted scaled photo coordinates and camera coordinates; (None, q) if a point is behind."""
    q = collinearity.camera_coordinates(world, state.station, state.cam_to_world)
    if not (q[:, 2] < 0.0).all():
        return None, q
    xu = collinearity.project(q)
    return state.p + state.f * distortion.distort(xu, state.k), q


def cost(world, obs, weights, state):
    return _evaluate(world, obs, weights, state)[0]


def _evaluate(world, obs, weights, state):
    """(cost, residuals (N, 2), camera coordinates q); the residuals are None if a point is behind."""
    pred, q = predict(world, state)
    if pred is None:
        return math.inf, None, q
    v = obs - pred
    return float(weights @ np.sum(v * v, axis=1)), v, q


def jacobian(world, state, free):
    """d(predicted)/d(free parameters), shape (2N, len(free))."""
    q = collinearity.camera_coordinates(world, state.station, state.cam_to_world)
    return jacobian_from(q, state, free)


def jacobian_from(q, state, free):
    """The same from the camera coordinates q of the points."""
    xu = collinearity.project(q)
    d_xu, d_k = distortion.distort_jacobian(xu, state.k)
    n = len(q)
    full = np.empty((n, 2, 12))
    full[:, :, :6] = state.f * (d_xu @ collinearity.jacobian(q, state.cam_to_world))
    full[:, :, FOCAL] = distortion.distort(xu, state.k)
    full[:, :, PPX] = (1.0, 0.0)
    full[:, :, PPY] = (0.0, 1.0)
    full[:, :, K1:] = state.f * d_k
    return full.reshape(2 * n, 12)[:, free]


def _apply(state, free, step):
    new = state.copy()
    full = np.zeros(12)
    full[free] = step
    new.station = state.station + full[:3]
    new.cam_to_world = state.cam_to_world @ rotation.expm_so3(full[3:6])
    new.f = state.f + full[FOCAL]
    new.p = state.p + full[PPX : PPY + 1]
    new.k = state.k + full[K1:]
    return new, full


def refine(world, obs, weights, state, free, eps_position, eps_rotation, max_iter=100):
    """Iterate from `state` to the least-squares optimum over the parameters listed in `free`."""
    free = np.asarray(sorted(free), dtype=int)
    current, res, q = _evaluate(world, obs, weights, state)
    if not math.isfinite(current):
        return Result(state, 0, False, current)
    w2 = np.repeat(weights, 2)[:, None]
    lam, iterations, converged = 0.0, 0, False
    while iterations < max_iter and not converged:
        # The residuals and camera coordinates of the accepted state, kept from its cost evaluation.
        v = res.reshape(-1)
        jac = jacobian_from(q, state, free)
        wj = jac * w2
        normal = jac.T @ wj
        rhs = v @ wj
        scale = 1.0 / np.sqrt(np.maximum(normal.diagonal(), 1e-300))
        scaled = normal * scale[:, None] * scale[None, :]
        eye = np.eye(len(free))
        while True:
            iterations += 1
            try:
                step = np.linalg.solve(scaled + lam * eye, rhs * scale) * scale
            except np.linalg.LinAlgError:
                return Result(state, iterations, False, current)
            new, full = _apply(state, free, step)
            small = (
                math.sqrt(full[:3] @ full[:3]) < eps_position
                and math.sqrt(full[3:6] @ full[3:6]) < eps_rotation
                and np.abs(full[6:]).max() < INTRINSIC_TOLERANCE
            )
            new_cost, new_res, new_q = _evaluate(world, obs, weights, new)
            if new_cost <= current * (1.0 + 1e-14):
                state, current, res, q = new, new_cost, new_res, new_q
                lam = 0.0 if lam < 1e-6 else lam * 0.1
                converged = small
                break
            if small:
                converged = True
                break
            lam = max(lam * 10.0, 1e-4)
            if lam > 1e12 or iterations >= max_iter:
                return Result(state, iterations, False, current)
    state.cam_to_world = rotation.nearest_rotation(state.cam_to_world)
    return Result(state, iterations, converged, current)
