# SPDX-License-Identifier: GPL-3.0-or-later
"""A reader of fSpy project files (.fspy), numpy and the standard library only.

The layout (a fact of fSpy's format, from its project-file code, stuffmatic/fSpy, GPL-3.0): the four
bytes ``fspy``; three little-endian unsigned 32-bit integers: the format version (1 is the only one
fSpy has written), the size of the state JSON in bytes and the size of the image in bytes (0: no
image); the state JSON (UTF-8); the image file's bytes as they were loaded (PNG, JPEG, ...).

Glossary and conventions
------------------------
- relative coordinates (the file's): x = 0 .. 1 from the left to the right edge of the image, y = 0 .. 1
  from the top to the bottom edge (y down). :meth:`FspyProject.to_pixels` turns them into
- pixel coordinates (the project's, see README "Conventions"): u right, v down, origin at the top-left
  corner, the centre of the top-left pixel at (0.5, 0.5); u = x * width, v = y * height.
- axis names: fSpy's ``xPositive`` ... ``zNegative`` are read as ``"x"``, ``"-x"``, ... ``"-z"``.
- calibration mode: 1 (one vanishing point, a known focal length and a horizon) or 2 (two vanishing
  points; the principal point at the centre, set by hand, or from a third vanishing point).

Every problem (another format version, a truncated file, sizes that do not add up, a field above the
limits below, invalid JSON, a missing key, a number that is not finite) raises
:class:`~core.errors.ResectionError` with a message naming the file and what is wrong.

>>> from pathlib import Path
>>> p = Path(__file__).parents[2] / "tests" / "data" / "fspy" / "defaults.fspy"
>>> project = load_fspy(p)
>>> project.calibration_mode, project.image_format, project.image_size
(2, 'png', (993, 577))
>>> [vp.axis for vp in project.vanishing_points]
['x', 'y']
"""

import json
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ResectionError
from .bounded_read import size_text

MAGIC = b"fspy"
VERSION = 1
HEADER_SIZE = 16
# Documented limits: fSpy's state JSON is a few kilobytes; a photo of 100 megapixels is well under
# 256 MiB as PNG or JPEG. Larger declared sizes are refused before anything is read.
MAX_STATE_BYTES = 1 << 20
MAX_IMAGE_BYTES = 256 << 20
# fSpy's points may lie off the image (an origin outside it), but not 10,000 image sizes away: such
# numbers are no drawing, and fSpy's construction from them overflows (the solve refuses points beyond
# line_input.OUTSIDE image sizes past an edge with its own message).
MAX_RELATIVE = 1e4
# fSpy's 1-VP focal length, in mm: shorter than any lens (the shortest fisheyes have about 1 mm), and
# a subnormal one breaks the construction.
MIN_FOCAL_MM = 0.01

AXES = {
    "xPositive": "x",
    "xNegative": "-x",
    "yPositive": "y",
    "yNegative": "-y",
    "zPositive": "z",
    "zNegative": "-z",
}
# fSpy's reference distance units, in metres (None: 'No unit'). fSpy reads the legacy 'Yards' as feet
# times three; so do we.
UNITS = {
    "No unit": None,
    "Millimeters": 0.001,
    "Centimeters": 0.01,
    "Meters": 1.0,
    "Kilometers": 1000.0,
    "Inches": 0.0254,
    "Feet": 0.3048,
    "Miles": 1609.344,
}
# fSpy's camera presets: sensor width and height in mm (facts from its camera-presets table).
SENSOR_PRESETS = {
    "aps-c": (22.3, 14.9),
    "canon_1d": (27.9, 18.6),
    "canon_1ds": (36.0, 24.0),
    "canon_5d": (36.0, 24.0),
    "canon_7d": (22.3, 14.9),
    "canon_60d": (22.3, 14.9),
    "canon_500d": (22.3, 14.9),
    "canon_550d": (22.3, 14.9),
    "canon_600d": (22.3, 14.9),
    "canon_1100d": (22.2, 14.7),
    "canon_g7x_mk2": (13.2, 8.8),
    "35_mm_film": (36.0, 24.0),
    "micro_4_3rds": (17.3, 14.0),
    "nikon_d3s": (36.0, 23.9),
    "nikon_d90": (23.6, 15.8),
    "nikon_d300s": (23.6, 15.8),
    "nikon_d3100": (23.1, 15.4),
    "nikon_d5000": (23.6, 15.8),
    "nikon_d5100": (23.6, 15.6),
    "nikon_d7000": (23.6, 15.6),
    "red_epic": (30.0, 15.0),
    "red_epic_2k": (11.1, 6.24),
    "red_epic_3k": (16.65, 9.36),
    "red_epic_4k": (22.2, 12.6),
    "sony_a55": (23.4, 15.6),
    "iphone_6s": (4.8, 3.6),
}
PRINCIPAL_POINT_MODES = {
    "Default": "centre",
    "Manual": "manual",
    "FromThirdVanishingPoint": "third-vanishing-point",
}
CALIBRATION_MODES = {"OneVanishingPoint": 1, "TwoVanishingPoints": 2}


