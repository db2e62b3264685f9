# SPDX-License-Identifier: GPL-3.0-or-later
"""Boge's iterative least squares with Levenberg-Marquardt damping: one driver for every camera model.

Each iteration linearises the collinearity equations into Boge's observation equations (his eqs.
5-9), with every partial derivative evaluated in full (eqs. 10-19; collinearity.py gives them in the
photo form), forms the normal equations N d = J^T W v "in the usual manner" (the text after his eq.
19), solves them, and adds the corrections to the station, (locally) to the rotation and to any
interior parameters. As in Boge, the process stops when successive changes fall below two checking
values (his Table 1): epsilon1 for the position (here in scaled world units, fit.Context) and
epsilon2 for the rotation (radians); interior parameters must also change by less than
INTRINSIC_TOLERANCE. Pure Gauss-Newton steps are taken while they reduce the weighted sum of squares;
where a step would increase it (a poor start), the normal equations are damped (N + lambda diag N:
Marquardt, SIAM J. Appl. Math. 11, 1963), which is Gauss-Newton's own remedy for divergence.

A model supplies what differs: the residuals and cost of a state, its normal equations, and the
update of a state by a step. :class:`PoseModel` here is the exterior orientation alone, on reduced
photo coordinates (the fast path); selfcal.Model adds the interior orientation and the distortion.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import collinearity, rotation

# Steps below these (scaled units) count as converged for the interior parameters.
INTRINSIC_TOLERANCE = 1e-12
# A step is accepted when the cost grows by no more than this (relative): rounding near the optimum.
ACCEPT_GROWTH = 1e-14


@dataclass
class Pose:
    """An exterior orientation in the solver's scaled frame."""

    station: np.ndarray
    cam_to_world: np.ndarray


@dataclass
class Result:
    state: object  # the model's state: a Pose, or a selfcal.State
    iterations: int
    converged: bool
    cost: float  # weighted sum of squared residuals, in the model's units

    @property
    def station(self):
        return self.state.station

    @property
    def cam_to_world(self):
        return self.state.cam_to_world


def pair_weights(weights):
    """The weight of each point for both of its photo coordinates, as a (2N, 1) column."""
    return np.repeat(weights, 2)[:, None]


def normal_equations(jac, w2, v=None):
    """N = J^T W J for the Jacobian (2N, u) and pair_weights w2; with the residuals v (2N,), also J^T W v.

    The one builder of the normal matrix: the refinement, the statistics and the blunder tests.
    """
    wj = jac * w2
    normal = jac.T @ wj
    return normal if v is None else (normal, v @ wj)


def weighted_cost(v, weights):
    """v^T W v for residuals v (N, 2) and weights (N,): the weighted sum of squares minimised."""
    return float(weights @ np.add.reduce(v * v, axis=1))


def pose_residuals(world, reduced, station, cam_to_world):
    """(v, q): reduced residuals observed - computed (eq. 1) and camera coordinates; v is None if a
    point is not in front of the camera."""
    q = collinearity.camera_coordinates(world, station, cam_to_world)
    if not (q[:, 2] < 0.0).all():
        return None, q
    # reduced - project(q), with the sign folded in (the same numbers: IEEE negation is exact).
    return reduced + q[:, :2] / q[:, 2:3], q


def reprojection_cost(world, reduced, weights, station, cam_to_world):
    """Weighted sum of squared reduced residuals; infinite if a point is not in front."""
    v, _ = pose_residuals(world, reduced, station, cam_to_world)
    return math.inf if v is None else weighted_cost(v, weights)


def reprojection_costs(world, reduced, weights, stations, cam_to_worlds):
    """:func:`reprojection_cost` of K poses (stations (K, 3), cam_to_worlds (K, 3, 3)) at once: a list.

    The same operations pose by pose (a stacked matmul multiplies each pose as the 2-D `@` does).
    """
    q = np.matmul(world - stations[:, None, :], cam_to_worlds)
    front = (q[:, :, 2] < 0.0).all(axis=1).tolist()
    with np.errstate(all="ignore"):  # poses with a point behind are scored inf, not divided
        v = reduced + q[:, :, :2] / q[:, :, 2:3]
        squares = np.add.reduce(v * v, axis=2)
    return [float(weights @ squares[k]) if ok else math.inf for k, ok in enumerate(front)]


