# SPDX-License-Identifier: GPL-3.0-or-later
"""Resection with interior orientation: focal length, principal point and radial distortion.

Stages, each starting from the last: (1) the focal length with the pose, (2) the principal point,
(3) the distortion terms. Parameters not asked for, or that the points cannot determine
(diagnostics.plan), stay fixed. The starts for a free focal length, cheapest first, until one ends in
a sound fit (residuals that plausible noise explains): the closed forms' own cameras (the DLT, the
plane homography: focal length and pose, focal_seed.py); their focal lengths (and the given value)
with the best pose for each; a scan of focal lengths. The lowest optimum of the starts tried is kept.
"""

import math

import numpy as np

from ..closed_forms import focal_seed, pose_search, seed, three_point
from ..geometry import collinearity, distortion, interior, spread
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


def closed_form_cameras(problem, ctx):
    """(focal, how it was found, start) from the closed forms and the given value.

    start: a seed.Candidate with the pose of the closed form (the DLT's projection matrix, the plane
    homography), in the frame of ctx, or None (the given value, or a pose with points behind).
    """
    rel = ctx.photo - problem.principal_point
    out = []
    sv = np.linalg.svd(ctx.world, compute_uv=False)
    if len(ctx.world) >= 6 and sv[2] > PLANAR * sv[0]:
        dlt = focal_seed.dlt_camera(ctx.world, rel)
        if dlt is not None:
            f, _, world_to_image, station = dlt
            cand = None if station is None else _candidate(ctx, station, world_to_image.T, "DLT")
            out.append((f, "DLT", cand))
    if sv[2] <= PLANAR * sv[0]:
        _, _, vt = np.linalg.svd(ctx.world, full_matrices=False)
        plane = focal_seed.planar_camera(ctx.world @ vt[:2].T, rel)
        if plane is not None:
            f, plane_to_image, t = plane
            cand = None
            if t is not None:
                # World to plane axes (u, v, their normal), then the plane's pose: M = R_plane E.
                axes = np.array([vt[0], vt[1], np.cross(vt[0], vt[1])])
                world_to_image = plane_to_image @ axes
                cand = _candidate(ctx, -world_to_image.T @ t, world_to_image.T, "plane homography")
            out.append((f, "plane homography", cand))
    if problem.principal_distance is not None:
        out.append((float(problem.principal_distance), "given value", None))
    return out


def _candidate(ctx, station, cam_to_world, method):
    """A closed-form pose as a seed.Candidate, or None when it puts a point behind the camera."""
    with np.errstate(all="ignore"):
        q = collinearity.camera_coordinates(ctx.world, station, cam_to_world)
    ok = bool(np.all(np.isfinite(q)) and np.all(q[:, 2] < 0.0))
    return seed.Candidate(station, cam_to_world, method, math.nan) if ok else None


def closed_form_agrees(problem, ctx, fit_):
    """True when a closed form's own camera has every point in front and the focal length of the fit
    (within 2 %), and the fit solved no other interior parameter.

    The DLT and the plane homography are projective fits, blind to the side of the camera a point is
    on: a pair behind the camera that a free focal length absorbed (solver._search) puts the closed
    form's camera far from the fit, or that point behind it.
    """
    same = np.array_equal(fit_.principal_point, problem.principal_point) and np.array_equal(
        fit_.k, problem.distortion
    )
    cameras = closed_form_cameras(problem, ctx) if same else []
    return any(c is not None and abs(f / fit_.principal_distance - 1.0) < 0.02 for f, _, c in cameras)


def focal_starts(problem, ctx):
    """(focal, how it was found) candidates: closed forms, the given value, then the scan."""
    return [(f, how) for f, how, _ in closed_form_cameras(problem, ctx)] + _scan(problem, ctx)


def _scan(problem, ctx):
    """The scan's (focal, "scan") values, over the fields of view of focal_seed.scan_values."""
    if problem.image_size is not None:
        half = 0.5 * float(np.hypot(*problem.image_size))
    else:
        rel = ctx.photo - problem.principal_point
        half = float(np.sqrt(np.max(np.sum(rel * rel, axis=1))))
    return [(float(f), "scan") for f in focal_seed.scan_values(half)]


