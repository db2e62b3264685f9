# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey files: control points, image points and OpenDroneMap's gcp_list.txt, read whole or not at all."""

import struct

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from core import ResectionError
from core.formats.point_tables import degrees_like
from core.formats.survey_files import (
    ControlPointRow,
    ImagePointRow,
    odm_control_points,
    odm_image_points,
    read_control_points,
    read_image_points,
    read_odm_gcp,
    write_image_points,
)


def _fails(reader, text, *words):
    with pytest.raises(ResectionError) as info:
        reader(text)
    msg = str(info.value)
    for w in words:
        assert w in msg, msg
    assert "Traceback" not in msg
    return msg


def _points(rows):
    return [(r.name, r.xyz, r.sigma) for r in rows]


EXPECTED = [("P1", (1.5, 2.0, 3.25), None), ("P2", (-4.0, 5e-3, 600.0), 0.01)]


# ---------------------------------------------------------------------------------------------------
# Control points: format variants


@pytest.mark.parametrize(
    "text",
    [
        "P1,1.5,2,3.25\nP2,-4,5e-3,600,0.01\n",
        "P1;1.5;2;3.25\nP2;-4;5e-3;600;0.01\n",
        "P1\t1.5\t2\t3.25\nP2\t-4\t5e-3\t600\t0.01\n",
        "P1 1.5 2 3.25\nP2   -4   5e-3  600 0.01\n",
        "  P1\t 1.5  2\t3.25  \nP2 \t-4 5e-3 600 0.01\n",  # blanks and tabs mixed
        "P1, 1.5, 2, 3.25\nP2, -4, 5e-3, 600, 0.01\n",  # blanks after the commas
        "name,X,Y,Z,sigma\nP1,1.5,2,3.25,\nP2,-4,5e-3,600,0.01\n",
        "Name;Easting;Northing;Height;Accuracy\nP1;1.5;2;3.25;\nP2;-4;5e-3;600;0.01\n",
        "ID\tEAST\tNORTH\tELEV\tsd\nP1\t1.5\t2\t3.25\nP2\t-4\t5e-3\t600\t0.01\n",
        "point x y z std\nP1 1.5 2 3.25\nP2 -4 5e-3 600 0.01\n",
        "X (m),Y (m),Z [m],name,sigma\n1.5,2,3.25,P1,\n-4,5e-3,600,P2,0.01\n",
        "sigma;z;name;y;x\n;3.25;P1;2;1.5\n0.01;600;P2;5e-3;-4\n",
        "h n e id accuracy\n3.25 2 1.5 P1\n600 5e-3 -4 P2 0.01\n",
        '"P1",1.5,2,3.25\n"P2","-4","5e-3","600","0.01"\n',  # quoted fields, numbers too
    ],
)
def test_every_separator_with_and_without_header(text):
    assert _points(read_control_points(text)) == EXPECTED


def test_line_numbers_count_comments_and_blank_lines():
    text = (
        "# survey of 2024-05-01\n\nname,x,y,z,sigma\n  # a comment\nP1,1.5,2,3.25\n\n\nP2,-4,5e-3,600,0.01\n"
    )
    rows = read_control_points(text)
    assert _points(rows) == EXPECTED
    assert [r.line for r in rows] == [5, 8]


@pytest.mark.parametrize("prefix", ["", "\ufeff"])
@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"])
def test_crlf_line_ends_and_byte_order_mark(prefix, newline):
    text = prefix + newline.join(["name;X;Y;Z;sigma", "P1;1.5;2;3.25", "P2;-4;5e-3;600;0.01", ""])
    rows = read_control_points(text)
    assert _points(rows) == EXPECTED
    assert rows[0].name == "P1"  # no BOM in the header or the first name
    assert [r.line for r in rows] == [2, 3]


def test_bytes_are_decoded_as_utf8_with_or_without_bom():
    text = "name,x,y,z\nHöhe 1,1,2,3\n"
    for data in (text.encode("utf-8"), text.encode("utf-8-sig")):
        assert read_control_points(data)[0].name == "Höhe 1"
    _fails(read_control_points, b"P1,1,2,3\n\xff\xfe\n", "not UTF-8")


