# SPDX-License-Identifier: GPL-3.0-or-later
"""LandXML 1.0-1.2 control points (CgPoints) read through survey_files, like a table or a GSI file.

The files are written by hand from the LandXML 1.2 schema's facts (tests/data/landxml/README.md, CC0).
"""

from pathlib import Path

import pytest

from core import ResectionError
from core.formats import survey_files
from core.formats.survey_files import MAX_SURVEY_BYTES, read_control_points, read_file

DATA = Path(__file__).parent.parent / "data" / "landxml"


def _xml(points, units='<Metric linearUnit="meter"/>', namespace="http://www.landxml.org/schema/LandXML-1.2"):
    xmlns = f' xmlns="{namespace}"' if namespace else ""
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<LandXML{xmlns} version="1.2" date="2026-12-21" time="10:00:00">\n'
        f"  <Units>{units}</Units>\n"
        "  <CgPoints>\n" + "".join(f"    {p}\n" for p in points) + "  </CgPoints>\n</LandXML>\n"
    )


THREE = [
    '<CgPoint name="A">5402011.512 512301.254 412.752</CgPoint>',
    '<CgPoint name="B">5402080.125 512350.250 415.500</CgPoint>',
    '<CgPoint name="C">5402100.000 512280.500 409.250</CgPoint>',
]
THREE_XYZ = [
    ("A", (512301.254, 5402011.512, 412.752)),
    ("B", (512350.25, 5402080.125, 415.5)),
    ("C", (512280.5, 5402100.0, 409.25)),
]


def _points(rows):
    return [(r.name, r.xyz) for r in rows]


def _fails(text, *words):
    with pytest.raises(ResectionError) as info:
        read_control_points(text)
    message = str(info.value)
    for w in words:
        assert w in message, message
    return message


def test_a_metric_landxml_1_2_file_gives_its_points_east_north_height():
    notes = []
    rows = read_control_points(read_file(DATA / "control_1_2_metric.xml"), notes=notes)
    # Northing easting elevation in the file; east, north, height here. The group's pntRef of GCP1
    # lists GCP1 once; the point named only by its oID takes that name; GCP2-again is at GCP2.
    assert _points(rows) == [
        ("GCP1", (512301.254, 5402011.512, 412.752)),
        ("GCP2", (512350.25, 5402080.125, 415.5)),
        ("7", (512280.5, 5402100.0, 409.25)),
        ("GCP4", (512330.125, 5402055.875, 420.125)),
        ("GCP2-again", (512350.25, 5402080.125, 415.5)),
    ]
    assert [r.line for r in rows] == [12, 13, 14, 17, 20]
    assert notes == ["'B1' has no elevation (2D): left out"]


def test_us_survey_feet_are_kept_in_feet_as_written():
    # Kept in the file's unit, as tables and GSI files are: the camera is then found in the survey's
    # own State Plane grid, in feet.
    notes = []
    rows = read_control_points(read_file(DATA / "control_1_0_usft.xml"), notes=notes)
    assert [r.name for r in rows] == ["101", "102", "103"]
    assert [r.xyz for r in rows] == [
        (2000000.0, 1000000.0, 500.0),
        (2000000.0, 1000393.7, 503.937),
        (2000393.7, 1000000.0, 496.063),
    ]
    assert notes == [
        "the LandXML file's coordinates are in US survey feet (1200/3937 m): kept in that unit (one "
        "Blender unit is one of them), so the camera is found in the survey's own grid and unit"
    ]


@pytest.mark.parametrize(
    ("units", "said"),
    [
        ('<Imperial linearUnit="foot"/>', "international feet (0.3048 m)"),
        ('<Metric linearUnit="millimeter"/>', "millimetres"),
        ('<Metric linearUnit="centimeter"/>', "centimetres"),
        ('<Metric linearUnit="kilometer"/>', "kilometres"),
        ('<Imperial linearUnit="inch"/>', "inches"),
    ],
)
def test_each_linear_unit_of_the_schema_is_named_and_kept(units, said):
    notes = []
    rows = read_control_points(
        _xml(['<CgPoint name="P">1000 2000 30.5</CgPoint>'] + THREE[1:], units), notes=notes
    )
    assert rows[0].xyz == (2000.0, 1000.0, 30.5)
    assert len(notes) == 1 and notes[0].startswith(f"the LandXML file's coordinates are in {said}: kept")


