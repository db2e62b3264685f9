# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey files as classes of input: decimal commas, ODM coordinate systems, formula names, any bytes."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import ResectionError
from core.formats import survey_files, text_table
from core.formats.survey_files import (
    ImagePointRow,
    read_control_points,
    read_image_points,
    read_odm_gcp,
    write_image_points,
)

integers = st.integers(-99999, 99999).map(str)
fractions = st.integers(0, 99999).map(str)


@settings(max_examples=200)
@given(
    st.lists(integers, min_size=3, max_size=3),
    st.integers(0, 2),
    fractions,
    st.sampled_from(["", "\n", "\r\n"]),
)
def test_one_decimal_comma_in_a_comma_file_is_refused(numbers, where, fraction, end):
    """name, X, Y, Z with one decimal comma is five integers: ambiguous, refused (never read)."""
    parts = list(numbers)
    parts[where] = f"{parts[where]},{fraction}"
    line = ",".join(["B", *parts])
    with pytest.raises(ResectionError, match="line 1: .*(ambiguous|decimal comma)"):
        read_control_points(line + end)
    # ... also among good lines, and whatever the line number.
    good = "A,1.5,2.5,3.5\nC,4.0,5.0,6.0\n"
    with pytest.raises(ResectionError, match="line 3: .*(ambiguous|decimal comma)"):
        read_control_points(good + line + end)


@settings(max_examples=100)
@given(st.lists(integers, min_size=3, max_size=3), st.lists(fractions, min_size=2, max_size=3))
def test_several_decimal_commas_in_a_comma_file_are_refused(numbers, extra):
    parts = [f"{n},{f}" for n, f in zip(numbers, extra)] + numbers[len(extra) :]
    with pytest.raises(ResectionError, match="decimal comma"):
        read_control_points(",".join(["B", *parts]) + "\n")


@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=4, max_size=4))
def test_five_values_with_decimal_points_are_name_xyz_sigma(values):
    x, y, z, sigma = (repr(float(v)) for v in values)
    sigma = repr(abs(float(sigma)))
    (row,) = read_control_points(f"B,{x},{y},{z},{sigma}\n")
    assert row.xyz == (float(x), float(y), float(z)) and row.sigma == float(sigma)


def test_integer_sigma_files_say_how_to_be_read():
    """Five integers are read with a header that names the columns."""
    with pytest.raises(ResectionError, match="add a header"):
        read_control_points("B,12,5,20,30\n")
    (row,) = read_control_points("name,X,Y,Z,sigma\nB,12,5,20,30\n")
    assert row.xyz == (12.0, 5.0, 20.0) and row.sigma == 30.0
    # Semicolons cannot be decimal commas here; a whole number after Z without a header is a point
    # code as often as a sigma: read as a code, and the note says how to have it read as a sigma.
    notes = []
    (row,) = read_control_points("B;12;5;20;30\n", notes=notes)
    assert row.xyz == (12.0, 5.0, 20.0) and row.sigma is None
    assert len(notes) == 1 and "read as point codes" in notes[0] and "name,X,Y,Z,sigma" in notes[0]


@pytest.mark.parametrize(
    "crs",
    [
        "EPSG:4326",
        "epsg:4326",
        "EPSG: 4258",
        "EPSG:4269",
        "EPSG:4979",
        "+proj=longlat +datum=WGS84 +no_defs",
        "+proj=latlong +ellps=GRS80",
        "+proj=lonlat",
        "WGS84",
        "WGS 84",
        "WGS84 lat lon",
        "WGS84 latitude longitude",
        "lat/lon",
        "geographic degrees",
        "OGC:CRS84",
    ],
)
def test_geographic_coordinate_systems_are_refused(crs):
    with pytest.raises(ResectionError, match="geographic .* degrees.*projected coordinates in metres"):
        read_odm_gcp(f"{crs}\n-80.1 25.7 3 4 5 a.jpg\n")


@pytest.mark.parametrize(
    "crs",
    [
        "EPSG:32617",
        "EPSG:25832",
        "EPSG:2056",
        "EPSG:4978",  # geocentric X, Y, Z in metres
        "+proj=utm +zone=17 +datum=WGS84 +units=m +no_defs",
        "+proj=tmerc +lat_0=0 +lon_0=9 +k=0.9996 +x_0=500000 +units=m",
        "WGS84 UTM 17N",
        "WGS84 UTM 33S",
    ],
)
def test_projected_coordinate_systems_are_read(crs):
    gcps = read_odm_gcp(f"{crs}\n430000.5 3634000.5 3 4 5 a.jpg\n")
    assert gcps.crs == crs and gcps.points[0].xyz == (430000.5, 3634000.5, 3.0)


@pytest.mark.parametrize("crs", ["UTM", "ETRS89", "my local grid", "EPSG"])
def test_unknown_coordinate_system_lines_are_refused(crs):
    with pytest.raises(ResectionError, match="EPSG:<code>.*PROJ string.*WGS84 UTM"):
        read_odm_gcp(f"{crs}\n1 2 3 4 5 a.jpg\n")