@dataclass(frozen=True)
class VanishingLines:
    """The segments drawn for one vanishing point: ``segments`` (n, 2, 2) relative, [segment, end, xy]."""

    axis: str
    segments: np.ndarray


@dataclass(frozen=True)
class ReferenceDistance:
    """fSpy's scale: two handles on the line from ``anchor`` towards the vanishing point of ``axis``.

    ``axis`` is None when no reference distance is set (fSpy then puts the camera 10 units from the
    origin along its ray); ``metres_per_unit`` is None for 'No unit'.
    """

    distance: float
    axis: str | None
    unit: str
    metres_per_unit: float | None
    anchor: np.ndarray
    handle_offsets: np.ndarray


@dataclass(frozen=True)
class Sensor:
    """The camera preset (None: custom) and the sensor size in mm that fSpy uses with it."""

    preset_id: str | None
    width_mm: float
    height_mm: float


@dataclass(frozen=True)
class FspyProject:
    """An fSpy project: the photo, its lines and settings. Points are relative (0..1, y down)."""

    version: int
    image: bytes | None = field(repr=False)
    image_format: str | None  # "png", "jpeg", "unknown" or None without an image
    image_size: tuple[int, int] | None  # (width, height) pixels, when the header can be read
    calibration_mode: int
    vanishing_points: tuple[VanishingLines, ...]  # 1 or 2, in fSpy's order
    third_vanishing_point: VanishingLines | None  # mode 2 only; its axis is the cross product's
    quad_mode: bool
    principal_point_mode: str  # "centre", "manual" or "third-vanishing-point"
    principal_point: np.ndarray  # the manual principal point (fSpy keeps it even when unused)
    origin: np.ndarray
    reference: ReferenceDistance
    sensor: Sensor
    focal_length_mm: float | None  # mode 1: the known focal length
    horizon: np.ndarray | None  # mode 1: two points (2, 2) on the horizon
    horizon_axis: str | None  # mode 1: the axis of the horizon's vanishing point (fSpy's second axis)
    warnings: tuple[str, ...] = field(default=())
    state: dict = field(default_factory=dict, repr=False)

    def to_pixels(self, points_relative):
        """Relative (x, y) -> pixels (u, v) = (x * width, y * height); needs the image size."""
        if self.image_size is None:
            raise ResectionError(
                "the fSpy project's image size is unknown (no image, or not a PNG or JPEG): "
                "give the photo's size in pixels"
            )
        w, h = self.image_size
        p = np.asarray(points_relative, dtype=float)
        return p * np.array([w, h], dtype=float)


def load_fspy(path):
    """Read an .fspy file from disk; see :func:`read_fspy`."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > HEADER_SIZE + MAX_STATE_BYTES + MAX_IMAGE_BYTES:
            raise ResectionError(
                f"{path.name}: {size} bytes is larger than any fSpy project this reader accepts "
                f"({size_text(MAX_IMAGE_BYTES)} image, {size_text(MAX_STATE_BYTES)} state)"
            )
        data = path.read_bytes()
    except OSError as exc:
        raise ResectionError(f"cannot read the fSpy project {path}: {exc.strerror or exc}") from None
    return read_fspy(data, name=path.name)


def read_fspy(data, name="fSpy project"):
    """Parse the bytes of an .fspy file into an :class:`FspyProject`; raises ResectionError."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ResectionError(f"{name}: expected the file's bytes, got {type(data).__name__}")
    data = bytes(data)
    if not data.startswith(MAGIC) and not MAGIC.startswith(data):
        raise ResectionError(f"{name} is not an fSpy project (it does not start with 'fspy')")
    if len(data) < HEADER_SIZE:
        raise ResectionError(
            f"{name} is truncated: {len(data)} bytes, fewer than the {HEADER_SIZE}-byte header"
        )
    version, state_size, image_size = struct.unpack_from("<III", data, 4)
    if version != VERSION:
        raise ResectionError(
            f"{name} is an fSpy project of format version {version}; only version {VERSION} can be read: "
            "open and save it again with fSpy 1.x"
        )
    if state_size > MAX_STATE_BYTES:
        raise ResectionError(
            f"{name} declares a state of {state_size} bytes, above the limit of {MAX_STATE_BYTES} bytes: "
            "the file is damaged"
        )
    if image_size > MAX_IMAGE_BYTES:
        raise ResectionError(
            f"{name} declares an image of {image_size} bytes, above the limit of "
            f"{size_text(MAX_IMAGE_BYTES)}: the file is damaged or the photo too large"
        )
    expected = HEADER_SIZE + state_size + image_size
    if len(data) < expected:
        raise ResectionError(
            f"{name} is truncated: its header announces {expected} bytes ({state_size} of state, "
            f"{image_size} of image), the file has {len(data)}"
        )
    if len(data) > expected:
        raise ResectionError(
            f"{name}: the sizes do not add up: the header announces {expected} bytes ({state_size} of "
            f"state, {image_size} of image), the file has {len(data)}"
        )
    raw = data[HEADER_SIZE : HEADER_SIZE + state_size]
    image = data[HEADER_SIZE + state_size :] if image_size else None
    state = _parse_json(raw, name)
    return _project(state, version, image, name)