def test_metres_are_kept_as_written_and_a_file_without_units_is_said_to_be_read_as_metres():
    notes = []
    assert _points(read_control_points(_xml(THREE), notes=notes)) == THREE_XYZ
    assert notes == []
    text = _xml(THREE).replace('  <Units><Metric linearUnit="meter"/></Units>\n', "")
    assert _points(read_control_points(text, notes=notes)) == THREE_XYZ
    assert notes == ["the LandXML file names no linear unit (no <Units>): its coordinates are read as metres"]


def test_miles_and_an_imperial_unit_without_its_foot_are_refused():
    _fails(_xml(THREE, '<Imperial linearUnit="mile"/>'), "line 3", "'mile'", "USSurveyFoot")
    _fails(_xml(THREE, "<Imperial/>"), "line 3", "no linear unit")


@pytest.mark.parametrize(
    "namespace",
    [
        "http://www.landxml.org/schema/LandXML-1.0",
        "http://www.landxml.org/schema/LandXML-1.1",
        "http://www.landxml.org/schema/LandXML-1.2",
        None,
    ],
)
def test_the_namespaces_of_1_0_1_1_and_1_2_and_none(namespace):
    assert _points(read_control_points(_xml(THREE, namespace=namespace))) == THREE_XYZ


def test_a_prefixed_namespace_and_another_vendors_elements():
    text = (
        '<lx:LandXML xmlns:lx="http://www.landxml.org/schema/LandXML-1.1" xmlns:v="urn:vendor">\n'
        '<lx:Units><lx:Metric linearUnit="meter"/></lx:Units>\n'
        "<lx:CgPoints>\n"
        + "\n".join(p.replace("CgPoint", "lx:CgPoint") for p in THREE)
        + '\n<v:CgPoints><v:CgPoint name="X">1 2 3</v:CgPoint></v:CgPoints>\n'
        "</lx:CgPoints>\n</lx:LandXML>\n"
    )
    # The vendor's elements of the same names are not LandXML's: left out.
    assert _points(read_control_points(text)) == THREE_XYZ


def test_nested_groups_at_any_depth():
    deep = "<CgPoints>" * 50 + THREE[2] + "</CgPoints>" * 50
    assert _points(read_control_points(_xml([*THREE[:2], deep]))) == THREE_XYZ


def test_references_follow_chains_and_a_missing_one_or_a_loop_is_refused_by_name():
    chain = [*THREE, '<CgPoint name="D" pntRef="E"/>', '<CgPoint name="E" pntRef="A"/>']
    rows = read_control_points(_xml(chain))
    assert _points(rows)[3:] == [("D", THREE_XYZ[0][1]), ("E", THREE_XYZ[0][1])]
    _fails(
        _xml([*THREE, '<CgPoint name="D" pntRef="Z"/>']), "line 8", "'D' refers to 'Z' (pntRef)", "no CgPoint"
    )
    _fails(_xml([*THREE, '<CgPoint pntRef="Z"/>']), "line 8", "refers to 'Z'")
    loop = [*THREE, '<CgPoint name="D" pntRef="E"/>', '<CgPoint name="E" pntRef="D"/>']
    _fails(_xml(loop), "'D' refers to", "a loop of references")


def test_a_name_at_two_places_is_refused_and_at_the_same_place_listed_once():
    again = [*THREE, '<CgPoint name="A">5402011.5120 512301.254 412.752</CgPoint>']
    assert _points(read_control_points(_xml(again))) == THREE_XYZ
    moved = [*THREE, '<CgPoint name="A">5402011.6 512301.254 412.752</CgPoint>']
    _fails(_xml(moved), "line 8", "'A' is given two positions (lines 5 and 8)")


