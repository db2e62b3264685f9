# SPDX-License-Identifier: GPL-3.0-or-later
"""One photo solved from its control points, line segments and camera priors together.

The closed-form start (closed_forms/line_start.py, or the control points alone through solver.solve
when the lines cannot give a rotation), then one least squares over every point, segment and prior
(adjustment/lines.py with the one Levenberg-Marquardt driver, refine.run), its statistics
(statistics.compute, with the redundancy of all the rows), and data snooping over the points and the
segments (robustness/line_checks.py): the worst significant one is flagged and named, left out, and
the search repeated; the flagged ones stay in the result unless remove_outliers is set (as points).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from . import solver
from .adjustment import calibrated, lines, parameters, priors, refine, selfcal, statistics
from .adjustment.fit import ARCSEC, Fit
from .closed_forms import line_start, vanishing
from .errors import ResectionError
from .geometry import rotation
from .problem import DEFAULT_POSITION_TOLERANCE_RELATIVE, DEFAULT_ROTATION_TOLERANCE_ARCSEC, Problem, Solution
from .robustness import line_checks

# Flag at most this share of the tested groups (the rest cannot be told apart from a wrong camera).
MAX_FLAGGED_SHARE = 0.3
# A solved roll beyond this (degrees, without a roll prior) gets a warning: the axes may be swapped.
ROLL_WARNING_DEG = 45.0


@dataclass
class LineResult:
    solution: Solution
    lines: list  # per segment: name, residuals (2,) photo frame, rms, flag, enabled
    priors: list  # per prior: name, residual, normalised
    constraints: list = field(default_factory=list)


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
    """The flagged groups, worst first: a list of (kind, index, T, F / critical)."""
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
        ratios = [f / crit if math.isfinite(f) and crit > 0 else 0.0 for _, f, crit in tests]
        worst = int(np.argmax(ratios)) if ratios else -1
        if worst < 0 or ratios[worst] <= 1.0:
            break
        kind, i = kinds[worst]
        flagged.append((kind, i, tests[worst][0], ratios[worst]))
        (point_on if kind == "point" else line_on)[i] = False
    return flagged


def _better_axis(setup, state, segment):
    """The axis ("x", "y", "z") that fits a flagged segment far better than its own, or None."""
    if segment.through is not None:
        return None

    def rms(direction):
        single = lines.Lines(
            [segment.name],
            ((segment.ends - setup.pp0) / setup.c0)[None],
            np.array([segment.sigma]),
            np.asarray(direction, dtype=float)[None],
            np.full((1, 2, 3), np.nan),
            np.zeros(1, dtype=bool),
        )
        return float(np.abs(lines.line_residuals(single, state)).max() * setup.c0)

    own = rms(segment.direction)
    best = min((rms(vanishing.axis_vector(a)), a) for a in "xyz")
    if (
        best[0] < 0.2 * own
        and best[0] < 5.0 * segment.sigma
        and np.abs(segment.direction @ vanishing.axis_vector(best[1])) < 0.99
    ):
        return best[1]
    return None


def _undetermined_message(names, spec, groups_found, have_points):
    """Plain words for what the lines and priors leave open (line_checks.undetermined's names)."""
    infinite = [g for g in groups_found if g.vp is not None and g.vp.at_infinity]
    if "x0" in names or "y0" in names:
        return (
            "the principal point is undetermined: with vanishing points of only two directions (two-point "
            "perspective) it can be anywhere on a circle; give it as a prior (the image centre), or draw "
            "lines "
            "along a third, perpendicular axis"
        )
    if "focal_length" in names:
        if infinite:
            return (
                f"{infinite[0].vp.label} are parallel in the photo (their vanishing point is at infinity), "
                "so the "
                "focal length is undetermined: give a focal length prior (for example from EXIF)"
            )
        single = [g.label for g in groups_found if len(g.members) == 1]
        hint = (
            f" (the lines along {', '.join(single)}: one segment each, a vanishing point needs two)"
            if single
            else ""
        )
        return (
            "the focal length is undetermined: draw lines along two perpendicular axes, or give a focal "
            f"length prior{hint}"
        )
    if any(n in names for n in parameters.STATION):
        if spec.origin is not None and not have_points and spec.reference is None and spec.height is None:
            return "the scale is undetermined: add a reference distance, the camera height or a control point"
        return (
            "the camera's position is undetermined: mark the world origin and give a reference distance, "
            "or add "
            "control points"
        )
    return "the rotation is undetermined: draw lines along two perpendicular axes, or add control points"


def solve(problem, segments, spec):
    """The LineResult of a Problem (its control points, possibly none), Segments and PhotoPriors."""
    _check_input(problem, segments)
    interior = _interior(problem, spec)
    active = problem.enabled & ~problem.check
    idx = np.flatnonzero(active)
    obs_world = problem.points_world[idx]
    obs_photo = problem.points_photo[idx]
    obs_weights = problem.weights[idx]
    obs_names = [problem.names[i] for i in idx]

    known_focal = None if interior.focal_free else (interior.focal, interior.focal_how)
    known_pp = None if interior.pp is None else (interior.pp, interior.pp_how)
    st = line_start.start(segments, spec, known_focal, known_pp, obs_world, obs_photo)
    if st.principal_point is None:
        # No orthocentre: the image centre (or the given point) starts a principal point to be solved.
        known_pp = (np.asarray(problem.principal_point, dtype=float), None)
        st = line_start.start(segments, spec, known_focal, known_pp, obs_world, obs_photo)
    if st.focal is None and interior.focal is not None:
        st = line_start.start(segments, spec, (interior.focal, None), known_pp, obs_world, obs_photo)
    constraints = [c for c in st.constraints]
    for how in (interior.focal_how, interior.pp_how):
        if how and not any(c.startswith(how.split(":")[0]) for c in constraints):
            constraints.append(how)
    warnings = list(st.warnings)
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
                raise ResectionError(_undetermined_message(["focal_length"], spec, st.directions, False))
            raise ResectionError(
                "the rotation is undetermined: draw lines along two perpendicular axes (or one horizontal "
                "axis "
                "and give the roll), or add control points"
            )
        r0, c0_station, f0, pp0, how = _points_start(problem, spec, pts_world, pts_photo, interior)
        st.cam_to_world, st.station, st.focal, st.principal_point = r0, c0_station, f0, pp0
        constraints.append(how)

    _check_focal(problem, st.focal, segments, obs_photo)
    if spec.origin is not None:
        obs_world = np.r_[obs_world, np.zeros((1, 3))]
        obs_photo = np.r_[obs_photo, spec.origin[0][None]]
        obs_weights = np.r_[obs_weights, 1.0 / spec.origin[1] ** 2]
        obs_names = obs_names + ["origin"]
    enabled = [s for s in segments if s.enabled]
    spread = [obs_world, st.station[None]] + [s.through for s in enabled if s.through is not None]
    cloud = np.concatenate(spread)
    centroid = cloud.mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((cloud - centroid) ** 2, axis=1))))
    c0, pp0 = float(st.focal), np.asarray(st.principal_point, dtype=float)
    free = list(selfcal.POSE) + ([selfcal.FOCAL] if interior.focal_free else [])
    free += [selfcal.PPX, selfcal.PPY] if interior.pp_free else []
    items = _prior_items(spec, interior, scale)
    eps_pos = (
        DEFAULT_POSITION_TOLERANCE_RELATIVE if problem.eps_position is None else problem.eps_position / scale
    )
    eps_rot = (
        DEFAULT_ROTATION_TOLERANCE_ARCSEC
        if problem.eps_rotation_arcsec is None
        else problem.eps_rotation_arcsec
    ) * ARCSEC
    setup = _Setup(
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
    state0 = selfcal.State((st.station - centroid) / scale, st.cam_to_world, 1.0, np.zeros(2))
    point_on = np.ones(len(obs_world), dtype=bool)
    line_on = np.ones(len(enabled), dtype=bool)
    model, result = _adjust(setup, state0, point_on, line_on)
    if not math.isfinite(result.cost):
        raise ResectionError(
            "no camera fits these lines and points with the points in front of it: check the pairs"
        )
    state = result.state
    jac, jw = _world_jacobian(setup, model, state)
    names = [parameters.NAMES[i] for i in model.free]
    normal = jw.T @ jw
    missing = line_checks.undetermined(normal, names)
    if missing:
        raise ResectionError(_undetermined_message(missing, spec, st.directions, len(idx) > 0))

    flagged = _snoop(setup, state, point_on, line_on) if problem.detect_outliers else []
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
        raise ResectionError(_undetermined_message(missing, spec, st.directions, len(idx) > 0))
    warnings += _roll_warning(spec, state)
    warnings += _reference_warning(spec, setup, state)
    return _result(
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
    )


def _prior_items(spec, interior, scale):
    items = []
    if interior.focal_free and spec.focal_length is not None:
        items.append(priors.Prior("focal_length", spec.focal_length[0], spec.focal_length[1]))
    if interior.pp_free and spec.principal_point is not None:
        items.append(priors.Prior("principal_point", spec.principal_point[0], spec.principal_point[1]))
    if spec.roll is not None:
        items.append(priors.soft("roll", spec.roll[0], spec.roll[1], 1.0))
    if spec.height is not None:
        value, sigma, plane = spec.height
        items.append(priors.soft("height", value, sigma, value, {"plane": plane}))
    if spec.reference is not None:
        ref = spec.reference
        extra = {"axis": vanishing.axis_vector(ref["axis"]), "image": ref["image"]}
        items.append(priors.soft("reference", ref["length"], ref["sigma"], ref["length"], extra))
    return items


# A focal length outside this range of the photo's half-diagonal is no lens (fields of view of 179.9
# and 0.1 deg).
FOCAL_RANGE = (1e-3, 1e3)
# Reference image points farther than this many origin sigmas from the axis line through the origin
# get a warning; priors more than this many sigmas off the solution too.
OFF_LINE_SIGMAS = 5.0
PRIOR_SIGMAS = 4.0


def _check_focal(problem, focal, segments, photo):
    """One error for a focal length that no lens has, for the size of this photo."""
    if problem.image_size is not None:
        half = 0.5 * float(np.hypot(*problem.image_size))
    else:
        ends = [s.ends for s in segments] + [photo]
        pts = np.concatenate([np.reshape(e, (-1, 2)) for e in ends])
        half = float(np.max(np.linalg.norm(pts, axis=1))) if len(pts) else 0.0
    if half > 0.0 and not FOCAL_RANGE[0] * half <= focal <= FOCAL_RANGE[1] * half:
        fov = math.degrees(2.0 * math.atan(half / focal))
        raise ResectionError(
            f"the focal length {focal:.4g} is no lens for this photo (a diagonal field of view of {fov:.3g} "
            "deg): "
            "check its value and units (mm or px)"
        )


def _reference_warning(spec, setup, state):
    """A warning when the reference's image points are off the image of its axis through the origin."""
    if spec.reference is None or spec.origin is None:
        return []
    origin = (-setup.centroid / setup.scale - state.station) @ state.cam_to_world
    axis = vanishing.axis_vector(spec.reference["axis"]) @ state.cam_to_world
    line = np.cross(lines.homogeneous(origin[None], state)[0], lines.homogeneous(axis[None], state)[0])
    ends = ((spec.reference["image"] - setup.pp0) / setup.c0)[None]
    off = float(np.max(np.abs(lines.signed_distances(ends, line[None])))) * setup.c0
    if off > OFF_LINE_SIGMAS * spec.origin[1]:
        return [
            f"the reference distance's image points are {off:.3g} image units off the "
            f"{spec.reference['axis']} axis "
            "through the origin: place them on that line"
        ]
    return []


def _prior_warnings(prior_out):
    out = []
    for entry in prior_out:
        norm = entry["normalised"]
        if norm is None or entry["name"] == "origin":
            continue
        size = float(np.linalg.norm(np.atleast_1d(norm)))
        if size > PRIOR_SIGMAS:
            out.append(
                f"the {entry['name'].replace('_', ' ')} prior is {size:.1f} standard deviations off the "
                "solution: "
                "it contradicts the lines and points; check its value and sigma"
            )
    return out


def _roll_warning(spec, state):
    roll = priors.roll_deg(state.cam_to_world)
    if spec.roll is None and abs(roll) > ROLL_WARNING_DEG:
        return [
            f"the camera is rolled by {roll:.0f} deg (world Z does not run up the photo): if the photo is "
            "upright, the lines' axes are probably swapped; check which axis is vertical"
        ]
    return []


def _number(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else [float(v) for v in x]


def _result(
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
):
    station = setup.centroid + setup.scale * state.station
    focal = setup.c0 * state.f
    pp = setup.pp0 + setup.c0 * state.p
    fit = Fit(
        station,
        state.cam_to_world,
        focal,
        pp,
        np.zeros(3),
        result.iterations,
        result.converged,
        0.0,
        "",
        None,
        None,
    )
    residuals = calibrated.residuals(problem, fit, station)
    active = problem.enabled & ~problem.check
    idx = np.flatnonzero(active)
    flagged_points = [setup.obs_names[i] for kind, i, _, _ in flagged if kind == "point"]
    flagged_lines = {setup.segments[i].name for kind, i, _, _ in flagged if kind == "line"}
    for kind, i, _, ratio in flagged:
        if kind == "point":
            what = (
                f"the pair {setup.obs_names[i]}" if setup.obs_names[i] != "origin" else "the origin's pixel"
            )
            warnings.append(
                f"{what} looks wrong (it fits {math.sqrt(ratio):.1f} times worse than the noise allows): "
                "check it"
            )
            continue
        seg = setup.segments[i]
        better = _better_axis(setup, state, seg)
        hint = (
            f": it runs towards the {better} vanishing point; assign it to {better}"
            if better
            else ": check its axis and endpoints"
        )
        warnings.append(f"line {seg.name} does not fit the direction {seg.label} of the others{hint}")
    # Every segment's residuals at the solution, enabled or not (photo frame, image units).
    all_lines = lines.Lines(
        [s.name for s in segments],
        np.array([(s.ends - setup.pp0) / setup.c0 for s in segments]).reshape(-1, 2, 2),
        np.array([s.sigma for s in segments], dtype=float),
        np.array([np.full(3, np.nan) if s.through is not None else s.direction for s in segments]).reshape(
            -1, 3
        ),
        np.array(
            [
                (s.through - setup.centroid) / setup.scale
                if s.through is not None
                else np.full((2, 3), np.nan)
                for s in segments
            ]
        ).reshape(-1, 2, 3),
        np.array([s.through is not None for s in segments], dtype=bool),
    )
    line_res = lines.line_residuals(all_lines, state) * setup.c0 if segments else np.zeros((0, 2))
    line_out = []
    for s, r in zip(segments, line_res):
        line_out.append(
            {
                "name": s.name,
                "residuals": r,
                "rms": float(np.sqrt(np.mean(r * r))),
                "flag": "outlier" if s.name in flagged_lines else None,
                "enabled": s.enabled,
            }
        )
    pri = priors.Priors(setup.prior_items, setup.centroid, setup.scale, setup.c0, setup.pp0)
    prior_out = []
    for p in setup.prior_items:
        r = pri.residual(p, state)
        prior_out.append(
            {"name": p.name, "residual": r, "normalised": None if p.fixed else _number(r / p.sigma)}
        )
    if "origin" in setup.obs_names:
        k = setup.obs_names.index("origin")
        q = (setup.obs_world[k] - station) @ state.cam_to_world
        pred = pp - focal * q[:2] / q[2]
        r = setup.obs_photo[k] - pred
        prior_out.append(
            {
                "name": "origin",
                "residual": r,
                "normalised": float(np.linalg.norm(r) * math.sqrt(setup.obs_weights[k])),
            }
        )
    warnings += _prior_warnings(prior_out)
    v = residuals[idx] if len(idx) else np.zeros((0, 2))
    if len(idx):
        rms = float(np.sqrt(np.sum(v * v) / len(idx)))
    else:
        rms = float(np.sqrt(np.mean(line_res[line_on] ** 2))) if line_on.any() else 0.0
    flags = ["check" if problem.check[i] else None for i in range(len(problem.names))]
    for name in flagged_points:
        if name in problem.names:
            flags[problem.names.index(name)] = "outlier"
    if not result.converged:
        warnings.append(
            f"the refinement stopped after {result.iterations} iterations before the changes fell below the "
            "checking values; the result may not be the least-squares optimum"
        )
    std_intr = None
    if stats.std_extra is not None:
        extra = dict(zip(names[6:], stats.std_extra))
        std_intr = {
            "focal_length": extra.get("focal_length"),
            "principal_point": [extra["x0"], extra["y0"]] if "x0" in extra else None,
            "distortion": None,
        }
    checks = np.flatnonzero(problem.check & problem.enabled)
    check_rms = None
    if len(checks):
        cv = residuals[checks]
        check_rms = float(np.sqrt(np.nansum(cv * cv) / len(checks)))
    values = [station, state.cam_to_world, focal, pp, line_res, v]
    if not all(np.all(np.isfinite(np.asarray(x, dtype=float))) for x in values):
        raise ResectionError("the solve did not give finite numbers: check the units and the lines")
    s_var = None if stats.sigma0 is None else stats.sigma0**2
    solved = (["focal_length"] if selfcal.FOCAL in setup.free else []) + (
        ["principal_point"] if selfcal.PPX in setup.free else []
    )
    solution = Solution(
        station=station,
        cam_to_world=state.cam_to_world,
        omega_phi_kappa_deg=np.degrees(rotation.opk_from_world_to_image(state.cam_to_world.T)),
        iterations=result.iterations,
        converged=result.converged,
        seed_method="; ".join(constraints),
        seed_station=st.station,
        seed_cam_to_world=st.cam_to_world,
        residuals=residuals,
        rms=rms,
        sigma0=stats.sigma0,
        std_position=stats.std_position,
        std_opk_deg=stats.std_opk_deg,
        correlation=stats.correlation,
        covariance=None if s_var is None else s_var * stats.cofactor,
        warnings=warnings,
        principal_distance=focal,
        principal_point=pp,
        distortion=np.zeros(3),
        solved=solved,
        std_intrinsics=std_intr,
        parameter_names=names,
        full_correlation=stats.full_correlation,
        flags=flags,
        outliers=sorted(n for n in flagged_points if n in problem.names),
        swaps=[],
        check_rms=check_rms,
    )
    return LineResult(solution, line_out, prior_out, constraints)