def _parse_json(raw, name):
    try:
        text = raw.decode("utf-8")
        # NaN and Infinity (which JSON does not allow) are let through here so that the check of each
        # field names the key that holds one.
        state = json.loads(text)
    except UnicodeDecodeError:
        raise ResectionError(f"{name}: the project state is not UTF-8 text: the file is damaged") from None
    except json.JSONDecodeError as exc:
        raise ResectionError(
            f"{name}: the project state is not valid JSON ({exc}): the file is damaged"
        ) from None
    except (ValueError, RecursionError):  # an integer of thousands of digits, nesting thousands deep
        raise ResectionError(
            f"{name}: the project state is not valid JSON for fSpy (a number of thousands of digits, or "
            "nesting thousands deep): the file is damaged"
        ) from None
    if not isinstance(state, dict):
        raise ResectionError(f"{name}: the project state is not a JSON object: the file is damaged")
    return state


class _State:
    """Typed access to the state JSON; every failure names the key path."""

    def __init__(self, name):
        self.name = name

    def fail(self, path, what):
        raise ResectionError(f"{self.name}: {'.'.join(path)} {what}: the file is damaged or not from fSpy")

    def get(self, obj, path, key, optional=False):
        if not isinstance(obj, dict):
            self.fail(path, "is not a JSON object")
        if key not in obj:
            if optional:
                return None
            self.fail([*path, key], "is missing")
        return obj[key]

    def obj(self, obj, path, key):
        value = self.get(obj, path, key)
        if not isinstance(value, dict):
            self.fail([*path, key], "is not a JSON object")
        return value

    def number(self, obj, path, key, positive=False):
        value = self.get(obj, path, key)
        return self.check_number(value, [*path, key], positive)

    def check_number(self, value, path, positive=False):
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, f"is {_kind(value)}, not a number")
        try:
            value = float(value)
        except OverflowError:
            self.fail(path, "is too large")
        if not math.isfinite(value):
            self.fail(path, "is not a finite number")
        if positive and value <= 0.0:
            self.fail(path, f"is {value:g}, it must be positive")
        return value

    def choice(self, obj, path, key, choices, nullable=False):
        value = self.get(obj, path, key)
        if value is None and nullable:
            return None
        if not isinstance(value, str) or value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            self.fail([*path, key], f"is {_short(value)}, not one of {allowed}")
        return value

    def point(self, value, path):
        if not isinstance(value, dict):
            self.fail(path, "is not a point {x, y}")
        xy = np.array([self.number(value, path, "x"), self.number(value, path, "y")])
        if np.any(np.abs(xy) > MAX_RELATIVE):
            self.fail(path, f"is at {xy[0]:g}, {xy[1]:g}, far outside the image (0 to 1)")
        return xy

    def pair(self, value, path):
        if not isinstance(value, list) or len(value) != 2:
            self.fail(path, "is not a pair of points")
        return np.stack([self.point(p, [*path, f"[{i}]"]) for i, p in enumerate(value)])

    def segments(self, obj, path, key):
        vp = self.obj(obj, path, key)
        segs = self.get(vp, [*path, key], "lineSegments")
        here = [*path, key, "lineSegments"]
        if not isinstance(segs, list) or len(segs) != 2:
            self.fail(here, "is not a list of two segments")
        return np.stack([self.pair(s, [*here, f"[{i}]"]) for i, s in enumerate(segs)])


