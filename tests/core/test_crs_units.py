# SPDX-License-Identifier: GPL-3.0-or-later
"""A GCP file's coordinate system tells its unit: EPSG codes and PROJ strings in feet are kept in feet
with a note, geographic and vertical systems refused, projected ones in the 4000s read (not refused).

The expected classes are the EPSG registry's own (epsg.io / the EPSG dataset), written here by hand,
not produced by the code under test.
"""

import numpy as np
import pytest

from core.errors import ResectionError
from core.formats import crs_units, landxml, odm_export, odm_gcp
from synth import block_scenes

# (code, what the EPSG registry says it is)
REGISTRY = [
    (2263, ("unit", "US ft")),  # NAD83 / New York Long Island (ftUS)
    (6539, ("unit", "US ft")),  # NAD83(2011) / New York Long Island (ftUS)
    (2229, ("unit", "US ft")),  # NAD83 / California zone 5 (ftUS)
    (2222, ("unit", "ft")),  # NAD83 / Arizona East (ft): international feet
    (2248, ("unit", "US ft")),  # NAD83 / Maryland (ftUS)
    (32617, None),  # WGS 84 / UTM zone 17N
    (25832, None),  # ETRS89 / UTM zone 32N
    (27700, None),  # OSGB36 / British National Grid
    (2056, None),  # CH1903+ / LV95
    (3857, None),  # WGS 84 / Pseudo-Mercator
    (4549, None),  # CGCS2000 / 3-degree Gauss-Kruger CM 120E (metres, in the 4000s)
    (4547, None),  # CGCS2000 / 3-degree Gauss-Kruger CM 114E
    (4087, None),  # WGS 84 / World Equidistant Cylindrical
    (4978, None),  # WGS 84 geocentric X, Y, Z in metres
    (4936, None),  # ETRS89 geocentric
    (7405, None),  # OSGB36 / British National Grid + ODN height (compound, metres)
    (4326, "degrees"),  # WGS 84
    (4258, "degrees"),  # ETRS89
    (4490, "degrees"),  # CGCS2000
    (6318, "degrees"),  # NAD83(2011), outside the 4000s
    (7844, "degrees"),  # GDA2020
    (9518, "degrees"),  # WGS 84 + EGM2008 height (compound, horizontal in degrees)
    (5703, "vertical"),  # NAVD88 height
    (5773, "vertical"),  # EGM96 height
]


@pytest.mark.parametrize("code, kind", REGISTRY)
def test_the_epsg_classes_are_the_registrys(code, kind):
    assert crs_units.epsg_class(code) == kind


def _gcp_file(crs, scale=1.0):
    rows = [(0, 0, 0), (30, 0, 1), (0, 30, 2), (30, 30, 0)]
    lines = [crs] + [
        f"{500000 + x * scale} {4000000 + y * scale} {z * scale} {100 + x} {200 + y} a.jpg P{i}"
        for i, (x, y, z) in enumerate(rows)
    ]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "crs, words",
    [
        ("EPSG:2263", "US survey feet (1200/3937 m)"),
        ("EPSG:2222", "international feet (0.3048 m)"),
        (
            "+proj=tmerc +lat_0=40.1666 +lon_0=-74.5 +k=0.9999 +x_0=150000 +units=us-ft +no_defs",
            "US survey feet",
        ),
        ("+proj=lcc +lat_1=40 +lat_2=41 +to_meter=0.3048006096012192", "US survey feet"),
        ("+proj=tmerc +units=ft", "international feet"),
        ("+proj=tmerc +units=yd", "international yard (0.9144 m)"),
        ("EPSG:2314", "Clarke's foot (0.3047972654 m)"),
        # PROJ reads +units= before +to_meter=, and the first of a repeated option (pj_init).
        ("+proj=tmerc +units=us-ft +to_meter=1", "US survey feet"),
        ("+proj=tmerc +units=us-ft +units=m", "US survey feet"),
        ("'+proj=utm +zone=17 +datum=WGS84 +units=us-ft'", "US survey feet"),  # ODM strips the quotes
        ("EPSG:2263+6360", "US survey feet"),  # NAVD88 height (ftUS)
        ("epsg:2263 + 6360", "US survey feet"),
    ],
)
def test_a_gcp_file_in_feet_is_kept_in_feet_with_a_note(crs, words):
    gcps = odm_gcp.read_odm_gcp(_gcp_file(crs, 3.28))
    assert gcps.points[1].xyz == (500000 + 30 * 3.28, 4000000.0, 3.28)  # as written
    note = gcps.unit_note()
    assert note.startswith("the GCP file's coordinate system") and words in note
    assert "kept in that unit" in note and note.endswith("; its heights are taken in that unit too")


