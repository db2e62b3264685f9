# SPDX-License-Identifier: GPL-3.0-or-later
"""Point tables: control points and image points, one point per line, read whole or not at all.

- control points: ``name, X, Y, Z`` and an optional ``sigma`` or description (a surveyor's PENZD
  file), or accuracies: horizontal and vertical (Pix4D's ``label, X, Y, Z, Accuracy Horz, Accuracy
  Vert``) or one an axis (Metashape's X, Y and Z accuracy); ``north_first`` reads ``name, N, E, Z``
  (PNEZD, the default of many survey packages, and X north in the geodetic convention of Central
  Europe);
- image points: ``name, X, Y, Z, u, v`` or ``name, u, v`` (pixels of existing control points).

The first line is a header when its coordinates are not numbers and it names a known column; so is
a comment line just before the first point that names a known column for each of its fields
(Metashape writes ``#Label,X/Easting,...``). With a header the columns may come in any order, and a
description or code column, and another program's estimated values and errors, are left out; a
length unit in brackets after a name ("Sigma (mm)") converts an accuracy to the coordinates' unit
(metres unless their names say otherwise), and X, Y and Z must name one unit. Fields,
numbers and the one error listing every bad line come from text_table.py; the text of every number
is kept beside its value. Names that a spreadsheet would run as a formula are written with an
apostrophe in front (:func:`escape_formula`).

Everything here is pure Python.
"""

import decimal
import functools
import math
import re
import unicodedata
from dataclasses import dataclass, field
from fractions import Fraction
from types import SimpleNamespace

from ..errors import ResectionError
from ..validation import MAX_COORDINATE, name_list
from .text_table import (
    MAX_LISTED,
    MAX_PROBLEM_LINES,
    NOTHING_IMPORTED,
    LineError,
    data_lines,
    declared_separator,
    detect_separator,
    non_finite,
    numeric_like,
    parse_number,
    raise_problems,
    shown,
    split_fields,
)

# "X (m)", "Easting [m]": the bracket alone (a leading \s* would make a run of blanks quadratic); the
# callers strip the blanks before it.
_UNIT = re.compile(r"[(\[][^()\[\]]*[)\]]$")
# Length units of a header name ("Sigma (mm)", "X [ft]"), in metres; the survey foot is 1200/3937 m.
# Exact fractions, so that a sigma of 9 mm is 0.009 m, the float nearest, not 9 * 0.001.
_METRES = {
    "m": Fraction(1),
    "mm": Fraction(1, 1000),
    "cm": Fraction(1, 100),
    "km": Fraction(1000),
    "ft": Fraction(3048, 10000),
    "US ft": Fraction(1200, 3937),
    "in": Fraction(254, 10000),
}


def unit_metres(unit):
    """The length in metres of one of length_unit's units ("m", "mm", "ft", "US ft", ...)."""
    return float(_METRES[unit])


LENGTH_UNITS = tuple(_METRES)  # length_unit's units
_UNIT_NAMES = {
    "m": "m",
    "meter": "m",
    "meters": "m",
    "metre": "m",
    "metres": "m",
    "mm": "mm",
    "millimeter": "mm",
    "millimeters": "mm",
    "millimetre": "mm",
    "millimetres": "mm",
    "cm": "cm",
    "centimeter": "cm",
    "centimeters": "cm",
    "centimetre": "cm",
    "centimetres": "cm",
    "km": "km",
    "kilometer": "km",
    "kilometers": "km",
    "kilometre": "km",
    "kilometres": "km",
    "ft": "ft",
    "feet": "ft",
    "foot": "ft",
    "intlft": "ft",
    "ift": "ft",
    "usft": "US ft",
    "ussurveyfeet": "US ft",
    "ussurveyfoot": "US ft",
    "sft": "US ft",
    "in": "in",
    "inch": "in",
    "inches": "in",
}


def _accuracy_names(*axes):
    """Header names of one accuracy column: each way of joining an axis and a word for accuracy."""
    words = ("accuracy", "acc", "sigma", "std", "stdev", "sd", "precision", "prec", "rms")
    names = set()
    for axis in axes:
        for word in words:
            names |= {f"{axis}_{word}", f"{word}_{axis}", f"{axis}{word}", f"{word}{axis}"}
    return names


