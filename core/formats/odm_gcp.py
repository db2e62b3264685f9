# SPDX-License-Identifier: GPL-3.0-or-later
"""OpenDroneMap's ``gcp_list.txt``: a coordinate system, then one GCP sighting per line.

The first line names the coordinate system (EPSG code, PROJ string or ``WGS84 UTM <zone><N|S>``),
which must be projected (or geocentric): in metres, or in one other length unit, which is kept
(crs_units.py tells it; a note says so); every further line is ``geo_x geo_y geo_z im_x im_y image_name
[gcp_name]``. The control points come once per name (:func:`odm_control_points`), the image points
per photo (:func:`odm_image_points`), a photo being matched to the file's image names by one rule
(:func:`image_sightings`). Read whole or not at all, with text_table.py's tokenizer and messages.
"""

import re
from dataclasses import dataclass

from ..errors import ResectionError
from ..fields import shown
from ..validation import MAX_COORDINATE, name_list
from .crs_units import epsg_class, epsg_height_unit, proj_units
from .epsg_codes import DATASET
from .point_tables import ImagePointRow, degrees_like, kept_unit_note, unit_words
from .text_table import NOTHING_IMPORTED, LineError, data_lines, numeric_like, parse_number, raise_problems

_ODM_NUMBERS = ("geo_x", "geo_y", "geo_z", "im_x", "im_y")
# ODM's engine, OpenSfM, counts pixels from the centre of the top-left pixel (its
# features.normalized_image_coordinates adds 0.5 to the file's values); ours from that pixel's corner
# (README, Conventions): ours = the file's + PIXEL_CENTRE, on reading and (less) on writing.
PIXEL_CENTRE = 0.5
_ODM_FORMAT = "geo_x geo_y geo_z im_x im_y image_name [gcp_name]"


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
    unit: str | None = None  # of the coordinates: None for metres, else as crs_units names it

    def unit_note(self):
        """The note for coordinates kept in a unit other than metres, or None."""
        if self.unit is None:
            return None
        note = kept_unit_note(f"the GCP file's coordinate system {shown(self.crs)} is", self.unit)
        return note + "; its heights are taken in that unit too"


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


# EPSG:<code>, or EPSG:<plane>+<heights> (a compound of two codes, as ODM's pyproj reads it).
_EPSG = re.compile(r"epsg\s*:\s*([0-9]{1,9})(?:\s*\+\s*([0-9]{1,9}))?", re.IGNORECASE)
_PROJ = re.compile(r"\+proj=(\S+)")  # PROJ's option names are lower case (and ODM looks for "+proj")
_WGS84_UTM = re.compile(r"wgs\s*84\s+utm\s+([0-9]{1,2})\s*([ns])", re.IGNORECASE)
_GEOGRAPHIC_PROJ = {"longlat", "latlong", "lonlat", "latlon"}
_PROJ_OPTION = re.compile(r"\+o_proj=(\S+)")
_DEGREE_WORDS = re.compile(r"\b(lat|lon|long|latitude|longitude|degrees?|geographic|crs84)\b", re.IGNORECASE)
ODM_CRS_FORMS = (
    "EPSG:<code> (e.g. EPSG:32617), a PROJ string (+proj=utm +zone=17 ...) or WGS84 UTM <zone><N or S>"
)


def check_odm_crs(crs, line=1):
    """The unit of a gcp_list.txt coordinate system (None: metres); ResectionError for one that is
    geographic (degrees), of heights alone, with heights in another unit than the plane, not in the
    EPSG dataset, or not one ODM reads.

    The resection needs coordinates in one length unit in every direction (projected, or geocentric
    X, Y, Z); longitude and latitude in degrees are not. Accepted: ODM_CRS_FORMS.
    """
    return _crs(crs, line)[0]


def odm_crs_line(crs):
    """The first line ODM reads for an accepted coordinate system (:func:`check_odm_crs`): EPSG:<code>
    and WGS84 UTM <zone><N|S> in ODM's own spelling, a PROJ string as given without quotes."""
    return _crs(crs, 1)[1]