def test_bom_before_a_headerless_file():
    assert read_control_points("\ufeffP1 1 2 3\r\n")[0].name == "P1"


@pytest.mark.parametrize(
    "text, name",
    [
        ('"Wall, FL",1,2,3\n', "Wall, FL"),
        ('"Wall; FL";1;2;3\n', "Wall; FL"),
        ('"Wall\tFL"\t1\t2\t3\n', "Wall\tFL"),
        ('"Wall FL base" 1 2 3\n', "Wall FL base"),
        ('"the ""old"" mark",1,2,3\n', 'the "old" mark'),
        ("Wall FL base,1,2,3\n", "Wall FL base"),  # blanks need no quotes with a separator
        ("Wall FL base;1;2;3\n", "Wall FL base"),
        ("Wall FL base\t1\t2\t3\n", "Wall FL base"),
        ('name,x,y,z\n"a,b",1,2,3\n', "a,b"),
    ],
)
def test_quoted_names_may_hold_the_separator(text, name):
    rows = read_control_points(text)
    assert [r.name for r in rows] == [name]
    assert rows[0].xyz == (1.0, 2.0, 3.0)


def test_optional_sigma_per_line_without_header():
    rows = read_control_points("A 0 0 0\nB 1 0 0 0.02\nC 0 1 0 0\n")
    assert [r.sigma for r in rows] == [None, 0.02, 0.0]
    assert all(isinstance(r, ControlPointRow) for r in rows)


# ---------------------------------------------------------------------------------------------------
# Control points: exact float64


@pytest.mark.parametrize("text", ["3634795.016123456", "430823.492", "-0.000000123456789", "6378137.0001"])
def test_coordinates_parse_to_the_exact_float64(text):
    row = read_control_points(f"P,{text},{text},{text}\n")[0]
    assert row.xyz == (float(text),) * 3
    assert row.xyz_text == (text,) * 3


def test_large_coordinates_keep_more_than_float32():
    row = read_control_points("name;E;N;H\nA;430823.492;3634795.016123456;1200.123\n")[0]
    assert row.xyz == (430823.492, 3634795.016123456, 1200.123)
    as_float32 = struct.unpack("f", struct.pack("f", row.xyz[1]))[0]
    assert as_float32 != row.xyz[1]  # the value would not survive float32
    assert repr(row.xyz[1]) == "3634795.016123456"


# ---------------------------------------------------------------------------------------------------
# Control points: errors


@pytest.mark.parametrize(
    "text, line, bad, good",
    [
        ("name;X;Y;Z\nP1;430823,492;3634795.016;12.0\n", 2, "430823,492", "430823.492"),
        ("P1;430823.492;3634795,016;12.0\n", 1, "3634795,016", "3634795.016"),
        ("P1\t1\t2\t1,5\n", 1, "1,5", "1.5"),
        ("P1 1,5 2 3\n", 1, "1,5", "1.5"),
        ("P1 430823,492 3634795,016 1200,5\n", 1, "430823,492", "430823.492"),
        ("# header\n\nP1;1;2;3\nP2;4;5;6;0,01\n", 4, "0,01", "0.01"),
    ],
)
def test_decimal_commas_are_refused_with_the_line_number(text, line, bad, good):
    msg = _fails(read_control_points, text, f"line {line}", "decimal comma", "decimal point", bad, good)
    assert "nothing was imported" in msg


def test_thousands_separators_are_refused():
    _fails(read_control_points, "P1;1.234,5;2;3\n", "line 1", "1234.5")
    _fails(read_control_points, "P1;430,823.492;2;3\n", "line 1", "thousands", "430823.492")