def _sound(ctx, result):
    """True when a converged self-calibration leaves residuals that plausible noise explains.

    The same bound as for a pose (pose_search.SUSPICIOUS): an RMS residual within that fraction of the
    RMS spread of the photo points. Such a fit is the optimum the scan would also reach: the scan
    values are tried only for a start that failed or left residuals no noise explains.
    """
    if result is None or not result.converged:
        return False
    rms_spread = spread.rms_spread(ctx.photo)
    return math.sqrt(result.cost / float(np.sum(ctx.weights))) <= pose_search.SUSPICIOUS * rms_spread


def _given_up(ctx, result, give_up_rms):
    """True when the fit's RMS is at least give_up_rms (its cost is at most max w * sum v^2)."""
    if give_up_rms is None or result is None:
        return False
    return result.cost >= float(np.max(ctx.weights)) * len(ctx.idx) * give_up_rms**2


def _refined(ctx, starts, stages, pp0, k0, result=None):
    """The best self-calibration from `starts` ((c0, how, (cost, seed, pose fit)) each) through the
    stages, or `result` when none is better."""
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
            same = how in ("given", cand.method)  # the closed form gave the pose too: one name
            method = cand.method if same else f"{cand.method}; focal length from {how}"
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


def fit(problem, ctx, plan, give_up_rms=None):
    """Solve pose and the free interior parameters; returns a Fit, or None if nothing works.

    give_up_rms: an RMS (image units) at or above which the closed forms' fits are final, without the
    scan (the mirror check, as solver._fit_pose); None searches in full.
    """
    pp0 = np.asarray(problem.principal_point, dtype=float)
    k0 = np.asarray(problem.distortion, dtype=float)
    stages = selfcal.stages(plan)
    if not plan.focal:
        best = _pose_for_focal(ctx, float(problem.principal_distance), pp0, k0)
        starts = [(float(problem.principal_distance), "given", best)] if best is not None else []
        return _refined(ctx, starts, stages, pp0, k0)
    cameras = closed_form_cameras(problem, ctx)
    # A closed form's own pose and focal length are a start close to the optimum: when the
    # self-calibration from one ends in a sound fit, no other start can improve it.
    direct = [(f, how, (math.nan, cand, cand)) for f, how, cand in cameras if cand is not None]
    result = _refined(ctx, direct, stages, pp0, k0)
    if _sound(ctx, result):
        return result
    tried = []
    for f, how, _ in cameras:
        if any(abs(f / g - 1.0) < 0.02 for g, _, _ in tried):
            continue
        best = _pose_for_focal(ctx, f, pp0, k0, max_iter=12)
        if best is not None:
            tried.append((f, how, best))
    # Every closed-form focal length is also refined from the best pose for it (it is in the right
    # basin even when a focal error makes its fixed-focal fit poor); then, when none ends in a sound
    # fit, the scan.
    result = _refined(ctx, tried, stages, pp0, k0, result)
    if _sound(ctx, result) or _given_up(ctx, result, give_up_rms):
        return result
    # Only the most promising scan values (by their seed cost) are searched like the closed forms.
    closed = [g for g, _, _ in tried]
    scan_f = [f for f, _ in _scan(problem, ctx) if all(abs(f / g - 1.0) >= 0.02 for g in closed)]
    ranking = scan_costs(ctx, scan_f, pp0, k0)
    scan = []
    for j in np.argsort(ranking, kind="stable")[:SCAN_REFINED]:
        if not math.isfinite(ranking[j]):
            break
        best = _pose_for_focal(ctx, scan_f[j], pp0, k0, max_iter=12)
        if best is not None:
            scan.append((scan_f[j], "scan", best))
    scan.sort(key=lambda t: t[2][0])
    return _refined(ctx, scan, stages, pp0, k0, result)


def residuals(problem, fit_, station_world):
    """Observed minus computed photo coordinates of every point (image units), NaN if behind."""
    q = collinearity.camera_coordinates(problem.points_world, station_world, fit_.cam_to_world)
    with np.errstate(divide="ignore", invalid="ignore"):
        xu = collinearity.project(q)
        pred = fit_.principal_point + fit_.principal_distance * distortion.distort(xu, fit_.k)
    res = problem.points_photo - pred
    res[q[:, 2] >= 0.0] = np.nan
    return res