def test_every_bad_point_is_named_in_one_message():
    bad = [
        '<CgPoint name="A">5402011,512 512301.254 412.752</CgPoint>',
        '<CgPoint name="B">1 2 3 4</CgPoint>',
        '<CgPoint name="C"/>',
        "<CgPoint>1 2 3</CgPoint>",
        '<CgPoint name="D" latitude="47.1" longitude="8.5"/>',
        '<CgPoint name="F">1 2 1e13</CgPoint>',
    ]
    message = _fails(_xml([*THREE, *bad]), "nothing was imported", "6 lines have problems")
    for words in (
        "line 8: the point 'A': northing '5402011,512' has a decimal comma",
        "line 9: the point 'B' has 4 values",
        "line 10: the point 'C' has no coordinates",
        "line 11: a CgPoint without a name or oID",
        "line 12: the point 'D' has no coordinates (only latitude and longitude, degrees)",
        "line 13: the point 'F': elevation 1e13 is beyond 1e+12",
    ):
        assert words in message, message


def test_only_2d_points_or_no_points_are_refused():
    _fails(_xml(['<CgPoint name="A">1 2</CgPoint>', '<CgPoint name="B">3 4</CgPoint>']), "'A' and 'B' are 2D")
    _fails(_xml([]), "no COGO points")


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("<LandXML>\n<CgPoints>\n<CgPoint name='A'>1 2 3</CgPoints>\n</LandXML>\n", 3, "mismatched tag"),
        ("<LandXML>\n<CgPoints>\n<CgPoint name='A>1 2 3</CgPoint>\n", 3, "not well-formed"),
        ("<LandXML>\n<Units>\n</LandXML>\n<x/>", 3, "mismatched tag"),
        ("<LandXML/>\n<LandXML/>\n", 2, "junk after document element"),
        ("<LandXML>\n&nbsp;\n</LandXML>", 2, "undefined entity"),
        ("<LandXML>\n<CgPoints>\n", 3, "no element found"),
    ],
)
def test_malformed_xml_is_one_error_with_its_line(text, line, reason):
    _fails(text, "could not read the LandXML file (nothing was imported)", f"line {line}:", reason)


def test_a_document_type_is_refused_before_its_entities_expand():
    laughs = (
        '<?xml version="1.0"?>\n<!DOCTYPE LandXML [\n<!ENTITY a "aaaaaaaaaa">\n'
        + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">\n' for i in range(9))
        + "]>\n<LandXML><CgPoints><CgPoint name='&j;'>1 2 3</CgPoint></CgPoints></LandXML>\n"
    )
    _fails(laughs, "line 2 declares a document type (<!DOCTYPE LandXML>)", "remove the declaration")
    external = '<!DOCTYPE LandXML SYSTEM "file:///etc/passwd">\n<LandXML/>'
    _fails(external, "line 1 declares a document type")


def test_a_file_over_the_size_limit_is_refused_before_parsing(tmp_path):
    text = _xml(THREE)
    big = text.replace("<CgPoints>", "<CgPoints>" + " " * MAX_SURVEY_BYTES)
    _fails(big, "larger than 8 MiB")
    path = tmp_path / "big.xml"
    path.write_text(big, encoding="utf-8")
    with pytest.raises(ResectionError, match="larger than 8 MiB"):
        read_file(path)


@pytest.mark.parametrize(
    "system",
    [
        '<CoordinateSystem epsgCode="4326"/>',
        '<CoordinateSystem name="NAD83" epsgCode="4269"/>',
        '<CoordinateSystem ogcWktCode=\'GEOGCS["WGS 84",DATUM["WGS_1984"]]\'/>',
    ],
)
def test_a_geographic_coordinate_system_is_refused(system):
    text = _xml(THREE).replace("  <CgPoints>", f"  {system}\n  <CgPoints>")
    _fails(text, "line 4: its coordinate system is", "degrees", "projected")


def test_a_projected_or_geocentric_coordinate_system_is_read():
    for system in ('<CoordinateSystem epsgCode="32632"/>', '<CoordinateSystem epsgCode="4978"/>'):
        text = _xml(THREE).replace("  <CgPoints>", f"  {system}\n  <CgPoints>")
        assert _points(read_control_points(text)) == THREE_XYZ