def test_every_bad_line_is_reported_together():
    text = "\n".join(
        [
            "name;X;Y;Z;sigma",  # 1
            "A;1;2;3",  # 2
            "B;1,5;2;3",  # 3 decimal comma
            "C;1;2",  # 4 missing Z
            "D;1;two;3",  # 5 not a number
            "E;1;2;nan",  # 6 non-finite
            "F;1;2;3;-0.5",  # 7 negative sigma
            "A;7;8;9",  # 8 duplicate of line 2
            'G;"1;2;3',  # 9 unclosed quote
            "H;1;2;3;4;5",  # 10 too many values
            "I;1;2;1e999",  # 11 too large
            ";1;2;3",  # 12 empty name
            "J;1;2;inf",  # 13 non-finite
        ]
    )
    msg = _fails(read_control_points, text, "11 lines have problems", "nothing was imported")
    for line in range(3, 13):  # the first ten
        assert f"line {line}:" in msg, msg
    assert msg.endswith("and 1 more line")
    assert "line 2:" not in msg
    assert "lines 2 and 8" in msg
    assert "'two' is not a number" in msg
    assert "negative" in msg
    assert "Z missing" in msg
    assert "not closed" in msg
    assert "the name is empty" in msg
    assert "nothing was imported" in msg


def test_several_problems_on_one_line_are_listed_on_that_line():
    msg = _fails(read_control_points, "P1;1,5;nan;x\n", "line 1:")
    assert "X '1,5'" in msg and "Y is 'nan'" in msg and "Z 'x'" in msg


def test_long_lists_are_cut_after_ten_lines():
    text = "".join(f"P{i};{i},5;0;0\n" for i in range(1, 26))
    msg = _fails(read_control_points, text, "25 lines have problems", "and 15 more lines")
    assert "line 10:" in msg and "line 11:" not in msg


def test_duplicate_names_name_both_lines():
    _fails(
        read_control_points, "A 0 0 0\nB 1 0 0\n\nA 0 1 0\n", "'A' is used twice", "lines 1 and 4", "unique"
    )


@pytest.mark.parametrize("text", ["", "\n\n  \n", "# only\n# comments\n", "\ufeff", "\r\n"])
def test_an_empty_file_is_refused(text):
    _fails(read_control_points, text, "empty", "name, X, Y, Z")


def test_a_header_without_points_is_refused():
    _fails(read_control_points, "name,x,y,z\n", "header (line 1) but no points")


def test_header_problems():
    _fails(read_control_points, "name,x,y,colour\nA,1,2,3\n", "line 1", "unknown column 'colour'")
    _fails(read_control_points, "name,x,x,z\nA,1,2,3\n", "line 1", "same column twice")
    _fails(read_control_points, "name,x,y\nA,1,2\n", "line 1", "no column for Z")
    # Image points refuse a column they do not know; control points leave it out (test_survey_accuracies).
    _fails(read_image_points, "name,u,v,w\nA,1,2,3\n", "unknown column 'w'")


# A surveyor's export: point, two horizontal coordinates, elevation and a point code (PNEZD or PENZD).
UTM_PENZD = "1,400123.456,5000123.456,101.2,CP1\n2,400180.5,5000150.0,102.0,iron pin\n"
UTM_PNEZD = "1,5000123.456,400123.456,101.2,CP1\n2,5000150.0,400180.5,102.0,iron pin\n"
UTM_ENZ = [("1", (400123.456, 5000123.456, 101.2), None), ("2", (400180.5, 5000150.0, 102.0), None)]


@pytest.mark.parametrize(
    "text",
    [
        UTM_PENZD,
        UTM_PENZD.replace(",", " ").replace("iron pin", "iron pin found"),
        "Point,Easting,Northing,Elevation,Description\n" + UTM_PENZD,
        "P,E,N,Z,D\n" + UTM_PENZD,
        "PtID;Northing;Easting;RL;Code;Remarks\n1;5000123.456;400123.456;101.2;CP;\n"
        "2;5000150.0;400180.5;102.0;IP;set 2019\n",
    ],
)
def test_a_point_code_or_remark_column_is_left_out(text):
    assert _points(read_control_points(text)) == UTM_ENZ


def test_north_first_reads_northings_before_eastings():
    assert _points(read_control_points(UTM_PNEZD, north_first=True)) == UTM_ENZ
    assert _points(read_control_points(UTM_PNEZD.replace(",", "\t"), north_first=True)) == UTM_ENZ
    # A bare X is the northing in the geodetic convention (Hochwert); named columns keep their names.
    geodetic = "Punkt;X;Y;Z\n1;5000123.456;400123.456;101.2\n2;5000150.0;400180.5;102.0\n"
    assert _points(read_control_points(geodetic, north_first=True)) == UTM_ENZ
    named = "Point,Northing,Easting,Elevation\n1,5000123.456,400123.456,101.2\n2,5000150.0,400180.5,102.0\n"
    assert _points(read_control_points(named, north_first=True)) == UTM_ENZ
    assert _points(read_control_points(named)) == UTM_ENZ