# Header names, compared case-insensitively after _normal().
_ALIASES = {
    "name": {
        "name",
        "id",
        "point",
        "pt",
        "point_id",
        "pointid",
        "point_name",
        "pointname",
        "label",
        "gcp",
        "punkt",
        "nom",
        "nombre",
        "nome",
        "naam",
        "punto",
        "nr",
        "number",
        "p",
        "pnt",
        "ptid",
        "pt_id",
        "pt_no",
        "ptno",
        "point_no",
        "pointno",
        "point_number",
        "no",
        # With a number sign (French and Spanish "N°", "N.º"; "Pt#", "Point #"; "No." and "Nr." are
        # "no" and "nr", as _normal reads a dot).
        "n°",
        "n_°",
        "n_o",
        "pt#",
        "pt_#",
        "pnt#",
        "point#",
        "point_#",
        "id#",
        "nummer",
        "punktnummer",
        "punktnr",
        "punkt_nr",
        "pkt",
        "pktnr",
        "pkt_nr",
        "numero",
        "matricule",
    },
    # Trimble's and Civil 3D's "Grid Easting", "Local Northing", "Point Elevation" too.
    "x": {"x", "east", "easting", "eastings", "e", "rechtswert", "ost", "est", "este", "oost"}
    | {"grid_easting", "local_easting"},
    "y": {"y", "north", "northing", "northings", "n", "hochwert", "nord", "norte", "noord"}
    | {"grid_northing", "local_northing"},
    "z": {
        "z",
        "h",
        "height",
        "elev",
        "elevation",
        "alt",
        "altitude",
        "hoehe",
        "hohe",
        "hauteur",
        "altura",
        "cota",
        "quota",
        "elevacion",
        "elevacao",
        "altitud",
        "altezza",
        "hoogte",
        "rl",
        "level",
        "hgt",
        "ht",
        "orthometric_height",
        "ortho_height",
        "point_elevation",
        "grid_elevation",
        "local_elevation",
        "local_height",
        # Beside an ellipsoidal height (below) the orthometric one must be known as Z, in each language.
        "altura_ortometrica",
        "altitud_ortometrica",
        "cota_ortometrica",
        "altitude_ortometrica",
        "quota_ortometrica",
        "altezza_ortometrica",
        "hauteur_orthometrique",
        "altitude_orthometrique",
        "orthometrische_hoehe",
        "orthometrische_hohe",
    },
    "z_ellipsoidal": {
        "ellipsoidal_height",
        "ell_height",
        "ell_h",
        "ellipsoid_height",
        "ellipsoidal_h",
        "h_ellipsoidal",
        "hae",
        "altura_elipsoidal",
        "altitud_elipsoidal",
        "hauteur_ellipsoidale",
        "altezza_ellissoidica",
        "ellipsoidische_hoehe",
        "ellipsoidische_hohe",
    },
    "sigma": {"sigma", "std", "stdev", "stddev", "std_dev", "sd", "accuracy", "acc", "precision"},
    # Accuracies of a GNSS survey, horizontal and vertical (Pix4D), or one an axis (Metashape).
    # Metashape's combined "Accuracy_X/Y_(m)" is horizontal too.
    "sigma_h": _accuracy_names("h", "hz", "horz", "horizontal", "hor", "2d", "xy", "x/y", "e/n", "en"),
    "sigma_v": _accuracy_names("v", "vert", "vertical", "ver"),
    "sigma_x": _accuracy_names("x", "e", "east", "easting") | {"sx", "s_x"},
    "sigma_y": _accuracy_names("y", "n", "north", "northing") | {"sy", "s_y"},
    "sigma_z": _accuracy_names("z", "height", "elevation", "alt", "altitude") | {"sz", "s_z"},
    "u": {"u", "px", "pixel_x", "image_x", "im_x", "col", "column"},
    "v": {"v", "py", "pixel_y", "image_y", "im_y", "row"},
    # Read and left out: a surveyor's point code or remark says nothing the solve uses.
    "description": {
        "description",
        "desc",
        "descr",
        "d",
        "code",
        "feature_code",
        "fcode",
        "feature",
        "remark",
        "remarks",
        "comment",
        "comments",
        "note",
        "notes",
        "attribute",
        "layer",
        "beschreibung",
        "bemerkung",
        "descripcion",
        "descricao",
        "descrizione",
        "omschrijving",
        "codigo",
        "codice",
        "code_description",
        "full_description",
        "raw_description",
        "descripcion_del_codigo",
    },
    # Read and left out: what another program computed (Metashape's estimates and their errors).
    "estimate": {
        "x_est",
        "y_est",
        "z_est",
        "error",
        "x_error",
        "y_error",
        "z_error",
        "error_m",
        "projections",
        "enabled",
        "enable",
    },
}
_KEY_OF = {alias: key for key, aliases in _ALIASES.items() for alias in aliases}
# Header names of geographic coordinates (degrees), refused with their own message.
_GEOGRAPHIC = {
    "lat",
    "latitude",
    "lon",
    "long",
    "lng",
    "longitude",
    "breite",
    "laenge",
    "lange",
    "latitud",
    "longitud",
    "latitudine",
    "longitudine",
}
# Longitude and latitude in degrees read as metres squash the site: a few hundred metres span a few
# thousandths of a degree while the heights span metres. Points whose X and Y stay within +-180, span
# at most _DEGREES_SPAN (about 11 km in degrees) and lie at least _DEGREES_RATIO spans from 0, while Z
# spans _DEGREES_RATIO times more, are taken for degrees (a metric survey so narrow and so tall
# would be points on one pole).
_DEGREES_SPAN = 0.1
_DEGREES_RATIO = 100.0
_LABEL = {
    "name": "name",
    "x": "X",
    "y": "Y",
    "z": "Z",
    "sigma": "sigma",
    "u": "u",
    "v": "v",
    "description": "description",
    "estimate": "estimated value",
    "other": "other",
    "sigma_h": "horizontal accuracy",
    "sigma_v": "vertical accuracy",
    "sigma_x": "X accuracy",
    "sigma_y": "Y accuracy",
    "sigma_z": "Z accuracy",
}
# Columns read and left out ("other": of names not known, see _header_columns).
_LEFT_OUT = frozenset({"description", "estimate", "other"})
# The kinds of standard deviation a control point may have (a header gives one kind).
_SIGMA_KINDS = (("sigma",), ("sigma_h", "sigma_v"), ("sigma_x", "sigma_y", "sigma_z"))
_ACCURACIES = _SIGMA_KINDS[1] + _SIGMA_KINDS[2]
# Accuracies of a control survey are centimetres to a metre or two; values after Z that are all
# this large or larger are more likely the pixels of an image-point file (name, X, Y, Z, u, v).
_PIXEL_LIKE = 10.0
# UTM northings have 7 digits away from the equator, eastings 6 (166 000 to 834 000 m): an east
# column of the one and a north column of the other is a file with northings first.
_NORTHING = (1e6, 1e7)
_EASTING = (1e5, 1e6)

_CONTROL_4 = ("name", "x", "y", "z")
_CONTROL_5 = ("name", "x", "y", "z", "sigma")
# Without a header, six and seven numbers are a point with its accuracies (Pix4D's, Metashape's).
_CONTROL_6 = ("name", "x", "y", "z", "sigma_h", "sigma_v")
_CONTROL_7 = ("name", "x", "y", "z", "sigma_x", "sigma_y", "sigma_z")
_IMAGE_3 = ("name", "u", "v")
_IMAGE_6 = ("name", "x", "y", "z", "u", "v")


@dataclass(frozen=True)
class ControlPointRow:
    """One control point of a file: world coordinates, optional standard deviation, its line.

    ``sigma_xyz``: the standard deviations along X, Y and Z when the file gives accuracies by axis or
    horizontal and vertical (then X and Y both have the horizontal one); None where not given.
    """

    name: str
    xyz: tuple[float, float, float]
    sigma: float | None
    line: int
    xyz_text: tuple[str, str, str] | None = field(default=None, compare=False)
    sigma_xyz: tuple[float | None, float | None, float | None] | None = None


@dataclass(frozen=True)
class ImagePointRow:
    """One image point of a file: pixel (u, v), and the world coordinates when the file has them."""

    name: str
    xyz: tuple[float, float, float] | None
    uv: tuple[float, float]
    line: int
    xyz_text: tuple[str, str, str] | None = field(default=None, compare=False)
    uv_text: tuple[str, str] | None = field(default=None, compare=False)


def _normal(text):
    """A header name in a canonical spelling: lower case, no accents (a localised export's
    "Elevación", "Höhe"), no unit, underscores for blanks and the dots of abbreviations ("Pt. No.",
    "Elev.", "Ortho. Height", "Std. Dev.")."""
    t = unicodedata.normalize("NFKD", text.strip().lower())
    t = "".join(ch for ch in t if not unicodedata.combining(ch))
    t = _UNIT.sub("", t).strip()
    return re.sub(r"[\s\-.]+", "_", t).strip("_")


# With north_first a bare X is the northing and Y the easting, their accuracies too.
_NORTH_FIRST = {"x": "y", "y": "x", "sigma_x": "sigma_y", "sigma_y": "sigma_x"}
_BARE_XY = {"x", "y", "sx", "s_x", "sy", "s_y"} | _accuracy_names("x", "y")


def _parts(text):
    """A header name in its canonical spelling, then its parts around "/" (Metashape's "X/Easting")."""
    normal = _normal(text)
    return [normal] + ([_normal(part) for part in normal.split("/")] if "/" in normal else [])


def _geographic(text):
    """True for a name of latitude or longitude: "Latitude", or Metashape's "X/Longitude" (its
    columns in a geographic coordinate system); not "Lon/Easting", which names either, nor a name
    with another known part ("Accuracy_X/Longitude")."""
    return _geographic_parts(_parts(text))


