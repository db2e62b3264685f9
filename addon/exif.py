# SPDX-License-Identifier: GPL-3.0-or-later
"""The camera's focal length from a photo's EXIF, as Blender camera settings (lens and sensor width).

EXIF is read by ExifRead (BSD-3-Clause), bundled as a pure-Python wheel (``wheels/`` and the
manifest's ``wheels`` key): Blender installs it into the site-packages of its extensions folder and
puts that folder on ``sys.path``, so it is imported as plain ``exifread``, lazily, on first use. If it
is missing, nothing is read and the camera keeps its defaults.

``camera_focal(path)`` gives the focal-length tags of a JPEG or TIFF (or any format ExifRead knows);
``lens_and_sensor(info, (width, height))`` turns them into a lens and a sensor width for a camera
with sensor fit 'AUTO' (the sensor width lies along the photo's longer side):

- **35 mm equivalent known** (FocalLengthIn35mmFilm): the equivalent focal is defined on the diagonal
  of the 36 x 24 mm frame (43.27 mm), i.e. the photo's diagonal sees the same angle as a 36 x 24 frame
  behind a lens of f35. The principal distance in pixels is then ``c_px = f35 * diag_px / 43.27``,
  whatever the photo's aspect, and with a 36 mm sensor on the longer side
  ``lens = c_px * 36 / max(width_px, height_px)``. For a 3:2 photo this is f35 itself; for a 4:3 one
  it is f35 * 1.040 (45 / 43.27: the diagonal is shorter relative to the width than in 3:2).
- **Only the real focal length known** (FocalLength): a focal length in mm says nothing about the
  field of view without the sensor's size, which EXIF does not hold. It can be had only from the
  focal-plane resolution (FocalPlaneXResolution pixels per FocalPlaneResolutionUnit, default inch
  as in the EXIF standard): the sensor is ``max(width_px, height_px) / px_per_mm`` wide along the
  longer side and the lens is the focal length. The tag counts the pixels of the photo as the camera
  wrote it, whose size EXIF gives too (PixelXDimension, PixelYDimension): a resized copy of it
  takes the sensor from that size. Without the tag: None.

A copy of another shape than the camera's (cropped) sees less than the tags say, and so does a
digital zoom (DigitalZoomRatio above 1): their focal-length tags are ignored with a note, and the
focal length is left to the solve.

``camera_focal`` also gives the Orientation tag (TIFF tag 274, EXIF 2.32 section 4.6.4): how
viewers turn the stored pixels for display. Blender shows the stored pixels as they are (checked
with bpy 4.2 and 5.0), so a phone's upright photo stored on its side shows on its side, and the
camera is solved for what Blender shows.

Nothing here raises for an absent, truncated or corrupt EXIF, and nothing is printed.
"""

import io
import logging
import math

DIAGONAL_35MM = math.hypot(36.0, 24.0)  # 43.2666 mm, the diagonal of a 36 x 24 mm frame
SENSOR_35MM = 36.0
MIN_LENGTH_MM = 1.0  # Blender's lower limit of Camera.lens and Camera.sensor_width
# A sensor wider than this from the focal-plane resolution is a wrong tag (a print resolution of 300
# dpi, say): the largest film formats are 9-inch aerial film (230 mm) and 8 x 10 in (254 mm).
MAX_SENSOR_MM = 300.0
# Two sizes whose side ratios differ by less than this have one shape (a resized copy).
SAME_SHAPE = 0.01
# Make and model this long at most (longer text is no camera's name and would flood the panel).
MAX_NAME = 64

# Orientation values other than 1 (as stored): viewers mirror and/or turn the photo (EXIF 2.32).
TURNED = (2, 3, 4, 5, 6, 7, 8)
QUARTER_TURNED = (5, 6, 7, 8)  # the width and height swap

# FocalPlaneResolutionUnit: 2 inch (the default), 3 cm; 4 mm and 5 um are written by some cameras.
_UNIT_MM = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}

# Focal lengths (mm) beyond these are not a camera's: the tag is ignored with a note.
FOCAL_LIMITS = (0.0, 10000.0)

_log = logging.getLogger(__name__)
_missing_reported = False


def _exifread():
    """The ExifRead module, or None (reported once, on stderr through logging) if it is missing."""
    global _missing_reported
    try:
        import exifread
    except ImportError:
        if not _missing_reported:
            _missing_reported = True
            _log.warning("ExifRead is not installed (the extension's bundled wheel): EXIF is not read")
        return None
    return exifread


def _tag(tags, name, ifds=("EXIF", "Image")):
    for ifd in ifds:
        tag = tags.get(f"{ifd} {name}")
        if tag is not None:
            return tag
    return None


