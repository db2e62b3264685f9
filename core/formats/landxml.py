# SPDX-License-Identifier: GPL-3.0-or-later
"""LandXML 1.0, 1.1 and 1.2: the COGO points (``<CgPoints>``) of a survey package's export.

Facts of the LandXML 1.2 schema used here (1.0 and 1.1 alike): the root element ``LandXML``, in the
namespace ``http://www.landxml.org/schema/LandXML-1.2`` (``-1.1``, ``-1.0``; a file without one is
read too); ``Units`` holds ``Metric`` or ``Imperial``, whose ``linearUnit`` is millimeter,
centimeter, meter or kilometer, or foot, USSurveyFoot, inch or mile; ``CoordinateSystem`` may name
an ``epsgCode`` or an ``ogcWktCode``; ``CgPoints`` holds ``CgPoint`` elements and further
``CgPoints`` (groups); a ``CgPoint`` is the text "northing easting [elevation]" (Y X Z, blank
separated), named by its ``name`` (else its ``oID``); ``pntRef`` names the point whose coordinates it
takes; ``code`` and ``desc`` are the surveyor's, left out here.

Read with the standard library's ``xml.etree`` parser, fed line by line so that every point and
every error has its line; a document type declaration (which could define entities that expand a
small file into gigabytes) is refused before anything expands, and the text is bounded by
text_table.MAX_SURVEY_BYTES. The coordinates are kept in the file's linear unit, as a table's or a
GSI file's are, so that the camera found is in the survey's own grid (a State Plane system in US
survey feet stays in feet); a note names a unit other than metres. A file is read whole or not at
all: one :class:`ResectionError` names every bad point.
Everything here is pure Python.
"""

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from xml.parsers import expat

from ..errors import ResectionError
from ..validation import MAX_COORDINATE, name_list
from .crs_units import epsg_class
from .epsg_codes import DATASET
from .point_tables import ControlPointRow, kept_unit_note, length_unit, refuse_degrees, unit_words
from .text_table import (
    MAX_LISTED,
    NOTHING_IMPORTED,
    UTF16_BOMS,
    LineError,
    decoded,
    parse_number,
    raise_problems,
    refuse_too_large,
    shown,
)

WHAT = "control points"
_FILE = "LandXML file"
_REFUSED = f"could not read the {_FILE}{NOTHING_IMPORTED}"
_NAMESPACE = re.compile(r"http://www\.landxml\.org/schema/LandXML-[0-9]+(\.[0-9]+)*")
_ENCODING = re.compile(rb"\s*<\?xml[^>]*?encoding\s*=\s*[\"']([A-Za-z0-9._\-]+)[\"']")
_AXES = ("northing", "easting", "elevation")  # the order of a CgPoint's text


@dataclass
class _Point:
    """A CgPoint as written: its line, attributes and text."""

    line: int
    attrib: dict
    text: list = field(default_factory=list)


