# SPDX-License-Identifier: GPL-3.0-or-later
"""One photo solved from its control points, line segments and camera priors together.

The closed-form start (closed_forms/line_start.py, or the control points alone through solver.solve
when the lines cannot give a rotation), then one least squares over every point, segment and prior
(adjustment/lines.py with the one Levenberg-Marquardt driver, refine.run), its statistics
(statistics.compute, with the redundancy of all the rows), and data snooping over the points and the
segments (robustness/line_checks.py): the worst significant one is flagged and named, left out, and
the search repeated; the flagged ones stay in the result unless remove_outliers is set (as points).
What cannot be determined or looks wrong is said by robustness/line_diagnostics.py, and the result is
written by line_report.py.
"""

import math
from dataclasses import dataclass

import numpy as np

from . import line_report, solver
from .adjustment import lines, parameters, priors, refine, selfcal, statistics, weight_range
from .adjustment.fit import checking_values
from .closed_forms import line_start
from .errors import ResectionError
from .geometry import rotation
from .problem import Problem
from .robustness import line_ambiguity, line_checks, line_diagnostics

# Flag at most this share of the tested groups (the rest cannot be told apart from a wrong camera).
MAX_FLAGGED_SHARE = 0.3


@dataclass
class _Interior:
    focal_free: bool
    focal: float | None  # the fixed value, or a start (None: from the lines or the points)
    focal_how: str | None
    pp_free: bool
    pp: np.ndarray | None
    pp_how: str | None


def _interior(problem, spec):
    fp, pp = spec.focal_length, spec.principal_point
    if fp is not None:
        free = fp[1] > 0.0
        how = (
            f"focal length: the prior {fp[0]:.6g} +- {fp[1]:.3g}"
            if free
            else f"focal length: fixed at {fp[0]:.6g}"
        )
        focal = fp[0]
    else:
        free = problem.solve_focal or problem.principal_distance is None
        focal = problem.principal_distance
        how = None if free else f"focal length: fixed at {focal:.6g}"
    if pp is not None:
        pp_free = pp[1] > 0.0
        pp_value = np.asarray(pp[0], dtype=float)
        pp_how = "principal point: the prior" if pp_free else "principal point: fixed"
    else:
        pp_free = problem.solve_principal_point
        pp_value = None if pp_free else np.asarray(problem.principal_point, dtype=float)
        pp_how = None if pp_free else "principal point: fixed"
    return _Interior(free, focal, how, pp_free, pp_value, pp_how)


def _check_input(problem, segments):
    if np.any(problem.distortion) or problem.solve_distortion:
        raise ResectionError(
            "lines are solved for a photo without lens distortion: set k1, k2, k3 to zero and do not solve "
            "them (or undistort the photo first)"
        )
    names = set(problem.names)
    clash = [s.name for s in segments if s.name in names]
    if clash:
        raise ResectionError(
            f"line {clash[0]} has the name of a point: give lines and points different names"
        )


def _points_start(problem, spec, obs_world, obs_photo, interior):
    """(cam_to_world, station, focal, pp, how) from the control points (and the origin) alone."""
    pp = interior.pp if interior.pp is not None else np.asarray(problem.principal_point, dtype=float)
    focal_known = not interior.focal_free and interior.focal is not None
    sub = Problem(
        obs_world,
        obs_photo,
        principal_distance=interior.focal,
        principal_point=pp,
        solve_focal=not focal_known,
        image_size=problem.image_size,
        detect_outliers=False,
    )
    try:
        sol = solver.solve(sub)
    except ResectionError as error:
        raise ResectionError(
            "the lines do not give the camera's rotation (draw lines along two perpendicular axes, or one "
            f"horizontal axis and give the roll) and the control points do not give it either: {error}"
        ) from None
    return (
        sol.cam_to_world,
        sol.station,
        sol.principal_distance,
        pp,
        "rotation and position: from the control points",
    )


