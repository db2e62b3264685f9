# SPDX-License-Identifier: GPL-3.0-or-later
"""A block's control points as OpenDroneMap's ``gcp_list.txt``, for ODM to take the block over.

The file is the one core/formats/odm_gcp.py reads: the coordinate system on the first line, then one line
``geo_x geo_y geo_z im_x im_y image_name gcp_name`` per image point of a control point. The image
points are written in ODM's pixels (y down from the top, counted from the centre of the top-left
pixel: ours less odm_gcp.PIXEL_CENTRE), the world positions as surveyed, every number in its
shortest exact form, so reading the file back gives the same doubles (for pixels at least half a
pixel from the top and left edges, where taking off a half is exact). Left out: tie points (ODM
finds its own), disabled picks and check points (ODM would use a check point as control).
"""

from pathlib import Path

from ..block.contract import block_from_json
from ..errors import ResectionError
from ..validation import name_list
from .crs_units import epsg_compound
from .exports import check_folder, target_path, write_files
from .odm_gcp import PIXEL_CENTRE, check_odm_crs, odm_crs_line
from .point_tables import unit_words

FILE_NAME = "gcp_list.txt"


def _field(name, what):
    if not isinstance(name, str) or not name or any(c.isspace() for c in name):
        # ODM splits a line at blanks: a name must be one field.
        raise ResectionError(f"{what} {name!r}: ODM reads a name without blanks; rename it")
    return name


def odm_gcp_text(data, crs):
    """The text of a gcp_list.txt for the block `data` (adjust_json input) in the coordinate system `crs`
    (EPSG:<code>, a PROJ string or WGS84 UTM <zone><N|S>: that of the control points' world values).

    ResectionError for a geographic or unknown coordinate system, photos in mm (ODM needs pixels),
    names with blanks, or no image point of a control point at all.
    """
    if not isinstance(crs, str) or not crs.strip() or "\n" in crs:
        raise ResectionError(f"the coordinate system must be one line of text, got {crs!r}")
    first = odm_crs_line(crs.strip())  # ODM's own spelling of an accepted system
    block_from_json(data)  # the adjust_json input's own checks and messages
    world = {c["name"]: c["world"] for c in data.get("control_points", [])}
    lines, mm = [first], []
    for photo in data.get("photos", []):
        picks = [
            p
            for p in photo["points"]
            if p["name"] in world and p.get("enabled", True) and not p.get("check", False)
        ]
        if not picks:
            continue
        if photo["image_units"] != "px":
            mm.append(photo["name"])
            continue
        image = _field(photo["name"], "the photo")
        for p in picks:
            values = (*world[p["name"]], *(float(x) - PIXEL_CENTRE for x in p["image"]))
            numbers = " ".join(repr(float(v)) for v in values)
            lines.append(f"{numbers} {image} {_field(p['name'], 'the control point')}")
    if mm:
        raise ResectionError(
            f"the photos {name_list(mm)} have image points in mm: ODM's GCP file holds pixels; "
            "give those photos in pixels (image_units 'px' and image_size)"
        )
    if len(lines) == 1:
        raise ResectionError("no photo has an image point of a control point: the GCP file would be empty")
    return "\n".join(lines) + "\n"


def height_note(crs):
    """A note when ODM would take the heights for metres though they are in the plane's other unit: a
    system without heights in feet (EPSG:2263, or a PROJ string without +vunits=), whose heights ODM
    passes through its conversion to UTM unchanged. None otherwise (metres, or heights named)."""
    unit = check_odm_crs(crs.strip())
    text = odm_crs_line(crs.strip())
    if text.startswith("EPSG:"):  # a compound of two codes, or one compound system's code
        named = "+" in text or epsg_compound(int(text[5:]))
    else:
        named = "+vunits=" in text or "+vto_meter=" in text
    if unit is None or named:
        return None
    return (
        f"the heights are in {unit_words(unit)} as the positions are, but ODM takes the heights "
        f"of {text} (a system without heights) for metres: name their system too, e.g. "
        "EPSG:<code>+<vertical code> (EPSG:2263+6360) or +vunits= in a PROJ string"
    )


def write_odm_gcp(data, crs, path, overwrite=False):
    """Write :func:`odm_gcp_text` to `path` (a file, or a folder to hold gcp_list.txt); returns the path.

    As core/formats/exports.py: an existing file is replaced only with ``overwrite=True``, the text goes to a
    temporary file beside it first, and every file-system error is a ResectionError with the file
    as it was.
    """
    target = target_path(path)
    if target.is_dir():
        target = target / FILE_NAME
    text = odm_gcp_text(data, crs)
    if target.exists() and not target.is_file():
        raise ResectionError(f"{target} is not a regular file: give a file name for the GCP file")
    if target.exists() and not overwrite:
        raise ResectionError(f"{target} already exists: choose another name, or confirm overwriting it")
    check_folder(target)
    write_files({Path(target): text})
    return target