@pytest.mark.parametrize(
    "crs",
    [
        "EPSG:32617",
        "EPSG:4549",
        "EPSG:4087",
        "EPSG:7405",
        "WGS84 UTM 17N",
        "+proj=utm +zone=17 +datum=WGS84 +units=m +no_defs",
        "+proj=utm +zone=17",
        "+proj=tmerc +units=m +to_meter=0.3048",  # +units= first (pj_init)
        "+proj=tmerc +UNITS=us-ft",  # PROJ's option names are lower case: not a unit option
        "EPSG:32617+5703",  # UTM 17N + NAVD88 height, both metres
    ],
)
def test_a_metric_gcp_file_has_no_unit_note(crs):
    gcps = odm_gcp.read_odm_gcp(_gcp_file(crs))
    assert gcps.unit is None and gcps.unit_note() is None


@pytest.mark.parametrize(
    "crs, message",
    [
        ("EPSG:6318", "geographic coordinates"),  # NAD83(2011): degrees, though outside 4000-4999
        ("EPSG:7844", "geographic coordinates"),
        ("EPSG:9518", "geographic coordinates"),
        ("EPSG:5703", "a vertical system (heights alone)"),
        (
            "+proj=tmerc +units=us-ft +vunits=m",
            "its heights are in metres, its plane coordinates in US survey",
        ),
        ("+proj=tmerc +units=m +vunits=ft", "its heights are in international feet"),
        ("+proj=tmerc +units=furlong", "+units=furlong is no unit PROJ knows"),
        ("+proj=tmerc +to_meter=0", "+to_meter=0 is no length in metres"),
        ("+proj=tmerc +to_meter=abc", "+to_meter=abc is no length in metres"),
        ("+proj=lcc +to_meter=1200/3937", "+to_meter=1200/3937 is no length in metres"),  # PROJ 9: no ratio
        ("+proj=lcc +to_meter=1_000", "+to_meter=1_000 is no length in metres"),
        ("+proj=tmerc +units=US-FT", "+units=US-FT is no unit PROJ knows"),  # case-sensitive
        ("'+proj=longlat +datum=WGS84'", "geographic coordinates"),
        ("EPSG:2263+5703", "its heights are in metres, its plane coordinates in US survey feet"),
        (
            "EPSG:32617+6360",
            "its heights are in US survey feet (1200/3937 m), its plane coordinates in metres",
        ),
        ("EPSG:4326+5773", "geographic coordinates"),
        ("EPSG:32617+4326", "EPSG:4326 after the '+' is no vertical system"),
        ("EPSG:6326", "EPSG:6326 is no coordinate reference system of the EPSG v11.022 dataset"),  # a datum
        ("EPSG:7030", "is no coordinate reference system"),  # the WGS 84 ellipsoid
        ("EPSG:99999", "is no coordinate reference system"),
        ("+PROJ=utm +zone=17", "not a coordinate system a GCP file may name"),  # PROJ reads "+proj" only
    ],
)
def test_a_gcp_file_in_degrees_heights_or_mixed_units_is_refused(crs, message):
    with pytest.raises(ResectionError, match="line 1") as err:
        odm_gcp.read_odm_gcp(_gcp_file(crs))
    assert message in str(err.value)


def test_a_landxml_file_in_cgcs2000_gauss_kruger_is_read_and_one_in_nad83_2011_degrees_refused():
    """epsgCode 4549 is projected (metres): before, every code of the 4000s was taken for degrees."""

    def xml(code):
        return (
            '<?xml version="1.0"?><LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" version="1.2">'
            '<Units><Metric linearUnit="meter"/></Units>'
            f'<CoordinateSystem epsgCode="{code}"/>'
            '<CgPoints><CgPoint name="A">4000000.0 500000.0 10.0</CgPoint>'
            '<CgPoint name="B">4000030.0 500010.0 11.0</CgPoint></CgPoints></LandXML>'
        )

    rows = landxml.read_control_points(xml(4549))
    assert [(r.name, r.xyz) for r in rows] == [
        ("A", (500000.0, 4000000.0, 10.0)),
        ("B", (500010.0, 4000030.0, 11.0)),
    ]
    with pytest.raises(ResectionError, match="EPSG:6318, longitude and latitude in degrees"):
        landxml.read_control_points(xml(6318))