def _geographic_parts(parts):
    # Degrees, and beside them at most a bare X or Y.
    return any(p in _GEOGRAPHIC for p in parts) and all(
        p not in _KEY_OF or (p in _BARE_XY and _KEY_OF[p] in ("x", "y")) for p in parts
    )


@functools.lru_cache(maxsize=4096)  # header names repeat: a file's separator is tried on each field
def _key(text, north_first=False):
    """The column of a header name. A name of two parts (Metashape's "X/Easting") is that of its
    known part, an explicit one (Easting) before a bare X or Y; an accuracy named by two parts
    ("Accuracy_X/Easting") is the accuracy of that axis. Latitude and longitude are None."""
    parts = _parts(text)
    if _geographic_parts(parts):
        return None
    known = [part for part in parts if part in _KEY_OF]
    explicit = [part for part in known if part not in _BARE_XY]
    if parts[0] not in _KEY_OF and any(_KEY_OF[p].startswith("sigma") for p in known):
        axes = [_KEY_OF[p] for p in explicit if _KEY_OF[p] in ("x", "y", "z")]
        if axes:
            return f"sigma_{axes[0]}"
        known = [p for p in known if _KEY_OF[p].startswith("sigma")]
        explicit = [p for p in known if p not in _BARE_XY]
    if explicit:
        return _KEY_OF[explicit[0]]
    if known:
        key = _KEY_OF[known[0]]
        return _NORTH_FIRST.get(key, key) if north_first else key
    return None


def _is_column_name(text):
    return _key(text) is not None


def _labels(keys):
    return name_list([_LABEL[k] for k in keys], limit=10)


def _header_keys(fields, north_first):
    """The column key of each header field (None for an empty or unknown name); an ellipsoidal
    height is Z only in a file without another (an orthometric elevation), else left out."""
    keys = [_key(text, north_first) if text.strip() else None for text, _ in fields]
    if "z_ellipsoidal" in keys:
        keys = [("other" if "z" in keys else "z") if k == "z_ellipsoidal" else k for k in keys]
    return keys


def _header_columns(number, fields, allowed, expected, what, north_first=False, notes=None):
    """Column keys of a header line (None for an empty name); ResectionError if it is unusable.

    With a list ``notes`` (control points), columns of other names (a GNSS receiver's RMS, PDOP,
    base station, longitude and latitude beside the easting and northing) are left out, with a note
    there, once the name and X, Y and Z are found; else they are refused.
    """
    keys = _header_keys(fields, north_first)
    lenient = notes is not None and all(k in keys for k in ("name", "x", "y", "z"))
    columns, unknown, twice, geographic, other = [], [], [], [], []
    for (text, _), key in zip(fields, keys):
        if not text.strip():
            columns.append(None)
            continue
        if lenient and (key is None or key == "other" or key not in allowed):
            other.append(repr(shown(text.strip())))
            key = "other"
        elif key is None and _geographic(text):
            geographic.append(repr(shown(text.strip())))
        elif key is None or key not in allowed:
            unknown.append(repr(shown(text.strip())))
        elif key in columns and key not in _LEFT_OUT:
            twice.append(repr(shown(text.strip())))
        columns.append(key)
    if other:
        used = [repr(shown(fields[columns.index(k)][0].strip())) for k in ("x", "y", "z")]
        many = len(other) > 1
        notes.append(
            f"the column{'s' if many else ''} {name_list(other)} {'are' if many else 'is'} left out: "
            f"X, Y and Z are {name_list(used)}"
        )
    problems = []
    if geographic:
        problems.append(
            f"the header names {name_list(geographic)}: latitude and longitude are degrees, not metres; "
            "convert the points to projected coordinates (e.g. their UTM zone) in columns X, Y and Z"
        )
    if unknown:
        problems.append(
            f"the header names unknown column{'s' if len(unknown) > 1 else ''} {name_list(unknown)}: "
            f"the columns are {expected}, in any order"
        )
    if twice:
        problems.append(f"the header names the same column twice ({name_list(twice)}): keep one")
    if "sigma_h" in columns and "sigma_z" in columns and not {"sigma_x", "sigma_y", "sigma_v"} & set(columns):
        # Horizontal and height accuracies (Metashape's "Accuracy_X/Y" and "Accuracy_Z"): vertical.
        columns = ["sigma_v" if k == "sigma_z" else k for k in columns]
    if sum(1 for kind in _SIGMA_KINDS if set(kind) & set(columns)) > 1:
        given = [k for k in columns if k and k.startswith("sigma")]
        problems.append(
            f"the header gives {_labels(given)}: give one sigma, horizontal and vertical accuracies, or "
            "X, Y and Z accuracies, not two of these"
        )
    if not problems:
        missing = [k for k in ("name", "x", "y", "z", "u", "v") if k in allowed and k not in columns]
        if "sigma" in allowed:  # control points: X, Y and Z are required
            required = missing
        else:  # image points: u and v are required, X, Y and Z all or none
            required = [k for k in missing if k in ("name", "u", "v")]
            xyz_missing = [k for k in missing if k in ("x", "y", "z")]
            if 0 < len(xyz_missing) < 3:
                have = [k for k in ("x", "y", "z") if k not in xyz_missing]
                problems.append(
                    f"the header has {_labels(have)} but not {_labels(xyz_missing)}: "
                    "give all three world coordinates or none"
                )
        if required:
            problems.append(f"the header has no column for {_labels(required)}: the columns are {expected}")
    raise_problems(what, [(number, p) for p in problems])
    return columns


def _read_table(text, what, allowed, expected, north_first=False, notes=None):
    """(separator, header columns or None, header line, [(line number, fields)], problems)."""
    comments = []
    declared, sep, lines = declared_separator(data_lines(text, what, comments), what)
    if not lines:
        raise ResectionError(
            f"the {what} file is empty (or holds only blank and comment lines): "
            f"give one point per line as {expected}"
        )
    if not declared:
        sep = detect_separator(lines, _is_column_name)
    columns = header_line = None
    header_fields = []
    first = _fields_or_none(lines[0][1], sep)
    if first and not any(numeric_like(t) for t, _ in first[1:]) and any(_key(t) for t, _ in first):
        header_line = lines[0][0]
        columns = _header_columns(header_line, first, allowed, expected, what, north_first, notes)
        header_fields = first
        lines = lines[1:]
        if not lines:
            raise ResectionError(f"the {what} file has a header (line {header_line}) but no points")
    elif first and any(number < lines[0][0] for number, _ in comments):
        # A header written as a comment (Metashape's "#Label,X/Easting,..."): the last comment line
        # before the first point with a field for each of the point's values, used only when each
        # field is a known column (or latitude or longitude), or, for control points (which leave
        # other columns out), when it names the name, X, Y and Z: a remark is never taken for one.
        # A comment that does not make a whole header is left a comment, as it always was; one that
        # does is the file's header, and refused as one if unusable (no Z, a column twice, degrees):
        # the points read without it would put its columns in the wrong places.
        number, named = [c for c in comments if c[0] < lines[0][0]][-1]
        named = _fields_or_none(named, sep) or []
        keys = _header_keys(named, north_first)
        coordinates = notes is not None and {"name", "x", "y", "z"} <= set(keys)
        if named and len(named) in (len(first), len(_trim(first, 0))):
            known = all(k in allowed or _geographic(t) for (t, _), k in zip(named, keys))
            if known or coordinates:
                columns = _header_columns(number, named, allowed, expected, what, north_first, notes)
                header_line, header_fields = number, named
        elif coordinates and keys[:4] != (
            ["name", "y", "x", "z"] if north_first else ["name", "x", "y", "z"]
        ):
            # It names the coordinates in another order than the points are read without a header.
            message = (
                f"this comment names the columns in another order than name, X, Y, Z, but has {len(named)} "
                f"fields where the first point (line {lines[0][0]}) has {len(_trim(first, 0))}: give it a "
                "field for each value (then it is the header), or remove it"
            )
            raise_problems(what, [(number, message)])
    units = _column_units(header_fields, columns or [], what, header_line, notes)
    parsed, problems = [], []
    for number, line in lines:
        try:
            parsed.append((number, split_fields(line, sep)))
        except LineError as exc:
            problems.append((number, str(exc)))
    _refuse_split_header(sep, columns, header_fields, header_line, parsed, what)
    return sep, columns, header_line, parsed, problems, units


