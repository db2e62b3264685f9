# SPDX-License-Identifier: GPL-3.0-or-later
"""Resection with interior orientation: focal length, principal point and radial distortion.

Stages, each starting from the last: (1) the focal length with the pose, from every closed-form start
(focal_seed.py) and a scan, keeping the best; (2) the principal point; (3) the distortion terms.
Parameters not asked for, or that the points cannot determine (diagnostics.plan), stay fixed.
"""

import math

import numpy as np

from ..closed_forms import focal_seed, pose_search, seed, three_point
from ..geometry import collinearity, distortion, interior
from ..robustness.diagnostics import PLANAR
from . import selfcal
from .fit import Fit


def _pose_for_focal(ctx, c, pp, k, max_iter=100):
    """Best pose with the interior orientation fixed: (cost in image units^2, start, refinement)."""
    reduced = distortion.undistort(interior.reduced_coordinates(ctx.photo, c, pp), k)
    rays = interior.rays(reduced)
    best, start, _ = pose_search.best_pose(
        ctx.world, reduced, rays, ctx.weights, ctx.eps_pos, ctx.eps_rot, max_iter=max_iter
    )
    return None if best is None else (best.cost * c * c, start, best)


# Scan values whose fixed-focal pose is refined: the best by the closed-form seed cost (scan_costs).
SCAN_REFINED = 3


def scan_costs(ctx, focals, pp, k):
    """The best three-point seed cost (image units squared) of each focal length, solved in one batch.

    A cheap ranking of the scan: only the most promising values go through the full pose search
    (seeds from Rampal's equations and refinement), which costs a hundred times more per value.
    """
    rays3, world3, owner, reds = [], [], [], []
    triples = None
    for j, f in enumerate(focals):
        reduced = distortion.undistort(interior.reduced_coordinates(ctx.photo, f, pp), k)
        reds.append(reduced)
        rays = interior.rays(reduced)
        if triples is None or np.any(k):
            # Without distortion the reduced points of two focal lengths differ by a scale, which
            # leaves the choice of triples (arg-max of distances and areas) as it is.
            triples = seed.choose_triples(ctx.world, reduced, 1)
        for tri in triples:
            idx = list(tri)
            rays3.append(rays[idx])
            world3.append(ctx.world[idx])
            owner.append(j)
    best = np.full(len(focals), math.inf)
    if not owner:
        return best
    which, dist = three_point.slant_distances_batch(np.array(rays3), np.array(world3))
    if len(which) == 0:
        return best
    cam = np.array(rays3)[which] * dist[:, :, None]
    stations, rots = seed.triangle_orientation_batch(cam, np.array(world3)[which])
    focal_of = np.asarray(owner)[which]
    f = np.asarray(focals, dtype=float)[focal_of]
    reduced = np.array(reds)[focal_of]
    q = np.matmul(ctx.world[None] - stations[:, None], rots)
    with np.errstate(all="ignore"):
        v = reduced + q[:, :, :2] / q[:, :, 2:3]
        cost = np.sum(ctx.weights * np.sum(v * v, axis=2), axis=1) * f * f
    cost[~np.all(q[:, :, 2] < 0.0, axis=1) | ~np.isfinite(cost)] = math.inf
    np.minimum.at(best, focal_of, cost)
    return best


def focal_starts(problem, ctx):
    """(focal, how it was found) candidates: closed forms, the given value, then the scan."""
    rel = ctx.photo - problem.principal_point
    out = []
    sv = np.linalg.svd(ctx.world, compute_uv=False)
    if len(ctx.world) >= 6 and sv[2] > PLANAR * sv[0]:
        dlt = focal_seed.dlt_intrinsics(ctx.world, rel)
        if dlt is not None:
            out.append((dlt[0], "DLT"))
    if sv[2] <= PLANAR * sv[0]:
        _, _, vt = np.linalg.svd(ctx.world, full_matrices=False)
        f = focal_seed.planar_focal(ctx.world @ vt[:2].T, rel)
        if f is not None:
            out.append((f, "plane homography"))
    if problem.principal_distance is not None:
        out.append((float(problem.principal_distance), "given value"))
    if problem.image_size is not None:
        half = 0.5 * float(np.hypot(*problem.image_size))
    else:
        half = float(np.sqrt(np.max(np.sum(rel * rel, axis=1))))
    out += [(float(f), "scan") for f in focal_seed.scan_values(half)]
    return out


