# SPDX-License-Identifier: GPL-3.0-or-later
"""The JSON contract of a block adjustment: ``adjust_json(dict) -> dict``.

Input: ``lenses`` [{name, focal_length, principal_point, distortion, solve}], ``control_points``
[{name, world, sigma (optional: one number or three, world units; without it the point is fixed)}],
``photos`` [{name, lens, image_units, image_size, points: [{name, image, weight, enabled, check}]}];
a point name that is not a control point is a tie point. Optional: ``convergence``,
``detect_outliers`` (default true), ``remove_outliers`` (default false), as for ``solve_json``;
``correlations`` (default false): add ``parameters`` and ``correlation_all``, the correlation matrix of
every pose and free lens parameter of the block.
Each photo may have ``lines`` along directions and ``priors`` (focal_length, principal_point, roll,
height on its camera; distances and axes between two points of the block, point_priors.py).

Output: ``photos`` (per photo what ``solve_json`` gives: position, rotation, omega_phi_kappa,
std_errors, correlation, residuals, rms, check_rms, and the lens values used), ``lenses`` (solved
values and standard errors), ``points`` [{name, kind, world, std_errors, covariance (3x3, world
units squared: the error ellipsoid), photos, intersection_angle, check_error (a control point
checked in 2 or more photos: its intersection from the check observations minus its known
position)}], ``sigma0``, ``redundancy``, ``outliers`` [{photo, name}], ``warnings``, ``iterations``,
``converged``, and with priors between points ``priors`` [{name, from, to, photo, residual,
normalised}]. Conventions (image units, pixel frame, omega-phi-kappa) are those of the single-photo
contract (README.md).

A weighted control point's sigma is in world units against image observations of unit weight in
image units (a priori sigma0 = 1 image unit): sigma 0.01 m beside weight-1 pixels means 0.01 m is
worth one pixel.
"""

import math
from types import SimpleNamespace

import numpy as np

from .. import line_input
from ..adjustment import lines, selfcal, weight_range
from ..adjustment.parameters import POSE
from ..contract import convergence, refuse_far_outside
from ..errors import ResectionError
from ..fields import as_flag, as_mapping, as_number, as_vector, required, shown
from ..geometry import interior, rotation
from ..robustness import line_diagnostics
from ..validation import (
    COINCIDENT,
    MAX_COORDINATE,
    MAX_DISTORTION,
    MAX_FIELD,
    MIN_SPREAD,
    MIN_WEIGHT,
    name_list,
)
from . import adjust, bootstrap, camera_rows, model, point_priors, statistics
from .model import LENS_PARAMETERS
from .observations import CONTROL, KIND_NAMES, TIE, WEIGHTED, Block, Lens

INPUT_KEYS = {
    "lenses",
    "control_points",
    "photos",
    "convergence",
    "detect_outliers",
    "remove_outliers",
    "correlations",
}
LENS_KEYS = {"name", "focal_length", "principal_point", "distortion", "solve"}
SOLVE_KEYS = {"focal_length", "principal_point", "distortion"}
CONTROL_KEYS = {"name", "world", "sigma"}
PHOTO_KEYS = {"name", "lens", "image_units", "image_size", "points", "lines", "priors"}
POINT_KEYS = {"name", "image", "weight", "enabled", "check"}
DISTORTION = ("k1", "k2", "k3")
UNITS = ("mm", "px")


def _list(value, what, empty_ok=False):
    if not isinstance(value, list):
        raise ResectionError(f"{what} must be a list, got {shown(value)}")
    if not value and not empty_ok:
        raise ResectionError(f"{what} is empty")
    return value


def _name(item, where):
    name = required(item, "name", where)
    if not isinstance(name, str) or not name:
        raise ResectionError(f"{where}: name must be a non-empty string, got {shown(name)}")
    return name


def _unique(names, what):
    seen, twice = set(), []
    for n in names:
        if n in seen:
            twice.append(n)
        seen.add(n)
    if twice:
        raise ResectionError(
            f"{what} {name_list(sorted(set(twice)))} appear more than once: names must be unique"
        )


def _bounded(values, what):
    """values, when none is beyond validation.MAX_COORDINATE (as the single photo's check_values:
    beyond it squares overflow, and no unit makes such numbers a camera or a survey)."""
    if any(abs(v) > MAX_COORDINATE for v in values):
        raise ResectionError(
            f"{what} is too large (beyond {MAX_COORDINATE:g}): check the units, or use a local origin"
        )
    return values


