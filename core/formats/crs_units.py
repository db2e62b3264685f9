# SPDX-License-Identifier: GPL-3.0-or-later
"""What a coordinate system's name says about its coordinates: degrees, heights alone, or a length unit.

An EPSG code is looked up in the EPSG dataset's classes (epsg_codes.py); a PROJ string says its unit
with ``+units=`` or ``+to_meter=`` (metres when it gives neither, as PROJ reads it); a compound
code ``EPSG:<plane>+<heights>`` has both units. A unit is named
by point_tables' key where it has one (ft, US ft, km, ...), else in words with its length.
"""

import bisect
import functools
import re

from . import epsg_codes
from .point_tables import LENGTH_UNITS, length_unit, unit_metres

# PROJ's own unit names (``proj -lu``) and their lengths in metres, by the key of point_tables.UNIT_WORDS
# where it has one.
_PROJ_UNITS = {
    "m": None,
    "km": "km",
    "dm": ("decimetre", 0.1),
    "cm": "cm",
    "mm": "mm",
    "kmi": ("international nautical mile", 1852.0),
    "in": "in",
    "ft": "ft",
    "yd": ("international yard", 0.9144),
    "mi": ("international statute mile", 1609.344),
    "fath": ("international fathom", 1.8288),
    "ch": ("international chain", 20.1168),
    "link": ("international link", 0.201168),
    "us-in": ("US survey inch", 1.0 / 39.37),
    "us-ft": "US ft",
    "us-yd": ("US survey yard", 3.6 / 3.937),
    "us-ch": ("US survey chain", 79.2 / 3.937),
    "us-mi": ("US survey statute mile", 6336.0 / 3.937),
    "ind-yd": ("Indian yard", 0.91439523),
    "ind-ft": ("Indian foot", 0.30479841),
    "ind-ch": ("Indian chain", 20.11669506),
}
# The lengths of the units with a key, to recognise a +to_meter= of one of them.
_KEYED = {k: unit_metres(k) for k in LENGTH_UNITS if k != "m"}


def _words(name, metres):
    return f"the unit {name} ({metres:.10g} m)"


def _unit(entry):
    """A _PROJ_UNITS or epsg_codes entry as a unit: None (metres), a UNIT_WORDS key, or words."""
    if entry is None or isinstance(entry, str):
        return entry
    return _words(*entry)


@functools.cache
def _table(groups):
    """(sorted range starts, [(start, end, class)]) of epsg_codes' groups (name, class or None)."""
    table = []
    for name, kind in groups:
        value = getattr(epsg_codes, name)
        rows = value if isinstance(value, tuple) else ((None, None, value),)
        for unit, metres, text in rows:
            key = None if unit is None else length_unit(unit)  # an EPSG name: "US survey foot"
            here = kind if unit is None else ("unit", key if key in _KEYED else _words(unit, metres))
            table += [(*_span(item), here) for item in text.split()]
    table.sort()
    return [t[0] for t in table], table


def _span(item):
    first, _, last = item.partition("-")
    return int(first), int(last or first)


def _lookup(groups, code, default=None):
    starts, table = _table(groups)
    k = bisect.bisect_right(starts, code) - 1
    if k >= 0 and table[k][0] <= code <= table[k][1]:
        return table[k][2]
    return default


_CLASSES = (("DEGREES", "degrees"), ("VERTICAL", "vertical"), ("UNITS", None))


def epsg_class(code):
    """'degrees', 'vertical', ('unit', unit), None (metres), or 'unknown' for a code that is no
    coordinate reference system of the dataset (a datum, an ellipsoid, a newer or a mistyped code)."""
    if _lookup((("SYSTEMS", True),), code) is None:
        return "unknown"
    return _lookup(_CLASSES, code)


def epsg_compound(code):
    """True for the code of a compound system (its plane and its heights in one code)."""
    return _lookup((("COMPOUND", True),), code) is True


def epsg_height_unit(code):
    """The unit of a vertical system's heights: None (metres), or as epsg_class names units."""
    kind = _lookup((("HEIGHT_UNITS", None),), code)
    return kind[1] if kind else None


# PROJ reads its options case-sensitively, the first of a repeated one, and +units= before
# +to_meter= (pj_init); a length is a plain decimal number (PROJ 9's CRS parser takes no ratio).
_OPTION = re.compile(r"(?:^|\s)\+(units|vunits|to_meter|vto_meter)=(\S*)")
_LENGTH = re.compile(r"[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?")


def proj_units(crs):
    """(plane unit, height unit) of a PROJ string, each None for metres; ValueError naming an option
    PROJ would not read (an unknown unit, a +to_meter= that is no positive length)."""
    found = {}
    for option, value in _OPTION.findall(crs):
        found.setdefault(option, value)
    plane = _option_unit(found, "units", "to_meter")
    # PROJ's heights are in the plane's unit unless +vunits= or +vto_meter= says otherwise.
    height = _option_unit(found, "vunits", "vto_meter") if {"vunits", "vto_meter"} & set(found) else plane
    return plane, height


def _option_unit(found, units, to_meter):
    if units in found:
        name = found[units]
        if name not in _PROJ_UNITS:
            raise ValueError(f"+{units}={name} is no unit PROJ knows (e.g. m, ft, us-ft)")
        return _unit(_PROJ_UNITS[name])
    if to_meter not in found:
        return None
    value = found[to_meter]
    metres = float(value) if _LENGTH.fullmatch(value) else 0.0
    if not 0.0 < metres < 1e7:
        raise ValueError(f"+{to_meter}={value} is no length in metres (a decimal number, e.g. 0.3048)")
    if abs(metres - 1.0) < 1e-9:
        return None
    return next((k for k, m in _KEYED.items() if abs(metres / m - 1.0) < 1e-9), f"units of {metres:.10g} m")
