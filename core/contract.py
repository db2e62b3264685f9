# SPDX-License-Identifier: GPL-3.0-or-later
"""The JSON contract shared by the command line, the Blender add-on and the tests.

``solve_json(dict) -> dict`` is a thin layer over :func:`core.solver.solve`: it checks the input's
structure (missing fields, wrong types, unknown keys and units), converts pixel input to the photo
frame and back, and writes every output key. Keys and conventions are documented in README.md.
"""

import itertools
import math

import numpy as np

from . import line_input, line_solver, solver, validation
from .adjustment import parameters
from .errors import ResectionError
from .fields import as_flag, as_mapping, as_number, as_vector, required, shown
from .geometry import interior
from .problem import Problem

INPUT_KEYS = {
    "image_units",
    "image_size",
    "focal_length",
    "principal_point",
    "points",
    "convergence",
    "initial",
    "solve",
    "distortion",
    "remove_outliers",
    "detect_outliers",
    "lines",
    "priors",
    "signed_directions",
}
POINT_KEYS = {"name", "world", "image", "weight", "enabled", "check"}
SOLVE_KEYS = {"focal_length", "principal_point", "distortion"}
DISTORTION = parameters.DISTORTION
UNITS = ("mm", "px")


def convergence(data):
    """The optional `convergence` {position, rotation} of an input: (position, arcsec), None if absent."""
    eps_pos = eps_rot = None
    if "convergence" in data:
        conv = as_mapping(data["convergence"], "convergence", {"position", "rotation"})
        if "position" in conv:
            eps_pos = as_number(conv["position"], "convergence.position")
        if "rotation" in conv:
            eps_rot = as_number(conv["rotation"], "convergence.rotation")
        for v, key in ((eps_pos, "position"), (eps_rot, "rotation")):
            if v is not None and v <= 0.0:
                raise ResectionError(f"convergence.{key} must be positive, got {v}")
    return eps_pos, eps_rot


