# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey files, the public entry: control points, image points and OpenDroneMap's ``gcp_list.txt``.

What the add-on and the tests import. The work is done by four modules, one concern each:

- text_table.py: the tokenizer (data lines, separators, quoted fields, numbers, one error that
  lists every bad line) and the bounded reading of a file (:func:`read_file`);
- point_tables.py: control-point and image-point tables (``name, X, Y, Z [, sigma or accuracies]``,
  ``name, X, Y, Z, u, v`` or ``name, u, v``), read and written;
- odm_gcp.py: OpenDroneMap's ``gcp_list.txt``, and the rule that matches a photo to its image names;
- leica_gsi.py: the point coordinates of a Leica GSI-8 or GSI-16 file, told from a table by its words;
- landxml.py: the COGO points of a LandXML 1.0-1.2 file, told from a table by its first character.

Every reader takes the text (str, or bytes in UTF-8) and returns all of it or raises one
:class:`ResectionError` naming every bad line. Everything here is pure Python.
"""

from . import landxml, leica_gsi, point_tables
from .odm_gcp import (
    ODM_CRS_FORMS,
    OdmGcp,
    OdmGcps,
    check_odm_crs,
    image_basename,
    image_sightings,
    odm_control_points,
    odm_image_points,
    read_odm_gcp,
)
from .point_tables import (
    FORMULA_START,
    ControlPointRow,
    ImagePointRow,
    escape_formula,
    read_image_points,
    unescape_formula,
    write_image_points,
)
from .text_table import MAX_LISTED, MAX_SURVEY_BYTES, NOTHING_IMPORTED, SAMPLE_LINES, read_file

__all__ = [
    "FORMULA_START",
    "MAX_LISTED",
    "MAX_SURVEY_BYTES",
    "NOTHING_IMPORTED",
    "ODM_CRS_FORMS",
    "SAMPLE_LINES",
    "ControlPointRow",
    "ImagePointRow",
    "OdmGcp",
    "OdmGcps",
    "check_odm_crs",
    "escape_formula",
    "image_basename",
    "image_sightings",
    "odm_control_points",
    "odm_image_points",
    "read_control_points",
    "read_file",
    "read_image_points",
    "read_odm_gcp",
    "unescape_formula",
    "write_image_points",
]


def read_control_points(text, north_first=False, notes=None):
    """Control points of a survey file: a LandXML file (XML) or a Leica GSI file by its words (both
    say which value is the northing, so ``north_first`` does not apply), else a table
    (point_tables.read_control_points)."""
    if landxml.looks_like_landxml(text):
        if north_first and notes is not None:
            notes.append(
                "North First does not apply to a LandXML file: it lists northing, easting, elevation"
            )
        return landxml.read_control_points(text, notes)
    if leica_gsi.looks_like_gsi(text):
        if north_first and notes is not None:
            notes.append("North First does not apply to a GSI file: its words name the easting and northing")
        return leica_gsi.read_control_points(text, notes)
    return point_tables.read_control_points(text, north_first, notes)