def _crs(crs, line):
    """(unit, ODM's spelling) of a first line, or ResectionError (check_odm_crs)."""
    where = f"the GCP file's coordinate system (line {line}) is {shown(crs)}"
    degrees = (
        f"{where}: geographic coordinates (longitude, latitude in degrees); the resection needs "
        "projected coordinates in metres: convert the GCPs to a projected system (e.g. their UTM zone, "
        "EPSG:326xx or EPSG:327xx) and write it on the first line"
    )
    text = crs.strip()
    epsg = _EPSG.fullmatch(text)
    if epsg:
        plane, heights = int(epsg.group(1)), epsg.group(2)
        unit = _epsg_unit(plane, where, degrees)
        if heights is not None:
            _epsg_heights(int(heights), unit, where)
        return unit, f"EPSG:{plane}" + (f"+{int(heights)}" if heights is not None else "")
    proj = text.strip("'")  # ODM strips the quotes of a quoted PROJ string
    found = _PROJ.search(proj)
    if found:
        # A rotated pole (ob_tran) of a geographic system is in degrees too.
        forms = {found.group(1).lower(), *(m.lower() for m in _PROJ_OPTION.findall(proj))}
        if forms & _GEOGRAPHIC_PROJ:
            raise ResectionError(degrees)
        try:
            plane, height = proj_units(proj)
        except ValueError as exc:
            raise ResectionError(f"{where}: {exc}") from None
        if plane != height:
            raise ResectionError(
                f"{where}: its heights are in {unit_words(height)}, its plane coordinates in "
                f"{unit_words(plane)}; the resection needs one unit in every direction: convert the "
                "heights (or give the GCPs in one unit)"
            )
        return plane, proj
    utm = _WGS84_UTM.fullmatch(text)
    if utm:
        if not 1 <= int(utm.group(1)) <= 60:
            raise ResectionError(f"{where}: UTM zones are 1 to 60; give {ODM_CRS_FORMS}")
        return None, f"WGS84 UTM {int(utm.group(1))}{utm.group(2).upper()}"
    if _DEGREE_WORDS.search(text) or re.fullmatch(r"wgs\s*-?\s*84", text, re.IGNORECASE):
        raise ResectionError(degrees)
    raise ResectionError(f"{where}: not a coordinate system a GCP file may name; give {ODM_CRS_FORMS}")


def _epsg_unit(code, where, degrees):
    """The unit of the plane of EPSG:<code>, or ResectionError (degrees, heights alone, no system)."""
    kind = epsg_class(code)
    if code == 0:
        raise ResectionError(f"{where}: EPSG:0 names no coordinate system; give {ODM_CRS_FORMS}")
    if kind == "degrees":
        raise ResectionError(degrees)
    if kind == "vertical":
        raise ResectionError(
            f"{where}: EPSG:{code} is a vertical system (heights alone); give the projected system of the "
            "GCPs' positions, e.g. their UTM zone, or a compound code of it and the heights"
        )
    if kind == "unknown":
        raise ResectionError(
            f"{where}: EPSG:{code} is no coordinate reference system of the {DATASET} dataset (a datum's "
            "or an ellipsoid's code, or a newer one?): give the projected system's code, or its PROJ string"
        )
    # A system in feet is kept in its unit, as a table's or a LandXML file's is.
    return kind[1] if kind else None


def _epsg_heights(code, unit, where):
    """ResectionError unless EPSG:<code> is a vertical system with its heights in `unit`."""
    if epsg_class(code) != "vertical":
        raise ResectionError(
            f"{where}: EPSG:{code} after the '+' is no vertical system; give <plane>+<heights>"
        )
    height = epsg_height_unit(code)
    if height != unit:
        raise ResectionError(
            f"{where}: its heights are in {unit_words(height)}, its plane coordinates in "
            f"{unit_words(unit)}; the resection needs one unit in every direction: convert the heights "
            "(or give the GCPs in one unit)"
        )