def _lens(item, i):
    where = f"lens #{i + 1}"
    item = as_mapping(item, where, LENS_KEYS)
    name = _name(item, where)
    where = f"lens {name}"
    free = []
    if "solve" in item:
        spec = as_mapping(item["solve"], f"{where}: solve", SOLVE_KEYS)
        if as_flag(spec.get("focal_length", False), f"{where}: solve.focal_length"):
            free.append(0)
        if as_flag(spec.get("principal_point", False), f"{where}: solve.principal_point"):
            free += [1, 2]
        terms = spec.get("distortion", [])
        if not isinstance(terms, list) or any(t not in DISTORTION for t in terms):
            raise ResectionError(
                f"{where}: solve.distortion must be a list of 'k1', 'k2', 'k3', got {shown(terms)}"
            )
        free += [3 + DISTORTION.index(t) for t in DISTORTION if t in terms]
    focal = None
    if "focal_length" in item or 0 not in free:
        focal = as_number(required(item, "focal_length", where), f"{where}: focal_length")
        if focal <= 0.0:
            raise ResectionError(f"{where}: focal_length must be positive, got {focal:g}")
        _bounded([focal], f"{where}: focal_length")
    k = np.zeros(3)
    if "distortion" in item:
        dist = as_mapping(item["distortion"], f"{where}: distortion", set(DISTORTION))
        k = np.array([as_number(dist.get(t, 0.0), f"{where}: distortion.{t}") for t in DISTORTION])
        if np.any(np.abs(k) > MAX_DISTORTION):
            raise ResectionError(
                f"{where}: distortion beyond any lens (|k| <= {MAX_DISTORTION:g}); Brown's coefficients "
                "act on image coordinates divided by the focal length"
            )
    pp = (
        _bounded(
            as_vector(item["principal_point"], 2, f"{where}: principal_point"), f"{where}: principal_point"
        )
        if "principal_point" in item
        else None
    )
    return Lens(name, "", None, focal, pp, k, tuple(free))


def _control(item, i):
    where = f"control point #{i + 1}"
    item = as_mapping(item, where, CONTROL_KEYS)
    name = _name(item, where)
    world = as_vector(required(item, "world", f"control point {name}"), 3, f"control point {name}: world")
    _bounded(world, f"control point {name}: world")
    sigma = None
    if "sigma" in item:
        raw = item["sigma"]
        what = f"control point {name}: sigma"
        sigma = [as_number(raw, what)] * 3 if not isinstance(raw, (list, tuple)) else as_vector(raw, 3, what)
        if min(sigma) <= 0.0:
            raise ResectionError(
                f"{what} must be positive (leave it out for a fixed point), got {shown(raw)}"
            )
        if min(sigma) < MIN_SPREAD or max(sigma) > MAX_COORDINATE:
            raise ResectionError(
                f"{what} {shown(raw)} is outside any survey's precision ({MIN_SPREAD:g} to "
                f"{MAX_COORDINATE:g}): check its units; leave it out for a fixed point"
            )
    return name, world, sigma


def _plain_point(pt):
    """(name, image, weight, enabled, check) of a point in the common form (name and two finite
    floats, nothing else), or None: a quick path for large blocks; anything else takes _point."""
    if type(pt) is not dict or len(pt) != 2:
        return None
    name, image = pt.get("name"), pt.get("image")
    if type(name) is not str or not name or type(image) is not list or len(image) != 2:
        return None
    u, v = image
    if type(u) is not float or type(v) is not float or not (abs(u) <= MAX_COORDINATE >= abs(v)):
        return None  # NaN fails the comparison too
    return name, image, 1.0, True, False


def _point(pt, where, photo_where):
    pt = as_mapping(pt, where, POINT_KEYS)
    pname = _name(pt, where)
    pw = f"{photo_where}, point {pname}"
    xy = _bounded(as_vector(required(pt, "image", pw), 2, f"{pw}: image"), f"{pw}: image")
    weight = as_number(pt.get("weight", 1.0), f"{pw}: weight")
    if weight <= 0.0:
        raise ResectionError(f"{pw}: weight must be positive (disable the point instead), got {weight:g}")
    if not MIN_WEIGHT <= weight <= MAX_COORDINATE:
        raise ResectionError(
            f"{pw}: weight must be a positive number from {MIN_WEIGHT:g} up to {MAX_COORDINATE:g}, "
            f"got {weight:g}"
        )
    enabled = as_flag(pt.get("enabled", True), f"{pw}: enabled")
    check = as_flag(pt.get("check", False), f"{pw}: check")
    return pname, xy, weight, enabled, check