def _refuse_split_header(sep, columns, header_fields, header_line, parsed, what):
    """A header split at blanks with more names than any point has values, one of them no column
    name: "Name Grid Easting Northing Z" is a name written with a blank ("Grid Easting"), and the
    columns after it would take the values one place to the left."""
    if sep is not None or not columns or "other" not in columns or not parsed:
        return
    at = columns.index("other")
    # Only a name before a coordinate column shifts values into the wrong places; one after them (a
    # PDOP or Status column left empty) leaves the coordinates where they are.
    most = max(len(fields) for _, fields in parsed)
    if most >= len(columns) or not {"x", "y", "z"} & set(columns[at + 1 :]):
        return
    word = header_fields[at][0].strip()
    joined = " ".join(t.strip() for t, _ in header_fields[at : at + 2])
    message = (
        f"the header names {len(columns)} columns but no point has more than {most} values, and "
        f"{shown(word)!r} is no column name: a column name with a blank ({shown(joined)!r}?) must be in "
        "quotes, or written with _ for the blank"
    )
    raise_problems(what, [(header_line, message)])


def length_unit(word):
    """The canonical length unit ("m", "mm", "ft", "US ft", ...) of a unit's name in any of the
    spellings known here ("Metres", "US survey feet", LandXML's "USSurveyFoot"), None if unknown."""
    return _UNIT_NAMES.get(re.sub(r"[\s._\-]+", "", word.lower()))


def _bracket(text):
    """The word in a header name's closing brackets ("Sigma (mm)": "mm"), or ""."""
    match = _UNIT.search(text.strip())
    return "" if match is None else match.group().strip(" ([])")


def _unit_of(text):
    """The length unit a header name gives in brackets ("Sigma (mm)": "mm"), None without a unit
    of length ("u (px)", "Error", "Lateral RMS")."""
    word = _bracket(text)
    return length_unit(word) if word else None


# What a note calls the length units a file may give (length_unit's names).
UNIT_WORDS = {
    "mm": "millimetres",
    "cm": "centimetres",
    "km": "kilometres",
    "ft": "international feet (0.3048 m)",
    "US ft": "US survey feet (1200/3937 m)",
    "in": "inches",
}


def unit_words(unit):
    """A unit in words: metres for None or "m", UNIT_WORDS' words for its keys, else its own words
    (crs_units.py names a rarer unit so)."""
    return "metres" if unit in (None, "m") else UNIT_WORDS.get(unit, unit)


def kept_unit_note(said, unit):
    """The note for coordinates read in a unit other than metres and kept in it: `said` starts it.
    unit: a key of UNIT_WORDS, or its own words (crs_units.py names a rarer unit so)."""
    return (
        f"{said} in {unit_words(unit)}: kept in that unit (one Blender unit is one of them), "
        "so the camera is found in the survey's own grid and unit"
    )


# Units in a header's brackets that are no length: a control point's sigma cannot be in them.
_NOT_LENGTHS = {"px", "pixel", "pixels", "deg", "degree", "degrees", "\u00b0", "rad", "mrad", "gon", "%"}


def _column_units(fields, columns, what, header_line, notes=None):
    """{column key: length unit} of the header's coordinate and accuracy columns that name one;
    ResectionError when X, Y and Z name different units (each is read in its own), or when an
    accuracy names a unit that is no length (pixels, degrees). Coordinates that name no unit beside
    ones that do are taken in theirs, with a note ("Easting (ft),Northing (ft),Elevation": a State
    Plane export's elevation is in feet too)."""
    units, problems = {}, []
    for (text, _), key in zip(fields, columns):
        unit = _unit_of(text) if key else None
        if unit is not None:
            units[key] = unit
        elif key in ("sigma", *_ACCURACIES):
            word = _bracket(text).lower()
            if word in _NOT_LENGTHS:
                problems.append(
                    f"the header gives the {_LABEL[key]} in {shown(word)}, which is no length: a control "
                    "point's standard deviation is in the unit of its coordinates (or in mm, cm, m, ft)"
                )
    coordinates = [k for k in ("x", "y", "z") if k in columns]
    given = {units[k] for k in coordinates if k in units}
    if len(given) > 1:
        said = ", ".join(f"{_LABEL[k]} in {units[k]}" for k in coordinates if k in units)
        problems.append(f"the header gives {said}: give X, Y and Z in one unit")
    elif given and given != {"m"} and any(k not in units for k in coordinates):
        unit = next(iter(given))
        said = " and ".join(_LABEL[k] for k in coordinates if k in units)
        bare = [k for k in coordinates if k not in units]
        units.update(dict.fromkeys(bare, unit))
        if notes is not None:
            notes.append(
                f"the header gives {said} in {unit} and {' and '.join(_LABEL[k] for k in bare)} without a "
                f"unit: read in {unit} too; if not, give each column its unit"
            )
    if problems:
        raise_problems(what, [(header_line, p) for p in problems])
    return units


def _sigma_scales(units, notes):
    """{accuracy column key: factor} turning each accuracy column given in another length unit than
    the coordinates (their header's unit, else metres) into the coordinates' unit, with a note."""
    coordinates = next((units[k] for k in ("x", "y", "z") if k in units), "m")
    if coordinates != "m" and notes is not None:
        notes.append(kept_unit_note("the header gives the coordinates", coordinates))
    scales = {}
    for key in ("sigma", *_ACCURACIES):
        unit = units.get(key)
        if unit is not None and unit != coordinates:
            scales[key] = _METRES[unit] / _METRES[coordinates]
    if scales and notes is not None:
        said = name_list([f"the {_LABEL[k]} in {units[k]}" for k in scales])
        verb = "is" if len(scales) == 1 else "are"
        notes.append(f"{said} {verb} converted to {coordinates}, the unit of the coordinates")
    return scales