@dataclass
class _Setup:
    """What one adjustment needs: the observations in the scaled frames and the unknowns."""

    obs_world: np.ndarray  # (N, 3) world: the active control points and the origin
    obs_photo: np.ndarray
    obs_weights: np.ndarray
    obs_names: list
    segments: list  # the enabled Segments, in the model's order
    centroid: np.ndarray
    scale: float
    c0: float
    pp0: np.ndarray
    free: list
    prior_items: list
    eps_pos: float
    eps_rot: float


def _lines_of(setup, segments):
    n = len(segments)
    dirs = np.full((n, 3), np.nan)
    through = np.full((n, 2, 3), np.nan)
    is_through = np.zeros(n, dtype=bool)
    for i, s in enumerate(segments):
        if s.through is not None:
            through[i] = (s.through - setup.centroid) / setup.scale
            is_through[i] = True
        else:
            dirs[i] = s.direction
    ends = np.array([(s.ends - setup.pp0) / setup.c0 for s in segments]).reshape(n, 2, 2)
    sigma = np.array([s.sigma for s in segments], dtype=float)
    return lines.Lines([s.name for s in segments], ends, sigma, dirs, through, is_through)


def _model(setup, point_on, line_on):
    segs = [s for s, on in zip(setup.segments, line_on) if on]
    world = (setup.obs_world[point_on] - setup.centroid) / setup.scale
    obs = (setup.obs_photo[point_on] - setup.pp0) / setup.c0
    pri = priors.Priors(setup.prior_items, setup.centroid, setup.scale, setup.c0, setup.pp0)
    return lines.Model(
        world, obs, setup.obs_weights[point_on], _lines_of(setup, segs), pri, setup.free, setup.c0
    )


def _groups(model, point_on, line_on):
    """Row index groups (and what each is: ('point', i) or ('line', i)) of the model's rows."""
    out, kinds = [], []
    row = 0
    for i in np.flatnonzero(point_on):
        out.append(np.array([row, row + 1]))
        kinds.append(("point", int(i)))
        row += 2
    on = np.flatnonzero(line_on)
    through = model.lines.is_through
    # The model's line rows: the direction segments first (one row each), then the through ones (two).
    for k, i in enumerate(on):
        if not through[k]:
            out.append(np.array([row]))
            kinds.append(("line", int(i)))
            row += 1
    for k, i in enumerate(on):
        if through[k]:
            out.append(np.array([row, row + 1]))
            kinds.append(("line", int(i)))
            row += 2
    return out, kinds


def _world_jacobian(setup, model, state):
    jac = model.jacobian(state)
    factors = np.ones(12)
    factors[:3] = 1.0 / setup.scale
    factors[selfcal.FOCAL :] = 1.0 / setup.c0
    return jac, jac * factors[model.free][None, :]


def _adjust(setup, state, point_on, line_on, max_iter=100):
    model = _model(setup, point_on, line_on)
    result = refine.run(model, state, setup.eps_pos, setup.eps_rot, max_iter)
    return model, result


def _snoop(setup, state, point_on, line_on):
    """(flagged, state): the flagged groups, worst first, as (kind, index, T, F / critical), and the
    least squares of the others (against which a flagged segment's better axis is judged)."""
    point_on, line_on = point_on.copy(), line_on.copy()
    flagged = []
    limit = int(MAX_FLAGGED_SHARE * (point_on.sum() + line_on.sum()))
    while len(flagged) < limit:
        model, result = _adjust(setup, state, point_on, line_on)
        if not math.isfinite(result.cost):
            break
        state = result.state
        v = model.rows(state)
        jac = model.jacobian(state)
        groups, kinds = _groups(model, point_on, line_on)
        tests = line_checks.snoop(jac, v, groups)
        ratios = [f / crit if crit > 0 and not math.isnan(f) else 0.0 for _, f, crit in tests]
        worst = int(np.argmax(ratios)) if ratios else -1
        if worst < 0 or ratios[worst] <= 1.0:
            break
        kind, i = kinds[worst]
        flagged.append((kind, i, tests[worst][0], ratios[worst]))
        (point_on if kind == "point" else line_on)[i] = False
    return flagged, state