def block_from_json(data):
    """The Block of a JSON input, and the per-photo pixel size (None for mm photos)."""
    data = as_mapping(data, "the input", INPUT_KEYS)
    lenses = [_lens(x, i) for i, x in enumerate(_list(required(data, "lenses", "the input"), "lenses"))]
    _unique([ln.name for ln in lenses], "the lenses")
    lens_index = {ln.name: i for i, ln in enumerate(lenses)}
    controls = [
        _control(x, i)
        for i, x in enumerate(_list(data.get("control_points", []), "control_points", empty_ok=True))
    ]
    _unique([c[0] for c in controls], "the control points")
    photos = _list(required(data, "photos", "the input"), "photos")
    names, sizes, photo_lens = [], [], []
    point_names = [c[0] for c in controls]
    point_index = {n: i for i, n in enumerate(point_names)}
    obs_photo, obs_point, obs_xy, obs_w, obs_on, obs_check = [], [], [], [], [], []
    line_specs, distances, axes = [], [], []
    held_by = {}  # (lens name, "focal_length" or "principal_point") -> (photo, value) of a fixed prior
    for p_i, photo in enumerate(photos):
        where = f"photo #{p_i + 1}"
        photo = as_mapping(photo, where, PHOTO_KEYS)
        name = _name(photo, where)
        where = f"photo {name}"
        lens_name = required(photo, "lens", where)
        if not isinstance(lens_name, str) or lens_name not in lens_index:
            raise ResectionError(
                f"{where}: unknown lens {shown(lens_name)}; the lenses are {name_list(sorted(lens_index))}"
            )
        lens = lenses[lens_index[lens_name]]
        units = required(photo, "image_units", where)
        if units not in UNITS:
            raise ResectionError(f"{where}: unknown image_units {shown(units)}: use 'mm' or 'px'")
        size = None
        if units == "px":
            size = tuple(as_vector(required(photo, "image_size", where), 2, f"{where}: image_size"))
            if min(size) <= 0.0:
                raise ResectionError(f"{where}: image_size must be two positive numbers, got {shown(size)}")
            _bounded(size, f"{where}: image_size")
        elif "image_size" in photo:
            raise ResectionError(
                f"{where}: image_size is given with image_units 'mm'; it applies to pixels only"
            )
        if lens.units and (lens.units, lens.size) != (units, size):
            raise ResectionError(
                f"{where}: its image_units and image_size differ from the other photos of lens {lens.name}: "
                "one lens is one camera, so its photos share them; give this photo its own lens"
            )
        lens.units, lens.size = units, size
        pts = _list(required(photo, "points", where), f"{where}: points")
        first = len(obs_xy)
        seen = set()
        for k, pt in enumerate(pts):
            fast = _plain_point(pt)
            if fast is None:
                fast = _point(pt, f"{where}, point #{k + 1}", where)
            pname, xy, weight, enabled, check = fast
            if pname in seen:
                raise ResectionError(f"{where}: point {pname} is picked more than once; keep one")
            seen.add(pname)
            if pname not in point_index:
                point_index[pname] = len(point_names)
                point_names.append(pname)
            obs_photo.append(p_i)
            obs_point.append(point_index[pname])
            obs_xy.append(xy)
            obs_w.append(weight)
            obs_on.append(enabled)
            obs_check.append(check)
        if size and len(obs_xy) > first:
            picked = [point_names[i] for i in obs_point[first:]]
            refuse_far_outside(np.array(obs_xy[first:]), size, picked, np.array(obs_on[first:]), f"{where}: ")
        _refuse_one_spot(obs_xy[first:], obs_on[first:], max(size) if size else lens.focal, units, where)
        if size and len(obs_xy) > first:
            obs_xy[first:] = interior.pixel_to_photo(np.array(obs_xy[first:]), size).tolist()
        names.append(name)
        sizes.append(size)
        photo_lens.append(lens_index[lens_name])
        line_specs.append(_photo_lines(photo, where, size, controls, lens, held_by))
        lens.photos.append(p_i)
    _unique(names, "the photos")
    # A lens of no photo is given back as it came; no observation reaches it to solve anything.
    unsolvable = [ln.name for ln in lenses if not ln.photos and (ln.free or ln.focal is None)]
    if unsolvable:
        raise ResectionError(
            f"the lens {name_list(unsolvable)} is used by no photo, so nothing can solve it: give a photo "
            "that lens, or remove it from the lenses"
        )
    obs_w, line_specs, held = _held(names, line_specs, obs_photo, obs_w, obs_on, obs_check)
    for name, spec in zip(names, line_specs):
        if spec:
            distances += [(name, d) for d in spec[1].distances]
            axes += [(name, a) for a in spec[1].axes]
    for ln in lenses:
        ln.units = ln.units or "mm"
        given = ln.pp
        ln.pp = (
            np.zeros(2)
            if given is None
            else (interior.pixel_to_photo(given, ln.size) if ln.size else np.asarray(given, dtype=float))
        )
    n = len(point_names)
    kind = np.full(n, TIE)
    world = np.full((n, 3), np.nan)
    sigma = np.zeros((n, 3))
    for i, (_, w, s) in enumerate(controls):
        world[i] = w
        kind[i] = CONTROL if s is None else WEIGHTED
        if s is not None:
            sigma[i] = s
    block = Block(
        lenses=lenses,
        photo_names=names,
        photo_lens=np.array(photo_lens, dtype=int),
        point_names=point_names,
        point_kind=kind,
        point_world=world,
        point_sigma=sigma,
        obs_photo=np.array(obs_photo, dtype=int),
        obs_point=np.array(obs_point, dtype=int),
        obs_xy=np.array(obs_xy, dtype=float).reshape(-1, 2),
        obs_weight=np.array(obs_w, dtype=float),
        obs_enabled=np.array(obs_on, dtype=bool),
        obs_check=np.array(obs_check, dtype=bool),
        point_index=point_index,
        camera_rows=[camera_rows.build(p, *spec) if spec else None for p, spec in enumerate(line_specs)],
        point_priors=point_priors.from_specs(distances, axes, point_index),
        warnings=held,
    )
    _check_lens_scale(block)
    return block, sizes