def problem_from_json(data):
    """The Problem of a JSON input dict, and the pixel image size (None for mm input)."""
    data = as_mapping(data, "the input", INPUT_KEYS)
    if "lines" in data or "priors" in data:
        # With lines and priors the control points are optional, and so is a focal length (then solved).
        data = {k: v for k, v in data.items() if k not in ("lines", "priors")}
        data.setdefault("points", [])
        if "focal_length" not in data:
            spec = data.get("solve", {})
            data["solve"] = {**spec, "focal_length": True} if isinstance(spec, dict) else spec
    units = required(data, "image_units", "the input")
    if units not in UNITS:
        raise ResectionError(f"unknown image_units {shown(units)}: use 'mm' or 'px'")
    size = None
    if units == "mm" and "image_size" in data:
        raise ResectionError(
            "image_size is given with image_units 'mm': it applies to pixel input only (mm photo "
            "coordinates have their origin at the centre of the photo); remove image_size, or give the "
            "image points in pixels with image_units 'px'"
        )
    if units == "px":
        if "image_size" not in data:
            raise ResectionError("image_units 'px' needs image_size [width, height] in pixels")
        size = as_vector(data["image_size"], 2, "image_size")
        if min(size) <= 0.0:
            raise ResectionError(f"image_size must be two positive numbers, got {shown(data['image_size'])}")
    solve_focal = solve_pp = False
    solve_dist = ()
    if "solve" in data:
        spec = as_mapping(data["solve"], "solve", SOLVE_KEYS)
        solve_focal = as_flag(spec.get("focal_length", False), "solve.focal_length")
        solve_pp = as_flag(spec.get("principal_point", False), "solve.principal_point")
        terms = spec.get("distortion", [])
        if not isinstance(terms, list) or any(t not in DISTORTION for t in terms):
            raise ResectionError(f"solve.distortion must be a list of 'k1', 'k2', 'k3', got {shown(terms)}")
        solve_dist = tuple(t for t in DISTORTION if t in terms)
    known = [0.0, 0.0, 0.0]
    if "distortion" in data:
        dist = as_mapping(data["distortion"], "distortion", set(DISTORTION))
        known = [as_number(dist.get(k, 0.0), f"distortion.{k}") for k in DISTORTION]
    if "focal_length" in data or not solve_focal:
        focal = as_number(required(data, "focal_length", "the input"), "focal_length")
        if focal <= 0.0:
            raise ResectionError(f"focal_length must be positive, got {focal}")
    else:
        focal = None
    if "principal_point" in data:
        pp = as_vector(data["principal_point"], 2, "principal_point")
        pp_photo = interior.pixel_to_photo(pp, size) if size else np.array(pp)
    else:
        pp_photo = np.zeros(2)

    points = required(data, "points", "the input")
    if not isinstance(points, list):
        raise ResectionError(f"points must be a list of point objects, got {type(points).__name__}")
    names, world, image, weights, enabled, check = _plain_points(points) or _points(points)
    image = np.array(image, dtype=float).reshape(-1, 2)
    if size and np.count_nonzero(enabled) >= 2:
        # Converted to the photo frame, pixels this close to each other become equal: say why.
        on = image[np.array(enabled)]
        spread = float(np.max(np.abs(on - on.mean(axis=0)))) if np.all(np.isfinite(on)) else math.inf
        if 0.0 < spread < validation.COINCIDENT * max(size):
            raise ResectionError(
                f"the image points lie within {spread:.3g} pixels of each other in a {size[0]:g} x "
                f"{size[1]:g} pixel photo: check that they are pixels (image_units 'px')"
            )
    photo = interior.pixel_to_photo(image, size) if size else image

    eps_pos, eps_rot = convergence(data)
    init_pos = init_opk = None
    if "initial" in data:
        init = as_mapping(data["initial"], "initial", {"position", "omega_phi_kappa"})
        init_pos = np.array(as_vector(required(init, "position", "initial"), 3, "initial.position"))
        init_opk = np.array(
            as_vector(required(init, "omega_phi_kappa", "initial"), 3, "initial.omega_phi_kappa")
        )
    problem = Problem(
        points_world=np.array(world, dtype=float).reshape(-1, 3),
        points_photo=photo,
        principal_distance=focal,
        principal_point=pp_photo,
        names=names,
        weights=np.array(weights, dtype=float),
        enabled=np.array(enabled, dtype=bool),
        eps_position=eps_pos,
        eps_rotation_arcsec=eps_rot,
        initial_station=init_pos,
        initial_opk_deg=init_opk,
        solve_focal=solve_focal,
        solve_principal_point=solve_pp,
        solve_distortion=solve_dist,
        distortion=known,
        image_size=tuple(size) if size else None,
        check=np.array(check, dtype=bool),
        remove_outliers=as_flag(data.get("remove_outliers", False), "remove_outliers"),
        detect_outliers=as_flag(data.get("detect_outliers", True), "detect_outliers"),
    )
    return problem, size


def _points(points):
    """(names, world, image, weights, enabled, check) of the point objects, each field checked in turn:
    the first bad one raises its ResectionError."""
    names, world, image, weights, enabled, check = [], [], [], [], [], []
    for i, p in enumerate(points):
        where = f"point #{i + 1}"
        p = as_mapping(p, where, POINT_KEYS)
        name = required(p, "name", where)
        if not isinstance(name, str) or not name:
            raise ResectionError(f"{where}: name must be a non-empty string, got {shown(name)}")
        where = f"point {name}"
        world.append(as_vector(required(p, "world", where), 3, f"{where}: world"))
        image.append(as_vector(required(p, "image", where), 2, f"{where}: image"))
        weights.append(as_number(p.get("weight", 1.0), f"{where}: weight"))
        enabled.append(as_flag(p.get("enabled", True), f"{where}: enabled"))
        check.append(as_flag(p.get("check", False), f"{where}: check"))
        names.append(name)
    return names, world, image, weights, enabled, check


def _float_rows(rows, length):
    """rows as an (N, length) float array if each is a list or tuple of `length` finite floats, else None."""
    if not set(map(type, rows)) <= {list, tuple} or not set(map(len, rows)) <= {length}:
        return None
    if not set(map(type, itertools.chain.from_iterable(rows))) <= {float}:
        return None
    a = np.array(rows, dtype=float).reshape(-1, length)
    return a if np.isfinite(a).all() else None


