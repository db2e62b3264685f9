# SPDX-License-Identifier: GPL-3.0-or-later
"""Space resection end to end: validate, normalise, seed, refine, and report.

The world coordinates are centred on the control centroid and scaled by their RMS spread, and the
photo coordinates reduced to the principal point and divided by the principal distance, before any
arithmetic: raw UTM coordinates (X ~ 430 000 m) then give the same answer as local ones, and the
stopping tests do not depend on the size of the coordinates.
"""

import dataclasses
import math

import numpy as np

from . import validation
from .adjustment import calibrated, parameters, selfcal, statistics, weight_range
from .adjustment.fit import Fit, context
from .closed_forms import pose_search, seed
from .errors import ResectionError
from .geometry import collinearity, distortion, interior, rotation
from .problem import Problem, Solution
from .robustness import diagnostics, robust


def _fit_pose(problem, ctx, give_up_rms=None):
    """The exterior orientation with the interior one known and no distortion (Rampal + Boge).

    give_up_rms: an RMS (image units) at or above which the refined rivals of the best seed triple
    are final; None searches in full.
    """
    c = float(problem.principal_distance)
    reduced = interior.reduced_coordinates(ctx.photo, c, problem.principal_point)
    rays = interior.rays(reduced)
    initial = None
    if problem.initial_station is not None:
        m = rotation.world_to_image_from_opk(*np.radians(problem.initial_opk_deg))
        station = (np.asarray(problem.initial_station, dtype=float) - ctx.centroid) / ctx.scale
        initial = seed.Candidate(station, m.T, "initial", float("nan"))
    give_up = None
    if give_up_rms is not None:
        # RMS >= give_up_rms whenever the weighted reduced cost reaches this (cost <= max w * sum v^2).
        give_up = float(np.max(ctx.weights)) * len(ctx.idx) * (give_up_rms / c) ** 2
    best, best_start, starts = pose_search.best_pose(
        ctx.world, reduced, rays, ctx.weights, ctx.eps_pos, ctx.eps_rot, initial=initial, give_up=give_up
    )
    if best is None:
        raise ResectionError(_no_solution_message(problem, ctx.idx, starts, ctx.world))
    return Fit(
        station=best.station,
        cam_to_world=best.cam_to_world,
        principal_distance=c,
        principal_point=np.asarray(problem.principal_point, dtype=float),
        k=np.zeros(3),
        iterations=best.iterations,
        converged=best.converged,
        cost=best.cost * c * c,
        seed_method=best_start.method,
        seed_station=best_start.station,
        seed_cam_to_world=best_start.cam_to_world,
    )


def _held_weights(problem):
    """(problem, warnings): the active points' weights held within what the pose refinement converges
    with (weight_range.held_point_weights), as the lines' solve and the block hold theirs, with a
    warning for each held."""
    active = problem.enabled & ~problem.check
    w = problem.weights[active]
    # Within POINTS_RATIO^-2 of each other, every weight is within it of the median: nothing is held.
    if not len(w) or np.maximum.reduce(w) <= np.minimum.reduce(w) / weight_range.POINTS_RATIO**2:
        return problem, []
    idx = np.flatnonzero(active)
    held, warnings = weight_range.held_point_weights(w, [problem.names[i] for i in idx.tolist()])
    weights = problem.weights.copy()
    weights[idx] = held
    return dataclasses.replace(problem, weights=weights), warnings


def _check_finite(fit, station, residuals, stats):
    """Never a NaN or an infinity in a result: an input at the edge of double precision is refused."""
    values = [station, fit.cam_to_world, residuals, [fit.principal_distance], fit.principal_point, fit.k]
    finite = bool(np.isfinite(np.concatenate([np.asarray(v, dtype=float).reshape(-1) for v in values])).all())
    if not (finite and statistics.finite(stats)):
        raise ResectionError(
            "the solve did not give finite numbers: the input is at the edge of double precision "
            "(check the units of the focal length and of the coordinates)"
        )


def _quick_pose(problem, active):
    """(station, cam_to_world) in world units for the interior orientation as given, no statistics."""
    ctx = context(problem, active)
    fit = _fit_pose(problem, ctx)
    return ctx.centroid + ctx.scale * fit.station, fit.cam_to_world


def diagnose(problem: Problem) -> list:
    """The plain-language warnings for a problem before solving it: what the points cannot determine.

    Checks the input as :func:`solve` does (raising ResectionError the same way), then says which
    requested interior parameters the points cannot determine (diagnostics.plan) and, when the focal
    length is free, whether the points are all at one depth (from a quick pose with the focal length
    given).
    """
    validation.check_values(problem)
    active = problem.enabled & ~problem.check
    checked = validation.check_geometry(problem, problem.initial_station is not None, active)
    plan = diagnostics.plan(problem, checked.idx, checked)
    warnings = list(plan.warnings)
    if plan.focal and problem.principal_distance is not None:
        # The depths need a pose: a quick one with the current focal length is close enough.
        try:
            station, cam_to_world = _quick_pose(problem, active)
        except ResectionError:
            return warnings
        depth = diagnostics.same_depth(problem, np.flatnonzero(active), station, cam_to_world)
        if depth:
            warnings.append(depth)
    return warnings