def fit(problem, ctx, plan):
    """Solve pose and the free interior parameters; returns a Fit, or None if nothing works."""
    pp0 = np.asarray(problem.principal_point, dtype=float)
    k0 = np.asarray(problem.distortion, dtype=float)
    if plan.focal:
        tried = []
        starts_all = focal_starts(problem, ctx)
        for f, how in starts_all:
            if how == "scan" or any(abs(f / g - 1.0) < 0.02 for g, _, _ in tried):
                continue
            best = _pose_for_focal(ctx, f, pp0, k0, max_iter=12)
            if best is not None:
                tried.append((f, how, best))
        # Only the most promising scan values (by their seed cost) are searched like the closed forms.
        closed = [g for g, _, _ in tried]
        scan_f = [
            f for f, how in starts_all if how == "scan" and all(abs(f / g - 1.0) >= 0.02 for g in closed)
        ]
        ranking = scan_costs(ctx, scan_f, pp0, k0)
        for j in np.argsort(ranking, kind="stable")[:SCAN_REFINED]:
            if not math.isfinite(ranking[j]):
                break
            best = _pose_for_focal(ctx, scan_f[j], pp0, k0, max_iter=12)
            if best is not None:
                tried.append((scan_f[j], "scan", best))
        # Every closed-form start is refined (it is in the right basin even when a focal error makes
        # its fixed-focal fit poor), and the three best scan values beside them.
        scan = sorted((t for t in tried if t[1] == "scan"), key=lambda t: t[2][0])
        starts = [t for t in tried if t[1] != "scan"] + scan[:3]
    else:
        best = _pose_for_focal(ctx, float(problem.principal_distance), pp0, k0)
        starts = [(float(problem.principal_distance), "given", best)] if best is not None else []
    stages = selfcal.stages(plan)
    result = None
    for c0, how, (_, cand, first) in starts:
        obs = interior.reduced_coordinates(ctx.photo, c0, pp0)
        state = selfcal.State(first.station, first.cam_to_world, 1.0, np.zeros(2), k0)
        iterations, converged = 0, True
        for free in stages:
            r = selfcal.refine_state(ctx.world, obs, ctx.weights, state, free, ctx.eps_pos, ctx.eps_rot)
            state, iterations, converged = r.state, iterations + r.iterations, r.converged
        cost = r.cost * c0 * c0
        if not math.isfinite(cost) or state.f <= 0.0:
            continue
        if result is None or cost < result.cost:
            method = cand.method if how == "given" else f"{cand.method}; focal length from {how}"
            result = Fit(
                station=state.station,
                cam_to_world=state.cam_to_world,
                principal_distance=c0 * state.f,
                principal_point=pp0 + c0 * state.p,
                k=state.k.copy(),
                iterations=iterations,
                converged=converged,
                cost=cost,
                seed_method=method,
                seed_station=cand.station,
                seed_cam_to_world=cand.cam_to_world,
            )
    return result


def residuals(problem, fit_, station_world):
    """Observed minus computed photo coordinates of every point (image units), NaN if behind."""
    q = collinearity.camera_coordinates(problem.points_world, station_world, fit_.cam_to_world)
    with np.errstate(divide="ignore", invalid="ignore"):
        xu = collinearity.project(q)
        pred = fit_.principal_point + fit_.principal_distance * distortion.distort(xu, fit_.k)
    res = problem.points_photo - pred
    res[q[:, 2] >= 0.0] = np.nan
    return res