# TIFF field types that hold numbers (EXIF 2.32, 4.6.2); BYTE and UNDEFINED hold bytes, ASCII text.
_NUMERIC = {3, 4, 5, 8, 9, 10, 11, 12}
_ASCII = 2


def _shown(tag):
    """A tag's value for a note, short and printable whatever it holds."""
    try:
        text = str(tag.values[0] if isinstance(tag.values, list) and tag.values else tag.values)
    except Exception:  # noqa: BLE001  (any odd value: say so rather than fail)
        text = "?"
    return text[:24] if text.isprintable() else "unreadable"


def _number(tags, name, notes=None, limits=(0.0, math.inf), ifds=("EXIF", "Image")):
    """The first value of a numeric tag as a finite float within limits, else None.

    A number written as text (ASCII, against the standard) is read whole, never digit by digit. A
    tag that is present but unusable (a zero denominator, text that is no number, bytes, a huge or
    negative value) is named in `notes`; an absent tag is not."""
    tag = _tag(tags, name, ifds)
    if tag is None:
        return None
    try:
        kind, values = getattr(tag, "field_type", None), tag.values
        if kind == _ASCII and isinstance(values, str):
            value = float(values.strip("\x00 "))
        else:
            value = float(values[0]) if kind in _NUMERIC else None
    except (ArithmeticError, AttributeError, IndexError, KeyError, TypeError, ValueError):
        value = None
    if value is None or not (math.isfinite(value) and limits[0] < value <= limits[1]):
        if notes is not None:
            notes.append(f"{name} {_shown(tag)}")
        return None
    return value


def _text(tags, name):
    tag = _tag(tags, name)
    values = getattr(tag, "values", None)
    if isinstance(values, bytes):
        values = values.decode("latin-1")
    if not isinstance(values, str):
        return None
    # Control characters (a NUL padding, garbage) would show as boxes in the panel: dropped.
    return "".join(c if c.isprintable() else " " for c in values).strip()[:MAX_NAME].strip() or None


def _px_per_mm(tags, notes):
    res = _number(tags, "FocalPlaneXResolution", notes)
    tag = _tag(tags, "FocalPlaneResolutionUnit")
    try:
        unit = 2 if tag is None else int(tag.values[0])
    except (ArithmeticError, AttributeError, IndexError, KeyError, TypeError, ValueError):
        unit = None
    if tag is not None and unit not in _UNIT_MM:
        notes.append(f"FocalPlaneResolutionUnit {_shown(tag)}")
        return None
    if res is None:
        return None
    return res / _UNIT_MM[unit]


def camera_focal(path):
    """The focal-length EXIF of the image file at path (or of the file's bytes, a packed photo's), or
    None (no EXIF, unreadable, no ExifRead).

    A dict with ``focal_length_mm`` (FocalLength), ``focal_length_35mm`` (FocalLengthIn35mmFilm),
    ``orientation`` (2 to 8, else None), ``make``, ``model`` and ``focal_plane_px_per_mm``
    (FocalPlaneXResolution in pixels per mm), each None when the tag is absent or unusable (zero,
    negative, huge, not a number), and ``ignored``: the unusable focal-length tags with their values,
    for a note in the panel. Never raises.
    """
    try:
        return _camera_focal(path)
    except Exception:  # noqa: BLE001  (odd EXIF must never stop a photo match: it is ignored)
        return {"ignored": ["EXIF unreadable"]}


def _camera_focal(path):
    exifread = _exifread()
    if exifread is None:
        return None
    logger = logging.getLogger("exifread")
    disabled, logger.disabled = logger.disabled, True  # it warns about files without EXIF
    try:
        with io.BytesIO(path) if isinstance(path, bytes) else open(path, "rb") as fh:
            tags = exifread.process_file(fh, details=False, extract_thumbnail=False)
    except Exception:  # any file or parsing error: no EXIF to use
        return None
    finally:
        logger.disabled = disabled
    if not tags:
        return None
    notes = []
    # Orientation is a TIFF tag of IFD0 (EXIF 2.32, 4.6.4), where viewers read it: not the EXIF IFD's.
    orientation = _number(tags, "Orientation", ifds=("Image",))
    width, height = (_number(tags, name, ifds=("EXIF",)) for name in ("ExifImageWidth", "ExifImageLength"))
    zoom = _number(tags, "DigitalZoomRatio", ifds=("EXIF",))  # 0: not used, 1: none
    return {
        "orientation": int(orientation) if orientation in TURNED else None,
        "exif_size": (width, height) if width and height else None,
        "digital_zoom": zoom if zoom and zoom > 1.0 else None,
        "focal_length_mm": _number(tags, "FocalLength", notes, FOCAL_LIMITS),
        "focal_length_35mm": _number(tags, "FocalLengthIn35mmFilm", notes, FOCAL_LIMITS),
        "make": _text(tags, "Make"),
        "model": _text(tags, "Model"),
        "focal_plane_px_per_mm": _px_per_mm(tags, notes),
        "ignored": notes,
    }