class _Collector:
    """The parser's target: the CgPoints' points, the Units and the CoordinateSystem, as they come."""

    def __init__(self):
        self.line = 0
        self.namespace = None
        self.stack = []  # local names of the open LandXML elements (None for other namespaces)
        self.points, self.units, self.systems = [], [], []
        self.current = None

    def start(self, tag, attrib):
        namespace, _, name = tag[1:].rpartition("}") if tag.startswith("{") else (None, "", tag)
        if not self.stack:
            if name != "LandXML" or (namespace is not None and not _NAMESPACE.fullmatch(namespace)):
                said = f"<{name}>" if namespace is None else f"<{name}> of the namespace {shown(namespace)!r}"
                raise ResectionError(
                    f"{_REFUSED}: it is XML, but its root element is "
                    f"{said}, not LandXML's <LandXML>: export the control points as LandXML 1.0-1.2 "
                    "or as a table"
                )
            self.namespace = namespace
        local = name if namespace == self.namespace else None
        parent = self.stack[-1] if self.stack else None
        self.stack.append(local)
        if local == "CgPoint" and parent == "CgPoints":
            self.current = _Point(self.line, dict(attrib))
        elif local in ("Metric", "Imperial") and parent == "Units":
            self.units.append((self.line, local, attrib.get("linearUnit")))
        elif local == "CoordinateSystem":
            self.systems.append((self.line, dict(attrib)))

    def end(self, tag):
        if self.stack.pop() == "CgPoint" and self.current is not None:
            self.points.append(self.current)
            self.current = None

    def data(self, text):
        # The point's own text, not that of another vendor's elements inside it.
        if self.current is not None and self.stack[-1] == "CgPoint":
            self.current.text.append(text)

    def doctype(self, name, pubid, system):
        # Called at the start of the declaration, before its entities are read or used.
        raise ResectionError(
            f"{_REFUSED}: line {self.line} declares a document type "
            f"(<!DOCTYPE {shown(name)}>), which LandXML does not use and which can define entities that "
            "expand the file many times over: remove the declaration"
        )

    def close(self):
        return self


def looks_like_landxml(text):
    """True when the text (str or bytes) is XML: its first character after a byte-order mark and
    blanks is "<", which no table or GSI line starts with. A file of other XML is refused as not
    LandXML by :func:`read_control_points`."""
    if isinstance(text, (bytes, bytearray)):
        head = bytes(text[:400])
        if head[:2] in UTF16_BOMS:
            head = head[2:]
        # UTF-16 (with or without its byte-order mark) writes "<" and blanks with a zero byte beside.
        return head.removeprefix(b"\xef\xbb\xbf").replace(b"\0", b"").lstrip()[:1] == b"<"
    return isinstance(text, str) and text.removeprefix("\ufeff").lstrip()[:1] == "<"


def _text(data):
    """The text of a LandXML file's bytes: in the encoding its XML declaration names (ISO-8859-1,
    Windows-1252), else UTF-8 or UTF-16 as every survey file (text_table.decoded)."""
    named = _ENCODING.match(data.removeprefix(b"\xef\xbb\xbf"))
    if named and data[:2] not in UTF16_BOMS:
        encoding = named.group(1).decode("ascii")
        if not re.fullmatch(r"utf-?(8|16)", encoding, re.IGNORECASE):
            try:
                return data.decode(encoding)
            except UnicodeDecodeError as exc:
                line = data.count(b"\n", 0, exc.start) + 1
                raise ResectionError(
                    f"{_REFUSED}: line {line} is not {encoding} text, "
                    "as its XML declaration says: save it as UTF-8"
                ) from None
            except (LookupError, UnicodeError):  # unknown, or a codec that is no text encoding
                raise ResectionError(
                    f"{_REFUSED}: its XML declaration names the encoding "
                    f"{shown(encoding)!r}, which is not known here: save it as UTF-8"
                ) from None
    return decoded(data, _FILE)


def _parse(text):
    collector = _Collector()
    parser = ET.XMLParser(target=collector)
    try:
        lines = text.split("\n")
        for number, line in enumerate(lines, 1):
            collector.line = number
            parser.feed(line + "\n" if number < len(lines) else line)
        parser.close()
    except ET.ParseError as exc:
        raise ResectionError(
            f"{_REFUSED}: line {exc.position[0]}: the XML is malformed "
            f"({expat.ErrorString(exc.code)}): export it again, or fix that line"
        ) from None
    return collector