def test_northings_read_as_eastings_are_noted():
    notes = []
    rows = read_control_points(UTM_PNEZD, notes=notes)
    assert rows[0].xyz == (5000123.456, 400123.456, 101.2)  # read as asked: name, E, N, Z
    assert len(notes) == 1 and "look like UTM northings" in notes[0] and "North First on" in notes[0]
    notes = []
    read_control_points(UTM_PENZD, north_first=True, notes=notes)
    assert len(notes) == 1 and "North First off" in notes[0]
    for text, north_first in ((UTM_PENZD, False), (UTM_PNEZD, True), ("A 1 2 3\nB 4 5 6\n", False)):
        notes = []
        read_control_points(text, north_first=north_first, notes=notes)
        assert notes == []


def test_a_fifth_value_with_a_unit_is_a_bad_sigma_not_a_code():
    _fails(read_control_points, "A,1,2,3,0.02m\n", "line 1", "sigma '0.02m' is not a number")
    _fails(read_control_points, "A 1 2 3 5 mm\n", "line 1", "6 values")
    assert _points(read_control_points("A,1,2,3,0.02\n")) == [("A", (1.0, 2.0, 3.0), 0.02)]


def test_lines_longer_or_shorter_than_the_header():
    msg = _fails(read_control_points, "name,x,y,z\nA,1,2,3,4\nB,1,2\n", "line 2", "header (line 1) has 4")
    assert "line 3: Z missing" in msg


def test_too_many_values_without_header_hint_at_quotes():
    _fails(read_control_points, "Wall FL base 1 2 3\n", "line 1", "6 values", "in quotes")


def test_first_line_that_is_neither_a_point_nor_a_header():
    _fails(read_control_points, "P1,a,b,c\nP2,1,2,3\n", "line 1", "X 'a' is not a number")


def test_an_empty_sigma_is_no_sigma_and_zero_is_allowed():
    rows = read_control_points("name,x,y,z,sigma\nA,1,2,3,\nB,4,5,6,0\n")
    assert [r.sigma for r in rows] == [None, 0.0]


# ---------------------------------------------------------------------------------------------------
# Image points


def test_image_points_with_world_coordinates():
    rows = read_image_points("name,X,Y,Z,u,v\nWall FL base,-4.0,-3.0,0.0,320.596,468.772\n")
    assert rows == [ImagePointRow("Wall FL base", (-4.0, -3.0, 0.0), (320.596, 468.772), 2)]
    assert rows[0].uv_text == ("320.596", "468.772")


@pytest.mark.parametrize(
    "text",
    [
        "A 10.5 20.25\nB 1 2\n",
        "A;10.5;20.25\nB;1;2\n",
        "name,u,v\nA,10.5,20.25\nB,1,2\n",
        "v\tu\tpoint\n20.25\t10.5\tA\n2\t1\tB\n",
    ],
)
def test_image_points_without_world_coordinates(text):
    rows = read_image_points(text)
    assert [(r.name, r.xyz, r.uv) for r in rows] == [("A", None, (10.5, 20.25)), ("B", None, (1.0, 2.0))]


def test_image_points_header_in_another_order():
    rows = read_image_points("u;v;Z;Y;X;name\n10;20;3;2;1;A\n")
    assert (rows[0].name, rows[0].xyz, rows[0].uv) == ("A", (1.0, 2.0, 3.0), (10.0, 20.0))


def test_the_first_point_decides_the_layout():
    msg = _fails(read_image_points, "A 1 2 3 10 20\nB 10 20\nC 1 2 3 4\n", "line 2", "line 3", "expected 6")
    assert "line 1" not in msg