def _fields_or_none(line, sep):
    try:
        return split_fields(line, sep)
    except LineError:
        return None


def _trim(fields, keep):
    """Drop empty unquoted fields at the end beyond the first `keep` (a trailing separator)."""
    fields = list(fields)
    while len(fields) > keep and not fields[-1][0] and not fields[-1][1]:
        fields.pop()
    return fields


def _assign(fields, columns, header_line):
    """{key: text} of a line's fields by column; LineError for values beyond the named columns."""
    values = {}
    for position, (text, _) in enumerate(fields):
        key = columns[position] if position < len(columns) else None
        if key is None:
            if text.strip():
                if position >= len(columns):
                    raise LineError(
                        f"{len(fields)} values, but the header (line {header_line}) has {len(columns)} "
                        "columns: remove the extra values"
                    )
                raise LineError(
                    f"the value {shown(text.strip())!r} is in column {position + 1}, which has no name in "
                    f"the header (line {header_line}): name the column or remove the value"
                )
            continue
        if key not in _LEFT_OUT:
            values[key] = text
    return values


def _named_values(fields, columns, header_line, required, expected):
    """({key: text}, name) of one line; LineError when a required column is missing."""
    values = _assign(fields, columns, header_line)
    missing = [k for k in required if k not in values]
    if missing:
        raise LineError(f"{_labels(missing)} missing: give {expected}")
    return values, _name(values, _quoted_name(fields, columns))


def _name(values, quoted_name):
    name = values.get("name", "")
    if not quoted_name:
        name = name.strip()
    if not name.strip():
        raise LineError("the name is empty: give every point a name")
    return unescape_formula(name)


# A spreadsheet runs a cell that starts with one of these as a formula (CSV injection). Such names
# are written with a leading apostrophe, which spreadsheets hide and the readers remove again.
FORMULA_START = frozenset("=+-@\t\r")


def _formula_like(name):
    """True when a spreadsheet could run the name as a formula: after any apostrophes and blanks it
    starts with = + - @ (or tab, CR). Apostrophes count so that escaping is reversible."""
    rest = name.lstrip("'")
    return rest[:1] in FORMULA_START or rest.lstrip()[:1] in FORMULA_START


def escape_formula(name):
    """The name with an apostrophe in front when a spreadsheet would read it as a formula.

    A name that already starts with apostrophes before such a start gets one more, so
    :func:`unescape_formula` restores every name exactly.
    """
    return "'" + name if _formula_like(name) else name


def unescape_formula(name):
    """Inverse of :func:`escape_formula`."""
    return name[1:] if name[:1] == "'" and _formula_like(name[1:]) else name


def check_duplicates(rows, problems):
    first = {}
    for row in rows:
        if row.name in first:
            problems.append(
                (
                    row.line,
                    f"the name {shown(row.name)!r} is used twice (lines {first[row.name]} and {row.line}): "
                    "names must be unique",
                )
            )
        else:
            first[row.name] = row.line


def _numbers(values, keys, problems_here):
    """Parsed numbers of these keys (None where a problem was recorded) and their texts."""
    out = []
    for key in keys:
        try:
            value = parse_number(values[key], _LABEL[key])
        except LineError as exc:
            problems_here.append(str(exc))
            value = None
        if value is not None and abs(value) > MAX_COORDINATE:
            # The solve refuses such coordinates (validation.py); a file of them has the wrong units.
            problems_here.append(
                f"{_LABEL[key]} {shown(values[key].strip())} is beyond {MAX_COORDINATE:g}, larger than any "
                "survey or photo: check the units and the columns"
            )
            value = None
        out.append(value)
    return out, tuple(values[k].strip() for k in keys)


def degrees_like(points, texts=None):
    """Why the world points (X, Y, Z) look like longitude and latitude in degrees, or None.

    Three points or more: see _DEGREES_SPAN: X and Y within +-180 (one of them within +-90),
    spanning at most 0.1 and lying at least 100 spans from 0, while Z spans at least 100 times more
    than X and Y. One or two points have no spans to compare: their digits decide (see
    _FEW_DEGREES). `texts`: the (X, Y, Z) texts as written in the file, one triple a point (else
    the shortest decimals of the floats).
    """
    if len(points) < 3:
        return _few_degrees_like(points, texts)
    xs, ys, zs = zip(*points)
    if not _degree_range(xs, ys):
        return None
    span = max(max(xs) - min(xs), max(ys) - min(ys))
    height = max(zs) - min(zs)
    centre = max(abs(sum(xs) / len(xs)), abs(sum(ys) / len(ys)))
    if not (
        0.0 < span <= _DEGREES_SPAN and height >= _DEGREES_RATIO * span and centre >= _DEGREES_RATIO * span
    ):
        return None
    return (
        f"X and Y differ by at most {span:.3g} near {xs[0]:g}, {ys[0]:g} while Z differs by {height:.3g}: "
        f"{_DEGREES_ADVICE}"
    )


_DEGREES_ADVICE = (
    "they look like longitude and latitude in degrees (or X and Y in other units than Z); the resection "
    "needs projected coordinates in metres: convert them (e.g. to their UTM zone)"
)
# One or two points in degrees: a GNSS or GIS export writes longitude and latitude to 6-10 decimals
# (1e-6 degree is 0.1 m, 1e-10 is 0.01 mm) and the height in metres to the millimetre or centimetre.
# In metres, 6 decimals would be micrometres, which no survey writes for X and Y but not for Z. So
# points whose X and Y have 6 to 10 decimals and Z at least 3 fewer, more than a degree from 0, 0
# (a local survey near its origin; in degrees the open sea) and, for two, within _DEGREES_SPAN of
# each other, are taken for degrees. Longer texts are a float printed whole (a program's export of
# metres), not a written precision; coordinates with fewer decimals say nothing either way.
_FEW_DEGREES = {"min_decimals": 6, "max_decimals": 10, "z_fewer": 3, "off_origin": 1.0}


def _degree_range(xs, ys):
    """True when X and Y are within +-180 and one of each point's two within +-90."""
    return max(map(abs, xs + ys)) <= 180.0 and all(min(abs(x), abs(y)) <= 90.0 for x, y in zip(xs, ys))


def _decimals(text):
    """The digits after the decimal point of a number's text ("408.20": 2, "4.2e-3": 4), or None."""
    try:
        exponent = decimal.Decimal(text.strip()).as_tuple().exponent
    except (decimal.InvalidOperation, AttributeError):
        return None
    return max(0, -exponent) if isinstance(exponent, int) else None