def _held(names, line_specs, obs_photo, obs_w, obs_on, obs_check):
    """(weights, line_specs, warnings) with the sigmas too small or too large beside the block's others
    held (weight_range.held, against the median image-unit sigma of the whole block: its normal
    equations weigh every photo's rows together)."""
    photo = np.array(obs_photo, dtype=int)
    weights = np.array(obs_w, dtype=float)
    usable = np.array(obs_on, dtype=bool) & ~np.array(obs_check, dtype=bool)
    empty = line_input.PhotoPriors()
    sigmas = list(1.0 / np.sqrt(weights[usable]))
    for spec in line_specs:
        if spec:
            sigmas += weight_range.image_sigmas(spec[0], spec[1], [])
    if not sigmas:
        return obs_w, line_specs, []
    median = float(np.median(sigmas))
    bounds = np.searchsorted(photo, np.arange(len(names) + 1))  # the observations are in photo order
    out, warnings = [], []
    for p, (name, spec) in enumerate(zip(names, line_specs)):
        mine = slice(bounds[p], bounds[p + 1])
        segments, pri = spec if spec else ([], empty)
        segments, pri, weights[mine], said = weight_range.held(
            segments, pri, weights[mine], median, f"photo {name}: "
        )
        out.append((segments, pri) if spec else None)
        warnings += said
    return weights, out, warnings


def _refuse_one_spot(xy, enabled, scale, units, where):
    """A photo whose enabled picks all lie at one spot (within validation.COINCIDENT of the image size,
    or of the focal length in mm) determines nothing, and its relative orientation would divide by
    their zero spread: refused, as a single photo's coincident image points are."""
    on = np.array(xy, dtype=float).reshape(-1, 2)[np.array(enabled, dtype=bool)]
    if len(on) < 2 or scale is None:
        return
    spread = float(np.max(np.abs(on - on.mean(axis=0))))
    if spread <= COINCIDENT * scale:
        raise ResectionError(
            f"{where}: its {len(on)} image points lie within {spread:.3g} {units} of each other: each "
            "point must be picked where the photo shows it (check the units of image and image_size)"
        )


def _check_lens_scale(block):
    """A focal length far too small for its photos' image points (rays beyond 179.9998 deg from the axis,
    validation.MAX_FIELD) is in the wrong units, as for a single photo."""
    for ln in block.lenses:
        if ln.focal is None or not ln.photos:
            continue
        xy = block.obs_xy[np.isin(block.obs_photo, ln.photos)]
        reach = float(np.sqrt(np.max(np.sum((xy - ln.pp) ** 2, axis=1)))) if len(xy) else 0.0
        if reach > MAX_FIELD * ln.focal:
            raise ResectionError(
                f"lens {ln.name}: the focal length {ln.focal:g} is far too small for image points {reach:g} "
                "image units from the principal point: check its units"
            )