def _plain_points(points):
    """What _points gives, taken in whole columns when every point is plain (strings, floats and
    booleans, as the add-on writes them); None otherwise, and _points then checks (and names) each."""
    if not points or not all(
        type(p) is dict and p.keys() <= POINT_KEYS and "world" in p and "image" in p for p in points
    ):
        return None
    names = [p.get("name") for p in points]
    if not all(type(n) is str and n for n in names):
        return None
    world = _float_rows([p["world"] for p in points], 3)
    image = _float_rows([p["image"] for p in points], 2)
    weights = [p.get("weight", 1.0) for p in points]
    enabled = [p.get("enabled", True) for p in points]
    check = [p.get("check", False) for p in points]
    if world is None or image is None or _float_rows([weights], len(weights)) is None:
        return None
    if not all(type(f) is bool for f in enabled) or not all(type(f) is bool for f in check):
        return None
    return names, world, image, weights, enabled, check


# A pixel this far outside the photo (in image widths / heights past an edge) is no pick of it.
OUTSIDE_REFUSED = 1.0
OUTSIDE_WARNED = 1.0  # pixels past an edge that get a warning


def refuse_far_outside(px, size, names, enabled, where=""):
    """ResectionError naming the enabled picks (pixels (n, 2)) beyond OUTSIDE_REFUSED image sizes past
    an edge of the photo; returns the pixels past the nearer edge (n, 2)."""
    w, h = size
    past = np.maximum(np.maximum(-px, px - np.array([w, h])), 0.0)  # pixels past the nearer edge
    far = np.any(past > OUTSIDE_REFUSED * np.array([w, h]), axis=1) & enabled
    if far.any():
        raise ResectionError(
            f"{where}point {validation.name_list(np.asarray(names, dtype=object)[far])}: the image point "
            f"lies far outside the {w:g} x {h:g} pixel photo, so it cannot have been picked on it: check "
            "image_size, the order of u and v, and the units"
        )
    return past


def image_warnings(problem, size):
    """Warnings about pixel input (points outside the photo); ResectionError for points far outside."""
    if size is None:
        return []
    px = interior.photo_to_pixel(problem.points_photo, size)
    w, h = size
    names = np.asarray(problem.names, dtype=object)
    past = refuse_far_outside(px, size, names, problem.enabled)
    out = np.any(past > OUTSIDE_WARNED, axis=1) & problem.enabled
    if not out.any():
        return []
    return [
        f"the image point{'s' if out.sum() > 1 else ''} {validation.name_list(names[out])} "
        f"{'lie' if out.sum() > 1 else 'lies'} outside the {w:g} x {h:g} pixel photo (up to "
        f"{past[out].max():.3g} px past its edge): check image_size and the picks"
    ]


def _floats(a):
    return [float(x) for x in a]


def solution_to_json(problem, solution, size):
    """The output dict of the contract; pixel input gets pixel output (v down)."""
    units = "px" if size else "mm"
    res = solution.residuals
    if size:
        res = interior.photo_vectors_to_pixel(res)
        pp = interior.photo_to_pixel(solution.principal_point, size)
    else:
        pp = solution.principal_point
    residuals = []
    missing = np.isnan(res).any(axis=1).tolist()
    for name, r, gone, on, flag in zip(problem.names, res.tolist(), missing, problem.enabled, solution.flags):
        entry = {"name": name, "image": None if gone else r, "flag": flag}
        if not on:
            entry["enabled"] = False
        residuals.append(entry)
    corr_all = solution.full_correlation
    if corr_all is not None and not all(c is None or math.isfinite(c) for row in corr_all for c in row):
        # A parameter held by a prior of a vanishing sigma has no defined correlation: null, as in the
        # block's output, never an infinity in the JSON.
        corr_all = [[c if c is None or math.isfinite(c) else None for c in row] for row in corr_all]
    if size and corr_all is not None and "y0" in solution.parameter_names:
        # v0 = h/2 - y0 (interior.py): in pixels the principal point's v runs against the photo's y,
        # so its correlations with every other parameter change sign (null ones, undefined, stay null).
        k = list(solution.parameter_names).index("y0")
        corr_all = [
            [-c if (i == k) != (j == k) and c is not None else c for j, c in enumerate(row)]
            for i, row in enumerate(corr_all)
        ]
    std = None
    if solution.std_position is not None:
        std = {"position": solution.std_position, "omega_phi_kappa": solution.std_opk_deg}
        intr = solution.std_intrinsics or {}
        for key in ("focal_length", "principal_point", "distortion"):
            if intr.get(key) is not None:
                std[key] = intr[key]
    return {
        "position": _floats(solution.station),
        "rotation": [_floats(row) for row in solution.cam_to_world],
        "omega_phi_kappa": _floats(solution.omega_phi_kappa_deg),
        "focal_length": float(solution.principal_distance),
        "principal_point": _floats(pp),
        "distortion": dict(zip(DISTORTION, _floats(solution.distortion))),
        "solved": list(solution.solved),
        "image_units": units,
        "iterations": int(solution.iterations),
        "converged": bool(solution.converged),
        "seed": {
            "method": solution.seed_method,
            "position": _floats(solution.seed_station),
            "rotation": [_floats(row) for row in solution.seed_cam_to_world],
        },
        "residuals": residuals,
        "rms": float(solution.rms),
        "sigma0": solution.sigma0,
        "std_errors": std,
        "correlation": solution.correlation,
        "parameters": list(solution.parameter_names),
        "correlation_all": corr_all,
        "outliers": list(solution.outliers),
        "swaps": [list(pair) for pair in solution.swaps],
        "check_rms": solution.check_rms,
        "warnings": list(solution.warnings),
    }