def _few_degrees_like(points, texts):
    """degrees_like of one or two points (see _FEW_DEGREES); None for none."""
    if not points:
        return None
    xs, ys, _ = zip(*points)
    if (
        not _degree_range(xs, ys)
        or min(max(abs(x), abs(y)) for x, y in zip(xs, ys)) < _FEW_DEGREES["off_origin"]
    ):
        return None
    if max(max(xs) - min(xs), max(ys) - min(ys)) > _DEGREES_SPAN:
        return None
    texts = texts or [None] * len(points)
    written = [t if t is not None else tuple(repr(float(c)) for c in p) for p, t in zip(points, texts)]
    for triple in written:
        dx, dy, dz = (_decimals(t) for t in triple)
        if None in (dx, dy, dz):
            return None
        fine = min(dx, dy)
        if not (
            _FEW_DEGREES["min_decimals"] <= fine
            and max(dx, dy) <= _FEW_DEGREES["max_decimals"]
            and dz <= fine - _FEW_DEGREES["z_fewer"]
        ):
            return None
    x, y, z = written[0]
    return (
        f"X and Y ({x}, {y}) are written to {min(_decimals(x), _decimals(y))} decimals or more (micrometres, "
        f"if they were metres) and Z ({z}) to {_decimals(z)}: {_DEGREES_ADVICE}"
    )


def refuse_degrees(what, points, texts=None):
    """ResectionError when :func:`degrees_like` finds the points in degrees."""
    reason = degrees_like(points, texts)
    if reason:
        raise ResectionError(f"could not read the {what}{NOTHING_IMPORTED}: {reason}")


def _quoted_name(fields, columns):
    for position, (_, quoted) in enumerate(fields):
        if position < len(columns) and columns[position] == "name":
            return quoted
    return False


def _comma_hint(sep, fields):
    """For a comma-separated line whose numbers have no decimal point: they may hold decimal commas.

    Decimal commas split one number into two fields, so any line of such a file with more values
    than its layout, or a layout that could be a shorter one plus split numbers, is suspect.
    """
    numbers = [t.strip() for t, quoted in fields[1:] if not quoted]
    if sep != "," or len(numbers) < 2 or not all(re.fullmatch(r"[+-]?[0-9]+", t) for t in numbers):
        return ""
    return " (a decimal comma? write decimals with a point)"


# A number with a unit ("0.02m", "5 mm") is a sigma written wrongly, not a point code.
_WITH_UNIT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)\s*(m|mm|cm|ft|px)", re.IGNORECASE)


def _described(fields):
    """True for a line without header of name, three numbers and then text: a surveyor's PENZD or
    PNEZD line (the fifth column is a point code or remark, never a sigma)."""
    fifth = fields[4][0].strip() if len(fields) >= 5 else ""
    return (
        all(numeric_like(t) for t, _ in fields[1:4])
        and bool(fifth)
        and not numeric_like(fifth)
        and not non_finite(fifth)
        and not _WITH_UNIT.fullmatch(fifth)
    )


# A number written as digits alone ("101", "0"); repr() of a float never is one ("5.0", "1e+16").
_WHOLE = re.compile(r"[+-]?[0-9]+")
_NUMBER_WITH_POINT = re.compile(r"[+-]?(?:[0-9]*\.[0-9]+|[0-9]+\.)(?:[eE][+-]?[0-9]+)?")


def _whole_codes(rows):
    """The fifth values of lines without header (name, X, Y, Z and one more) when they are all whole
    numbers, not all zero: Civil 3D's, Carlson's and TBC's numeric point codes (101, 7). A sigma
    is written with a decimal point (0.02); a whole one would be 1 m or more, or in mm. Else []."""
    fifths = [f[4][0].strip() for f in rows if len(f) == 5 and f[4][0].strip()]
    if fifths and all(_WHOLE.fullmatch(t) for t in fifths) and any(float(t) != 0.0 for t in fifths):
        return fifths
    return []