def _unit(collector, notes):
    """The length unit of the coordinates (point_tables.length_unit), from the Units (two that differ
    are refused: the file does not say which its points are in)."""
    if not collector.units:
        if notes is not None:
            notes.append(f"the {_FILE} names no linear unit (no <Units>): its coordinates are read as metres")
        return "m"
    units = [_one_unit(entry) for entry in collector.units]
    differ = [(entry, unit) for entry, unit in zip(collector.units, units) if unit != units[0]]
    if differ:
        (line, kind, word), (other, other_kind, other_word) = collector.units[0], differ[0][0]
        raise_problems(
            WHAT,
            intro=_REFUSED,
            problems=[
                (
                    other,
                    f"the <{other_kind}> units give {shown(other_word or 'none')!r} where line {line}'s "
                    f"<{kind}> gave {shown(word or 'none')!r}: which unit are the points in? Give one "
                    "<Units>",
                )
            ],
        )
    return units[0]


def _one_unit(entry):
    """The length unit of one <Metric> or <Imperial> entry (line, kind, linearUnit), or one error."""
    line, kind, word = entry
    if word is None and kind == "Metric":
        return "m"
    unit = length_unit(word) if word else None
    if unit is None:
        given = f"the linear unit {shown(word)!r}" if word else "no linear unit"
        raise_problems(
            WHAT,
            intro=_REFUSED,
            problems=[
                (
                    line,
                    f"the <{kind}> units give {given}: give linearUnit meter, millimeter, centimeter, "
                    "kilometer, foot, USSurveyFoot or inch",
                )
            ],
        )
    return unit


def _epsg_code(attrib):
    """The digits of a CoordinateSystem's epsgCode (an "EPSG:" prefix taken off), or ""."""
    code = re.sub(r"^epsg\s*:\s*", "", attrib.get("epsgCode", "").strip(), flags=re.IGNORECASE)
    return code if re.fullmatch(r"[0-9]{1,9}", code) else ""


def _check_system(collector):
    """ResectionError for a CoordinateSystem in degrees (an EPSG code or WKT of a geographic system) or
    of heights alone."""
    for line, attrib in collector.systems:
        code = _epsg_code(attrib)
        wkt = attrib.get("ogcWktCode", "").lstrip().upper()
        kind = epsg_class(int(code)) if code else None
        if kind == "degrees" or wkt.startswith(("GEOGCS", "GEOGCRS", "GEOGRAPHICCRS")):
            said = f"EPSG:{code}" if code else "geographic (its WKT)"
            raise ResectionError(
                f"{_REFUSED}: line {line}: its coordinate system is "
                f"{said}, longitude and latitude in degrees; the resection needs projected coordinates in "
                "metres: export the points in a projected system (e.g. their UTM zone)"
            )
        if kind == "vertical":
            raise ResectionError(
                f"{_REFUSED}: line {line}: its coordinate system EPSG:{code} is a vertical system (heights "
                "alone): export the points in their projected system"
            )


def _system_notes(collector, unit, notes):
    """Notes (to `notes`, if given) on an EPSG code in another unit than the <Units> (which the values
    are in), or that is no coordinate system of the EPSG dataset."""
    for line, attrib in collector.systems if notes is not None else ():
        code = _epsg_code(attrib)
        if not code:
            continue
        kind = epsg_class(int(code))
        said = f"the {_FILE}'s coordinate system EPSG:{code} (line {line})"
        if kind == "unknown":
            notes.append(
                f"{said} is no coordinate reference system of the {DATASET} dataset: the coordinates are "
                "read in the unit of its <Units>"
            )
        elif unit_words(kind[1] if kind else None) != unit_words(unit):
            system = unit_words(kind[1] if kind else None)
            notes.append(
                f"{said} is in {system}, but its <Units> give {unit_words(unit)}: "
                "the coordinates are read in the unit of <Units>, which they are written in; check the "
                "export's units"
            )


