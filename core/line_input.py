# SPDX-License-Identifier: GPL-3.0-or-later
"""The `lines` and `priors` of a photo in a JSON input, checked and converted to the photo frame.

Shared by solve_json (contract.py) and adjust_json (block/contract.py); the keys are those of the
contract agreed with the Blender side (README, "Lines and priors"). Image positions come in the
input's image_units (pixels: u right, v down) and leave here in the photo frame (x right, y up,
interior.py); standard deviations stay in image units, degrees or world units.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .closed_forms import vanishing
from .errors import ResectionError
from .fields import as_flag, as_mapping, as_number, as_vector, required, shown
from .geometry import interior
from .validation import MAX_COORDINATE, MIN_SPREAD

LINE_KEYS = {"name", "endpoints", "direction", "through", "sigma", "enabled"}
PRIOR_KEYS = {"focal_length", "principal_point", "roll", "height", "origin", "reference", "distances", "axes"}
DEFAULT_SIGMA = 1.0


@dataclass
class Segment:
    """A segment on the photo: endpoints (2, 2) in the photo frame, its world direction (unit, signed
    as given), a label for messages (the axis name "x", or "A->B"), and for a segment on a 3D line its
    two points."""

    name: str
    ends: np.ndarray
    direction: np.ndarray
    label: str
    sigma: float
    enabled: bool = True
    through: np.ndarray | None = None  # (2, 3) world points
    through_names: tuple | None = None


@dataclass
class PhotoPriors:
    """Each prior as (value, sigma) with sigma 0 for fixed; None when not given."""

    focal_length: tuple | None = None
    principal_point: tuple | None = None  # (photo-frame value, sigma)
    roll: tuple | None = None
    height: tuple | None = None  # (value, sigma, plane)
    origin: tuple | None = None  # (photo-frame point, sigma)
    reference: dict | None = None  # axis, image (2, 2) photo frame, length, sigma
    distances: list = field(default_factory=list)  # (from, to, value, sigma)
    axes: list = field(default_factory=list)  # (from, to, axis, sigma degrees)

    @property
    def any(self):
        values = (
            self.focal_length,
            self.principal_point,
            self.roll,
            self.height,
            self.origin,
            self.reference,
        )
        return any(v is not None for v in values) or bool(self.distances or self.axes)


# An image position this far past the photo's edge (in its longer side) cannot have been drawn on it.
# Wider than for a picked point (contract.OUTSIDE_REFUSED): a segment may run on past the photo's edge
# and an origin lie outside it (as fSpy allows). mm positions beyond MAX_MM are refused.
OUTSIDE = 10.0
MAX_MM = 1e6


def _to_photo(points, size, what):
    """Image positions in the photo frame; one error when they cannot lie on the photo."""
    p = np.asarray(points, dtype=float)
    if size:
        w, h = size
        past = np.maximum(np.maximum(-p, p - np.array([w, h])), 0.0)
        if np.any(past > OUTSIDE * max(w, h)):
            raise ResectionError(
                f"{what} lies far outside the {w:g} x {h:g} pixel photo, so it cannot have been drawn on it: "
                "check image_size, the order of u and v, and the units"
            )
        return interior.pixel_to_photo(p, size)
    if np.any(np.abs(p) > MAX_MM):
        raise ResectionError(f"{what} is beyond {MAX_MM:g} image units from the centre: check the units")
    return p


def _sigma(spec, where, default=None):
    if "sigma" not in spec:
        if default is None:
            return 0.0
        return default
    s = as_number(spec["sigma"], f"{where}: sigma")
    if s < 0.0:
        raise ResectionError(f"{where}: sigma must be zero (fixed) or positive, got {s:g}")
    if 0.0 < s < MIN_SPREAD:  # its weight 1 / sigma^2 would overflow: it means fixed
        raise ResectionError(f"{where}: sigma {s:g} is too small to weigh: give 0 to hold the value fixed")
    return s


def _world_size(value, where, what):
    """A length, height or plane in world units that double precision can solve with, or one error."""
    if abs(value) > MAX_COORDINATE or 0.0 < abs(value) < MIN_SPREAD:
        raise ResectionError(
            f"{where}: the {what} {value:g} is beyond what can be solved with (|value| from "
            f"{MIN_SPREAD:g} to {MAX_COORDINATE:g} world units): check its units"
        )
    return value


def _point_pair(value, worlds, where):
    if not isinstance(value, list) or len(value) != 2 or not all(isinstance(n, str) for n in value):
        raise ResectionError(f"{where} must be two control point names [from, to], got {shown(value)}")
    missing = [n for n in value if n not in worlds]
    if missing:
        raise ResectionError(
            f"{where}: no control point named {', '.join(repr(n) for n in missing)} in this input"
        )
    a, b = (np.asarray(worlds[n], dtype=float) for n in value)
    if value[0] == value[1] or not np.linalg.norm(b - a) > 0.0:
        raise ResectionError(
            f"{where}: the points {value[0]} and {value[1]} coincide, so they give no direction"
        )
    return a, b


def segments_from_json(items, size, worlds, where_photo="the input"):
    """The Segments of a `lines` list; `worlds` maps control point names to world coordinates."""
    if not isinstance(items, list):
        raise ResectionError(f"{where_photo}: lines must be a list of line objects, got {shown(items)}")
    out, seen = [], set()
    for i, item in enumerate(items):
        where = f"line #{i + 1}"
        item = as_mapping(item, where, LINE_KEYS)
        name = required(item, "name", where)
        if not isinstance(name, str) or not name:
            raise ResectionError(f"{where}: name must be a non-empty string, got {shown(name)}")
        where = f"line {name}"
        if name in seen:
            raise ResectionError(f"{where_photo}: two lines are named {name!r}: give each line its own name")
        seen.add(name)
        ends = required(item, "endpoints", where)
        if not isinstance(ends, list) or len(ends) != 2:
            raise ResectionError(f"{where}: endpoints must be two points [[u, v], [u, v]], got {shown(ends)}")
        ends = np.array([as_vector(e, 2, f"{where}: endpoints") for e in ends])
        if not np.linalg.norm(ends[1] - ends[0]) > 0.0:
            raise ResectionError(f"{where}: its two endpoints coincide: drag them apart along the edge")
        through = through_names = None
        if "through" in item:
            a, b = _point_pair(item["through"], worlds, f"{where}: through")
            through, through_names = np.array([a, b]), tuple(item["through"])
        if "direction" in item:
            d = item["direction"]
            if isinstance(d, str):
                if d not in vanishing.AXIS_NAMES:
                    raise ResectionError(
                        f"{where}: direction must be one of {', '.join(vanishing.AXIS_NAMES)} or two control "
                        f"point names [from, to], got {shown(d)}"
                    )
                direction, label = vanishing.axis_vector(d), d
            else:
                a, b = _point_pair(d, worlds, f"{where}: direction")
                direction, label = (b - a) / np.linalg.norm(b - a), f"{d[0]}->{d[1]}"
            if through is not None:
                along = (through[1] - through[0]) / np.linalg.norm(through[1] - through[0])
                if np.linalg.norm(np.cross(along, direction)) > 1e-9:
                    raise ResectionError(
                        f"{where}: its direction {label} is not along the line through "
                        f"{through_names[0]} and {through_names[1]}: give one of the two"
                    )
        elif through is not None:
            direction = (through[1] - through[0]) / np.linalg.norm(through[1] - through[0])
            label = f"{through_names[0]}->{through_names[1]}"
        else:
            raise ResectionError(
                f"{where}: give its direction (an axis, or [from, to]) or the line it is on (through)"
            )
        sigma = _sigma(item, where, DEFAULT_SIGMA)
        if not sigma > 0.0:
            raise ResectionError(f"{where}: sigma must be positive (image units), got {sigma:g}")
        enabled = as_flag(item.get("enabled", True), f"{where}: enabled")
        out.append(
            Segment(
                name,
                _to_photo(ends, size, f"{where}: an endpoint"),
                direction,
                label,
                sigma,
                enabled,
                through,
                through_names,
            )
        )
    return out


def _value_sigma(spec, where):
    spec = as_mapping(spec, where, {"value", "sigma"})
    value = as_number(required(spec, "value", where), f"{where}: value")
    return value, _sigma(spec, where)


def priors_from_json(spec, size, worlds=None, where_photo="the input"):
    """The PhotoPriors of a `priors` object (None: no priors)."""
    out = PhotoPriors()
    if spec is None:
        return out
    spec = as_mapping(spec, f"{where_photo}: priors", PRIOR_KEYS)
    if "focal_length" in spec:
        out.focal_length = _value_sigma(spec["focal_length"], "priors.focal_length")
        if not 0.0 < out.focal_length[0] <= MAX_COORDINATE:  # beyond it squares overflow (validation)
            raise ResectionError(
                f"priors.focal_length: value must be positive and at most {MAX_COORDINATE:g}, got "
                f"{out.focal_length[0]:g}"
            )
    if "principal_point" in spec:
        pp = as_mapping(spec["principal_point"], "priors.principal_point", {"value", "sigma"})
        if "value" in pp:
            value = _to_photo(
                as_vector(pp["value"], 2, "priors.principal_point: value"), size, "priors.principal_point"
            )
        else:
            value = np.zeros(2)  # the image centre is the photo frame's origin
        out.principal_point = (np.asarray(value, dtype=float), _sigma(pp, "priors.principal_point"))
    if "roll" in spec:
        out.roll = _value_sigma(spec["roll"], "priors.roll")
        if abs(out.roll[0]) > 180.0:
            raise ResectionError(
                f"priors.roll: value must be an angle from -180 to 180 deg, got {out.roll[0]:g}"
            )
    if "height" in spec:
        h = as_mapping(spec["height"], "priors.height", {"value", "sigma", "plane"})
        value = as_number(required(h, "value", "priors.height"), "priors.height: value")
        plane = as_number(h.get("plane", 0.0), "priors.height: plane")
        if not value > 0.0:
            raise ResectionError(
                f"priors.height: the camera's height above the plane must be positive, got {value:g}"
            )
        _world_size(value, "priors.height", "height")
        _world_size(plane, "priors.height", "plane")
        out.height = (value, _sigma(h, "priors.height"), plane)
    if "origin" in spec:
        o = as_mapping(spec["origin"], "priors.origin", {"image", "sigma"})
        point = _to_photo(
            as_vector(required(o, "image", "priors.origin"), 2, "priors.origin: image"), size, "priors.origin"
        )
        sigma = _sigma(o, "priors.origin", DEFAULT_SIGMA)
        if not sigma > 0.0:
            raise ResectionError(f"priors.origin: sigma must be positive (image units), got {sigma:g}")
        out.origin = (np.asarray(point, dtype=float), sigma)
    if "reference" in spec:
        r = as_mapping(spec["reference"], "priors.reference", {"axis", "image", "length", "sigma", "anchor"})
        axis = required(r, "axis", "priors.reference")
        if axis not in ("x", "y", "z"):
            raise ResectionError(f"priors.reference: axis must be 'x', 'y' or 'z', got {shown(axis)}")
        image = required(r, "image", "priors.reference")
        if not isinstance(image, list) or len(image) != 2:
            raise ResectionError(
                f"priors.reference: image must be two points [[u, v], [u, v]], got {shown(image)}"
            )
        image = np.array([as_vector(p, 2, "priors.reference: image") for p in image])
        if not np.linalg.norm(image[1] - image[0]) > 0.0:
            raise ResectionError(
                "priors.reference: its two image points coincide: drag them apart along the axis"
            )
        length = as_number(required(r, "length", "priors.reference"), "priors.reference: length")
        if not length > 0.0:
            raise ResectionError(f"priors.reference: length must be positive, got {length:g}")
        _world_size(length, "priors.reference", "length")
        anchor = None
        if "anchor" in r:
            # fSpy's anchor: a point of the plane through the origin normal to the axis, on the line.
            anchor = _to_photo(
                as_vector(r["anchor"], 2, "priors.reference: anchor"), size, "priors.reference: anchor"
            )
        out.reference = {
            "axis": axis,
            "image": np.asarray(_to_photo(image, size, "priors.reference: an image point"), dtype=float),
            "length": length,
            "sigma": _sigma(r, "priors.reference"),
            "anchor": None if anchor is None else np.asarray(anchor, dtype=float),
        }
    if "distances" in spec:
        items = spec["distances"]
        if not isinstance(items, list):
            raise ResectionError(f"priors.distances must be a list, got {shown(items)}")
        for i, d in enumerate(items):
            where = f"{where_photo}: priors.distances #{i + 1}"
            d = as_mapping(d, where, {"from", "to", "value", "sigma"})
            a, b = required(d, "from", where), required(d, "to", where)
            if not (isinstance(a, str) and isinstance(b, str)) or a == b:
                raise ResectionError(f"{where}: from and to must be two different point names")
            value = as_number(required(d, "value", where), f"{where}: value")
            if not value > 0.0:
                raise ResectionError(f"{where}: value must be positive, got {value:g}")
            out.distances.append((a, b, value, _sigma(d, where)))
    if "axes" in spec:
        items = spec["axes"]
        if not isinstance(items, list):
            raise ResectionError(f"priors.axes must be a list, got {shown(items)}")
        for i, d in enumerate(items):
            where = f"{where_photo}: priors.axes #{i + 1}"
            d = as_mapping(d, where, {"from", "to", "axis", "sigma"})
            a, b = required(d, "from", where), required(d, "to", where)
            axis = required(d, "axis", where)
            if not (isinstance(a, str) and isinstance(b, str)) or a == b:
                raise ResectionError(f"{where}: from and to must be two different point names")
            if axis not in ("x", "y", "z"):
                raise ResectionError(f"{where}: axis must be 'x', 'y' or 'z', got {shown(axis)}")
            out.axes.append((a, b, axis, _sigma(d, where)))  # sigma in degrees
    return out


def roll_horizon(roll_deg):
    """The horizon's image direction (du, dv), v down, of a roll (priors.roll_deg): (cos r, sin r)."""
    r = math.radians(roll_deg)
    return (math.cos(r), math.sin(r))
