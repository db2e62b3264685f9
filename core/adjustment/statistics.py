# SPDX-License-Identifier: GPL-3.0-or-later
"""A-posteriori statistics of the resection: sigma0, covariance, standard errors, correlations.

As in Boge (and Hallert), after the last iteration the normal matrix N = J^T W J of the full
collinearity equations gives the cofactor matrix Q = N^-1, the unit-weight standard error
sigma0 = sqrt(v^T W v / (2n - u)) for u unknowns and the covariance sigma0^2 Q. N is formed by the
refinement's builder (refine.normal_equations) in world and image units at the solution, for the
station, the local rotation (always regular) and any interior parameters solved, then carried to
omega-phi-kappa by the Jacobian of the angles, which is singular only at phi = +-90 deg: there omega
and kappa have no standard error (only their sum or difference is defined) and are reported as None.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import collinearity, rotation
from . import refine, selfcal

# The normal equations count as singular when their Jacobi-scaled condition number exceeds this.
SINGULAR_CONDITION = 1e13


@dataclass
class Statistics:
    sigma0: float | None
    cofactor: np.ndarray  # 6x6, (X0, Y0, Z0, omega, phi, kappa); angles in radians; NaN where undefined
    std_position: list | None
    std_opk_deg: list | None
    correlation: list | None
    std_extra: list | None = None  # the interior parameters after the pose, in their own units
    full_correlation: list | None = None


def normal_matrix(ctx, fit, free):
    """N in world and image units at the fit, for the pose (local rotation) and the free interior
    parameters `free` (selfcal layout): the statistics' normal matrix, by the refinement's builder.
    """
    c = fit.principal_distance
    if list(free) == list(selfcal.POSE) and not np.asarray(fit.k).any():
        # The pose-only Jacobian, without the distortion's chain rule (the same numbers, faster).
        q = collinearity.camera_coordinates(ctx.world, fit.station, fit.cam_to_world)
        jac = collinearity.jacobian(q, fit.cam_to_world).reshape(-1, 6) * c
        jac[:, :3] /= ctx.scale
    else:
        # The scaled model is obs / c: pose and distortion columns scale by c, focal and principal
        # point columns are already in image units per image unit; the station is in scaled world
        # units. (Each path keeps its own rounding: a self-calibration's N can be so ill-conditioned
        # that one ulp more or less in J moves its standard errors by 1e-9.)
        factors = np.array([c / ctx.scale] * 3 + [c] * 3 + [1.0, 1.0, 1.0] + [c] * 3)[list(free)]
        state = selfcal.State(fit.station, fit.cam_to_world, 1.0, np.zeros(2), fit.k)
        jac = selfcal.jacobian(ctx.world, state, free) * factors[None, :]
    return refine.normal_equations(jac, refine.pair_weights(ctx.weights))


def scaled_inverse(normal):
    """N^-1 by Jacobi scaling and Cholesky, or None when N is singular for the geometry."""
    d = normal.diagonal()
    if not np.minimum.reduce(d) > 0.0:  # every N_ii > 0 (a NaN fails too)
        return None
    s = 1.0 / np.sqrt(d)
    scaled = normal * s[:, None] * s[None, :]
    try:
        chol = np.linalg.cholesky(scaled)
    except np.linalg.LinAlgError:
        return None
    # cond(scaled) is about (max L_ii / min L_ii)^2 for its Cholesky factor L.
    diag = chol.diagonal()
    if (np.maximum.reduce(diag) / np.minimum.reduce(diag)) ** 2 > SINGULAR_CONDITION:
        return None
    inv_chol = np.linalg.inv(chol)
    return (inv_chol.T @ inv_chol) * s[:, None] * s[None, :]


def finite(stats):
    """True when every number the statistics report is finite (None, an undefined one, is allowed):
    a geometry at the edge of double precision can overflow them where the camera itself did not."""
    extra = [stats.sigma0, *(stats.std_position or []), *(stats.std_opk_deg or []), *(stats.std_extra or [])]
    extra += [x for row in stats.correlation or [] for x in row]  # the full one's output nulls an inf
    return all(x is None or math.isfinite(x) for x in extra)


def _nan_to_none(matrix):
    return [[None if x != x else x for x in row] for row in matrix.tolist()]


def compute(normal, weighted_ssr, n_points, opk, redundancy=None):
    """Statistics from N, the weighted residual sum of squares v^T W v (image units^2) and the angles.

    N is (6 + m) square: station, local rotation, then m interior parameters (passed through as they
    are). The redundancy is 2n - 6 - m, unless given (observations other than points: lines.py).
    """
    size = normal.shape[0]
    q_local = scaled_inverse(normal)
    if q_local is None:
        return None
    if redundancy is None:
        redundancy = 2 * n_points - size
    sigma0 = math.sqrt(weighted_ssr / redundancy) if redundancy > 0 else None
    g = refine.identity(size).copy()
    gimbal = abs(math.cos(opk[1])) < 1e-9
    if not gimbal:
        g[3:6, 3:6] = np.linalg.inv(rotation.local_from_opk_jacobian(*opk))
    cof = g @ q_local @ g.T
    if gimbal:
        # The angles are not differentiable functions of the rotation here (phi = asin(m31) at 1).
        cof[3:6, :] = np.nan
        cof[:, 3:6] = np.nan
    diag = cof.diagonal()
    with np.errstate(invalid="ignore"):
        corr = cof / np.sqrt(diag[:, None] * diag[None, :])  # np.outer(diag, diag)
    full = _nan_to_none(corr)
    correlation = [row[:6] for row in full[:6]]
    if sigma0 is None:
        return Statistics(None, cof, None, None, correlation, None, full)
    std = sigma0 * np.sqrt(diag)
    std_opk = [None if x != x else x for x in np.degrees(std[3:6]).tolist()]
    return Statistics(sigma0, cof, std[:3].tolist(), std_opk, correlation, std[6:].tolist(), full)