def _kind(value):
    return {type(None): "null", bool: "a boolean", str: "a string", list: "a list", dict: "an object"}.get(
        type(value), type(value).__name__
    )


def _short(value):
    text = json.dumps(value) if not isinstance(value, bytes) else repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _project(state, version, image, name):
    s = _State(name)
    warnings = []
    glob = s.obj(state, [], "globalSettings")
    mode = CALIBRATION_MODES[s.choice(glob, ["globalSettings"], "calibrationMode", CALIBRATION_MODES)]

    base_path = ["calibrationSettingsBase"]
    base = s.obj(state, [], "calibrationSettingsBase")
    axis1 = AXES[s.choice(base, base_path, "firstVanishingPointAxis", AXES)]
    axis2 = AXES[s.choice(base, base_path, "secondVanishingPointAxis", AXES)]
    if axis1.lstrip("-") == axis2.lstrip("-"):
        s.fail(
            [*base_path, "secondVanishingPointAxis"],
            f"is on the same axis line as the first vanishing point's ({axis1} and {axis2})",
        )
    ref_axis = s.choice(base, base_path, "referenceDistanceAxis", AXES, nullable=True)
    ref_distance = s.number(base, base_path, "referenceDistance")
    unit = s.choice(base, base_path, "referenceDistanceUnit", [*UNITS, "Yards"])
    if unit == "Yards":
        unit, ref_distance = "Feet", 3.0 * ref_distance
    if ref_axis is not None and ref_distance <= 0.0:
        s.fail([*base_path, "referenceDistance"], f"is {ref_distance:g}, it must be positive")
    cam_path = [*base_path, "cameraData"]
    cam = s.obj(base, base_path, "cameraData")
    preset = s.get(cam, cam_path, "presetId")
    if preset is not None and not isinstance(preset, str):
        s.fail([*cam_path, "presetId"], f"is {_kind(preset)}, not a preset name or null")
    custom = (
        s.number(cam, cam_path, "customSensorWidth", positive=True),
        s.number(cam, cam_path, "customSensorHeight", positive=True),
    )
    if preset is not None and preset not in SENSOR_PRESETS:
        # fSpy itself falls back to the custom sensor for a preset it no longer knows.
        warnings.append(
            f"the camera preset {_short(preset)} is unknown; the custom sensor "
            f"{custom[0]:g} x {custom[1]:g} mm is used, as fSpy does"
        )
        preset = None
    sensor = Sensor(preset, *(SENSOR_PRESETS[preset] if preset else custom))

    cp_path = ["controlPointsStateBase"]
    cp = s.obj(state, [], "controlPointsStateBase")
    principal_point = s.point(s.get(cp, cp_path, "principalPoint"), [*cp_path, "principalPoint"])
    origin = s.point(s.get(cp, cp_path, "origin"), [*cp_path, "origin"])
    anchor = s.point(s.get(cp, cp_path, "referenceDistanceAnchor"), [*cp_path, "referenceDistanceAnchor"])
    offsets = s.get(cp, cp_path, "referenceDistanceHandleOffsets")
    off_path = [*cp_path, "referenceDistanceHandleOffsets"]
    if not isinstance(offsets, list) or len(offsets) != 2:
        s.fail(off_path, "is not a list of two numbers")
    offsets = np.array([s.check_number(v, [*off_path, f"[{i}]"]) for i, v in enumerate(offsets)])
    if np.any(np.abs(offsets) > MAX_RELATIVE):  # along the axis, in the units of the points
        far = f"are {offsets[0]:g}, {offsets[1]:g}: beyond {MAX_RELATIVE:g} image sizes, no drawing"
        s.fail(off_path, far)
    first = VanishingLines(axis1, s.segments(cp, cp_path, "firstVanishingPoint"))
    reference = ReferenceDistance(
        ref_distance,
        None if ref_axis is None else AXES[ref_axis],
        unit,
        UNITS[unit],
        anchor,
        offsets,
    )

    third = None
    quad = False
    focal_mm = None
    horizon = None
    if mode == 2:
        set_path = ["calibrationSettings2VP"]
        settings = s.obj(state, [], "calibrationSettings2VP")
        pp_mode = s.choice(settings, set_path, "principalPointMode", PRINCIPAL_POINT_MODES)
        quad = s.get(settings, set_path, "quadModeEnabled")
        if not isinstance(quad, bool):
            s.fail([*set_path, "quadModeEnabled"], f"is {_kind(quad)}, not true or false")
        cp2_path = ["controlPointsState2VP"]
        cp2 = s.obj(state, [], "controlPointsState2VP")
        if quad:
            # Quad mode (fSpy): the second vanishing point's segments join the first's endpoints.
            seg = first.segments
            second_segments = np.stack([[seg[0, 0], seg[1, 0]], [seg[0, 1], seg[1, 1]]])
        else:
            second_segments = s.segments(cp2, cp2_path, "secondVanishingPoint")
        third_axis = _cross_axis(axis1, axis2)
        third = VanishingLines(third_axis, s.segments(cp2, cp2_path, "thirdVanishingPoint"))
        vanishing = (first, VanishingLines(axis2, second_segments))
    else:
        set_path = ["calibrationSettings1VP"]
        settings = s.obj(state, [], "calibrationSettings1VP")
        pp_mode = s.choice(settings, set_path, "principalPointMode", ["Default", "Manual"])
        focal_mm = s.number(settings, set_path, "absoluteFocalLength", positive=True)
        if focal_mm < MIN_FOCAL_MM:
            s.fail([*set_path, "absoluteFocalLength"], f"is {focal_mm:g} mm, shorter than any lens")
        cp1_path = ["controlPointsState1VP"]
        cp1 = s.obj(state, [], "controlPointsState1VP")
        horizon = s.pair(s.get(cp1, cp1_path, "horizon"), [*cp1_path, "horizon"])
        vanishing = (first,)

    image_format, size = image_header(image) if image is not None else (None, None)
    if image_format == "unknown":
        warnings.append("the photo inside the project is not a PNG or JPEG: its size cannot be read here")
    elif image is not None and size is None:
        warnings.append(
            f"the photo inside the project is a damaged {image_format.upper()}: no size in its header"
        )
    return FspyProject(
        version=version,
        image=image,
        image_format=image_format,
        image_size=size,
        calibration_mode=mode,
        vanishing_points=vanishing,
        third_vanishing_point=third,
        quad_mode=quad,
        principal_point_mode=PRINCIPAL_POINT_MODES[pp_mode],
        principal_point=principal_point,
        origin=origin,
        reference=reference,
        sensor=sensor,
        focal_length_mm=focal_mm,
        horizon=horizon,
        horizon_axis=axis2 if mode == 1 else None,
        warnings=tuple(warnings),
        state=state,
    )