def _coordinates(point, label):
    """The (northing, easting[, elevation]) texts of a CgPoint's own text, () without one;
    LineError when they are not two or three numbers."""
    texts = "".join(point.text).split()
    if len(texts) not in (0, 2, 3):
        raise LineError(
            f"the point {label} has {len(texts)} values ({shown(' '.join(texts))}): give northing, easting "
            "and elevation"
        )
    problems = []
    for axis, text in zip(_AXES, texts):
        try:
            value = parse_number(text, axis)
        except LineError as exc:
            problems.append(str(exc))
            continue
        if abs(value) > MAX_COORDINATE:
            problems.append(f"{axis} {shown(text)} is beyond {MAX_COORDINATE:g}: check the units")
    if problems:
        raise LineError(f"the point {label}: " + "; ".join(problems))
    return tuple(texts)


def _own_and_referred(own_refs, where, unit, notes):
    """A note for each point that gives its own coordinates and a pntRef to a point elsewhere: its
    own are used (a reference that Civil 3D writes within its tolerance is near them)."""
    for line, name, ref, coordinates in own_refs if notes is not None else ():
        target = where.get(ref)
        if target is None or len(target[1]) != len(coordinates):
            continue
        gap = math.dist(_values(target[1]), _values(coordinates))
        if gap > 0.0:
            notes.append(
                f"the point {shown(name)!r} (line {line}) gives its own position and refers to "
                f"{shown(ref)!r} (pntRef), {gap:.4g} {unit} from it: its own position is used"
            )


def _values(texts):
    return tuple(float(t) for t in texts)


def _resolve(named, refs, bad, problems):
    """{name: (line, coordinate texts)} of the points that take their coordinates from another's
    (pntRef), followed through chains of references; `bad`: names of points refused already."""
    ends = {}
    out = {}
    for name, (line, _) in refs.items():
        looped, ref = _chain_end(name, named, refs, ends)
        if ref in named:
            out[name] = (line, named[ref][1])
        elif ref not in bad:
            why = "a loop of references" if looped else "which no CgPoint of the file is named"
            problems.append((line, f"the point {shown(name)!r} refers to {shown(ref)!r} (pntRef), {why}"))
    return out


def _chain_end(name, named, refs, ends):
    """(looped, the name) a chain of references from `name` ends at: a named point, a name no point
    has, or, for a loop, the first point met twice (`name` itself when it is on the loop). `ends`
    memoises every point walked through, so that each is walked once however long the chains."""
    path, seen, ref = [name], {name}, refs[name][1]
    while name not in ends:
        if ref in named or ref not in refs:
            outcome = (False, ref)
        elif ref in ends:
            looped, end = ends[ref]
            outcome = (True, ref) if looped and end is None else (looped, end)  # None: on a loop
        elif ref in seen:
            on_loop = path.index(ref)
            ends.update(dict.fromkeys(path[on_loop:], (True, None)))
            path, outcome = path[:on_loop], (True, ref)
        else:
            path.append(ref)
            seen.add(ref)
            ref = refs[ref][1]
            continue
        ends.update(dict.fromkeys(path, outcome))
    looped, end = ends[name]
    return looped, name if end is None else end


