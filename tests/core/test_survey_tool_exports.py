# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey files as other tools write them, where earlier passes did not go: point-number headers
with a number sign (N°, No., Pt#), markers never surveyed in a file without header, UTF-16 without
a byte-order mark, and OpenDroneMap gcp_list.txt lines a user typed or converted by hand."""

import re

import pytest

from core import ResectionError
from core.formats.survey_files import read_control_points, read_image_points, read_odm_gcp

POINTS = [("101", (512301.254, 5402011.512, 231.402)), ("102", (512330.1, 5402030.2, 231.8))]


@pytest.mark.parametrize(
    "header",
    [
        "N°;X;Y;Z",  # French and Spanish exports (Covadis, Mensura, TopoCal)
        "N.º;X;Y;Z",
        "No.;Easting;Northing;Elevation",
        "Nr.;Rechtswert;Hochwert;Höhe",  # German
        "Pt#;E;N;Z",
        "Point #;Easting;Northing;Elevation",
        "ID#;X;Y;Z",
    ],
)
def test_a_point_number_column_with_a_number_sign_names_the_points(header):
    text = header + "\n" + "".join(f"{n};{x!r};{y!r};{z!r}\n" for n, (x, y, z) in POINTS)
    rows = read_control_points(text)
    assert [(r.name, r.xyz) for r in rows] == POINTS


@pytest.mark.parametrize(
    "header",
    [
        "Pt. ID,Easting,Northing,Elev.",
        "Pt. No.,E (m),N (m),H (m)",
        "Point ID,Easting,Northing,Ortho. Height",
        "Pt No,E,N,Ell. Height",  # an ellipsoidal height alone is the Z
        "Nummer,Ost,Nord,Höhe",
        "Punktnummer,Rechtswert,Hochwert,Höhe",
        "Pkt,E,N,H",
        "Número,Este,Norte,Cota",
        "Matricule,X,Y,Z",
    ],
)
def test_abbreviated_and_localised_header_names_of_survey_packages(header):
    text = header + "\n" + "".join(f"{n},{x!r},{y!r},{z!r}\n" for n, (x, y, z) in POINTS)
    assert [(r.name, r.xyz) for r in read_control_points(text)] == POINTS


@pytest.mark.parametrize(
    "header",
    [
        "Point Number,Northing,Easting,Point Elevation,Full Description",  # Civil 3D
        "Point Number,Northing,Easting,Elevation,Raw Description",
        "Name,Grid Northing,Grid Easting,Elevation,Code",  # Trimble Access
        "Name,Local Northing,Local Easting,Local Elevation,Code",
        "Pt#,Northing,Easting,Elevation,Description",  # Carlson
    ],
)
def test_northing_first_headers_of_civil_and_field_software(header):
    text = header + "\n" + "".join(f"{n},{y!r},{x!r},{z!r},CP\n" for n, (x, y, z) in POINTS)
    notes = []
    assert [(r.name, r.xyz) for r in read_control_points(text, notes=notes)] == POINTS
    assert notes == []  # the description is a known column, left out without a note


def test_an_abbreviated_standard_deviation_is_the_sigma_and_the_ellipsoidal_height_left_out():
    text = "Pt. ID,Easting,Northing,Ortho. Height,Ell. Height,Std. Dev.\n" + "".join(
        f"{n},{x!r},{y!r},{z!r},{z + 47.5!r},0.02\n" for n, (x, y, z) in POINTS
    )
    rows = read_control_points(text)
    assert [(r.name, r.xyz, r.sigma) for r in rows] == [(n, xyz, 0.02) for n, xyz in POINTS]


def test_n_alone_stays_the_northing_beside_a_number_sign_name():
    rows = read_control_points("N°,N,E,Z\n101,5402011.512,512301.254,231.402\n")
    assert [(r.name, r.xyz) for r in rows] == [POINTS[0]]
    rows = read_image_points("Pt#,u,v\n101,10.5,20.5\n")
    assert [(r.name, r.uv) for r in rows] == [("101", (10.5, 20.5))]


@pytest.mark.parametrize(
    "blank, accuracies",
    [(",,,", ",0.02,0.05"), (",,,", ",0.01,0.01,0.03"), (", , ,", ",0.02,0.05")],
)
def test_a_marker_without_coordinates_but_with_accuracies_is_left_out_without_header(blank, accuracies):
    # Pix4D's and Metashape's marker lists keep the accuracies of a marker that was never surveyed.
    values = accuracies.count(",")
    given = ",0.02,0.03" if values == 2 else ",0.01,0.02,0.03"
    text = f"A{blank}{accuracies}\n" + "".join(f"{n},{x!r},{y!r},{z!r}{given}\n" for n, (x, y, z) in POINTS)
    notes = []
    rows = read_control_points(text, notes=notes)
    assert [(r.name, r.xyz) for r in rows] == POINTS
    expected = (0.02, 0.02, 0.03) if values == 2 else (0.01, 0.02, 0.03)
    assert [r.sigma_xyz for r in rows] == [expected, expected]
    assert notes == ["'A' has no coordinates (empty X, Y and Z): left out"]


def test_a_line_with_only_some_coordinates_and_accuracies_is_refused_for_the_empty_one():
    text = "A,512301.254,,231.402,0.02,0.05\nB,512330.1,5402030.2,231.8,0.02,0.05\n"
    with pytest.raises(ResectionError, match="line 1: Y is empty: give a number"):
        read_control_points(text)


@pytest.mark.parametrize("encoding", ["utf-16-le", "utf-16-be"])
def test_utf16_without_a_byte_order_mark_reads_as_its_text(encoding):
    text = "Name\tEasting\tNorthing\tHöhe\r\n" + "".join(
        f"{n}\t{x!r}\t{y!r}\t{z!r}\r\n" for n, (x, y, z) in POINTS
    )
    assert read_control_points(text.encode(encoding)) == read_control_points(text)
    odm = "EPSG:32633\n512301.254 5402011.512 231.402 1200.5 800.25 IMG_1.JPG 101\n"
    assert read_odm_gcp(odm.encode(encoding)).points == read_odm_gcp(odm).points


def test_a_zero_byte_is_refused_as_not_text_with_its_line():
    data = b"name,x,y,z\nA,1.5,2.5,3.5\nB,4.5\x00,5.5,6.5\n"
    with pytest.raises(ResectionError) as info:
        read_control_points(data)
    assert str(info.value) == (
        "the control points file is not text: line 3 holds a NUL (zero) byte (a binary file, or "
        "damaged UTF-16 text?): save it as UTF-8 text"
    )


def test_a_gcp_file_of_commas_says_that_odm_splits_at_blanks():
    text = "EPSG:32633\n512301.254,5402011.512,231.402,1200.5,800.25,IMG_1.JPG,101\n"
    with pytest.raises(ResectionError) as info:
        read_odm_gcp(text)
    assert str(info.value).endswith(
        "line 2: 1 value, geo_y, geo_z, im_x, im_y and image_name missing: give "
        "geo_x geo_y geo_z im_x im_y image_name [gcp_name] (separate the values with blanks or tabs, not "
        "commas)"
    )


@pytest.mark.parametrize("column, value", [(0, "1e300"), (2, "-4e15"), (3, "3e200"), (4, "1e13")])
def test_gcp_values_beyond_any_survey_or_photo_are_refused_by_line(column, value):
    fields = ["512301.254", "5402011.512", "231.402", "1200.5", "800.25", "IMG_1.JPG", "101"]
    fields[column] = value
    text = "EPSG:32633\n512330.1 5402030.2 231.8 10 20 IMG_1.JPG 102\n" + " ".join(fields) + "\n"
    label = ("geo_x", "geo_y", "geo_z", "im_x", "im_y")[column]
    with pytest.raises(ResectionError, match=rf"line 3: {label} '{value}' is beyond 1e\+12"):
        read_odm_gcp(text)


def test_a_gcp_file_that_is_not_utf8_is_named_once():
    with pytest.raises(ResectionError) as info:
        read_odm_gcp("EPSG:32633\n512301.2 5402011.5 231.4 1200 800 café.jpg\n".encode("latin-1"))
    assert str(info.value).startswith("the GCP file is not UTF-8 text (line 2,")


@pytest.mark.parametrize("after_z", ["", " 0.02", " 0.02 0.03"])
def test_a_name_with_a_blank_in_a_blank_separated_file_is_not_read_as_x_and_a_sigma(after_z):
    # Before: the point 'Point' at X 1, Y 512301.254, Z 5402011.512, with a sigma of 231.402 m.
    line = "Point 1 512301.254 5402011.512 231.402" + after_z
    with pytest.raises(ResectionError) as info:
        read_control_points(line + "\n")
    message = str(info.value)
    assert message.startswith("could not read the control points (nothing was imported): line 1: read as ")
    assert "X 1 and a standard deviation of 231.402" in message
    assert message.endswith(
        """if its name is 'Point 1', put it in quotes ("Point 1"), or add a header line"""
    )
    rows = read_control_points(f'"Point 1" 512301.254 5402011.512 231.402{after_z}\n')
    assert [(r.name, r.xyz) for r in rows] == [("Point 1", (512301.254, 5402011.512, 231.402))]


@pytest.mark.parametrize(
    "line, sigma",
    [("A 100 200.5 300.5 0.02", 0.02), ("A 100.0 200.5 300.5 20.5", 20.5), ("A,1,200.5,300.5,231.4", 231.4)],
)
def test_a_whole_x_with_a_survey_sigma_or_in_a_comma_file_stays_a_point(line, sigma):
    (row,) = read_control_points(line + "\n")
    assert row.name == "A" and row.sigma == sigma


def test_a_name_with_a_blank_in_a_blank_separated_file_of_point_codes_is_refused():
    text = "101 512301.254 5402011.512 231.402 CP\nPoint 1 512330.1 5402030.2 231.8 CP\n"
    with pytest.raises(ResectionError) as info:
        read_control_points(text)
    assert str(info.value).endswith(
        """line 2: read as name, X, Y, Z and a code, this point has X 1 and the code '231.8 CP': if its """
        """name is 'Point 1', put it in quotes ("Point 1")"""
    )
    rows = read_control_points(text.replace("Point 1", '"Point 1"'))
    assert [(r.name, r.xyz) for r in rows] == [POINTS[0], ("Point 1", (512330.1, 5402030.2, 231.8))]
    # A code that starts with a whole number is a code ("12 inch" pipe).
    rows = read_control_points("101 512301 5402011.512 231.402 12 inch\n102 512330.1 5402030.2 231.8 CP\n")
    assert [r.name for r in rows] == ["101", "102"]


@pytest.mark.parametrize(
    "header, values, sigma, sigma_xyz, note",
    [
        ("Name,X,Y,Z,Sigma (mm)", "5", 0.005, None, "the sigma in mm is converted to m"),
        ("Name,X (m),Y (m),Z (m),Std [cm]", "2", 0.02, None, "the sigma in cm is converted to m"),
        (
            "Name,Easting,Northing,Elevation,H accuracy (mm),V accuracy (mm)",
            "5,9",
            None,
            (0.005, 0.005, 0.009),
            "the horizontal accuracy in mm and the vertical accuracy in mm are converted to m",
        ),
        ("Name,X (ft),Y (ft),Z (ft),Sigma (in)", "6", 0.5, None, "the sigma in in is converted to ft"),
        ("Name,X,Y,Z,Sigma (m)", "0.02", 0.02, None, None),
        (
            "#Label,X/Easting,Y/Northing,Z/Altitude,Accuracy_X/Y_(m),Accuracy_Z_(m)",
            "0.01,0.02",
            None,
            (0.01, 0.01, 0.02),
            None,
        ),
    ],
)
def test_accuracies_in_another_unit_than_the_coordinates_are_converted_with_a_note(
    header, values, sigma, sigma_xyz, note
):
    # Before: a "Sigma (mm)" of 5 was a standard deviation of 5 m.
    text = header + "\n" + "".join(f"{n},{x!r},{y!r},{z!r},{values}\n" for n, (x, y, z) in POINTS)
    notes = []
    rows = read_control_points(text, notes=notes)
    assert [(r.name, r.xyz, r.sigma, r.sigma_xyz) for r in rows] == [
        (n, xyz, sigma, sigma_xyz) for n, xyz in POINTS
    ]
    kept = [n for n in notes if n.startswith("the header gives the coordinates in")]  # ft: tested below
    assert [n for n in notes if n not in kept] == ([f"{note}, the unit of the coordinates"] if note else [])
    assert len(kept) == ("(ft)" in header)


def test_coordinates_without_a_unit_beside_ones_in_feet_are_read_in_feet_with_a_note():
    # A State Plane export: "Easting (ft),Northing (ft),Elevation". Before: no word of the bare one.
    text = "Name,Easting (ft),Northing (ft),Elevation\n" + "".join(
        f"{n},{x!r},{y!r},{z!r}\n" for n, (x, y, z) in POINTS
    )
    notes = []
    assert [(r.name, r.xyz) for r in read_control_points(text, notes=notes)] == POINTS
    assert notes[0] == (
        "the header gives X and Y in ft and Z without a unit: read in ft too; if not, give each column "
        "its unit"
    )
    assert "kept in that unit" in notes[1] and len(notes) == 2


def test_coordinates_in_another_unit_than_metres_are_kept_in_it_with_a_note():
    # Before: a table in feet was read in feet without a word (LandXML and GSI files said so).
    text = "Name,X (US ft),Y (US ft),Z (US ft)\n" + "".join(
        f"{n},{x!r},{y!r},{z!r}\n" for n, (x, y, z) in POINTS
    )
    notes = []
    rows = read_control_points(text, notes=notes)
    assert [(r.name, r.xyz) for r in rows] == POINTS
    assert notes == [
        "the header gives the coordinates in US survey feet (1200/3937 m): kept in that unit (one Blender "
        "unit is one of them), so the camera is found in the survey's own grid and unit"
    ]


@pytest.mark.parametrize(
    "header, words",
    [
        ("Name,X,Y,Z,Sigma (px)", "the header gives the sigma in px, which is no length"),
        ("Name,X,Y,Z,Std [deg]", "the header gives the sigma in deg, which is no length"),
    ],
)
def test_units_that_leave_a_column_in_doubt_are_refused_naming_them(header, words):
    # Before: Z read in feet beside X and Y in metres, a sigma in pixels read as metres, without a word.
    values = ",0.5" if "Sigma" in header or "Std" in header else ""
    text = header + "\n" + "".join(f"{n},{x!r},{y!r},{z!r}{values}\n" for n, (x, y, z) in POINTS)
    with pytest.raises(ResectionError, match=re.escape(words)):
        read_control_points(text, notes=[])


def test_coordinates_in_two_units_are_refused():
    text = "Name,Easting (US ft),Northing (US ft),Elevation (m)\n101,1680781.5,17723129.0,231.402\n"
    with pytest.raises(ResectionError) as info:
        read_control_points(text)
    assert str(info.value) == (
        "could not read the control points (nothing was imported): line 1: the header gives X in US ft, "
        "Y in US ft, Z in m: give X, Y and Z in one unit"
    )


def test_an_image_point_line_of_one_value_says_one_value():
    with pytest.raises(
        ResectionError, match="line 1: 1 value, expected 3 \\(name, u and v\\) like the first"
    ):
        read_image_points("A\nB,1,2\n")
