# SPDX-License-Identifier: GPL-3.0-or-later
"""The result of a solve with lines (line_solver.py): the Solution of the contract, and per segment and
per prior their residuals, with the warnings of what was flagged."""

import math
from dataclasses import dataclass, field

import numpy as np

from .adjustment import calibrated, lines, priors, selfcal, statistics
from .adjustment.fit import Fit
from .errors import ResectionError
from .geometry import rotation
from .problem import Solution
from .robustness import line_diagnostics


@dataclass
class LineResult:
    solution: Solution
    lines: list  # per segment: name, residuals (2,) photo frame, rms, flag, enabled
    priors: list  # per prior: name, residual, normalised
    constraints: list = field(default_factory=list)


def _number(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else [float(v) for v in x]


def report(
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
):
    """The LineResult at the solution `state` of the adjustment (line_solver.solve's pieces): the
    Solution (points' residuals, statistics, interior), every segment's residuals, every prior's, and
    a warning for each flagged point or segment (its better axis judged at `clean`, the least squares
    without the flagged ones)."""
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
            size = (
                "the others fit exactly without it"
                if math.isinf(ratio)
                else (f"it fits {math.sqrt(ratio):.1f} times worse than the noise allows")
            )
            warnings.append(f"{what} looks wrong ({size}): check it")
            continue
        seg = setup.segments[i]
        better = line_diagnostics.better_axis(setup, clean, seg)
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
    warnings += line_diagnostics.prior_warnings(prior_out)
    warnings += line_diagnostics.large_sigma0(stats.sigma0, bool(flagged))
    v = residuals[idx] if len(idx) else np.zeros((0, 2))
    if len(idx):
        rms = float(np.sqrt(np.sum(v * v) / len(idx)))
    else:
        # line_on marks the enabled segments (setup.segments); line_res holds every segment.
        used = {s.name for s, on in zip(setup.segments, line_on) if on}
        taken = np.array([s.name in used for s in segments], dtype=bool)
        rms = float(np.sqrt(np.mean(line_res[taken] ** 2))) if taken.any() else 0.0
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
    finite = all(np.all(np.isfinite(np.asarray(x, dtype=float))) for x in values)
    if not (finite and statistics.finite(stats)):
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