def test_image_point_errors():
    _fails(read_image_points, "A 1 2 3 4\n", "line 1", "5 values", "name, u, v")
    _fails(read_image_points, "name,x,y,z,u,v\nA,1,,3,4,5\n", "line 2", "Y is empty")
    _fails(read_image_points, "name,x,u,v\nA,1,4,5\n", "line 1", "X but not Y and Z")
    _fails(read_image_points, "name,x,y,z\nA,1,2,3\n", "no column for u and v")
    _fails(read_image_points, "A;10,5;20\n", "line 1", "u '10,5'", "decimal point (10.5)")
    _fails(read_image_points, "A 1 2\nA 3 4\n", "lines 1 and 2")
    _fails(read_image_points, "", "empty")


def test_write_image_points_round_trips_exactly():
    rows = [
        ImagePointRow("P1", (430823.492, 3634795.016123456, 1200.5), (0.1 + 0.2, 1 / 3), 0),
        ImagePointRow('Wall, "FL"', (-4.0, -3.0, 0.0), (1e-300, 5e11), 0),
        ImagePointRow(" padded ", None, (10.0, 20.0), 0),
        ImagePointRow("#7", (1.0, 2.0, 3.0), (-0.0, 7.0), 0),
    ]
    text = write_image_points(rows)
    assert text.splitlines()[0] == "name,X,Y,Z,u,v"
    assert (
        text.splitlines()[1]
        == "P1,430823.492,3634795.016123456,1200.5,0.30000000000000004,0.3333333333333333"
    )
    back = read_image_points(text)
    assert [(r.name, r.xyz, r.uv) for r in back] == [(r.name, r.xyz, r.uv) for r in rows]


def test_write_image_points_refuses_rows_it_could_not_read_back():
    for row in (
        ImagePointRow("", None, (1.0, 2.0), 0),
        ImagePointRow("a\nb", None, (1.0, 2.0), 0),
        ImagePointRow("a", None, (float("nan"), 2.0), 0),
        ImagePointRow("a", (1.0, 2.0), (1.0, 2.0), 0),
        ImagePointRow("a", None, (1.0, 5e300), 0),  # beyond 1e12: the import refuses it
    ):
        with pytest.raises(ResectionError, match="row 1"):
            write_image_points([row])
    with pytest.raises(ResectionError, match="used twice"):
        write_image_points([ImagePointRow("a", None, (1.0, 2.0), 0)] * 2)


def test_the_example_csv_reads():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "house_points.csv"
    rows = read_image_points(path.read_text())
    assert len(rows) >= 4 and all(r.xyz is not None for r in rows)


# ---------------------------------------------------------------------------------------------------
# OpenDroneMap gcp_list.txt

ODM = """EPSG:32617
430823.492 3634795.016 100.25 1200.5 800.75 DJI_0001.JPG gcp1
430823.492 3634795.016 100.25 300 400 DJI_0002.JPG gcp1
430900.0 3634700.0 90.0 5 6 DJI_0001.JPG gcp2 extra columns 1 2
430950.5 3634750.5 95.5 7 8 DJI_0002.JPG
430950.5 3634750.5 95.5 9 10 DJI_0003.JPG
"""


def test_odm_epsg_with_six_and_seven_columns():
    gcps = read_odm_gcp(ODM)
    assert gcps.crs == "EPSG:32617"
    # The file's pixels count from the centre of the top-left pixel (OpenSfM's reading), ours from its
    # corner: half a pixel more.
    assert [(p.name, p.image, p.uv, p.line) for p in gcps.points] == [
        ("gcp1", "DJI_0001.JPG", (1201.0, 801.25), 2),
        ("gcp1", "DJI_0002.JPG", (300.5, 400.5), 3),
        ("gcp2", "DJI_0001.JPG", (5.5, 6.5), 4),
        ("gcp_430950.5_3634750.5", "DJI_0002.JPG", (7.5, 8.5), 5),
        ("gcp_430950.5_3634750.5", "DJI_0003.JPG", (9.5, 10.5), 6),
    ]
    assert gcps.points[0].xyz == (430823.492, 3634795.016, 100.25)
    assert [p.generated_name for p in gcps.points] == [False, False, False, True, True]