def _cross_axis(a, b):
    """The signed axis name of axis a x axis b (both signed names of different lines)."""
    unit = {"x": 0, "y": 1, "z": 2}
    va, vb = np.zeros(3), np.zeros(3)
    va[unit[a.lstrip("-")]] = -1.0 if a.startswith("-") else 1.0
    vb[unit[b.lstrip("-")]] = -1.0 if b.startswith("-") else 1.0
    c = np.cross(va, vb)
    k = int(np.argmax(np.abs(c)))
    return ("-" if c[k] < 0 else "") + "xyz"[k]


def image_header(image):
    """(format, (width, height) or None) from a PNG or JPEG header, without an imaging library."""
    if image.startswith(b"\x89PNG\r\n\x1a\n"):
        # PNG (ISO/IEC 15948): the first chunk is IHDR, its data starts with width and height (u32 BE).
        if len(image) >= 24 and image[12:16] == b"IHDR":
            w, h = struct.unpack_from(">II", image, 16)
            if 0 < w < 1 << 31 and 0 < h < 1 << 31:
                return "png", (w, h)
        return "png", None
    if image.startswith(b"\xff\xd8"):
        return "jpeg", _jpeg_size(image)
    return "unknown", None


def _jpeg_size(image):
    """Walk the JPEG markers (ITU T.81, Annex B) to the first start-of-frame; its height, width (u16 BE)."""
    i = 2
    n = len(image)
    while i + 4 <= n:
        if image[i] != 0xFF:
            return None
        marker = image[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in (0x01, 0xD8) or 0xD0 <= marker <= 0xD7:  # markers without a length
            i += 2
            continue
        (length,) = struct.unpack_from(">H", image, i + 2)
        if length < 2:
            return None
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            if i + 9 > n:
                return None
            h, w = struct.unpack_from(">HH", image, i + 5)
            return (w, h) if w > 0 and h > 0 else None
        if marker in (0xD9, 0xDA):  # end of image, start of scan before any frame header
            return None
        i += 2 + length
    return None