def _hold(held_by, lens, what, value, where, shown_value):
    """Record that the photo `where` fixes `what` of `lens` at `value`; refused when another photo of
    the lens fixed it at another value (one lens is one camera: the last would silently win)."""
    key = (lens.name, what)
    if key in held_by and not np.allclose(held_by[key][1], value, rtol=1e-9, atol=0.0):
        other, first = held_by[key][0], held_by[key][1]
        raise ResectionError(
            f"{where}: priors.{what} fixes lens {lens.name} at {shown_value(value)}, and {other} fixes it at "
            f"{shown_value(first)}: the photos of one lens share one {what.replace('_', ' ')}; give them "
            "the same value, or a sigma, or give this photo its own lens"
        )
    held_by.setdefault(key, (where, value))


def _photo_lines(photo, where, size, controls, lens, held_by):
    """(Segments, PhotoPriors) of a block photo, or None; fixed lens priors lock the lens's values."""
    if "lines" not in photo and "priors" not in photo:
        return None
    worlds = {c[0]: c[1] for c in controls}
    segments = line_input.segments_from_json(photo.get("lines", []), size, worlds, where)
    spec = line_input.priors_from_json(photo.get("priors"), size, worlds, where)
    weighted = {c[0] for c in controls if c[2] is not None}
    for s in segments:
        soft = [n for n in (s.through_names or ()) if n in weighted]
        if soft:
            raise ResectionError(
                f"{where}: line {s.name} is on the 3D line through {s.through_names[0]} and "
                f"{s.through_names[1]}, and {soft[0]} is a weighted control point (it has a sigma): a line "
                "in a block goes through fixed control points only; give it without sigma, or use a "
                "direction"
            )
    if segments and (np.any(lens.k) or any(slot >= 3 for slot in lens.free)):
        raise ResectionError(
            f"{where}: lines are solved for a lens without distortion, and lens {lens.name} has (or solves) "
            "k1-k3: undistort the photo first, or leave its lines out"
        )
    if spec.focal_length is not None and spec.focal_length[1] == 0.0:
        _hold(held_by, lens, "focal_length", spec.focal_length[0], where, lambda v: f"{v:g}")
        lens.focal = spec.focal_length[0]  # fixed: held out of the unknowns
        lens.free = tuple(s for s in lens.free if s != 0)
    elif spec.focal_length is not None and lens.focal is None:
        lens.focal = spec.focal_length[0]  # the prior starts an unknown focal length
    if spec.principal_point is not None and spec.principal_point[1] == 0.0:
        given = interior.photo_to_pixel(spec.principal_point[0], size) if size else spec.principal_point[0]
        _hold(held_by, lens, "principal_point", np.asarray(given, dtype=float), where, _shown_point)
        lens.pp = list(given) if size else given
        lens.free = tuple(s for s in lens.free if s not in (1, 2))
    return segments, spec


def _shown_point(xy):
    return f"({xy[0]:g}, {xy[1]:g})"


def _options(data):
    eps_pos, eps_rot = convergence(data)
    return {
        "eps_position": eps_pos,
        "eps_rotation_arcsec": eps_rot,
        "detect_outliers": as_flag(data.get("detect_outliers", True), "detect_outliers"),
        "remove_outliers": as_flag(data.get("remove_outliers", False), "remove_outliers"),
    }


def _floats(a):
    return [float(x) for x in a]


def _none_nan(x):
    return None if x is None or not math.isfinite(x) else float(x)


def _check_tie_checks(block):
    """A check observation needs a known point: a tie point cannot be a check point."""
    bad = block.obs_check & (block.point_kind[block.obs_point] == TIE)
    if bad.any():
        labels = [block.label(o) for o in np.flatnonzero(bad)]
        raise ResectionError(
            f"{name_list(labels)}: a check point must be a control point (its world position is what is "
            "checked); untick check, or add the control point"
        )


def adjust_json(data):
    """Adjust the block of photos described by a JSON-style dict; returns the output dict.

    Raises ResectionError (a ValueError) with a message naming the problem on bad input.
    """
    with np.errstate(all="ignore"):
        block, sizes = block_from_json(data)
        wanted = as_flag(data.get("correlations", False), "correlations")
        _check_tie_checks(block)
        result = adjust.run(block, **_options(data))
        out = _output(block, sizes, result)
        if wanted:
            out.update(_correlations(block, result))
        return out