def read_control_points(text, north_first=False, notes=None):
    """The control points of a CSV or whitespace table: name, X, Y, Z and an optional sigma or
    description; ``north_first``: name, N, E, Z (a header's bare X is then the northing).

    Without a header the fifth column is read as a whole: point codes or remarks when a line has
    text there, or when all its values are whole numbers (101, 7: then with a note, since a sigma of
    such values would be 1 m or more, or in mm), else sigmas.

    Returns a list of :class:`ControlPointRow` in file order, ``xyz`` always (east, north, height).
    Raises one :class:`ResectionError` listing every malformed line (with its number), duplicate
    names, or an empty file. A list given as ``notes`` receives warnings that do not stop the import.
    """
    what = "control points"
    expected = "name, X, Y, Z and optionally sigma"
    # Control points leave out columns of other names (with a note); a list for the notes of this
    # read alone, so that the caller's choice of passing `notes` does not change what is read.
    said = []
    sep, header, header_line, parsed, problems, units = _read_table(
        text, what, set(_CONTROL_5) | _LEFT_OUT | set(_ACCURACIES), expected, north_first, said
    )
    if notes is not None:
        notes.extend(said)
    scales = _sigma_scales(units, notes)  # "Sigma (mm)" beside coordinates in metres
    # Without a header, north_first swaps X and Y, and their accuracies.
    swap = (lambda layout: tuple(_NORTH_FIRST.get(k, k) for k in layout)) if north_first else tuple
    positional = swap(_CONTROL_5)
    accuracies = {6: swap(_CONTROL_6), 7: swap(_CONTROL_7)}
    # One column means one thing: once a line without header has a point code or remark after Z,
    # the fifth value of every line is one, numbers too ("101"), not a sigma.
    if header is None:
        parsed = [(number, _trim(fields, 4)) for number, fields in parsed]
    coded = header is None and any(_described(f) for _, f in parsed)
    codes = [] if header is not None or coded else _whole_codes([f for _, f in parsed])
    if codes and notes is not None:
        distinct = list(dict.fromkeys(codes))
        listed = ", ".join(distinct[:MAX_LISTED]) + (", ..." if len(distinct) > MAX_LISTED else "")
        # Whole numbers all along the line: "North 1 1000 2000 100" may be the point "North 1".
        blank = sep is None and all(len(f) > 1 and _WHOLE.fullmatch(f[1][0].strip()) for _, f in parsed)
        first = parsed[0][1]  # codes come from lines, so there is one
        named = f"{first[0][0].strip()} {first[1][0].strip()}" if blank else ""
        notes.append(
            f"the values after Z ({listed}) are whole numbers: read as point codes, not as sigmas; if they "
            "are sigmas, add a header line (name,X,Y,Z,sigma) or write them with a decimal point (5.0)"
            + (f"; if the names hold a blank (such as {shown(named)!r}), put them in quotes" if blank else "")
        )
    rows, six, unsurveyed, stopped = [], 0, [], None
    for number, fields in parsed:
        if len(problems) >= MAX_PROBLEM_LINES:
            stopped = number
            break
        here = []
        try:
            if header is None:
                # A described line makes `coded`; in a coded file every line with a fifth value is one.
                if coded and len(fields) >= 5 and all(numeric_like(t) for t, _ in fields[1:4]):
                    _refuse_blank_in_name(sep, fields, coded=True)
                    fields = fields[:4] + [(" ".join(t for t, _ in fields[4:]), False)]
                    columns = positional[:4] + ("description",)
                elif len(fields) < 4:
                    missing = _labels(_CONTROL_4[len(fields) :])
                    count = f"{len(fields)} value{'s' if len(fields) > 1 else ''}"
                    raise LineError(f"{count}, {missing} missing: give {expected}")
                elif len(fields) in accuracies and all(
                    numeric_like(t) or non_finite(t) or (k < 4 and not t.strip())
                    for k, (t, _) in enumerate(fields[1:], 1)
                ):
                    # Empty X, Y and Z (a marker never surveyed, its accuracies kept) are left out
                    # below; an empty one beside others is refused there as empty.
                    if _comma_hint(sep, fields):
                        raise LineError(
                            f"{shown(', '.join(t for t, _ in fields[1:]))} is ambiguous in a comma-separated "
                            "file: numbers without a decimal point may hold decimal commas (12,5 for 12.5); "
                            "write decimals with a point, or add a header line"
                        )
                    _refuse_blank_in_name(sep, fields)
                    # Pix4D's horizontal and vertical accuracies, or Metashape's X, Y and Z ones.
                    columns = accuracies[len(fields)]
                    six += len(fields) == 6
                elif len(fields) > 5:
                    hint = (
                        " (a name with blanks must be in quotes)" if sep is None else _comma_hint(sep, fields)
                    )
                    if len(fields) in accuracies and all(numeric_like(t) for t, _ in fields[1:4]):
                        # "0.02m": six or seven values are accuracies after Z, written as numbers.
                        hint += (
                            f"; or the {'horizontal and vertical' if len(fields) == 6 else 'X, Y and Z'} "
                            "accuracies after Z, as plain numbers"
                        )
                    raise LineError(f"{len(fields)} values, expected {expected}{hint}")
                elif len(fields) == 5 and _comma_hint(sep, fields):
                    # "B,12,5,20,30" is B at (12, 5, 20) with sigma 30, or B at (12.5, 20, 30).
                    raise LineError(
                        f"{shown(', '.join(t for t, _ in fields[1:]))} is ambiguous in a comma-separated "
                        "file: five values without a decimal point may hold a decimal comma (12,5 for 12.5) "
                        "instead of name, X, Y, Z, sigma; write decimals with a point, or add a header "
                        "line (name,X,Y,Z,sigma)"
                    )
                elif len(fields) == 5 and codes:
                    columns = positional[:4] + ("description",)
                else:
                    _refuse_blank_in_name(sep, fields)
                    columns = positional[: len(fields)]
            else:
                columns = header
                fields = _trim(fields, 0)
            if _unsurveyed(fields, columns):
                # A marker placed on photos but never surveyed (Metashape exports it with empty fields).
                values = _assign(fields, columns, header_line)
                unsurveyed.append((number, _name(values, _quoted_name(fields, columns))))
                continue
            values, name = _named_values(fields, columns, header_line, _CONTROL_4, expected)
        except LineError as exc:
            problems.append((number, str(exc)))
            continue
        xyz, xyz_text = _numbers(values, ("x", "y", "z"), here)
        sigma = _deviation(values, "sigma", "sigma", here)
        if sigma is not None and "sigma" in scales:
            sigma = _in_unit(sigma, scales["sigma"], "sigma", here)
        sigma_xyz = _accuracies(values, here, scales)
        if here:
            problems.append((number, "; ".join(here)))
            continue
        rows.append(ControlPointRow(name, tuple(xyz), sigma, number, xyz_text, sigma_xyz))
    # An unsurveyed line that repeats a name is a duplicate too (not a point "left out" that is kept).
    named = sorted([(r.line, r.name) for r in rows] + unsurveyed)
    check_duplicates([SimpleNamespace(line=line, name=name) for line, name in named], problems)
    raise_problems(what, problems, stopped=stopped)
    if unsurveyed:
        names = name_list([repr(shown(n)) for _, n in unsurveyed], limit=MAX_LISTED)
        many = len(unsurveyed) > 1
        if not rows:
            raise ResectionError(
                f"no point of the {what} file has coordinates: X, Y and Z of {names} are empty; "
                "give the surveyed X, Y and Z of each point"
            )
        if notes is not None:
            notes.append(f"{names} {'have' if many else 'has'} no coordinates (empty X, Y and Z): left out")
    refuse_degrees(what, [r.xyz for r in rows], [r.xyz_text for r in rows])
    if notes is not None and header is None and _swapped_like(rows):
        east, north = (3, 2) if north_first else (2, 3)
        notes.append(
            f"the eastings (column {east}) look like UTM northings and the northings (column {north}) like "
            "eastings: if the file lists them the other way round, import it again with North First "
            f"{'off' if north_first else 'on'}"
        )
    pixel_like = [
        r for r in rows if r.sigma_xyz and None not in r.sigma_xyz and min(r.sigma_xyz) >= _PIXEL_LIKE
    ]
    if notes is not None and rows and six == len(pixel_like) == len(rows):
        notes.append(
            "the values after Z are read as horizontal and vertical accuracies, but all are "
            f"{_PIXEL_LIKE:g} or more: if they are pixels (an image-point file: name, X, Y, Z, u, v), "
            "import it with Import Pairs"
        )
    if notes is not None and header is not None and _swapped_like(rows):
        # A header that names them the other way round (a comment header copied from another file).
        east, north = header.index("x") + 1, header.index("y") + 1
        notes.append(
            f"the eastings (column {east}) look like UTM northings and the northings (column {north}) like "
            f"eastings: if the header (line {header_line}) names them the other way round, swap their names"
        )
    return rows


def _refuse_blank_in_name(sep, fields, coded=False):
    """LineError for a line of a file split at blanks that reads as name, X, Y, Z and a sigma,
    accuracies or a point code only if its name is its first word: "Point 1 512301.25 5402011.51
    231.40" is X 1 and a sigma of 231.4 m, which no survey has (with `coded`, of a file of point
    codes: a code that starts with a decimal number, as the height would); its name is "Point 1",
    written without quotes."""
    if sep is not None or len(fields) < 5 or any(quoted for _, quoted in fields[:2]):
        return
    x, fifth = fields[1][0].strip(), fields[4][0].strip()
    if not (_WHOLE.fullmatch(x) and _NUMBER_WITH_POINT.fullmatch(fifth)):
        return
    name = f"{fields[0][0].strip()} {x}"
    quote = f'if its name is {shown(name)!r}, put it in quotes ("{shown(name)}")'
    if coded:
        code = " ".join(t for t, _ in fields[4:])
        raise LineError(
            f"read as name, X, Y, Z and a code, this point has X {x} and the code {shown(code)!r}: {quote}"
        )
    if float(fifth) >= _PIXEL_LIKE:
        raise LineError(
            f"read as name, X, Y, Z and {'a sigma' if len(fields) == 5 else 'accuracies'}, this point has "
            f"X {x} and a standard deviation of {shown(fifth)}, larger than any survey's: {quote}, or add "
            "a header line"
        )


def _unsurveyed(fields, columns):
    """True for a line with a name but nothing in its X, Y and Z columns (absent or blank)."""
    texts = {key: text for (text, _), key in zip(fields, columns) if key}
    return bool(texts.get("name", "").strip()) and not any(texts.get(k, "").strip() for k in ("x", "y", "z"))