def _settings(info, image_size):
    """(lens_mm, sensor_width_mm, source) for sensor fit 'AUTO', or None (see the module docstring)."""
    if not info:
        return None
    try:
        width, height = (float(n) for n in image_size)
    except (TypeError, ValueError):
        return None
    if not (width > 0.0 and height > 0.0):
        return None
    if _not_the_view(info, (width, height)):
        return None
    longer = max(width, height)
    written = info.get("exif_size")
    resized = (
        f", a resized copy of {written[0]:g} x {written[1]:g} px"
        if _resized(written, (width, height))
        else ""
    )
    f35 = info.get("focal_length_35mm")
    focal = info.get("focal_length_mm")
    px_per_mm = info.get("focal_plane_px_per_mm")
    found = []  # the 35 mm equivalent first; the focal-plane route if it gives no usable lens
    if f35:
        c_px = f35 * math.hypot(width, height) / DIAGONAL_35MM  # a resized copy keeps the angles
        found.append((c_px * SENSOR_35MM / longer, SENSOR_35MM, f"35 mm equivalent {f35:g} mm{resized}"))
    if focal and px_per_mm:
        # The tag counts the pixels of the photo as written: a resized copy has the same sensor.
        sensor = (max(written) if resized else longer) / px_per_mm
        source = f"focal length {focal:g} mm, sensor {sensor:.2f} mm from the focal-plane resolution"
        found.append((focal, sensor, source + resized))
    for lens, sensor, source in found:
        usable = math.isfinite(lens) and math.isfinite(sensor) and min(lens, sensor) >= MIN_LENGTH_MM
        if usable and sensor <= MAX_SENSOR_MM:
            return lens, sensor, source
    return None


def _resized(written, size):
    """True when the photo has the shape but not the size of the one the camera wrote (EXIF's)."""
    return bool(written) and sorted(written) != sorted(size) and not _cropped(written, size)


def _cropped(written, size):
    """True when the photo's shape differs from the one the camera wrote (a turn is the same shape)."""
    if not written:
        return False
    (a, b), (c, d) = sorted(written), sorted(size)
    return abs((a / b) / (c / d) - 1.0) > SAME_SHAPE


def _not_the_view(info, size):
    """Why the focal-length tags do not give this photo's field of view (a crop, a digital zoom), or ""."""
    written = info.get("exif_size")
    if _cropped(written, size):
        return (
            f"the photo is {size[0]:g} x {size[1]:g} px, a crop of the {written[0]:g} x {written[1]:g} px "
            "the camera wrote, so its focal length is to be solved"
        )
    if info.get("digital_zoom"):
        return (
            f"a digital zoom of {info['digital_zoom']:g} x (DigitalZoomRatio) narrows the view the focal "
            "length gives, so its focal length is to be solved"
        )
    return ""


def lens_and_sensor(info, image_size):
    """(lens_mm, sensor_width_mm) from camera_focal's dict for a photo of image_size = (width, height)
    pixels and a camera with sensor fit 'AUTO', or None when the EXIF does not give the field of view."""
    settings = _settings(info, image_size)
    return None if settings is None else settings[:2]


def note(info, image_size):
    """For the panel: why the photo's EXIF focal length was not used (e.g. "EXIF ignored:
    FocalLength 1/0"); "" when it was used or the photo has no focal-length EXIF at all."""
    if not info or describe(info, image_size):
        return ""
    try:
        reason = _not_the_view(info, tuple(float(n) for n in image_size))
    except (TypeError, ValueError, ZeroDivisionError):
        reason = ""
    if reason and (info.get("focal_length_35mm") or info.get("focal_length_mm")):
        return "EXIF ignored: " + reason
    ignored = list(info.get("ignored") or [])
    if not ignored and (info.get("focal_length_35mm") or info.get("focal_plane_px_per_mm")):
        ignored = ["the lens or sensor it gives is out of range"]
    return ("EXIF ignored: " + ", ".join(ignored[:3])) if ignored else ""


def describe(info, image_size):
    """Where lens_and_sensor's values come from, e.g. "EXIF: 35 mm equivalent 28 mm (Canon EOS 5D)";
    "" when it gives none."""
    settings = _settings(info, image_size)
    if settings is None:
        return ""
    make, model = info.get("make"), info.get("model")
    if make and model and model.lower().startswith(make.lower()):
        make = None
    camera = " ".join(s for s in (make, model) if s)
    return f"EXIF: {settings[2]}" + (f" ({camera})" if camera else "")
