# SPDX-License-Identifier: GPL-3.0-or-later
"""Tie points from oriented photos: a linear intersection of the rays, then refined with cameras held.

1. Linear: the point closest to all its rays in the least-squares sense, sum_o (I - d_o d_o^T)
   (P - X0_o) = 0 for unit ray directions d_o in world coordinates (the midpoint method generalised
   to many rays; Hartley & Sturm 1997, "Triangulation", sec. 5.3; Hartley & Zisserman 2003, sec. 12.2
   for the linear family). One 3x3 system per point, all points at once.
2. Refined: Gauss-Newton on the reprojection error of the point alone (the cameras and lenses held),
   the optimal triangulation of Hartley & Zisserman sec. 12.1 for any number of views, with the
   point's 3x3 normal equations from the same derivatives as the adjustment (model.py).

The intersection angle of a point is the largest angle between two of its rays (found from the ray
farthest from the mean direction): nearly parallel rays fix the point badly in depth.
"""

import numpy as np

from ..block import model
from ..geometry import distortion

REFINE_ITERATIONS = 5


def camera_rays(block, state, obs):
    """Unit camera-frame rays (x_u, y_u, -1)/norm of observations `obs`, distortion removed."""
    out = np.empty((len(obs), 3))
    lenses = block.photo_lens[block.obs_photo[obs]]
    for lens in np.unique(lenses):
        sel = np.flatnonzero(lenses == lens)
        reduced = (block.obs_xy[obs[sel]] - state.pp[lens]) / state.focal[lens]
        ideal = distortion.undistort(reduced, state.k[lens])
        cam = np.concatenate([ideal, -np.ones((len(sel), 1))], axis=1)
        out[sel] = cam / np.linalg.norm(cam, axis=1)[:, None]
    return out


def ray_directions(block, state, obs):
    """Unit world directions of the rays of observations `obs` (the photo and lens of each)."""
    rays = camera_rays(block, state, obs)
    return np.einsum("oij,oj->oi", state.rotations[block.obs_photo[obs]], rays)


def _sum_by(index, values, n):
    flat = values.reshape(len(values), -1)
    return np.stack([np.bincount(index, flat[:, e], minlength=n) for e in range(flat.shape[1])], axis=1)


def linear(centres, directions, index, n):
    """Least-squares points of the rays (centres, directions) grouped by `index` (0..n-1)."""
    proj = np.eye(3)[None] - directions[:, :, None] * directions[:, None, :]
    a = _sum_by(index, proj, n).reshape(n, 3, 3)
    b = _sum_by(index, np.einsum("oij,oj->oi", proj, centres), n)
    points = np.full((n, 3), np.nan)
    ok = np.linalg.det(a) > 1e-12
    points[ok] = np.linalg.solve(a[ok], b[ok][:, :, None])[:, :, 0]
    return points


def angles(directions, index, n):
    """The intersection angle (radians) of every point's rays; 0 for a point with one ray."""
    mean = _sum_by(index, directions, n)
    mean /= np.maximum(np.linalg.norm(mean, axis=1), 1e-300)[:, None]
    cos_to_mean = np.sum(directions * mean[index], axis=1)
    far = np.full(n, -1)
    order = np.lexsort((cos_to_mean, index))  # per point, the ray farthest from the mean first
    first = np.ones(len(order), dtype=bool)
    first[1:] = index[order][1:] != index[order][:-1]
    far[index[order][first]] = order[first]
    cos_pair = np.sum(directions * directions[far[index]], axis=1)
    smallest = np.full(n, 1.0)
    np.minimum.at(smallest, index, cos_pair)
    return np.arccos(np.clip(smallest, -1.0, 1.0))


def refine(block, state, obs, index, points, iterations=REFINE_ITERATIONS):
    """Gauss-Newton on each point's reprojection error with the photos held; NaN where it fails."""
    points = points.copy()
    n = len(points)
    w = block.obs_weight[obs]
    photos = block.obs_photo[obs]
    lenses = block.photo_lens[photos]
    for _ in range(iterations):
        good = np.all(np.isfinite(points), axis=1)
        q = model.camera_coordinates(state, photos, np.nan_to_num(points[index]))
        back = (q[:, 2] >= 0.0) | ~good[index]
        behind = np.zeros(n, dtype=bool)
        behind[index[back]] = True
        q[back, 2] = -1.0
        v = block.obs_xy[obs] - model.predicted(state, lenses, q)
        _, _, jac = model.jacobians(state, photos, lenses, q)
        wj = jac * w[:, None, None]
        normal = _sum_by(index, np.einsum("oai,oaj->oij", wj, jac), n).reshape(n, 3, 3)
        rhs = _sum_by(index, np.einsum("oai,oa->oi", wj, v), n)
        ok = ~behind & (np.linalg.det(normal) > 0.0)
        step = np.zeros((n, 3))
        step[ok] = np.linalg.solve(normal[ok], rhs[ok][:, :, None])[:, :, 0]
        points[behind] = np.nan
        points += step
        if np.all(np.abs(step[ok]) <= 1e-12 * (1.0 + np.abs(points[ok]))):
            break
    return points


def in_front(block, state, obs, index, points):
    """True for the points in front of every photo that sees them."""
    ok = np.all(np.isfinite(points), axis=1)
    photos = block.obs_photo[obs]
    p = np.nan_to_num(points[index])
    q_z = np.einsum("oi,oi->o", p - state.stations[photos], state.rotations[photos][:, :, 2])
    bad = np.zeros(len(points), dtype=bool)
    np.logical_or.at(bad, index, q_z >= 0.0)
    return ok & ~bad