def test_odm_images_share_control_points():
    gcps = read_odm_gcp(ODM)
    assert odm_control_points(gcps) == {
        "gcp1": (430823.492, 3634795.016, 100.25),
        "gcp2": (430900.0, 3634700.0, 90.0),
        "gcp_430950.5_3634750.5": (430950.5, 3634750.5, 95.5),
    }
    rows = odm_image_points(gcps, "DJI_0002.JPG")
    assert [(r.name, r.xyz, r.uv, r.line) for r in rows] == [
        ("gcp1", (430823.492, 3634795.016, 100.25), (300.5, 400.5), 3),
        ("gcp_430950.5_3634750.5", (430950.5, 3634750.5, 95.5), (7.5, 8.5), 5),
    ]


@pytest.mark.parametrize(
    "crs",
    ["+proj=utm +zone=17 +datum=WGS84 +units=m +no_defs", "WGS84 UTM 17N", "EPSG:25832"],
)
def test_odm_coordinate_system_lines(crs):
    gcps = read_odm_gcp(f"\ufeff{crs}\r\n1 2 3 4 5 a.jpg\r\n")
    assert gcps.crs == crs
    assert gcps.points[0].name == "gcp_1_2"


def test_odm_tabs_and_names_with_blanks():
    gcps = read_odm_gcp("EPSG:32617\n1.5\t2\t3\t4\t5\tmy photo 1.jpg\tcorner A\n1.5\t2\t3\t6\t7\tb.jpg\n")
    assert [(p.name, p.image) for p in gcps.points] == [("corner A", "my photo 1.jpg"), ("corner A", "b.jpg")]


def test_odm_unnamed_points_that_differ_only_in_height():
    gcps = read_odm_gcp("EPSG:32617\n1 2 3 4 5 a.jpg\n1 2 9 6 7 a.jpg\n1 2 3 8 9 b.jpg\n")
    assert [p.name for p in gcps.points] == ["gcp_1_2_3", "gcp_1_2_9", "gcp_1_2_3"]
    assert len(odm_control_points(gcps)) == 2


def test_odm_image_names_match_exactly_then_by_base_name():
    gcps = read_odm_gcp("EPSG:32617\n1 2 3 4 5 images/a.JPG\n1 2 3 6 7 a.jpg\n4 5 6 8 9 b.jpg\n")
    assert [r.uv for r in odm_image_points(gcps, "a.jpg")] == [(6.5, 7.5)]
    assert [r.uv for r in odm_image_points(gcps, "images/a.JPG")] == [(4.5, 5.5)]
    assert [r.uv for r in odm_image_points(gcps, "/home/me/photos/a.JPG")] == [(4.5, 5.5)]
    assert [r.uv for r in odm_image_points(gcps, "C:\\photos\\b.jpg")] == [(8.5, 9.5)]
    _fails(lambda g: odm_image_points(g, "A.JPG"), gcps, "no points for the image 'A.JPG'", "'b.jpg'")
    two = read_odm_gcp("EPSG:32617\n1 2 3 4 5 x/a.jpg\n1 2 3 6 7 y/a.jpg\n")
    _fails(lambda g: odm_image_points(g, "a.jpg"), two, "'x/a.jpg' and 'y/a.jpg'", "as written")


def test_odm_one_name_with_two_positions_is_refused():
    gcps = read_odm_gcp("EPSG:32617\n1 2 3 4 5 a.jpg g\n1 2 3.5 6 7 b.jpg g\n")
    _fails(odm_control_points, gcps, "line 3", "'g'", "line 2", "3.5")


def test_odm_errors_are_collected():
    text = (
        "EPSG:32617\n1 2 3 4 a.jpg\n1,5 2 3 4 5 a.jpg\n1 2 nan 4 5 a.jpg\n1 2 3 4 5 a.jpg\n1 2 3 6 7 a.jpg\n"
    )
    msg = _fails(read_odm_gcp, text, "4 lines have problems", "nothing was imported")
    assert "line 2: 5 values, image_name missing" in msg
    assert "line 3: geo_x '1,5' has a decimal comma" in msg
    assert "line 4: geo_z is 'nan'" in msg
    assert "line 6: the image 'a.jpg' has the GCP 'gcp_1_2' twice (lines 5 and 6)" in msg