names = st.text(min_size=1, max_size=12).filter(lambda s: s.strip() and "\n" not in s and "\r" not in s)
formula_names = st.tuples(
    st.sampled_from(["", " ", "'", "''", "\x0c", " '"]), st.sampled_from(list("=+-@\t'")), st.text(max_size=8)
).map("".join)


@settings(max_examples=300)
@given(st.lists(st.one_of(names, formula_names), min_size=1, max_size=6, unique=True))
def test_pair_csv_round_trip_is_exact_and_formula_safe(row_names):
    rows = [ImagePointRow(n, (1.0 * i, 2.5, -3.0), (10.25, 20.5), 0) for i, n in enumerate(row_names)]
    ok = all(n.strip() and "\n" not in n and "\r" not in n for n in row_names)
    try:
        text = write_image_points(rows)
    except ResectionError:
        assert not ok
        return
    assert ok
    for line in text.split("\n")[1:-1]:
        # No cell starts as a formula: the name field (quoted or not), after blanks, starts with
        # none of = + - @ tab.
        first = (line[1:] if line.startswith('"') else line).lstrip()
        assert first[:1] not in set("=+-@\t\r"), line
    back = read_image_points(text)
    assert [r.name for r in back] == row_names
    assert [r.xyz for r in back] == [r.xyz for r in rows]


@pytest.mark.parametrize("name", ['=HYPERLINK("http://x")', "+1", "-2", "@SUM(A1)", "\tX", "'=A", "''", "'"])
def test_formula_names_are_escaped_and_restored(name):
    text = write_image_points([ImagePointRow(name, None, (1.0, 2.0), 0)])
    assert "'" in text.splitlines()[1] or name.startswith("'")
    assert read_image_points(text)[0].name == name


READERS = [read_control_points, read_image_points, read_odm_gcp]


@settings(max_examples=300)
@given(st.sampled_from(READERS), st.one_of(st.binary(max_size=300), st.text(max_size=300)))
def test_any_bytes_or_text_give_a_result_or_one_error(reader, data):
    _result_or_error(reader, data)


def _result_or_error(reader, data):
    try:
        result = reader(data)
    except ResectionError as exc:
        assert str(exc)
        return
    points = result.points if hasattr(result, "points") else result
    for row in points:
        values = [*(row.xyz or ()), *getattr(row, "uv", ())]
        assert all(math.isfinite(v) for v in values)


table_lines = st.lists(
    st.lists(
        st.one_of(
            st.sampled_from(["A", "name", "X", "u", '"q, r"', "", " "]), integers, st.floats().map(repr)
        ),
        max_size=7,
    ).flatmap(lambda f: st.sampled_from([",", ";", "\t", " "]).map(lambda sep: sep.join(f))),
    max_size=6,
).map("\n".join)


@settings(max_examples=300)
@given(st.sampled_from(READERS), table_lines)
def test_table_like_text_gives_a_result_or_one_error(reader, text):
    _result_or_error(reader, text)


@pytest.mark.parametrize("reader", READERS)
def test_a_file_above_the_size_limit_is_refused_before_parsing(reader):
    line = "P,430000.125,3634000.25,400.5\n"
    text = line * (survey_files.MAX_SURVEY_BYTES // len(line) + 1)
    assert len(text) > survey_files.MAX_SURVEY_BYTES
    for data in (text, text.encode()):
        with pytest.raises(ResectionError, match="larger than 8 MiB, the limit for one import"):
            reader(data)


def test_read_file_reads_at_most_the_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(text_table, "MAX_SURVEY_BYTES", 100)  # where the limit is read
    path = tmp_path / "points.csv"
    path.write_text("A,1,2,3\n" * 12)  # 96 bytes: read whole
    assert survey_files.read_file(path) == path.read_bytes()
    path.write_text("A,1,2,3\n" * 13)
    with pytest.raises(ResectionError, match=f"{path} is larger than"):
        survey_files.read_file(path)
    with pytest.raises(ResectionError, match="cannot read"):
        survey_files.read_file(tmp_path / "missing.csv")
    with pytest.raises(ResectionError, match="cannot read"):
        survey_files.read_file(tmp_path)


def test_the_largest_accepted_file_is_read():
    """Just under the limit (about 130,000 points) is read, every point exactly."""
    lines = [f"P{i},{430000.0 + i / 8!r},{3634000.0 - i / 4!r},{400.5 + i % 7}" for i in range(130_000)]
    text = "\n".join(lines) + "\n"
    assert len(text) <= survey_files.MAX_SURVEY_BYTES
    rows = read_control_points(text)
    assert len(rows) == 130_000 and rows[-1].xyz == (
        430000.0 + 129_999 / 8,
        3634000.0 - 129_999 / 4,
        400.5 + 129_999 % 7,
    )