def solve(problem: Problem) -> Solution:
    """Find the exterior (and, if asked, interior) orientation of one photo.

    Raises ResectionError on bad input or when no camera fits the points.
    """
    return solve_bounded(problem, None)


def solve_bounded(problem: Problem, give_up_rms) -> Solution:
    """:func:`solve`, with the pose search cut short once its RMS is known to be >= give_up_rms.

    For a caller that only asks whether some camera fits far better than give_up_rms (the mirror
    check): the answer is then a camera, not necessarily the best one. None is :func:`solve`.
    """
    validation.check_values(problem)
    problem, held = _held_weights(problem)
    have_initial = problem.initial_station is not None
    active = problem.enabled & ~problem.check
    checked = validation.check_geometry(problem, have_initial, active)
    ctx = context(problem, active, checked)
    plan = diagnostics.plan(problem, ctx.idx, checked)
    warnings = held + list(plan.warnings)
    calibrating = plan.count > 0 or bool(np.asarray(problem.distortion).any())
    if calibrating and have_initial:
        warnings.append("the initial approximation is not used when interior parameters are solved")
    fit, failure = _first_fit(problem, ctx, plan, calibrating, give_up_rms)
    blunders = robust.Blunders()
    if problem.detect_outliers:
        blunders = _search(problem, ctx, fit, calibrating)
    outliers = [int(ctx.idx[i]) for i in blunders.outliers]
    behind = [int(ctx.idx[i]) for i in blunders.behind]
    swaps = [(int(ctx.idx[a]), int(ctx.idx[b])) for a, b in blunders.swaps]
    for a, b in swaps:
        outliers += [i for i in (a, b) if i not in outliers]
    if fit is None and not outliers:
        raise failure
    warnings += _blunder_warnings(problem, blunders, ctx, swaps)
    # A pair behind the camera cannot take part in the least squares (its collinearity equations
    # have no solution in front): it is always left out, the other flagged pairs only if asked.
    drop = list(outliers) if problem.remove_outliers else list(behind)
    if outliers and not drop and blunders.station is not None and not (calibrating and fit is None):
        # The least squares of every point, from the robust pose: wrong pairs can pull a fit from a
        # closed-form seed into a degenerate minimum that this start avoids.
        fit = _refit_from(problem, ctx, fit, blunders, ctx)
    if outliers and not drop and (fit is None or _degenerate(ctx, fit)):
        warnings.append("with the flagged pairs no camera is determined: they were left out")
        drop = list(outliers)
    if drop:
        robust_ctx = ctx
        active = active.copy()
        active[drop] = False
        checked = validation.check_geometry(problem, have_initial, active)
        ctx = context(problem, active, checked)
        plan = diagnostics.plan(problem, ctx.idx, checked)
        fit, failure = _first_fit(problem, ctx, plan, calibrating)
        if fit is None and blunders.station is not None and not calibrating:
            # The closed-form starts failed on the remaining points (other wrong pairs among them):
            # the robust pose is a start that they cannot spoil.
            fit = _refit_from(problem, ctx, fit, blunders, robust_ctx)
        if fit is None:
            raise failure

    free = selfcal.stages(plan)[-1]
    solved = selfcal.solved_names(plan)
    normal = statistics.normal_matrix(ctx, fit, free)
    opk = rotation.opk_from_world_to_image(fit.cam_to_world.T)
    stats = statistics.compute(normal, fit.cost, len(ctx.idx), opk)
    if stats is None:
        three = (
            "; with three points the camera is refined from the initial approximation alone: check it"
            if len(ctx.idx) < 4
            else ""
        )
        raise ResectionError(
            "these points do not determine the camera (the normal equations are singular): "
            "spread the points over the photo and in depth, or add points" + three
        )
    names = [parameters.NAMES[i] for i in free]  # free starts with the pose, 0-5
    station = ctx.centroid + ctx.scale * fit.station
    warnings += diagnostics.after(
        problem, ctx.idx, station, fit.cam_to_world, plan, names, stats.full_correlation
    )

    residuals = calibrated.residuals(problem, fit, station)
    v = residuals[ctx.idx]
    rms = float(np.sqrt(np.add.reduce(v * v, axis=None) / len(ctx.idx)))
    mirror = diagnostics.mirrored(problem, ctx.idx, rms, fit)
    warnings[:0] = mirror
    warnings += diagnostics.large_residuals(problem, ctx.idx, residuals, rms, bool(outliers), bool(mirror))
    checks = (problem.check & problem.enabled).nonzero()[0]  # np.flatnonzero
    check_rms = None
    if len(checks):
        cv = residuals[checks]
        check_rms = float(np.sqrt(np.nansum(cv * cv) / len(checks)))
    check = problem.check.tolist()
    flags = ["check" if check[i] else None for i in range(len(problem.names))]
    for i in outliers:
        flags[i] = "outlier"
    if not fit.converged:
        warnings.append(
            f"the refinement stopped after {fit.iterations} iterations before the changes fell "
            "below the checking values; the result may not be the least-squares optimum"
        )
    if not calibrating and fit.seed_method != "initial" and have_initial:
        warnings.append("the refinement from the initial approximation failed; the closed-form seed was used")
    std_intr = None
    if stats.std_extra is not None:
        extra = dict(zip(names[6:], stats.std_extra))
        std_intr = {
            "focal_length": extra.get("focal_length"),
            "principal_point": [extra["x0"], extra["y0"]] if "x0" in extra else None,
            "distortion": {k: extra[k] for k in distortion.NAMES if k in extra} or None,
        }
    _check_finite(fit, station, v, stats)  # v: the residuals of ctx.idx
    s_var = None if stats.sigma0 is None else stats.sigma0**2
    return Solution(
        station=station,
        cam_to_world=fit.cam_to_world,
        omega_phi_kappa_deg=np.degrees(opk),
        iterations=fit.iterations,
        converged=fit.converged,
        seed_method=fit.seed_method,
        seed_station=ctx.centroid + ctx.scale * fit.seed_station,
        seed_cam_to_world=fit.seed_cam_to_world,
        residuals=residuals,
        rms=rms,
        sigma0=stats.sigma0,
        std_position=stats.std_position,
        std_opk_deg=stats.std_opk_deg,
        correlation=stats.correlation,
        covariance=None if s_var is None else s_var * stats.cofactor,
        warnings=warnings,
        principal_distance=fit.principal_distance,
        principal_point=fit.principal_point,
        distortion=fit.k,
        solved=solved,
        std_intrinsics=std_intr,
        parameter_names=names,
        full_correlation=stats.full_correlation,
        flags=flags,
        outliers=[problem.names[i] for i in sorted(outliers)],
        swaps=[[problem.names[a], problem.names[b]] for a, b in swaps],
        check_rms=check_rms,
    )