def test_odm_header_problems():
    _fails(read_odm_gcp, "", "empty", "EPSG:32617")
    _fails(read_odm_gcp, "EPSG:32617\n\n", "no GCP lines")
    _fails(read_odm_gcp, "1 2 3 4 5 a.jpg\n", "line 1", "coordinate system")


# ---------------------------------------------------------------------------------------------------
# Properties

NAMES = st.text(
    st.characters(blacklist_characters="\r\n", blacklist_categories=("Cs",)), min_size=1, max_size=12
)
# Up to 1e12, the largest coordinate the readers (and the solve) take.
FLOATS = st.floats(min_value=-1e12, max_value=1e12)
SIGMAS = st.none() | st.floats(min_value=0.0, allow_infinity=False)
HEADER = {"name": "Name", "x": "Easting", "y": "north", "z": "H", "sigma": "STD"}


def _quote(name):
    return '"' + name.replace('"', '""') + '"'


@settings(max_examples=200, deadline=None)
@given(
    rows=st.lists(st.tuples(NAMES.filter(str.strip), FLOATS, FLOATS, FLOATS, SIGMAS), min_size=1, max_size=8),
    sep=st.sampled_from([",", ";", "\t", " ", "   ", " \t "]),
    header=st.none() | st.permutations(["name", "x", "y", "z", "sigma"]),
    newline=st.sampled_from(["\n", "\r\n"]),
    bom=st.booleans(),
)
def test_written_control_points_read_back_equal(rows, sep, header, newline, bom):
    unique = list({r[0]: r for r in rows}.values())
    assume(degrees_like([r[1:4] for r in unique]) is None)  # refused as degrees: tested below
    lines = []
    if header is not None:
        lines.append(sep.join(HEADER[k] for k in header))
    for name, x, y, z, sigma in unique:
        values = {"name": _quote(name), "x": repr(x), "y": repr(y), "z": repr(z)}
        values["sigma"] = '""' if sigma is None else repr(sigma)
        order = header or (["name", "x", "y", "z"] + ([] if sigma is None else ["sigma"]))
        lines.append(sep.join(values[k] for k in order))
    text = ("\ufeff" if bom else "") + newline.join(lines) + newline
    back = read_control_points(text)
    assert [(r.name, r.xyz, r.sigma) for r in back] == [(n, (x, y, z), s) for n, x, y, z, s in unique]


@settings(max_examples=200, deadline=None)
@given(
    rows=st.lists(
        st.tuples(
            NAMES.filter(str.strip), st.none() | st.tuples(FLOATS, FLOATS, FLOATS), st.tuples(FLOATS, FLOATS)
        ),
        min_size=1,
        max_size=8,
        unique_by=lambda r: r[0],
    )
)
def test_written_image_points_read_back_equal(rows):
    assume(degrees_like([xyz for _, xyz, _ in rows if xyz is not None]) is None)
    text = write_image_points([ImagePointRow(n, xyz, uv, 0) for n, xyz, uv in rows])
    back = read_image_points(text)
    assert [(r.name, r.xyz, r.uv) for r in back] == rows
    assert [r.line for r in back] == list(range(2, len(rows) + 2))


GARBAGE_CHARS = '0123456789.,;\t "#-+eEnaNIfx\r\n\ufeff/\\ab_'
GARBAGE = st.lists(st.text(GARBAGE_CHARS, max_size=40) | st.text(max_size=20), max_size=8).map("\n".join)


def _only_resection_errors(function, text):
    try:
        return function(text)
    except ResectionError as exc:
        assert str(exc)
        return None


@settings(max_examples=400, deadline=None)
@given(text=GARBAGE)
def test_garbage_raises_nothing_but_resection_error(text):
    for reader in (read_control_points, read_image_points):
        rows = _only_resection_errors(reader, text)
        if rows is not None:
            assert all(r.name.strip() for r in rows)
    gcps = _only_resection_errors(read_odm_gcp, text)
    if gcps is not None:
        _only_resection_errors(odm_control_points, gcps)
        for image in {p.image for p in gcps.points}:
            assert odm_image_points(gcps, image)


@settings(max_examples=100, deadline=None)
@given(data=st.binary(max_size=60))
def test_random_bytes_raise_nothing_but_resection_error(data):
    for reader in (read_control_points, read_image_points, read_odm_gcp):
        _only_resection_errors(reader, data)