def solve(problem, segments, spec, signed=False):
    """The LineResult of a Problem (its control points, possibly none), Segments and PhotoPriors;
    ``signed``: the directions' signs are meant (line_start.start)."""
    _check_input(problem, segments)
    interior = _interior(problem, spec)
    active = problem.enabled & ~problem.check
    idx = np.flatnonzero(active)
    obs_world = problem.points_world[idx]
    obs_photo = problem.points_photo[idx]
    # Sigmas too small beside the others for float64 are held at the smallest it can weigh.
    segments, spec, obs_weights, held = weight_range.held(segments, spec, problem.weights[idx])
    obs_names = [problem.names[i] for i in idx]

    known_focal = None if interior.focal_free else (interior.focal, interior.focal_how)
    known_pp = None if interior.pp is None else (interior.pp, interior.pp_how)
    st = line_start.start(segments, spec, known_focal, known_pp, obs_world, obs_photo, signed)
    if st.principal_point is None:
        # No orthocentre: the image centre (or the given point) starts a principal point to be solved.
        known_pp = (np.asarray(problem.principal_point, dtype=float), None)
        st = line_start.start(segments, spec, known_focal, known_pp, obs_world, obs_photo, signed)
    if st.focal is None and interior.focal is not None:
        st = line_start.start(segments, spec, (interior.focal, None), known_pp, obs_world, obs_photo, signed)
    constraints = list(st.constraints)
    for how in (interior.focal_how, interior.pp_how):
        if not how:
            continue
        same = [i for i, c in enumerate(constraints) if c.startswith(how.split(":")[0])]
        if not same:
            constraints.append(how)
        elif "prior" in how:
            # A soft prior joins what the lines say: "focal length: from ... and the prior 1500 +- 20".
            constraints[same[0]] += " and" + how.split(":", 1)[1]
    if (
        interior.pp_free
        and spec.principal_point is None
        and not any(c.startswith("principal") for c in constraints)
    ):
        constraints.append("principal point: solved with the rest, from the image centre")
    warnings = held + list(st.warnings)
    if not any(s.enabled for s in segments) and not len(idx):
        raise ResectionError(
            "there is nothing to solve from: draw lines along the axes, or add control points"
        )
    if st.cam_to_world is None:
        pts_world = obs_world
        pts_photo = obs_photo
        if spec.origin is not None:
            pts_world = np.r_[obs_world, np.zeros((1, 3))]
            pts_photo = np.r_[obs_photo, spec.origin[0][None]]
        if len(pts_world) < 3:
            if st.focal is None and interior.focal_free:
                raise ResectionError(
                    line_diagnostics.undetermined_message(["focal_length"], spec, st.directions, False)
                )
            raise ResectionError(
                "the rotation is undetermined: draw lines along two perpendicular axes (or one horizontal "
                "axis "
                "and give the roll), or add control points"
            )
        r0, c0_station, f0, pp0, how = _points_start(problem, spec, pts_world, pts_photo, interior)
        st.cam_to_world, st.station, st.focal, st.principal_point = r0, c0_station, f0, pp0
        constraints.append(how)

    line_diagnostics.check_focal(problem, st.focal, segments, obs_photo)
    if spec.origin is not None:
        obs_world = np.r_[obs_world, np.zeros((1, 3))]
        obs_photo = np.r_[obs_photo, spec.origin[0][None]]
        obs_weights = np.r_[obs_weights, 1.0 / spec.origin[1] ** 2]
        obs_names = obs_names + ["origin"]
    enabled = [s for s in segments if s.enabled]
    free = list(selfcal.POSE) + ([selfcal.FOCAL] if interior.focal_free else [])
    free += [selfcal.PPX, selfcal.PPY] if interior.pp_free else []
    items = priors.photo_priors(spec, interior.focal_free, interior.pp_free)

    def setup_for(station):
        spread = [obs_world, station[None]] + [s.through for s in enabled if s.through is not None]
        cloud = np.concatenate(spread)
        centroid = cloud.mean(axis=0)
        scale = float(np.sqrt(np.mean(np.sum((cloud - centroid) ** 2, axis=1))))
        c0, pp0 = float(st.focal), np.asarray(st.principal_point, dtype=float)
        eps_pos, eps_rot = checking_values(problem.eps_position, problem.eps_rotation_arcsec, scale)
        return _Setup(
            obs_world,
            obs_photo,
            obs_weights,
            obs_names,
            enabled,
            centroid,
            scale,
            c0,
            pp0,
            free,
            items,
            eps_pos,
            eps_rot,
        )

    point_on = np.ones(len(obs_world), dtype=bool)
    line_on = np.ones(len(enabled), dtype=bool)
    # Every camera the lines allow (line_start: up to four half turns about world axes through the
    # origin). Lines, the origin and a reference distance fit each equally (line_ambiguity.py), so
    # they are adjusted, and compared, only when other data may tell them apart.
    starts = st.alternatives or [(st.cam_to_world, st.station)]
    symmetric = not len(idx) and spec.roll is None and spec.height is None
    symmetric = symmetric and not any(s.through is not None for s in enabled)

    def adjusted(k):
        r0, station0 = starts[k]
        setup = setup_for(station0)
        state0 = selfcal.State((station0 - setup.centroid) / setup.scale, r0, 1.0, np.zeros(2))
        return (setup, *_adjust(setup, state0, point_on, line_on))

    # The first direction with a vanishing point sets the sign (line_start.rotations), unless its
    # segments are parallel in the photo.
    first = next((g for g in st.directions if g.vp is not None), None)
    first = first.label if first is not None and first.vp.at_infinity else None
    pick, told = 0, []
    if len(starts) == 1:
        chosen = adjusted(0)
    elif symmetric:
        rotations, stations = zip(*starts)
        pick, told = line_ambiguity.choose(rotations, stations, [0.0] * len(starts), signed, first=first)
        chosen = adjusted(pick)
    else:
        tried = [adjusted(k) for k in range(len(starts))]
        rotations = [t[2].state.cam_to_world for t in tried]
        stations = [t[0].centroid + t[0].scale * t[2].state.station for t in tried]
        plane = spec.height[2] if spec.height is not None else 0.0
        pick, told = line_ambiguity.choose(
            rotations, stations, [t[2].cost for t in tried], signed, plane, first
        )
        chosen = tried[pick]
    warnings += told
    setup, model, result = chosen
    st.cam_to_world, st.station = starts[pick]
    if not math.isfinite(result.cost):
        raise ResectionError(
            "no camera fits these lines and points with the points in front of it: check the pairs"
            if len(idx)
            else "no camera fits these lines and priors: check the values and units of the origin, the "
            "reference distance and the camera height"
        )
    state = result.state
    jac, jw = _world_jacobian(setup, model, state)
    names = [parameters.NAMES[i] for i in model.free]
    normal = jw.T @ jw
    missing = line_checks.undetermined(normal, names)
    if missing:
        raise ResectionError(
            line_diagnostics.undetermined_message(missing, spec, st.directions, len(idx) > 0)
        )

    flagged, clean = _snoop(setup, state, point_on, line_on) if problem.detect_outliers else ([], state)
    if flagged and problem.remove_outliers:
        for kind, i, _, _ in flagged:
            (point_on if kind == "point" else line_on)[i] = False
        model, result = _adjust(setup, state, point_on, line_on)
        state = result.state
        jac, jw = _world_jacobian(setup, model, state)
        normal = jw.T @ jw
    v = model.rows(state)
    cost = float(v @ v)
    redundancy = len(v) - len(names)
    opk = rotation.opk_from_world_to_image(state.cam_to_world.T)
    stats = statistics.compute(normal, cost, 0, opk, redundancy=redundancy)
    if stats is None:
        missing = line_checks.undetermined(normal, names) or names
        raise ResectionError(
            line_diagnostics.undetermined_message(missing, spec, st.directions, len(idx) > 0)
        )
    if not any(line_ambiguity.UPSIDE_DOWN in w for w in told):  # it says Z does not run up the photo
        warnings += line_diagnostics.roll_warning(spec, state, segments)
    warnings += line_diagnostics.reference_warning(spec, setup, state)
    return line_report.report(
        problem,
        setup,
        state,
        result,
        stats,
        names,
        flagged,
        point_on,
        line_on,
        segments,
        st,
        constraints,
        warnings,
        clean,
    )