def _refit_from(problem, ctx, fit, blunders, robust_ctx):
    """The pose-only least squares of the points of `ctx` from the robust pose; the better of the two.

    `fit` may be None (no closed-form start led to a camera); the robust pose is in the scaled frame
    of `robust_ctx`, carried here to the frame of `ctx`.
    """
    c = problem.principal_distance if fit is None else fit.principal_distance
    pp = problem.principal_point if fit is None else fit.principal_point
    k = problem.distortion if fit is None else fit.k
    obs = interior.reduced_coordinates(ctx.photo, c, pp)
    station = (robust_ctx.centroid + robust_ctx.scale * blunders.station - ctx.centroid) / ctx.scale
    state = selfcal.State(station, blunders.cam_to_world, 1.0, np.zeros(2), k)
    r = selfcal.refine_state(ctx.world, obs, ctx.weights, state, selfcal.POSE, ctx.eps_pos, ctx.eps_rot)
    cost = r.cost * c * c
    if not math.isfinite(cost):
        return fit
    if fit is not None and cost >= fit.cost and not _degenerate(ctx, fit):
        return fit
    if fit is None:
        return Fit(
            station=r.state.station,
            cam_to_world=r.state.cam_to_world,
            principal_distance=float(c),
            principal_point=np.asarray(pp, dtype=float),
            k=np.asarray(k, dtype=float),
            iterations=r.iterations,
            converged=r.converged,
            cost=cost,
            seed_method="robust",
            seed_station=station,
            seed_cam_to_world=blunders.cam_to_world,
        )
    return dataclasses.replace(
        fit,
        station=r.state.station,
        cam_to_world=r.state.cam_to_world,
        iterations=r.iterations,
        converged=r.converged,
        cost=cost,
    )


def _degenerate(ctx, fit):
    """True when the normal equations of the fit are singular (no camera is determined)."""
    return statistics.scaled_inverse(statistics.normal_matrix(ctx, fit, selfcal.POSE)) is None


def _first_fit(problem, ctx, plan, calibrating, give_up_rms=None):
    """(fit, None), or (None, the ResectionError) when no camera fits all the points of `ctx`."""
    try:
        return _fit(problem, ctx, plan, calibrating, give_up_rms), None
    except ResectionError as error:
        return None, error