def _correlations(block, result):
    """``parameters`` (``<photo>.<X0 ... kappa>``, ``<lens>.<focal_length ... k3>``) and ``correlation_all``
    (their correlation matrix, null where undefined), the names spelled as the single photo's."""
    lay = result.layout
    names = [f"{block.photo_names[p]}.{n}" for p in lay.photos for n in POSE]
    for i, slots in enumerate(lay.lens_slots):
        names += [f"{block.lenses[i].name}.{LENS_PARAMETERS[s]}" for s in slots]
    pixel = [i for i, ln in enumerate(block.lenses) if ln.size]
    corr = statistics.camera_correlation(result.stats, lay, result.state, pixel)
    matrix = None if corr is None else [[_none_nan(x) for x in row] for row in corr.tolist()]
    return {"parameters": names, "correlation_all": matrix}


def _lens_output(block, lens_i, result):
    ln = block.lenses[lens_i]
    st = result.state
    pp = st.pp[lens_i]
    size = ln.size
    std = statistics.lens_std(result.stats, result.layout, lens_i)
    solved = [LENS_PARAMETERS[s] for s in result.layout.lens_slots[lens_i]]
    out = {
        "name": ln.name,
        "focal_length": _none_nan(st.focal[lens_i]),
        "principal_point": _floats(interior.photo_to_pixel(pp, size) if size else pp),
        "distortion": dict(zip(DISTORTION, _floats(st.k[lens_i]))),
        "image_units": ln.units,
        "solved": ["principal_point" if s in ("x0", "y0") else s for s in solved if s != "y0"],
        "std_errors": None,
    }
    if std is not None:
        e = {}
        if 0 in std:
            e["focal_length"] = std[0]
        if 1 in std:
            e["principal_point"] = [std[1], std[2]]
        ks = {DISTORTION[s - 3]: std[s] for s in (3, 4, 5) if s in std}
        if ks:
            e["distortion"] = ks
        out["std_errors"] = e
    return out


def _residuals_all(block, result):
    """Residuals (n_obs, 2) of every observation (photo frame), NaN where none can be computed."""
    st = result.state
    frame = result.orientation.frame
    in_layout = np.zeros(block.n_photos, dtype=bool)
    in_layout[result.layout.photos] = True
    res = np.full((len(block.obs_photo), 2), np.nan)
    known = np.zeros(block.n_points, dtype=bool)
    known[result.layout.free_points] = True
    control = block.point_kind == CONTROL
    known |= control
    pts = st.points.copy()
    pts[control] = frame.to_scaled(block.point_world[control])
    o = np.flatnonzero(in_layout[block.obs_photo] & known[block.obs_point])
    q = model.camera_coordinates(st, block.obs_photo[o], pts[block.obs_point[o]])
    front = q[:, 2] < 0.0
    o, q = o[front], q[front]
    res[o] = block.obs_xy[o] - model.predicted(st, block.photo_lens[block.obs_photo[o]], q)
    return res, in_layout


def _check_points(block, result, in_layout):
    """World position of every control point intersected from its check observations alone (with the
    adjusted photos held), or None: its difference from the known position is an independent check."""
    check = block.obs_check & block.obs_enabled
    points = np.zeros(block.n_points, dtype=bool)
    points[block.obs_point[check]] = True
    out = [None] * block.n_points
    if not points.any():
        return out
    pts, ok, _ = bootstrap.intersect(block, result.state, check, in_layout, points)
    for j in np.flatnonzero(ok & points):
        out[j] = result.orientation.frame.to_world(pts[j])
    return out


def _camera_rows_output(rows, st, p, lens, size, frame, flagged=()):
    """A photo's "lines" (residuals in image units, left of the predicted line positive; "flag":
    "outlier" for the names in `flagged`) and "priors"."""
    state = selfcal.State(st.stations[p], st.rotations[p], st.focal[lens], st.pp[lens])
    out = {"lines": [], "priors": []}
    line_set = camera_rows.lines_in_frame(rows, frame.centroid, frame.scale)
    if line_set is not None:
        res = lines.line_residuals(line_set, state)
        for name, r in zip(line_set.names, res):
            out["lines"].append(
                {
                    "name": name,
                    "residuals": _floats(r),
                    "rms": float(np.sqrt(np.mean(r * r))),
                    "flag": "outlier" if name in flagged else None,
                }
            )
    pri = camera_rows.frame_priors(rows, frame.centroid, frame.scale)
    for item in rows.priors:
        r = np.asarray(pri.residual(item, state), dtype=float)
        if item.name in ("principal_point", "origin") and size:
            r = interior.photo_vectors_to_pixel(r)
        value = float(r) if r.ndim == 0 else _floats(r)
        norm = float(r / item.sigma) if r.ndim == 0 else _floats(r / item.sigma)
        out["priors"].append(
            {"name": item.name, "residual": value, "normalised": None if item.fixed else norm}
        )
    return out