class PoseModel:
    """The exterior orientation alone: the collinearity equations on reduced photo coordinates."""

    def __init__(self, world, reduced, weights):
        self.world, self.reduced, self.weights = world, reduced, weights
        self.w2 = pair_weights(weights)
        self.size = 6

    def evaluate(self, pose):
        """(cost, (v, q)), or (inf, None) when a point is behind the camera."""
        v, q = pose_residuals(self.world, self.reduced, pose.station, pose.cam_to_world)
        if v is None:
            return math.inf, None
        return weighted_cost(v, self.weights), (v, q)

    def normal_equations(self, pose, evaluation):
        v, q = evaluation
        jac = collinearity.jacobian(q, pose.cam_to_world).reshape(-1, 6)
        return normal_equations(jac, self.w2, v.reshape(-1))

    def update(self, pose, step):
        """The station moved by step[:3], the rotation turned locally by step[3:] (collinearity.py)."""
        return Pose(pose.station + step[:3], pose.cam_to_world @ rotation.expm_so3(step[3:]))

    def finish(self, pose):
        return Pose(pose.station, rotation.nearest_rotation(pose.cam_to_world))


def run(model, state, eps_position, eps_rotation, max_iter=100):
    """Iterate `model` from `state` to the least-squares optimum; a Result (the state in model units).

    eps_position in the scaled world units, eps_rotation in radians.
    """
    cost, evaluation = model.evaluate(state)
    if not math.isfinite(cost):
        return Result(state, 0, False, cost)
    eye = np.eye(model.size)
    lam, iterations, converged = 0.0, 0, False
    while iterations < max_iter and not converged:
        # The residuals and camera coordinates of the accepted state, kept from its cost evaluation.
        normal, rhs = model.normal_equations(state, evaluation)
        # Jacobi scaling keeps the solve accurate however the columns differ in size; damping adds
        # lambda to the scaled diagonal, i.e. lambda diag(N) (Levenberg-Marquardt).
        scale = 1.0 / np.sqrt(np.maximum(normal.diagonal(), 1e-300))
        scaled = normal * scale[:, None] * scale[None, :]
        while True:
            iterations += 1
            try:
                step = np.linalg.solve(scaled + lam * eye if lam else scaled, rhs * scale) * scale
            except np.linalg.LinAlgError:
                return Result(state, iterations, False, cost)
            dp, dr = step[:3], step[3:6]
            small = (
                math.sqrt(dp @ dp) < eps_position
                and math.sqrt(dr @ dr) < eps_rotation
                and (len(step) == 6 or np.abs(step[6:]).max() < INTRINSIC_TOLERANCE)
            )
            new = model.update(state, step)
            new_cost, new_evaluation = model.evaluate(new)
            if new_cost <= cost * (1.0 + ACCEPT_GROWTH):
                state, cost, evaluation = new, new_cost, new_evaluation
                lam = 0.0 if lam < 1e-6 else lam * 0.1
                converged = small
                break
            if small:
                # Below the checking values, but rounding made the cost grow: this is the optimum.
                converged = True
                break
            lam = max(lam * 10.0, 1e-4)
            if lam > 1e12 or iterations >= max_iter:
                return Result(state, iterations, False, cost)
    return Result(model.finish(state), iterations, converged, cost)


def refine(world, reduced, weights, station, cam_to_world, eps_position, eps_rotation, max_iter=100):
    """The pose-only least squares from (station, cam_to_world); a Result whose state is a Pose.

    world: centred, scaled control (N, 3); reduced: (N, 2) reduced photo coordinates; weights (N,).
    """
    model = PoseModel(world, reduced, weights)
    return run(model, Pose(station, cam_to_world), eps_position, eps_rotation, max_iter)
