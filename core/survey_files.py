# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey files: control points, image points and OpenDroneMap's ``gcp_list.txt``.

Control-point and image-point files are simple tables, one point per line:

- control points: ``name, X, Y, Z`` and an optional ``sigma``;
- image points: ``name, X, Y, Z, u, v`` or ``name, u, v`` (pixels of existing control points).

The separator (comma, semicolon, tab or runs of blanks) is detected once per file from its first
data lines; a field in double quotes may contain the separator (``""`` is a quote inside quotes).
The first line is a header when its coordinates are not numbers and it names a known column; with
a header the columns may come in any order. Blank lines and lines starting with ``#`` are skipped,
CR-LF line ends and a byte-order mark are fine.

Numbers are plain decimals read with Python's ``float`` on the original text, so float64 values
such as UTM coordinates survive exactly; the text is kept beside each value. Decimal commas
(``1,5``), thousands separators and non-finite values are refused. A file is read whole or not at
all: every malformed line is collected, with its line number, into one :class:`ResectionError`.

Everything here is pure Python.
"""

import math
import re
from dataclasses import dataclass, field

from .errors import ResectionError
from .validation import name_list

# Larger survey files are refused before they are parsed: 8 MiB is about 130,000 points, read in a
# few seconds (README, "What happens when things go wrong").
MAX_SURVEY_BYTES = 8 * 1024 * 1024
# The number of problem lines a message lists before "and N more lines".
MAX_LISTED = 10
# The number of data lines (header included) that decide a file's separator.
SAMPLE_LINES = 5

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_DECIMAL_COMMA = re.compile(r"[+-]?[0-9]*,[0-9]+(?:[eE][+-]?[0-9]+)?")
_THOUSANDS_COMMA = re.compile(r"[+-]?[0-9]{1,3}(?:,[0-9]{3})+\.[0-9]*")
_THOUSANDS_DOT = re.compile(r"[+-]?[0-9]{1,3}(?:\.[0-9]{3})+,[0-9]*")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_BLANKS = re.compile(r"[ \t]+")
_UNIT = re.compile(r"\s*[(\[][^()\[\]]*[)\]]$")  # "X (m)", "Easting [m]"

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
    },
    "x": {"x", "east", "easting", "e", "rechtswert"},
    "y": {"y", "north", "northing", "n", "hochwert"},
    "z": {"z", "h", "height", "elev", "elevation", "alt", "altitude", "hoehe", "höhe"},
    "sigma": {"sigma", "std", "stdev", "stddev", "std_dev", "sd", "accuracy", "acc", "precision"},
    "u": {"u", "px", "pixel_x", "image_x", "im_x", "col", "column"},
    "v": {"v", "py", "pixel_y", "image_y", "im_y", "row"},
}
_KEY_OF = {alias: key for key, aliases in _ALIASES.items() for alias in aliases}
_LABEL = {"name": "name", "x": "X", "y": "Y", "z": "Z", "sigma": "sigma", "u": "u", "v": "v"}

_CONTROL_4 = ("name", "x", "y", "z")
_CONTROL_5 = ("name", "x", "y", "z", "sigma")
_IMAGE_3 = ("name", "u", "v")
_IMAGE_6 = ("name", "x", "y", "z", "u", "v")
_ODM_NUMBERS = ("geo_x", "geo_y", "geo_z", "im_x", "im_y")
_ODM_FORMAT = "geo_x geo_y geo_z im_x im_y image_name [gcp_name]"


@dataclass(frozen=True)
class ControlPointRow:
    """One control point of a file: world coordinates, optional standard deviation, its line."""

    name: str
    xyz: tuple[float, float, float]
    sigma: float | None
    line: int
    xyz_text: tuple[str, str, str] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class ImagePointRow:
    """One image point of a file: pixel (u, v), and the world coordinates when the file has them."""

    name: str
    xyz: tuple[float, float, float] | None
    uv: tuple[float, float]
    line: int
    xyz_text: tuple[str, str, str] | None = field(default=None, compare=False)
    uv_text: tuple[str, str] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class OdmGcp:
    """One line of a gcp_list.txt: a GCP seen at pixel (im_x, im_y) = uv of one image."""

    name: str
    xyz: tuple[float, float, float]
    image: str
    uv: tuple[float, float]
    line: int
    generated_name: bool = False


@dataclass
class OdmGcps:
    """A gcp_list.txt: its coordinate system (as written) and its lines."""

    crs: str
    points: list[OdmGcp]


class _LineError(Exception):
    """A problem with one line (or one field of it); collected with the line number."""


# ---------------------------------------------------------------------------------------------------
# Lines, fields and numbers


def _too_large(what, where=""):
    return ResectionError(
        f"the {what} file{where} is larger than {MAX_SURVEY_BYTES // (1024 * 1024)} MiB, the limit for "
        "one import: split it, or keep the points this photo sees"
    )


def read_file(path, what="survey"):
    """The bytes of a survey file, reading at most MAX_SURVEY_BYTES + 1; ResectionError, never OSError."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SURVEY_BYTES + 1)
    except OSError as exc:
        raise ResectionError(f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_SURVEY_BYTES:
        raise _too_large(what, f" {path}")
    return data


def _lines(text, what):
    """(line number, line) of every data line: no blank lines, no comments; CR-LF and BOM removed."""
    if isinstance(text, (str, bytes, bytearray)) and len(text) > MAX_SURVEY_BYTES:
        raise _too_large(what)
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise ResectionError(
                f"the {what} file is not UTF-8 text (byte {exc.start + 1} is not valid): save it as UTF-8"
            ) from None
    if not isinstance(text, str):
        raise ResectionError(f"the {what} must be given as text, got {type(text).__name__}")
    if text.startswith("\ufeff"):
        text = text[1:]
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    out = []
    for number, line in enumerate(text.split("\n"), 1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            out.append((number, line))
    return out


def _split(line, sep):
    """The fields of one line as (text, quoted) pairs; sep is ',', ';', '\\t' or None (blanks)."""
    if '"' not in line:  # the common case, in one pass of str.split (large files)
        if sep is not None:
            return [(part.strip(), False) for part in line.split(sep)]
        parts = _BLANKS.split(line.strip(" \t"))
        return [] if parts == [""] else [(part.strip(), False) for part in parts]
    blanks = " " if sep == "\t" else " \t"
    fields = []
    i, n = 0, len(line)
    while True:
        while i < n and line[i] in blanks:
            i += 1
        if sep is None and i >= n:
            break
        if i < n and line[i] == '"':
            parts, j = [], i + 1
            while True:
                k = line.find('"', j)
                if k < 0:
                    raise _LineError('a quote (") is not closed: close it on the same line')
                parts.append(line[j:k])
                if k + 1 < n and line[k + 1] == '"':
                    parts.append('"')
                    j = k + 2
                    continue
                i = k + 1
                break
            text, quoted = "".join(parts), True
            after = i
            while i < n and line[i] in blanks:
                i += 1
            if i < n and line[i] != sep and not (sep is None and i > after):
                raise _LineError(f"text follows the closing quote of {text!r}: put the whole field in quotes")
        else:
            start = i
            while i < n and (line[i] not in blanks if sep is None else line[i] != sep):
                i += 1
            text, quoted = line[start:i].strip(), False
        fields.append((text, quoted))
        if sep is not None:
            if i >= n:
                break
            i += 1  # past the separator
    return fields


def _numeric_like(text):
    """A number, or what a number would look like with a decimal comma (for detection)."""
    t = text.strip()
    return bool(_NUMBER.fullmatch(t) or _DECIMAL_COMMA.fullmatch(t))


def _normal(text):
    """A header name in a canonical spelling: lower case, no unit, underscores for blanks."""
    t = _UNIT.sub("", text.strip().lower()).strip()
    return re.sub(r"[\s\-]+", "_", t)


def _key(text):
    return _KEY_OF.get(_normal(text))


def _detect_separator(lines):
    """The separator whose split of the first lines gives the most numbers and column names.

    Ties go to the first of semicolon, tab, comma, blanks: a semicolon or tab file may hold decimal
    commas (which are then refused), and names with blanks are common in all of them.
    """
    best, best_score = None, -1
    for sep in (";", "\t", ",", None):
        score = 0
        for _, line in lines[:SAMPLE_LINES]:
            try:
                fields = _split(line, sep)
            except _LineError:
                continue
            score += sum(1 for text, _ in fields if _numeric_like(text) or _key(text) is not None)
        if score > best_score:
            best, best_score = sep, score
    return best


def _number(text, label):
    """float(text) for a plain decimal number, else _LineError saying what is wrong and what to do."""
    t = text.strip()
    if not t:
        raise _LineError(f"{label} is empty: give a number")
    if _NUMBER.fullmatch(t):
        value = float(t)
        if not math.isfinite(value):
            raise _LineError(f"{label} {t} is too large for a number")
        return value
    if _NON_FINITE.fullmatch(t):
        raise _LineError(f"{label} is {t!r}, not a finite number: give its value")
    if _DECIMAL_COMMA.fullmatch(t):
        fixed = t.replace(",", ".")
        raise _LineError(f"{label} {t!r} has a decimal comma: write it with a decimal point ({fixed})")
    if _THOUSANDS_DOT.fullmatch(t):
        fixed = t.replace(".", "").replace(",", ".")
        raise _LineError(
            f"{label} {t!r} has a decimal comma and thousands separators: write it as {fixed} "
            "(decimal point, no separators)"
        )
    if _THOUSANDS_COMMA.fullmatch(t):
        raise _LineError(f"{label} {t!r} has thousands separators: write it as {t.replace(',', '')}")
    raise _LineError(f"{label} {t!r} is not a number")


def _report(what, problems, intro=None):
    """Raise one ResectionError listing every (line, message), grouped by line; nothing if none.

    The message starts with `intro`, by default "could not read the <what> (nothing was imported)".
    """
    if not problems:
        return
    by_line = {}
    for number, message in sorted(problems, key=lambda p: p[0]):
        by_line.setdefault(number, []).append(message)
    entries = [f"line {number}: " + "; ".join(messages) for number, messages in by_line.items()]
    intro = intro or f"could not read the {what} (nothing was imported)"
    if len(entries) == 1:
        raise ResectionError(f"{intro}: {entries[0]}")
    shown = entries[:MAX_LISTED]
    text = f"{intro}, {len(entries)} lines have problems:\n"
    text += "\n".join("  " + e for e in shown)
    rest = len(entries) - len(shown)
    if rest:
        text += f"\n  and {rest} more line{'s' if rest > 1 else ''}"
    raise ResectionError(text)


# ---------------------------------------------------------------------------------------------------
# Tables: control points and image points


def _labels(keys):
    return name_list([_LABEL[k] for k in keys], limit=10)


def _header_columns(number, fields, allowed, expected, what):
    """Column keys of a header line (None for an empty name); ResectionError if it is unusable."""
    columns, unknown, twice = [], [], []
    for text, _ in fields:
        if not text.strip():
            columns.append(None)
            continue
        key = _key(text)
        if key is None or key not in allowed:
            unknown.append(repr(text.strip()))
        elif key in columns:
            twice.append(repr(text.strip()))
        columns.append(key)
    problems = []
    if unknown:
        problems.append(
            f"the header names unknown column{'s' if len(unknown) > 1 else ''} {name_list(unknown)}: "
            f"the columns are {expected}, in any order"
        )
    if twice:
        problems.append(f"the header names the same column twice ({name_list(twice)}): keep one")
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
    _report(what, [(number, p) for p in problems])
    return columns


def _read_table(text, what, allowed, expected):
    """(separator, header columns or None, header line, [(line number, fields)], problems)."""
    lines = _lines(text, what)
    if not lines:
        raise ResectionError(
            f"the {what} file is empty (or holds only blank and comment lines): "
            f"give one point per line as {expected}"
        )
    sep = _detect_separator(lines)
    columns = header_line = None
    try:
        first = _split(lines[0][1], sep)
    except _LineError:
        first = None
    if first and not any(_numeric_like(t) for t, _ in first[1:]) and any(_key(t) for t, _ in first):
        header_line = lines[0][0]
        columns = _header_columns(header_line, first, allowed, expected, what)
        lines = lines[1:]
        if not lines:
            raise ResectionError(f"the {what} file has a header (line {header_line}) but no points")
    parsed, problems = [], []
    for number, line in lines:
        try:
            parsed.append((number, _split(line, sep)))
        except _LineError as exc:
            problems.append((number, str(exc)))
    return sep, columns, header_line, parsed, problems


def _trim(fields, keep):
    """Drop empty unquoted fields at the end beyond the first `keep` (a trailing separator)."""
    fields = list(fields)
    while len(fields) > keep and not fields[-1][0] and not fields[-1][1]:
        fields.pop()
    return fields


def _assign(fields, columns, header_line):
    """{key: text} of a line's fields by column; _LineError for values beyond the named columns."""
    values = {}
    for position, (text, _) in enumerate(fields):
        key = columns[position] if position < len(columns) else None
        if key is None:
            if text.strip():
                if position >= len(columns):
                    raise _LineError(
                        f"{len(fields)} values, but the header (line {header_line}) has {len(columns)} "
                        "columns: remove the extra values"
                    )
                raise _LineError(
                    f"the value {text.strip()!r} is in column {position + 1}, which has no name in the "
                    f"header (line {header_line}): name the column or remove the value"
                )
            continue
        values[key] = text
    return values


def _name(values, quoted_name):
    name = values.get("name", "")
    if not quoted_name:
        name = name.strip()
    if not name.strip():
        raise _LineError("the name is empty: give every point a name")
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


def _check_duplicates(rows, problems):
    first = {}
    for row in rows:
        if row.name in first:
            problems.append(
                (
                    row.line,
                    f"the name {row.name!r} is used twice (lines {first[row.name]} and {row.line}): "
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
            out.append(_number(values[key], _LABEL[key]))
        except _LineError as exc:
            problems_here.append(str(exc))
            out.append(None)
    return out, tuple(values[k].strip() for k in keys)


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


def read_control_points(text):
    """The control points of a CSV or whitespace table: name, X, Y, Z and an optional sigma.

    Returns a list of :class:`ControlPointRow` in file order. Raises one :class:`ResectionError`
    listing every malformed line (with its number), duplicate names, or an empty file.
    """
    what = "control points"
    expected = "name, X, Y, Z and optionally sigma"
    sep, header, header_line, parsed, problems = _read_table(text, what, set(_CONTROL_5), expected)
    rows = []
    for number, fields in parsed:
        here = []
        try:
            if header is None:
                fields = _trim(fields, 4)
                if len(fields) < 4:
                    missing = _labels(_CONTROL_4[len(fields) :])
                    count = f"{len(fields)} value{'s' if len(fields) > 1 else ''}"
                    raise _LineError(f"{count}, {missing} missing: give {expected}")
                if len(fields) > 5:
                    hint = (
                        " (a name with blanks must be in quotes)" if sep is None else _comma_hint(sep, fields)
                    )
                    raise _LineError(f"{len(fields)} values, expected {expected}{hint}")
                if len(fields) == 5 and _comma_hint(sep, fields):
                    # "B,12,5,20,30" is B at (12, 5, 20) with sigma 30, or B at (12.5, 20, 30).
                    raise _LineError(
                        f"{', '.join(t for t, _ in fields[1:])} is ambiguous in a comma-separated file: "
                        "five values without a decimal point may hold a decimal comma (12,5 for 12.5) "
                        "instead of name, X, Y, Z, sigma; write decimals with a point, or add a header "
                        "line (name,X,Y,Z,sigma)"
                    )
                columns = _CONTROL_5[: len(fields)]
            else:
                columns = header
                fields = _trim(fields, 0)
            values = _assign(fields, columns, header_line)
            missing = [k for k in _CONTROL_4 if k not in values]
            if missing:
                raise _LineError(f"{_labels(missing)} missing: give {expected}")
            name = _name(values, _quoted_name(fields, columns))
        except _LineError as exc:
            problems.append((number, str(exc)))
            continue
        xyz, xyz_text = _numbers(values, ("x", "y", "z"), here)
        sigma = None
        if values.get("sigma", "").strip():
            try:
                sigma = _number(values["sigma"], "sigma")
                if sigma < 0.0:
                    here.append(
                        f"sigma {values['sigma'].strip()} is negative: give a standard deviation of zero "
                        "or more, or leave it out"
                    )
            except _LineError as exc:
                here.append(str(exc))
        if here:
            problems.append((number, "; ".join(here)))
            continue
        rows.append(ControlPointRow(name, tuple(xyz), sigma, number, xyz_text))
    _check_duplicates(rows, problems)
    _report(what, problems)
    return rows


def read_image_points(text):
    """The image points of a table: name, X, Y, Z, u, v or name, u, v (pixels of known points).

    Without a header the layout follows the column count of the first point (6 or 3); with a header
    X, Y and Z may be left out, and a line may leave all three empty. Returns a list of
    :class:`ImagePointRow` (``xyz`` None without world coordinates); errors as for
    :func:`read_control_points`.
    """
    what = "image points"
    expected = "name, X, Y, Z, u, v or name, u, v"
    sep, header, header_line, parsed, problems = _read_table(text, what, set(_IMAGE_6), expected)
    layout = None
    if header is None:
        for _, fields in parsed:
            count = len(_trim(fields, 3))
            if count in (3, 6):
                layout = _IMAGE_6 if count == 6 else _IMAGE_3
                break
    rows = []
    for number, fields in parsed:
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
                    if layout is None:
                        raise _LineError(f"{len(fields)} values, expected {expected}{hint}")
                    raise _LineError(
                        f"{len(fields)} values, expected {len(layout)} ({_labels(layout)}) like the first "
                        f"point: give every line the same columns{hint}"
                    )
                columns = layout
            else:
                columns = header
                fields = _trim(fields, 0)
            values = _assign(fields, columns, header_line)
            missing = [k for k in ("name", "u", "v") if k not in values]
            if missing:
                raise _LineError(f"{_labels(missing)} missing: give {expected}")
            name = _name(values, _quoted_name(fields, columns))
        except _LineError as exc:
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
    _check_duplicates(rows, problems)
    _report(what, problems)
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
    names, duplicate names, non-finite numbers).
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


# ---------------------------------------------------------------------------------------------------
# OpenDroneMap gcp_list.txt


def _odm_fields(line):
    """Tab-separated fields when the line has six of them (names may hold blanks), else blanks."""
    if "\t" in line:
        fields = [f.strip() for f in line.split("\t")]
        if len(fields) >= 6 and all(fields[:6]):
            return fields
    return line.split()


def _short(value):
    text = repr(value)
    return text[:-2] if text.endswith(".0") else text


_EPSG = re.compile(r"epsg\s*:\s*([0-9]+)", re.IGNORECASE)
_PROJ = re.compile(r"\+proj=(\S+)", re.IGNORECASE)
_WGS84_UTM = re.compile(r"wgs\s*84\s+utm\s+([0-9]{1,2})\s*([ns])", re.IGNORECASE)
_GEOGRAPHIC_PROJ = {"longlat", "latlong", "lonlat", "latlon"}
# EPSG 4000-4999 are geographic systems (degrees), but for these geocentric (metric X, Y, Z) ones.
_GEOCENTRIC_EPSG = {4936, 4978}
_DEGREE_WORDS = re.compile(r"\b(lat|lon|long|latitude|longitude|degrees?|geographic|crs84)\b", re.IGNORECASE)
ODM_CRS_FORMS = (
    "EPSG:<code> (e.g. EPSG:32617), a PROJ string (+proj=utm +zone=17 ...) or WGS84 UTM <zone><N or S>"
)


def check_odm_crs(crs, line=1):
    """Refuse a gcp_list.txt coordinate system that is geographic (degrees) or not one ODM reads.

    The resection needs projected, metric coordinates (a world in which a metre is a metre in every
    direction); longitude and latitude in degrees are not. Accepted: ODM_CRS_FORMS.
    """
    where = f"the GCP file's coordinate system (line {line}) is {crs!r}"
    degrees = (
        f"{where}: geographic coordinates (longitude, latitude in degrees); the resection needs "
        "projected coordinates in metres: convert the GCPs to a projected system (e.g. their UTM zone, "
        "EPSG:326xx or EPSG:327xx) and write it on the first line"
    )
    epsg = _EPSG.fullmatch(crs.strip())
    if epsg:
        code = int(epsg.group(1))
        if 4000 <= code <= 4999 and code not in _GEOCENTRIC_EPSG:
            raise ResectionError(degrees)
        return
    proj = _PROJ.search(crs)
    if proj:
        if proj.group(1).lower() in _GEOGRAPHIC_PROJ:
            raise ResectionError(degrees)
        return
    if _WGS84_UTM.fullmatch(crs.strip()):
        return
    if _DEGREE_WORDS.search(crs) or re.fullmatch(r"wgs\s*-?\s*84", crs.strip(), re.IGNORECASE):
        raise ResectionError(degrees)
    raise ResectionError(f"{where}: not a coordinate system a GCP file may name; give {ODM_CRS_FORMS}")


def read_odm_gcp(text):
    """An OpenDroneMap gcp_list.txt: the coordinate system line, then one GCP sighting per line.

    Lines are ``geo_x geo_y geo_z im_x im_y image_name [gcp_name]`` separated by blanks or tabs;
    further columns are ignored. A line without gcp_name is named after its coordinates
    (``gcp_<geo_x>_<geo_y>``, with ``_<geo_z>`` when points differ only in height), or after the
    named GCP with exactly these coordinates, so one control point is shared by every image that
    sees it. (im_x, im_y) are kept as written: pixels from the top-left of the image, y down.
    """
    what = "GCP file"
    lines = _lines(text, what)
    if not lines:
        raise ResectionError(
            f"the {what} is empty: its first line must be the coordinate system (e.g. EPSG:32617), "
            f"then one line per GCP: {_ODM_FORMAT}"
        )
    crs_number, crs_line = lines[0]
    crs = crs_line.strip()
    tokens = crs.split()
    if len(tokens) >= 5 and all(_numeric_like(t) for t in tokens[:5]):
        raise ResectionError(
            f"could not read the {what}: line {crs_number} is a GCP, but the first line must name the "
            "coordinate system, e.g. EPSG:32617, a PROJ string (+proj=utm +zone=17 +datum=WGS84 "
            "+units=m +no_defs) or WGS84 UTM 17N"
        )
    check_odm_crs(crs, crs_number)
    if len(lines) == 1:
        raise ResectionError(f"the {what} has a coordinate system (line {crs_number}) but no GCP lines")
    parsed, problems = [], []
    for number, line in lines[1:]:
        fields = _odm_fields(line)
        if len(fields) < 6:
            labels = [*_ODM_NUMBERS, "image_name"]
            problems.append(
                (
                    number,
                    f"{len(fields)} values, {name_list(labels[len(fields) :])} missing: give {_ODM_FORMAT}",
                )
            )
            continue
        here, values = [], []
        for label, value in zip(_ODM_NUMBERS, fields[:5]):
            try:
                values.append(_number(value, label))
            except _LineError as exc:
                here.append(str(exc))
        if here:
            problems.append((number, "; ".join(here)))
            continue
        name = fields[6] if len(fields) > 6 and fields[6] else None
        parsed.append((number, tuple(values[:3]), fields[5], (values[3], values[4]), name))
    # Names for unnamed lines: the named GCP at exactly these coordinates, else from the coordinates.
    named_at = {}
    for _, xyz, _, _, name in parsed:
        if name is not None:
            named_at.setdefault(xyz, set()).add(name)
    heights = {}
    for _, xyz, _, _, name in parsed:
        if name is None:
            heights.setdefault(xyz[:2], set()).add(xyz[2])
    points, first_seen = [], {}
    for number, xyz, image, uv, name in parsed:
        generated = False
        if name is None:
            names = named_at.get(xyz, set())
            if len(names) == 1:
                name = next(iter(names))
            else:
                generated = True
                name = f"gcp_{_short(xyz[0])}_{_short(xyz[1])}"
                if len(heights[xyz[:2]]) > 1:
                    name += f"_{_short(xyz[2])}"
        key = (image, name)
        if key in first_seen:
            problems.append(
                (
                    number,
                    f"the image {image!r} has the GCP {name!r} twice (lines {first_seen[key]} and {number}): "
                    "keep one",
                )
            )
            continue
        first_seen[key] = number
        points.append(OdmGcp(name, xyz, image, uv, number, generated))
    _report(what, problems)
    return OdmGcps(crs, points)


def odm_control_points(gcps):
    """{name: (X, Y, Z)} of every GCP once, in file order; ResectionError for a name at two places."""
    where, problems = {}, []
    for point in gcps.points:
        if point.name not in where:
            where[point.name] = (point.xyz, point.line)
        elif where[point.name][0] != point.xyz:
            xyz, line = where[point.name]
            problems.append(
                (
                    point.line,
                    f"the GCP {point.name!r} has other coordinates than on line {line} "
                    f"({', '.join(map(repr, point.xyz))} instead of {', '.join(map(repr, xyz))}): "
                    "give one GCP one position, or name the two differently",
                )
            )
    _report("GCP file", problems, intro="the GCP file gives a GCP two positions")
    return {name: xyz for name, (xyz, _) in where.items()}


def _basename(path):
    return re.split(r"[\\/]", path)[-1]


def odm_image_points(gcps, image_name):
    """The GCPs seen in one image, as :class:`ImagePointRow` with their world coordinates.

    The image name is matched exactly (case-sensitively) first, then by its base name without
    directory on either side; ResectionError when no image (or more than one by base name) matches.
    """
    chosen = [p for p in gcps.points if p.image == image_name]
    if not chosen:
        base = _basename(image_name)
        chosen = [p for p in gcps.points if _basename(p.image) == base]
        images = sorted({p.image for p in chosen})
        if len(images) > 1:
            raise ResectionError(
                f"the image {image_name!r} matches {name_list(map(repr, images))} of the GCP file by "
                "its base name: give its name as written in the file"
            )
    if not chosen:
        images = list(dict.fromkeys(p.image for p in gcps.points))
        raise ResectionError(
            f"the GCP file has no points for the image {image_name!r}; its images are "
            f"{name_list(map(repr, images))}"
        )
    return [ImagePointRow(p.name, p.xyz, p.uv, p.line) for p in chosen]


def image_basename(name):
    """An image name without its directory (/ or \\), as GCP files are matched to photos."""
    return _basename(name)