def _search(problem, ctx, fit, calibrating):
    """The blunder search with the interior orientation of the fit, or as given if there is none.

    A self-calibration can absorb a pair behind the camera into absurd interior values (a focal
    length or a k1 far off), under which nothing looks wrong. So when it flags nothing, the search is
    repeated with the interior as given, then with the solved and the closed-form focal lengths
    (calibrated.focal_starts; one of those within 2 % of another is not repeated) without the solved
    principal point and distortion; a pair found behind the camera there is conclusive and those
    results are kept. None of these is needed when a closed form's own camera confirms the fit
    (calibrated.closed_form_agrees): then no pair behind the camera was absorbed.
    """
    given = _given_interior(problem)
    first = robust.detect(ctx, fit or given) if (fit or given) is not None else robust.Blunders()
    if not calibrating or fit is None or first.outliers:
        return first
    if calibrated.closed_form_agrees(problem, ctx, fit):
        return first
    others = [given] if given is not None else []
    k0 = np.asarray(problem.distortion, dtype=float)
    pp0 = np.asarray(problem.principal_point, dtype=float)
    focals = [fit.principal_distance]
    for f, how in calibrated.focal_starts(problem, ctx):
        # A closed form within 2 % of a focal length already searched repeats that search (the same
        # tolerance as for the starts, calibrated.fit); the given value is the given interior's.
        listed = focals + ([given.principal_distance] if given is not None else [])
        if how != "scan" and all(abs(f / g - 1.0) >= 0.02 for g in listed):
            focals.append(f)
    for f in focals:
        others.append(dataclasses.replace(fit, station=None, principal_distance=f, principal_point=pp0, k=k0))
    for interior_orientation in others:
        again = robust.detect(ctx, interior_orientation)
        if again.behind:
            return again
    return first


def _given_interior(problem):
    """The interior orientation as given, for a blunder search without a fit of all points, or None."""
    if problem.principal_distance is None:
        return None
    pp = np.asarray(problem.principal_point, dtype=float)
    return Fit(
        None,
        None,
        float(problem.principal_distance),
        pp,
        problem.distortion,
        0,
        False,
        math.inf,
        "",
        None,
        None,
    )


def _fit(problem, ctx, plan, calibrating, give_up_rms=None):
    if not calibrating:
        return _fit_pose(problem, ctx, give_up_rms)
    fit = calibrated.fit(problem, ctx, plan, give_up_rms)
    if fit is None:
        raise ResectionError("no camera fits these points: check the pairs")
    return fit


def _blunder_warnings(problem, blunders, ctx, swaps):
    """Plain words for every flagged pair: which, by how much, and what to do."""
    out = []
    swapped = {i for pair in swaps for i in pair}
    for a, b in swaps:
        out.append(
            f"{problem.names[a]} and {problem.names[b]} look swapped: each image point fits the other's "
            "control point; exchange their pairing"
        )
    noise = blunders.sigma
    for i in blunders.outliers:
        index = int(ctx.idx[i])
        if index in swapped:
            continue
        t, length = blunders.statistics.get(i, (None, None))
        if i in blunders.behind:
            out.append(
                f"the pair {problem.names[index]} looks wrong: its control point is behind the camera "
                "that the other pairs give; it was left out (check which point it should be paired with)"
            )
            continue
        size = f" ({length:.3g} image units, {math.sqrt(t):.0f} times what the noise explains)" if t else ""
        action = "it was left out" if problem.remove_outliers else "check it, or disable it"
        out.append(f"the pair {problem.names[index]} looks wrong{size}: {action}")
    if noise is not None and blunders.outliers:
        out.append(f"the noise of the other points is about {noise:.3g} image units")
    return out


def _no_solution_message(problem, idx, starts, world):
    """Explain a failure, naming the points that the best seed puts behind the camera."""
    if not starts:
        return "no starting orientation could be found for these points"
    if all(s.method == "initial" for s in starts) and len(idx) < 4:
        # Three points: the user's start is the only one (no closed form without a fourth point).
        return (
            "from the initial approximation no camera was found with every point in front of it: check "
            "its position and angles (omega, phi, kappa in degrees), or pair a fourth point so that no "
            "start is needed"
        )
    names = [problem.names[i] for i in idx]
    s = next((s for s in starts if s.method != "initial"), starts[0])
    q = collinearity.camera_coordinates(world, s.station, s.cam_to_world)
    behind = [names[i] for i in np.flatnonzero(q[:, 2] >= 0.0)]
    if behind:
        return (
            "no camera fits these points with all of them in front of it; "
            f"{validation.name_list(behind)} would be behind the camera: check these pairs"
        )
    return "the refinement did not converge from any closed-form start: check the pairs"