@settings(max_examples=200, deadline=None)
@given(
    good=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 999)), min_size=1, max_size=5),
    bad_at=st.integers(0, 4),
)
def test_a_decimal_comma_anywhere_names_its_line(good, bad_at):
    lines = [f"P{i};{a}.{b};1;2" for i, (a, b) in enumerate(good)]
    bad_at = min(bad_at, len(lines) - 1)
    a, b = good[bad_at]
    lines[bad_at] = f"P{bad_at};{a},{b};1;2"
    _fails(read_control_points, "\n".join(lines), f"line {bad_at + 1}: X '{a},{b}'", "decimal point")


# Civil 3D, Carlson and TBC write numeric point codes (101, 7) as often as text ones: without a
# header a column of whole numbers after Z is read as codes, with a note (a sigma of 101 m would
# weigh the point down to nothing without a word; sigmas are written with a decimal point).
@pytest.mark.parametrize(
    "text, shown",
    [
        ("1,400123.456,5000123.456,101.2,101\n2,400180.5,5000150.0,102.0,205\n", "101, 205"),
        ("1 400123.456 5000123.456 101.2 7\n2 400180.5 5000150.0 102.0 7\n", "(7)"),
        ("1;400123.456;5000123.456;101.2;12\n2;400180.5;5000150.0;102.0;0\n", "12, 0"),
    ],
)
def test_whole_numbers_after_z_without_header_are_point_codes_with_a_note(text, shown):
    notes = []
    assert _points(read_control_points(text, notes=notes)) == UTM_ENZ
    assert len(notes) == 1 and shown in notes[0] and "point codes, not as sigmas" in notes[0]
    assert "header line (name,X,Y,Z,sigma)" in notes[0]


def test_sigmas_with_a_decimal_point_or_a_header_are_sigmas():
    notes = []
    text = "A 1 2 3 5.0\nB 1 2 4 0\nC 1 2 5 5e-3\nD 1 2 6 1\n"
    assert [r.sigma for r in read_control_points(text, notes=notes)] == [5.0, 0.0, 0.005, 1.0]
    assert [r.sigma for r in read_control_points("A 1 2 3 1e+16\n", notes=notes)] == [1e16]  # repr()
    assert [r.sigma for r in read_control_points("A 1 2 3 0\nB 1 2 4 0\n", notes=notes)] == [0.0, 0.0]
    assert [r.sigma for r in read_control_points("name,x,y,z,sigma\nA,1,2,3,5\n", notes=notes)] == [5.0]
    assert notes == []
    coded = "Point,Easting,Northing,Elevation,Code\n1,400123.456,5000123.456,101.2,101\n"
    assert _points(read_control_points(coded, notes=notes)) == [UTM_ENZ[0]] and notes == []


def test_whole_numbers_in_a_comma_file_of_whole_coordinates_stay_ambiguous():
    _fails(read_control_points, "B,12,5,20,30\n", "line 1", "decimal comma")


def test_in_a_file_of_point_codes_a_numeric_code_is_a_code_too():
    # Line 2's "101" and line 3's "0.5" sit in the code column of this file, not a sigma column.
    text = (
        "1,400123.456,5000123.456,101.2,CP\n2,400180.5,5000150.0,102.0,101\n"
        "3,400190.5,5000160.0,103.0,0.5\n4,400200.5,5000170.0,104.0,12 old nail\n"
        "5,400210.5,5000180.0,105.0\n"
    )
    rows = read_control_points(text)
    assert [r.sigma for r in rows] == [None] * 5
    assert [r.xyz[2] for r in rows] == [101.2, 102.0, 103.0, 104.0, 105.0]
    rows = read_control_points(text.replace(",", " "))
    assert [r.sigma for r in rows] == [None] * 5


def test_height_column_names_of_gnss_exports():
    for name in ("Orthometric Height", "Ellipsoidal Height (m)"):
        text = f"Point Id,Easting,Northing,{name},Code\n1,400123.456,5000123.456,101.2,GCP\n"
        assert _points(read_control_points(text)) == [UTM_ENZ[0]]