def _output(block, sizes, result):
    _finite(block, result)
    st, lay, stats = result.state, result.layout, result.stats
    frame = result.orientation.frame
    res_all, in_layout = _residuals_all(block, result)
    outlier_set = set(result.outliers)
    local = {int(p): i for i, p in enumerate(lay.photos)}
    photos, prior_warnings = [], []
    for p, name in enumerate(block.photo_names):
        lens = block.photo_lens[p]
        entry = {"name": name, "lens": block.lenses[lens].name, "oriented": bool(in_layout[p])}
        obs = np.flatnonzero(block.obs_photo == p)
        size = sizes[p]
        vs = res_all[obs]
        if size is not None:
            vs = interior.photo_vectors_to_pixel(vs)
        residuals = []
        for o, v, gone, on, check in zip(
            obs.tolist(),
            vs.tolist(),
            np.isnan(vs).any(axis=1).tolist(),
            block.obs_enabled[obs].tolist(),
            block.obs_check[obs].tolist(),
        ):
            flag = "outlier" if o in outlier_set else ("check" if check else None)
            r = {"name": block.point_names[block.obs_point[o]], "image": None if gone else v, "flag": flag}
            if not on:
                r["enabled"] = False
            residuals.append(r)
        entry["residuals"] = residuals
        if not in_layout[p]:
            photos.append(entry)
            continue
        i = local[p]
        used = np.flatnonzero(result.active & (block.obs_photo == p))
        v = res_all[used]
        checks = obs[block.obs_check[obs] & block.obs_enabled[obs] & ~np.isnan(res_all[obs, 0])]
        cov = statistics.pose_covariance(stats, lay, i, st, frame)
        std, corr = None, None
        if cov is not None:
            d = np.diag(cov)
            std = {
                "position": _floats(np.sqrt(d[:3])),
                "omega_phi_kappa": [
                    None if not math.isfinite(x) else float(np.degrees(np.sqrt(x))) for x in d[3:]
                ],
            }
            with np.errstate(invalid="ignore", divide="ignore"):
                c = cov / np.sqrt(np.outer(d, d))
            corr = [[_none_nan(x) for x in row] for row in c.tolist()]
        pp = st.pp[lens]
        entry.update(
            {
                "position": _floats(frame.to_world(st.stations[p])),
                "rotation": [_floats(row) for row in st.rotations[p]],
                "omega_phi_kappa": _floats(np.degrees(_opk(st.rotations[p]))),
                "focal_length": float(st.focal[lens]),
                "principal_point": _floats(interior.photo_to_pixel(pp, size) if size else pp),
                "distortion": dict(zip(DISTORTION, _floats(st.k[lens]))),
                "image_units": "px" if size else "mm",
                "method": result.orientation.method[p],
                "std_errors": std,
                "correlation": corr,
                "rms": float(np.sqrt(np.sum(v * v) / len(used))) if len(used) else None,
                "check_rms": float(np.sqrt(np.sum(res_all[checks] ** 2) / len(checks)))
                if len(checks)
                else None,
            }
        )
        if block.camera_rows and block.camera_rows[p] is not None:
            flagged = {name for q, name in result.line_outliers if q == p}
            entry.update(_camera_rows_output(block.camera_rows[p], st, p, lens, size, frame, flagged))
            # A prior the solution leaves far off, in the single photo's words (line_report.py).
            prior_warnings += [f"photo {name}: {w}" for w in line_diagnostics.prior_warnings(entry["priors"])]
        photos.append(entry)
    check_pos = _check_points(block, result, in_layout)
    pcov = statistics.point_covariance(stats, frame)
    pstd = statistics.point_std(stats, frame)
    free_pos = {int(j): i for i, j in enumerate(lay.free_points)}
    points = []
    used = np.flatnonzero(result.active)
    used = used[np.argsort(block.obs_point[used], kind="stable")]
    bounds = np.searchsorted(block.obs_point[used], np.arange(block.n_points + 1))
    for j, name in enumerate(block.point_names):
        obs = used[bounds[j] : bounds[j + 1]]
        kind = int(block.point_kind[j])
        cov = None
        if kind == TIE and j not in free_pos:
            world, std = None, None
        elif j in free_pos:
            world = _floats(frame.to_world(st.points[j]))
            std = None if pstd is None else _floats(pstd[free_pos[j]])
            cov = None if pcov is None else [_floats(row) for row in pcov[free_pos[j]]]
        else:
            world, std = _floats(block.point_world[j]), None
        angle = result.orientation.angles[j]
        points.append(
            {
                "name": name,
                "kind": KIND_NAMES[kind],
                "world": world,
                "std_errors": std,
                "covariance": cov,
                "photos": [block.photo_names[p] for p in block.obs_photo[obs]],
                "intersection_angle": None if not math.isfinite(angle) else float(np.degrees(angle)),
                "check_error": None if check_pos[j] is None else _floats(check_pos[j] - block.point_world[j]),
            }
        )
    checks = np.flatnonzero(block.obs_check & block.obs_enabled & ~np.isnan(res_all[:, 0]))
    out = {
        "photos": photos,
        "lenses": [_lens_output(block, i, result) for i in range(len(block.lenses))],
        "points": points,
        "sigma0": stats.sigma0,
        "redundancy": int(stats.redundancy),
        "outliers": [
            {"photo": block.photo_names[block.obs_photo[o]], "name": block.point_names[block.obs_point[o]]}
            for o in result.outliers
        ]
        + [{"photo": block.photo_names[p], "name": name, "kind": "line"} for p, name in result.line_outliers],
        "check_rms": float(np.sqrt(np.sum(res_all[checks] ** 2) / len(checks))) if len(checks) else None,
        "iterations": int(result.iterations),
        "converged": bool(result.converged),
        "warnings": list(result.warnings) + _outlier_warnings(block, result) + prior_warnings,
    }
    if block.point_priors:
        worlds = [p["world"] for p in points]
        out["priors"] = point_priors.output(
            block.point_priors, [None if w is None else np.array(w) for w in worlds]
        )
        out["warnings"] += point_priors.unmet(
            block.point_priors, [None if w is None else np.array(w) for w in worlds]
        )
        out["warnings"] += [
            f"priors.{'distances' if e['name'] == 'distance' else 'axes'} {e['from']}-{e['to']} (photo "
            f"{e['photo']}) took no part: a point of it is not in the adjustment (a tie point needs 2 photos)"
            for e in out["priors"]
            if e["residual"] is None
        ]
    return out


