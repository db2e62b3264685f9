# SPDX-License-Identifier: GPL-3.0-or-later
"""Write core/formats/epsg_codes.py: which EPSG codes are not plane coordinates in metres.

Reads PROJ's copy of the EPSG dataset (proj.db, from pyproj; a developer's tool: the extension itself
has no dependency). Usage: ``python scripts/epsg_units.py`` with pyproj installed (any environment).
Each code of a coordinate reference system falls in one class: geographic (longitude and latitude in
degrees: the horizontal part of a compound system decides), vertical (heights alone), a projected
system in a length unit other than the metre (its axes' unit), or the default: plane or geocentric
coordinates in metres. Consecutive codes of one class are written as ranges.
"""

import os
import sqlite3
import sys
import textwrap

import pyproj

OUT = os.path.join(os.path.dirname(__file__), "..", "core", "formats", "epsg_codes.py")
# A unit within this of the metre is the metre here (the German legal metre: 1.0000135965 m).
METRE_LIKE = 1e-4


def _axis_unit(con, auth, code):
    rows = con.execute(
        "select u.name, u.conv_factor from axis a join unit_of_measure u on u.auth_name = a.uom_auth_name "
        "and u.code = a.uom_code where a.coordinate_system_auth_name = ? and a.coordinate_system_code = ?",
        (auth, code),
    ).fetchall()
    assert len(set(rows)) == 1, (auth, code, rows)
    return rows[0]


def _units(con, table):
    """(code, unit name, metres) of every EPSG system of `table` (projected_crs, vertical_crs)."""
    rows = con.execute(
        f"select code, coordinate_system_auth_name, coordinate_system_code from {table} "
        "where auth_name = 'EPSG'"
    ).fetchall()
    for code, cs_auth, cs_code in rows:
        yield (int(code), *_axis_unit(con, cs_auth, cs_code))


def vertical_units(con):
    """{code: (unit name, metres)} of the EPSG vertical systems whose heights are not in metres."""
    return {code: (name, f) for code, name, f in _units(con, "vertical_crs") if abs(f - 1.0) > METRE_LIKE}


def compound_codes(con):
    """The codes of the EPSG compound systems (a plane and its heights in one code)."""
    return {int(c) for (c,) in con.execute("select code from compound_crs where auth_name = 'EPSG'")}


def classes(con):
    """{code: class} for every EPSG CRS not in metres: 'degrees', 'vertical' or (unit name, metres)."""
    out, metric = {}, set()
    for code, kind in con.execute("select code, type from geodetic_crs where auth_name = 'EPSG'"):
        if kind.startswith("geographic"):
            out[int(code)] = "degrees"
        else:
            metric.add(int(code))  # geocentric X, Y, Z in metres
    for code, name, factor in _units(con, "projected_crs"):
        if abs(factor - 1.0) > METRE_LIKE:
            out[code] = (name, factor)
        else:
            metric.add(code)
    for (code,) in con.execute("select code from vertical_crs where auth_name = 'EPSG'"):
        out[int(code)] = "vertical"
    for code, h_auth, h_code in con.execute(
        "select code, horiz_crs_auth_name, horiz_crs_code from compound_crs where auth_name = 'EPSG'"
    ):
        assert h_auth == "EPSG", code
        if int(h_code) in out:
            out[int(code)] = out[int(h_code)]
        else:
            assert int(h_code) in metric, code
            metric.add(int(code))
    return out, metric


def ranges(codes):
    """'a-b c e-f': the sorted codes, consecutive ones as ranges."""
    runs = []
    for c in sorted(codes):
        if runs and runs[-1][1] == c - 1:
            runs[-1][1] = c
        else:
            runs.append([c, c])
    return " ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in runs)


def block(text, indent):
    """A long string as lines of `ruff format`'s layout: implicitly concatenated pieces."""
    chunks = textwrap.wrap(text, 96)
    return [f'{indent}"{c}{" " if k < len(chunks) - 1 else ""}"' for k, c in enumerate(chunks)]


def _unit_rows(found):
    """The rows (unit, metres, codes) of the codes of `found` in a unit, most codes first."""
    groups, lines = {}, []
    for code, kind in found.items():
        if isinstance(kind, tuple):
            groups.setdefault(kind, []).append(code)
    for (unit, factor), codes in sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        text = ranges(codes)
        if len(text) < 40:  # the layout of `ruff format`: one line, or one item a line
            lines.append(f'    ("{unit}", {factor!r}, ("{text}")),')
        else:
            lines += ["    (", f'        "{unit}",', f"        {factor!r},", "        ("]
            lines += block(text, "            ") + ["        ),", "    ),"]
    return lines


def main():
    db = os.path.join(pyproj.datadir.get_data_dir(), "proj.db")
    con = sqlite3.connect(db)
    meta = dict(con.execute("select key, value from metadata"))
    found, metric = classes(con)
    heights = vertical_units(con)
    known = set(found) | metric
    groups = {}
    for code, kind in found.items():
        groups.setdefault(kind, []).append(code)
    lines = [
        "# SPDX-License-Identifier: GPL-3.0-or-later",
        '"""Which EPSG codes name coordinates that are not plane (or geocentric) coordinates in metres.',
        "",
        f"Written by scripts/epsg_units.py from the EPSG dataset {meta['EPSG.VERSION']}",
        f"({meta['EPSG.DATE']}) in PROJ {meta['PROJ.VERSION']}'s proj.db; do not edit.",
        "A code of SYSTEMS in none of the others is a metric system.",
        '"""',
        "",
        f'DATASET = "EPSG {meta["EPSG.VERSION"]}"',
        "",
        "# Longitude and latitude in degrees (geographic systems, and compound ones on them).",
        "DEGREES = (",
    ]

    lines += block(ranges(groups.pop("degrees")), "    ")
    lines += [")", "# Heights alone (vertical systems).", "VERTICAL = ("]
    lines += block(ranges(groups.pop("vertical")), "    ")
    lines += [")", "# Compound systems: a plane and its heights in one code."]
    lines += ["COMPOUND = ("]
    lines += block(ranges(compound_codes(con)), "    ")
    lines += [")", "# Every coordinate reference system of the dataset (no datum's or ellipsoid's code)."]
    lines += ["SYSTEMS = ("]
    lines += block(ranges(known), "    ")
    lines += [
        ")",
        "# Vertical systems whose heights are not in metres: (unit, metres, codes), as UNITS below.",
        "HEIGHT_UNITS = (",
    ]
    lines += _unit_rows(heights)
    lines += [
        ")",
        "# Projected systems (and compound ones on them) in another unit: (unit, metres, codes).",
        "# The units by their EPSG names (crs_units.py reads them with point_tables.length_unit).",
        "UNITS = (",
    ]
    lines += _unit_rows(found)
    lines += [")", ""]
    text = "\n".join(lines)
    with open(OUT, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"wrote {OUT}: {len(known)} systems, {len(found)} not in metres", file=sys.stderr)


if __name__ == "__main__":
    main()