def test_longitude_and_latitude_in_the_points_are_refused_as_degrees():
    # Northing easting: latitude, longitude (Zurich), heights in metres, three points and one.
    points = [
        '<CgPoint name="A">47.376912 8.541721 408.2</CgPoint>',
        '<CgPoint name="B">47.377051 8.541911 409.9</CgPoint>',
        '<CgPoint name="C">47.377102 8.541634 411.0</CgPoint>',
    ]
    _fails(_xml(points), "longitude and latitude in degrees", "projected")
    _fails(_xml(points[:1]), "(8.541721, 47.376912) are written to 6 decimals", "degrees")


def test_an_encoding_named_by_the_declaration_and_utf16():
    text = _xml(['<CgPoint name="Höhe 1">5402011.512 512301.254 412.752</CgPoint>', *THREE[1:]])
    latin = text.replace('encoding="UTF-8"', 'encoding="ISO-8859-1"').encode("latin-1")
    assert read_control_points(latin)[0].name == "Höhe 1"
    assert read_control_points(text.encode("utf-16"))[0].name == "Höhe 1"
    assert read_control_points(("\ufeff" + text).encode("utf-8"))[0].name == "Höhe 1"
    _fails(text.encode("latin-1"), "not UTF-8")  # declared UTF-8 but is not
    _fails(text.replace("UTF-8", "x-unknown-42").encode(), "'x-unknown-42'", "save it as UTF-8")


def test_other_xml_is_refused_as_not_landxml():
    _fails('<?xml version="1.0"?>\n<kml xmlns="http://www.opengis.net/kml/2.2"/>', "root element is <kml>")
    _fails('<LandXML xmlns="urn:other"/>', "<LandXML> of the namespace 'urn:other'")


def test_told_from_a_table_by_its_content_and_north_first_does_not_apply():
    notes = []
    assert _points(read_control_points(_xml(THREE), north_first=True, notes=notes)) == THREE_XYZ
    assert notes == ["North First does not apply to a LandXML file: it lists northing, easting, elevation"]
    # A table is still a table, and a table's name is never taken for XML.
    assert survey_files.read_control_points("A 1 2 3\nB 4 5 6\nC 7 8 10\n")[0].xyz == (1.0, 2.0, 3.0)
    assert not survey_files.landxml.looks_like_landxml("name,x,y,z\n<A>,1,2,3\n")
    assert survey_files.landxml.looks_like_landxml(b"\xef\xbb\xbf  \n<?xml version='1.0'?><LandXML/>")
    assert survey_files.landxml.looks_like_landxml(_xml(THREE).encode("utf-16-le"))


def test_a_vendors_element_inside_a_point_is_left_out():
    point = '<CgPoint name="A">5402011.512 512301.254 412.752<v:x xmlns:v="urn:v">9 9 9</v:x></CgPoint>'
    assert _points(read_control_points(_xml([point, *THREE[1:]]))) == THREE_XYZ


def test_utf16_without_byte_order_mark_and_with_leading_blanks_is_told_as_xml():
    text = "\n  " + _xml(THREE).replace('encoding="UTF-8"', 'encoding="UTF-16"').split("\n", 1)[1]
    for encoding in ("utf-16-le", "utf-16-be"):
        assert survey_files.landxml.looks_like_landxml(text.encode(encoding))
        assert _points(read_control_points(text.encode(encoding))) == THREE_XYZ


def test_a_reference_and_a_point_of_one_name_are_one_point_if_at_one_place():
    same = [
        *THREE,
        '<CgPoint name="D" pntRef="A"/>',
        '<CgPoint name="D">5402011.512 512301.254 412.752</CgPoint>',
    ]
    assert _points(read_control_points(_xml(same)))[3:] == [("D", THREE_XYZ[0][1])]
    other = [*THREE, '<CgPoint name="D" pntRef="A"/>', '<CgPoint name="D">1 2 3</CgPoint>']
    _fails(_xml(other), "line 9", "'D' is given two positions (lines 8 and 9)")