def diagnose_json(data):
    """The plain-language warnings for an input before solving it (no solve); raises like solve_json.

    Checks the input as solve_json does, then says what the points cannot determine (solver.diagnose).
    """
    with np.errstate(all="ignore"):
        return _diagnose(data)


def _diagnose(data):
    problem, size = problem_from_json(data)
    validation.check_values(problem)
    outside = image_warnings(problem, size)
    if isinstance(data, dict) and ("lines" in data or "priors" in data):
        # What lines and priors determine is known only by solving them (line_solver.py): its warnings.
        return outside + _solve_lines(data, problem, size)["warnings"]
    return outside + solver.diagnose(problem)


def lines_from_json(data, problem, size):
    """The Segments and PhotoPriors of an input (empty when it has none)."""
    worlds = dict(zip(problem.names, problem.points_world))
    segments = line_input.segments_from_json(data.get("lines", []), size, worlds)
    spec = line_input.priors_from_json(data.get("priors"), size, worlds)
    if spec.distances or spec.axes:
        raise ResectionError(
            "priors.distances and priors.axes are for a block (adjust_json): in one photo, give the points' "
            "world coordinates instead"
        )
    return segments, spec


def _vector_out(r, size):
    r = np.asarray(r, dtype=float)
    if r.ndim == 0:
        return float(r)
    return _floats(interior.photo_vectors_to_pixel(r) if size else r)


def line_result_to_json(problem, result, size):
    """The output of a solve with lines: the usual keys, with lines, priors and constraints."""
    out = solution_to_json(problem, result.solution, size)
    out["lines"] = []
    for entry in result.lines:
        # The residuals are signed distances (left of the predicted line positive, as seen on the photo):
        # the same numbers in the photo and the pixel frames.
        line = {
            "name": entry["name"],
            "residuals": _floats(entry["residuals"]),
            "rms": entry["rms"],
            "flag": entry["flag"],
        }
        if not entry["enabled"]:
            line["enabled"] = False
        out["lines"].append(line)
    out["priors"] = []
    for entry in result.priors:
        norm = entry["normalised"]
        if norm is not None and np.ndim(norm):
            norm = _floats(norm)
        out["priors"].append(
            {"name": entry["name"], "residual": _vector_out(entry["residual"], size), "normalised": norm}
        )
    out["constraints"] = list(result.constraints)
    return out


def _solve_lines(data, problem, size):
    segments, spec = lines_from_json(data, problem, size)
    # The lines' direction signs meant as fSpy means them (each towards its vanishing point).
    signed = as_flag(data.get("signed_directions", False), "signed_directions")
    return line_result_to_json(problem, line_solver.solve(problem, segments, spec, signed), size)


def solve_json(data):
    """Solve the resection described by a JSON-style dict; returns the output dict.

    Raises ResectionError (with a message naming the problem and the points) on bad input.
    """
    # Overflow and invalid operations are handled where they matter (a final finiteness check);
    # numpy's RuntimeWarnings are noise for the caller.
    with np.errstate(all="ignore"):
        problem, size = problem_from_json(data)
        validation.check_values(problem)
        outside = image_warnings(problem, size)
        if isinstance(data, dict) and ("lines" in data or "priors" in data):
            out = _solve_lines(data, problem, size)
        else:
            out = solution_to_json(problem, solver.solve(problem), size)
    out["warnings"] = outside + out["warnings"]
    return out