def _deviation(values, key, label, problems_here):
    """The standard deviation in a line's column `key` (None when empty or bad: a bad one, or a
    negative one, is added to problems_here as "<label> <text> is ...")."""
    text = values.get(key, "").strip()
    if not text:
        return None
    try:
        value = parse_number(text, _LABEL[key])
    except LineError as exc:
        problems_here.append(str(exc))
        return None
    if value < 0.0:
        problems_here.append(
            f"{label} {shown(text)} is negative: give a standard deviation of zero or more, or leave it out"
        )
    return value


def _in_unit(value, scale, label, problems_here):
    """A standard deviation times its column's unit scale (exactly, then rounded once), or None with a
    problem when the product is beyond float64 (1e308 km)."""
    try:
        return float(Fraction(value) * scale)
    except OverflowError:
        problems_here.append(f"{label} {value:g} is too large in its unit: check its units")
        return None


def _accuracies(values, problems_here, scales):
    """(sigma X, sigma Y, sigma Z) of a line's accuracy columns (None where empty), or None if it has
    none; a horizontal accuracy is that of X and Y. `scales`: _sigma_scales."""
    given = {}
    for key in _ACCURACIES:
        value = _deviation(values, key, f"the {_LABEL[key]}", problems_here)
        if value is not None:
            label = f"the {_LABEL[key]}"
            given[key] = _in_unit(value, scales[key], label, problems_here) if key in scales else value
    if not given:
        return None
    if "sigma_h" in given or "sigma_v" in given:
        return (given.get("sigma_h"), given.get("sigma_h"), given.get("sigma_v"))
    return tuple(given.get(k) for k in ("sigma_x", "sigma_y", "sigma_z"))


def _swapped_like(rows):
    """True when every point's east value has the digits of a UTM northing and its north value those
    of an easting (see _NORTHING)."""
    return all(
        _NORTHING[0] <= r.xyz[0] < _NORTHING[1] and _EASTING[0] <= r.xyz[1] < _EASTING[1] for r in rows
    )


def read_image_points(text):
    """The image points of a table: name, X, Y, Z, u, v or name, u, v (pixels of known points).

    Without a header the layout follows the column count of the first point (6 or 3); with a header
    X, Y and Z may be left out, and a line may leave all three empty. Returns a list of
    :class:`ImagePointRow` (``xyz`` None without world coordinates); errors as for
    :func:`read_control_points`.
    """
    what = "image points"
    expected = "name, X, Y, Z, u, v or name, u, v"
    sep, header, header_line, parsed, problems, _ = _read_table(text, what, set(_IMAGE_6), expected)
    layout = None
    if header is None:
        for _, fields in parsed:
            count = len(_trim(fields, 3))
            if count in (3, 6):
                layout = _IMAGE_6 if count == 6 else _IMAGE_3
                break
    rows, stopped = [], None
    for number, fields in parsed:
        if len(problems) >= MAX_PROBLEM_LINES:
            stopped = number
            break
        here = []
        try:
            if header is None:
                fields = _trim(fields, 3)
                if layout is None or len(fields) != len(layout):
                    hint = (
                        " (a name with blanks must be in quotes)"
                        if sep is None and len(fields) > 3
                        else _comma_hint(sep, fields)
                    )
                    count = f"{len(fields)} value{'s' if len(fields) != 1 else ''}"
                    if layout is None:
                        raise LineError(f"{count}, expected {expected}{hint}")
                    raise LineError(
                        f"{count}, expected {len(layout)} ({_labels(layout)}) like the first "
                        f"point: give every line the same columns{hint}"
                    )
                columns = layout
            else:
                columns = header
                fields = _trim(fields, 0)
            values, name = _named_values(fields, columns, header_line, ("name", "u", "v"), expected)
        except LineError as exc:
            problems.append((number, str(exc)))
            continue
        xyz = xyz_text = None
        given = [k for k in ("x", "y", "z") if values.get(k, "").strip()]
        if given:
            if len(given) < 3:
                empty = [k for k in ("x", "y", "z") if k not in given]
                here.append(
                    f"{_labels(empty)} {'is' if len(empty) == 1 else 'are'} empty: give X, Y and Z or none"
                )
            else:
                xyz, xyz_text = _numbers(values, ("x", "y", "z"), here)
        uv, uv_text = _numbers(values, ("u", "v"), here)
        if here:
            problems.append((number, "; ".join(here)))
            continue
        rows.append(
            ImagePointRow(name, None if xyz is None else tuple(xyz), tuple(uv), number, xyz_text, uv_text)
        )
    check_duplicates(rows, problems)
    raise_problems(what, problems, stopped=stopped)
    located = [r for r in rows if r.xyz is not None]
    refuse_degrees(what, [r.xyz for r in located], [r.xyz_text for r in located])
    return rows


def _csv_name(name):
    """A name as a CSV field, in quotes when it holds a separator, a quote or outer blanks."""
    if any(c in name for c in ',;"\t ') or name != name.strip() or name.startswith("#"):
        return '"' + name.replace('"', '""') + '"'
    return name


def write_image_points(rows):
    """CSV text ``name,X,Y,Z,u,v`` of image points (X, Y, Z empty where ``xyz`` is None).

    Numbers are written with repr(), so :func:`read_image_points` gives back the same floats; a name
    that a spreadsheet would run as a formula (= + - @, tab, CR first) gets an apostrophe in front,
    which the readers remove (:func:`escape_formula`).
    Raises :class:`ResectionError` for rows that could not be read back (empty or multi-line
    names, duplicate names, non-finite numbers or numbers beyond validation.MAX_COORDINATE).
    """
    lines = ["name,X,Y,Z,u,v"]
    problems = []
    seen = set()
    for index, row in enumerate(rows, 1):
        name, xyz, uv = row.name, row.xyz, row.uv
        label = f"row {index} ({name!r})"
        if not isinstance(name, str) or not name.strip() or "\n" in name or "\r" in name:
            problems.append(f"{label}: a name must be non-empty text on one line")
            continue
        if name in seen:
            problems.append(f"{label}: the name is used twice: names must be unique")
            continue
        seen.add(name)
        try:
            numbers = ([] if xyz is None else [float(c) for c in xyz]) + [float(c) for c in uv]
        except (TypeError, ValueError):
            problems.append(f"{label}: the coordinates must be numbers")
            continue
        if len(numbers) != (2 if xyz is None else 5) or not all(math.isfinite(c) for c in numbers):
            problems.append(f"{label}: give three finite world coordinates (or none) and two finite pixels")
            continue
        if any(abs(c) > MAX_COORDINATE for c in numbers):
            problems.append(f"{label}: a coordinate is beyond {MAX_COORDINATE:g}, which the import refuses")
            continue
        texts = [repr(c) for c in numbers]
        if xyz is None:
            texts = ["", "", ""] + texts
        lines.append(",".join([_csv_name(escape_formula(name)), *texts]))
    if problems:
        shown = problems[:MAX_LISTED]
        rest = len(problems) - len(shown)
        more = f"; and {rest} more" if rest else ""
        raise ResectionError("could not write the image points: " + "; ".join(shown) + more)
    return "\n".join(lines) + "\n"