@pytest.mark.parametrize(
    "given, written",
    [
        ("epsg : 32617", "EPSG:32617"),
        ("EPSG:2263 + 6360", "EPSG:2263+6360"),
        ("wgs84 utm 17n", "WGS84 UTM 17N"),
        ("WGS 84  UTM 7 s", "WGS84 UTM 7S"),
        ("'+proj=utm +zone=17 +datum=WGS84 +units=m'", "+proj=utm +zone=17 +datum=WGS84 +units=m"),
    ],
)
def test_the_export_writes_the_first_line_in_the_spelling_odm_reads(given, written):
    """ODM's parser (opendm/location.py) takes exactly "WGS84 UTM <zone><N|S>" and an "epsg:" prefix."""
    rng = np.random.default_rng(7)
    data = block_scenes.grid(rng, 2, 3, 200).to_json(rng, noise_px=0.5)
    first = odm_export.odm_gcp_text(data, given).splitlines()[0]
    assert first == written


def test_an_export_in_feet_without_a_height_system_says_how_odm_reads_its_heights():
    """ODM converts the positions to UTM and passes the heights through: for a system without heights
    in feet they are taken for metres."""
    note = odm_export.height_note("EPSG:2263")
    assert note.startswith(
        "the heights are in US survey feet (1200/3937 m) as the positions are, but ODM takes"
    )
    assert "EPSG:2263+6360" in note
    assert "+proj=tmerc" in odm_export.height_note("+proj=tmerc +units=us-ft")
    # EPSG:8700 is one compound system: NAD83 / Arizona East (ft) + NAVD88 height (ft).
    for named in ("EPSG:2263+6360", "EPSG:8700", "+proj=tmerc +units=us-ft +vunits=us-ft", "EPSG:32617"):
        assert odm_export.height_note(named) is None


def _landxml(system, units='<Metric linearUnit="meter"/>'):
    return (
        '<?xml version="1.0"?><LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" version="1.2">'
        f"<Units>{units}</Units>{system}"
        '<CgPoints><CgPoint name="A">4000000.0 500000.0 10.0</CgPoint>'
        '<CgPoint name="B">4000030.0 500010.0 11.0</CgPoint></CgPoints></LandXML>'
    )


def test_a_landxml_code_in_another_unit_than_its_units_is_said():
    notes = []
    rows = landxml.read_control_points(_landxml('<CoordinateSystem epsgCode="2263"/>'), notes)
    assert rows[0].xyz == (500000.0, 4000000.0, 10.0)  # as <Units> say: metres
    assert any(
        "EPSG:2263 (line 1) is in US survey feet (1200/3937 m), but its <Units> give metres" in n
        for n in notes
    )
    notes = []
    landxml.read_control_points(_landxml('<CoordinateSystem epsgCode="32617"/>'), notes)
    assert notes == []


def test_a_landxml_code_of_heights_alone_or_with_a_prefix_in_degrees_is_refused():
    with pytest.raises(ResectionError, match="EPSG:5703 is a vertical system"):
        landxml.read_control_points(_landxml('<CoordinateSystem epsgCode="5703"/>'))
    with pytest.raises(ResectionError, match="EPSG:4326, longitude and latitude in degrees"):
        landxml.read_control_points(_landxml('<CoordinateSystem epsgCode="EPSG:4326"/>'))
    notes = []
    landxml.read_control_points(_landxml('<CoordinateSystem epsgCode="6326"/>'), notes)
    assert any("EPSG:6326 (line 1) is no coordinate reference system of the EPSG v11.022" in n for n in notes)


def test_a_landxml_file_in_degrees_is_refused_before_its_units_are_looked_at():
    """No unit fixes degrees: that message first (before: the unit's, then the degrees' on the next try)."""
    xml = _landxml('<CoordinateSystem epsgCode="4326"/>', units='<Imperial linearUnit="chain"/>')
    with pytest.raises(ResectionError, match="EPSG:4326, longitude and latitude in degrees"):
        landxml.read_control_points(xml)


def test_a_landxml_point_with_its_own_position_and_a_reference_elsewhere_says_which_is_used():
    xml = _landxml("").replace(
        "</CgPoints>", '<CgPoint name="C" pntRef="A">4000000.0 500000.5 10.0</CgPoint></CgPoints>'
    )
    notes = []
    rows = {r.name: r.xyz for r in landxml.read_control_points(xml, notes)}
    assert rows["C"] == (500000.5, 4000000.0, 10.0)  # its own
    assert (
        "the point 'C' (line 1) gives its own position and refers to 'A' (pntRef), 0.5 m from it" in notes[0]
    )
    same = xml.replace("500000.5", "500000.0")
    notes = []
    landxml.read_control_points(same, notes)
    assert notes == []