def read_control_points(text, notes=None):
    """The control points of a LandXML file: every CgPoint of its CgPoints (and their groups).

    Returns ControlPointRow in file order, ``xyz`` (easting, northing, elevation) in metres. A point
    without elevation (2D) is left out with a note naming it; the file is refused when none has one.
    Raises one ResectionError for malformed XML (its line), a document type declaration, a unit or
    coordinate system it cannot read (miles; degrees), or points that are bad: values that are not
    two or three numbers, no name, a reference to no point, one name at two places. A list given as
    ``notes`` receives what was assumed, converted or left out.
    """
    refuse_too_large(text, _FILE)
    if isinstance(text, (bytes, bytearray)):
        text = _text(bytes(text))
    collector = _parse(text.removeprefix("\ufeff"))
    _check_system(collector)  # degrees and heights alone first: no unit fixes them
    unit = _unit(collector, notes)
    _system_notes(collector, unit, notes)
    problems, named, refs, order, bad, listed = [], {}, {}, [], set(), []
    own_refs = []  # (line, name, pntRef, coordinates) of points that give both
    for point in collector.points:
        name = point.attrib.get("name") or point.attrib.get("oID") or ""
        ref = point.attrib.get("pntRef")
        label = repr(shown(name)) if name.strip() else f"on line {point.line}"
        try:
            coordinates = _coordinates(point, label)
        except LineError as exc:
            problems.append((point.line, str(exc)))
            bad.add(name)
            continue
        if not name.strip() and not (ref and not coordinates):
            problems.append((point.line, "a CgPoint without a name or oID: give every point a name"))
            continue
        if not coordinates:
            if not ref:
                degrees = " (only latitude and longitude, degrees)" if "latitude" in point.attrib else ""
                problems.append(
                    (
                        point.line,
                        f"the point {label} has no coordinates{degrees}: give northing easting elevation",
                    )
                )
            elif name and name != ref:
                if name in refs and refs[name][1] != ref:
                    problems.append(
                        (
                            point.line,
                            f"the name {shown(name)!r} refers to two points (lines {refs[name][0]} and "
                            f"{point.line}): names must be unique",
                        )
                    )
                elif name not in refs:
                    refs[name] = (point.line, ref)
                    order.append(name)
            else:
                # A pntRef of its own name, or without a name, lists that point in a group: once.
                listed.append((point.line, ref))
            continue
        if ref and ref != name and name.strip():
            own_refs.append((point.line, name, ref, coordinates))
        if name in named and _values(named[name][1]) != _values(coordinates):
            first = named[name][0]
            problems.append(
                (
                    point.line,
                    f"the name {shown(name)!r} is given two positions (lines {first} and {point.line}): "
                    "names must be unique",
                )
            )
            continue
        if name not in named:
            named[name] = (point.line, coordinates)
            order.append(name)
    referred = _resolve(named, refs, bad, problems)
    for line, ref in listed:
        if ref not in named and ref not in refs and ref not in bad:
            problems.append(
                (line, f"a CgPoint refers to {shown(ref)!r} (pntRef), which no CgPoint of the file is named")
            )
    for name, (line, texts) in referred.items():
        if name in named and _values(named[name][1]) != _values(texts):
            first = min(line, named[name][0])
            problems.append(
                (
                    max(line, named[name][0]),
                    f"the name {shown(name)!r} is given two positions (lines {first} and "
                    f"{max(line, named[name][0])}): names must be unique",
                )
            )
    raise_problems(WHAT, problems, intro=_REFUSED)
    where = {**referred, **named}
    _own_and_referred(own_refs, where, unit, notes)
    order = list(dict.fromkeys(order))  # a name given by a reference and by its own coordinates
    flat = [n for n in order if len(where[n][1]) == 2]
    points = [(n, *where[n]) for n in order if len(where[n][1]) == 3]
    flat_names = name_list([repr(shown(n)) for n in flat], limit=MAX_LISTED) if flat else ""
    if not points and flat:
        raise ResectionError(
            f"{_REFUSED}: none of its points has an elevation ({flat_names} "
            f"{'are' if len(flat) > 1 else 'is'} 2D): give the control points their elevations"
        )
    if not points:
        raise ResectionError(
            f"{_REFUSED}: it has no COGO points (<CgPoint> in <CgPoints>): export the control points "
            "as COGO points"
        )
    if flat and notes is not None:
        notes.append(f"{flat_names} {'have' if len(flat) > 1 else 'has'} no elevation (2D): left out")
    # Read as written: northing, easting, elevation; the rows are (east, north, height).
    texts = [(t[1], t[0], t[2]) for _, _, t in points]
    refuse_degrees(WHAT, [tuple(float(c) for c in t) for t in texts], texts)
    if unit != "m" and notes is not None:
        notes.append(kept_unit_note(f"the {_FILE}'s coordinates are", unit))
    return [
        ControlPointRow(name, tuple(float(c) for c in t), None, line, t)
        for (name, line, _), t in zip(points, texts)
    ]