def _opk(cam_to_world):
    return np.array(rotation.opk_from_world_to_image(cam_to_world.T))


def _line_warnings(block, result):
    """One warning per flagged segment, with the axis it fits instead (line_diagnostics.better_axis),
    in the words of the single photo's (line_report.py)."""
    out = []
    st = result.state
    unscaled = SimpleNamespace(pp0=np.zeros(2), c0=1.0)  # the block's segments are in image units
    for p, name in result.line_outliers:
        seg = next(s for s in block.camera_rows[p].segments if s.name == name)
        lens = block.photo_lens[p]
        state = selfcal.State(st.stations[p], st.rotations[p], st.focal[lens], st.pp[lens])
        better = line_diagnostics.better_axis(unscaled, state, seg)
        hint = (
            f": it runs towards the {better} vanishing point; assign it to {better}"
            if better
            else ": check its axis and endpoints"
        )
        where = f"line {name} in {block.photo_names[p]}"
        if seg.through is not None:
            a, b = seg.through_names
            out.append(
                f"{where} does not fit the 3D line through {a} and {b}: check its endpoints and points"
            )
        else:
            out.append(f"{where} does not fit the direction {seg.label} of the others{hint}")
    return out


def _outlier_warnings(block, result):
    if not result.outliers:
        return _line_warnings(block, result)
    labels = [block.label(o) for o in result.outliers]
    action = "they were left out" if len(labels) > 1 else "it was left out"
    kept = result.active[result.outliers].any()
    if kept:
        action = "check, disable or re-pick " + ("them" if len(labels) > 1 else "it")
    return [
        f"the image point{'s' if len(labels) > 1 else ''} {name_list(labels)} "
        f"{'look' if len(labels) > 1 else 'looks'} wrong (data snooping): {action}"
    ] + _line_warnings(block, result)


def _finite(block, result):
    """Never a NaN or an infinity in a result: checked on the arrays the output is made from."""
    st, lay = result.state, result.layout
    arrays = [
        st.stations[lay.photos],
        st.rotations[lay.photos],
        st.points[lay.free_points],
        st.focal,
        st.pp,
        st.k,
    ]
    stats = result.stats
    arrays.append([stats.sigma0 if stats.sigma0 is not None else 0.0])
    if stats.covariance is not None:
        arrays += [np.diag(stats.covariance.q_cc), stats.covariance.q_pp.reshape(-1)]
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise ResectionError(
            "the adjustment did not give finite numbers: the input is at the edge of double precision "
            "(check the units of the focal lengths and of the coordinates)"
        )