def read_odm_gcp(text):
    """An OpenDroneMap gcp_list.txt: the coordinate system line, then one GCP sighting per line.

    Lines are ``geo_x geo_y geo_z im_x im_y image_name [gcp_name]`` separated by blanks or tabs;
    further columns are ignored. A line without gcp_name is named after its coordinates
    (``gcp_<geo_x>_<geo_y>``, with ``_<geo_z>`` when points differ only in height), or after the
    named GCP with exactly these coordinates, so one control point is shared by every image that
    sees it. (im_x, im_y) are pixels from the centre of the image's top-left pixel, y down; `uv` is
    in our pixels, from its corner (PIXEL_CENTRE added).
    """
    what = "GCP file"
    lines = data_lines(text, what)
    if not lines:
        raise ResectionError(
            f"the {what} is empty: its first line must be the coordinate system (e.g. EPSG:32617), "
            f"then one line per GCP: {_ODM_FORMAT}"
        )
    crs_number, crs_line = lines[0]
    crs = crs_line.strip()
    tokens = crs.split()
    if len(tokens) >= 5 and all(numeric_like(t) for t in tokens[:5]):
        raise ResectionError(
            f"could not read the {what}: line {crs_number} is a GCP, but the first line must name the "
            "coordinate system, e.g. EPSG:32617, a PROJ string (+proj=utm +zone=17 +datum=WGS84 "
            "+units=m +no_defs) or WGS84 UTM 17N"
        )
    unit = check_odm_crs(crs, crs_number)
    if len(lines) == 1:
        raise ResectionError(f"the {what} has a coordinate system (line {crs_number}) but no GCP lines")
    parsed, problems = [], []
    for number, line in lines[1:]:
        fields = _odm_fields(line)
        if len(fields) < 6:
            labels = [*_ODM_NUMBERS, "image_name"]
            # OpenDroneMap splits at blanks and tabs only: a comma-separated line is one value.
            commas = " (separate the values with blanks or tabs, not commas)" if "," in line else ""
            problems.append(
                (
                    number,
                    f"{len(fields)} value{'s' if len(fields) != 1 else ''}, "
                    f"{name_list(labels[len(fields) :])} missing: give {_ODM_FORMAT}{commas}",
                )
            )
            continue
        here, values = [], []
        for label, value in zip(_ODM_NUMBERS, fields[:5]):
            try:
                values.append(parse_number(value, label))
            except LineError as exc:
                here.append(str(exc))
                continue
            if abs(values[-1]) > MAX_COORDINATE:
                # As in a table of points (point_tables._numbers): the solve refuses such values.
                here.append(
                    f"{label} {shown(value)} is beyond {MAX_COORDINATE:g}, larger than any survey or "
                    "photo: check the units and the columns"
                )
        if here:
            problems.append((number, "; ".join(here)))
            continue
        name = fields[6] if len(fields) > 6 and fields[6] else None
        uv = (values[3] + PIXEL_CENTRE, values[4] + PIXEL_CENTRE)
        parsed.append((number, tuple(values[:3]), fields[5], uv, name))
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
    raise_problems(what, problems)
    reason = degrees_like(list(dict.fromkeys(p.xyz for p in points)))
    if reason:
        raise ResectionError(
            f"could not read the {what}{NOTHING_IMPORTED}: its coordinate system is {shown(crs)}, "
            f"but its {reason}"
        )
    return OdmGcps(crs, points, unit)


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
    raise_problems("GCP file", problems, intro="the GCP file gives a GCP two positions")
    return {name: xyz for name, (xyz, _) in where.items()}


def image_basename(name):
    """An image name without its directory (/ or \\), as GCP files are matched to photos."""
    return re.split(r"[\\/]", name)[-1]


def image_sightings(gcps, image_name):
    """The GCP lines of one image: its name matched exactly (case-sensitively) first, then by its base
    name without directory on either side; [] when the file does not name it.

    ResectionError when more than one image of the file has that base name.
    """
    chosen = [p for p in gcps.points if p.image == image_name]
    if not chosen:
        base = image_basename(image_name)
        chosen = [p for p in gcps.points if image_basename(p.image) == base]
        images = sorted({p.image for p in chosen})
        if len(images) > 1:
            raise ResectionError(
                f"the image {image_name!r} matches {name_list(map(repr, images))} of the GCP file by "
                "its base name: give its name as written in the file"
            )
    return chosen


def odm_image_points(gcps, image_name):
    """The GCPs seen in one image (:func:`image_sightings`), as :class:`ImagePointRow` with their world
    coordinates; ResectionError when no image (or more than one by base name) matches.
    """
    chosen = image_sightings(gcps, image_name)
    if not chosen:
        images = list(dict.fromkeys(p.image for p in gcps.points))
        raise ResectionError(
            f"the GCP file has no points for the image {image_name!r}; its images are "
            f"{name_list(map(repr, images))}"
        )
    return [ImagePointRow(p.name, p.xyz, p.uv, p.line) for p in chosen]
