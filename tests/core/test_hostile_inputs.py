# SPDX-License-Identifier: GPL-3.0-or-later
"""Input files and JSON as other tools and hostile users make them: the right values or one message.

Each case was found by fuzzing the readers (survey tables, gcp_list.txt, COLMAP text models, fSpy
projects, the block and lines contracts) and failed before its fix: a traceback (ValueError,
TypeError, LinAlgError), an infinite camera, a file refused that other tools read, or degrees taken as
metres without a word. Expected values are literals of the hand-written inputs.
"""

import copy
import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core import Problem, ResectionError, adjust_json, solve, solve_json
from core.formats import colmap_text, fspy_file, fspy_input
from core.formats.survey_files import read_control_points, read_image_points, read_odm_gcp
from synth import block_scenes, scenes
from tests.core.test_lines_fspy import assert_same
from tests.core.test_vanishing import STATE, fspy_oracle

ROOT = Path(__file__).resolve().parents[2]
FSPY = ROOT / "tests" / "data" / "fspy" / "defaults.fspy"  # fSpy's own default project (README there)


def _refused(call, *words):
    with pytest.raises(ResectionError) as info:
        call()
    message = str(info.value)
    for word in words:
        assert word in message, message
    assert "Traceback" not in message and len(message) < 700, message
    return message


def _points(rows):
    return [(r.name, r.xyz) for r in rows]


# ---------------------------------------------------------------------------------------------------
# Survey tables as spreadsheets write them


def test_excel_unicode_text_utf16_reads():
    # Excel's "Unicode Text" and Notepad's "Unicode": UTF-16 with a byte-order mark, tab-separated.
    for encoding in ("utf-16", "utf-16-be"):
        text = "Name\tX\tY\tZ\r\nP1\t1.5\t2\t3.25\r\nHöhe 2\t-4\t0.005\t600\r\n"
        data = text.encode(encoding)
        if encoding == "utf-16-be":
            data = b"\xfe\xff" + data
        assert _points(read_control_points(data)) == [
            ("P1", (1.5, 2.0, 3.25)),
            ("Höhe 2", (-4.0, 0.005, 600.0)),
        ]


def test_excels_sep_line_names_the_separator():
    rows = read_control_points("sep=;\r\nName;X;Y;Z\r\nP1;1.5;2;3\r\nP2;4;5;6\r\n")
    assert _points(rows) == [("P1", (1.5, 2.0, 3.0)), ("P2", (4.0, 5.0, 6.0))]
    assert [r.line for r in rows] == [3, 4]
    # With its comma a comma-separated file of integers is no longer guessed at.
    assert _points(read_image_points("sep=,\nA,10,20\nB,11,21\n")) == [("A", None), ("B", None)]
    _refused(lambda: read_control_points("sep=|\nA|1|2|3\n"), "separator '|'", "line 1")


def test_a_windows_1252_file_names_its_line_and_the_fix():
    data = "name;x;y;z\nA;1;2;3\nHöhe;4;5;6\n".encode("cp1252")
    _refused(lambda: read_control_points(data), "not UTF-8", "line 3", "save it as UTF-8")


@pytest.mark.parametrize(
    "header",
    ["nom;est;nord;altitude", "nombre;este;norte;cota", "naam;oost;noord;hoogte", "Nr;Ost;Nord;Höhe"],
)
def test_headers_in_other_languages(header):
    rows = read_control_points(header + "\nP1;1.5;2;3\n")
    assert _points(rows) == [("P1", (1.5, 2.0, 3.0))]


@pytest.mark.parametrize("header", ["name,lat,lon,alt", "Point;Latitude;Longitude;Height", "id lng lat h"])
def test_a_latitude_longitude_header_is_refused_as_degrees(header):
    sep = ";" if ";" in header else ("," if "," in header else " ")
    text = header + "\n" + sep.join(["A", "47.3769", "8.5417", "408"]) + "\n"
    _refused(lambda: read_control_points(text), "line 1", "degrees, not metres", "projected")


LATLON = (
    "A 47.376912 8.541721 408.2\nB 47.377051 8.541911 409.9\nC 47.377102 8.541634 411.0\n"
    "D 47.376877 8.541502 407.5\n"
)


def test_latitude_and_longitude_read_as_metres_are_refused():
    _refused(lambda: read_control_points(LATLON), "longitude and latitude in degrees", "projected")
    _refused(lambda: read_control_points(LATLON.replace(" ", ",")), "degrees")
    six = "".join(f"{line} {100 + i} {200 + i}\n" for i, line in enumerate(LATLON.splitlines()))
    _refused(lambda: read_image_points(six), "degrees")


@pytest.mark.parametrize(
    "text",
    [
        "A 430823.49 3634795.01 1200.5\nB 430830.2 3634801.7 1201\nC 430815 3634790 1199.2\n",  # UTM
        "A 0 0 0\nB 5.2 0 0\nC 5.2 3.1 2.6\nD 0 3.1 2.6\n",  # a room, metres
        "A 0.01 0.02 0\nB 0.03 0.01 0.4\nC 0.05 0.04 0.9\n",  # a thin pole near the origin
        "A 12.31 4.52 0\nB 12.52 4.55 0\nC 12.40 4.71 0\n",  # a flat object off the origin
    ],
)
def test_metric_surveys_are_not_taken_for_degrees(text):
    assert len(read_control_points(text)) == len(text.splitlines())


def test_coordinates_beyond_1e12_are_refused_by_line():
    _refused(lambda: read_control_points("A 1 2 3\nB 1e13 2 3\n"), "line 2", "X 1e13 is beyond 1e+12")
    _refused(lambda: read_image_points("A 10 -5e300\n"), "line 1", "v -5e300")


def test_a_gcp_file_with_a_huge_epsg_code_gives_one_short_message():
    # Before: ValueError from int() (Python refuses more than 4300 digits).
    message = _refused(
        lambda: read_odm_gcp("EPSG:" + "9" * 5000 + "\n1 2 3 4 5 a.jpg\n"), "not a coordinate system"
    )
    assert "9" * 100 not in message


def test_a_gcp_file_in_utm_with_degrees_in_it_is_refused():
    text = (
        "EPSG:32632\n8.541721 47.376912 408.2 100 200 a.jpg A\n8.541911 47.377051 409.9 300 210 a.jpg B\n"
        "8.541634 47.377102 411.0 200 400 a.jpg C\n"
    )
    _refused(lambda: read_odm_gcp(text), "'EPSG:32632'", "longitude and latitude in degrees")
    utm = text.replace("8.54", "4308").replace("47.37", "363479")
    assert len(read_odm_gcp(utm).points) == 3


# ---------------------------------------------------------------------------------------------------
# COLMAP text models as other tools write them

CAMERAS = "# Camera list\n1 SIMPLE_RADIAL 640 480 500 320 240 -0.02\n"
IMAGES = (
    "# Image list\n"
    "1 1 0 0 0 0 0 5 1 left.jpg\n"
    "300 200 1 340 210 2 10 10 -1\n"
    "7 1 0 0 0 -1 0 5 1 right.jpg\n"
    "220 200 1 260 210 2\n"
)
POINTS = "# 3D points\n1 0 0 0 128 128 128 0.1 1 0 7 0\n2 0.2 0.02 0 128 128 128 0.1 1 1 7 1\n"


def _model(tmp_path, cameras=CAMERAS, images=IMAGES, points=POINTS, encoding="utf-8"):
    for name, text in (("cameras.txt", cameras), ("images.txt", images), ("points3D.txt", points)):
        (tmp_path / name).write_bytes(text.encode(encoding))
    return tmp_path


def _check_hand_model(block, colmap):
    assert block["lenses"] == [
        {
            "name": "camera 1",
            "focal_length": 500.0,
            "principal_point": [320.0, 240.0],
            "distortion": {"k1": -0.02, "k2": 0.0, "k3": 0.0},
        }
    ]
    assert [p["name"] for p in block["photos"]] == ["left.jpg", "right.jpg"]
    assert block["photos"][0]["points"] == [
        {"name": "P1", "image": [300.0, 200.0]},
        {"name": "P2", "image": [340.0, 210.0]},
    ]
    # Image 7 at t = (-1, 0, 5) with the identity rotation: its centre is -R^T t = (1, 0, -5).
    assert colmap["photos"]["right.jpg"]["position"] == [1.0, 0.0, -5.0]
    assert colmap["points"] == {"P1": [0.0, 0.0, 0.0], "P2": [0.2, 0.02, 0.0]}


def test_a_hand_written_model_reads(tmp_path):
    _check_hand_model(*colmap_text.read(_model(tmp_path)))


def test_a_byte_order_mark_crlf_and_indented_comments_are_read_as_colmap_reads_them(tmp_path):
    # Before: the mark made line 1 a camera "\ufeff#" of model "Camera"; "  # ..." was an image.
    def windows(text):
        return "\ufeff" + text.replace("# ", "   # ").replace("\n", "\r\n")

    folder = _model(tmp_path, windows(CAMERAS), windows(IMAGES), windows(POINTS))
    _check_hand_model(*colmap_text.read(folder))


def test_a_track_index_that_is_not_an_ascii_number_is_named(tmp_path):
    # Before: "²".isdigit() is True and int("²") raised ValueError.
    folder = _model(tmp_path, points=POINTS.replace("1 0 7 0\n", "1 ² 7 0\n", 1))
    _refused(lambda: colmap_text.read(folder), "points3D.txt line 2", "observation ²")


@pytest.mark.parametrize(
    "file, old, new, words",
    [
        ("images", "0 0 5 1 left", "0 0 1e300 1 left", ["images.txt line 2", "1e300 is beyond 1e+12"]),
        ("images", "300 200 1", "3e15 200 1", ["images.txt line 3", "3e15"]),
        ("points", "2 0.2 0.02 0", "2 0.2 1e200 0", ["points3D.txt line 3", "1e200"]),
        ("cameras", "500 320", "1e300 320", ["cameras.txt line 2", "1e300"]),
        ("cameras", "-0.02", "-250", ["cameras.txt line 2", "distortion beyond any lens"]),
    ],
)
def test_values_no_model_holds_are_refused(tmp_path, file, old, new, words):
    # Before: read, and a camera placed at 1e300 (infinite in Blender's single precision).
    texts = {"cameras": CAMERAS, "images": IMAGES, "points": POINTS}
    texts[file] = texts[file].replace(old, new, 1)
    folder = _model(tmp_path, **texts)
    _refused(lambda: colmap_text.read(folder), *words)


@pytest.mark.parametrize("file", ["cameras.txt", "images.txt", "points3D.txt"])
def test_a_model_file_beyond_the_size_limit_is_refused_with_the_limit(tmp_path, monkeypatch, file):
    # Before: read whole, whatever its size (a runaway file filled the memory). The limit is lowered to
    # 1 MiB here to keep the test small; the file is a valid model padded with comment lines.
    monkeypatch.setattr(colmap_text, "MAX_MODEL_BYTES", 1 << 20)
    folder = _model(tmp_path)
    path = folder / file
    text = path.read_bytes()
    path.write_bytes(b"#" * ((1 << 20) - len(text) - 1) + b"\n" + text)
    assert path.stat().st_size == 1 << 20
    _check_hand_model(*colmap_text.read(folder))  # at the limit: read
    path.write_bytes(b"#" + path.read_bytes())
    _refused(lambda: colmap_text.read(folder), file, "larger than 1 MiB", "COLMAP model")


def test_part_of_a_binary_model_names_what_it_lacks(tmp_path):
    for name in ("cameras.bin", "images.bin"):
        (tmp_path / name).write_bytes(b"\0" * 8)
    _refused(lambda: colmap_text.read(tmp_path), "binary model", "points3D.bin missing")
    (tmp_path / "points3D.bin").write_bytes(b"\0" * 8)  # an empty model (no record) reads as one
    block, colmap = colmap_text.read(tmp_path)
    assert block["photos"] == [] and colmap == {"photos": {}, "points": {}, "notes": []}


def test_a_track_that_leaves_out_an_image_seeing_its_point_is_refused(tmp_path):
    # Before: read, right.jpg's pick of point 2 kept though point 2's track knew only left.jpg (the
    # files of two models, or a points3D.txt edited by hand).
    points = POINTS.replace("1 1 7 1\n", "1 1\n")
    _refused(
        lambda: colmap_text.read(_model(tmp_path, points=points)),
        "images.txt",
        "image right.jpg sees the point 2",
        "leaves the image out",
    )


def test_a_missing_points2d_line_names_the_image(tmp_path):
    images = IMAGES.replace("300 200 1 340 210 2 10 10 -1\n", "")
    _refused(lambda: colmap_text.read(_model(tmp_path, images=images)), "images.txt line 3", "image left.jpg")


def test_a_file_ending_without_the_last_images_empty_points2d_line_reads(tmp_path):
    images = IMAGES + "8 1 0 0 0 1 0 5 1 third.jpg"  # no POINTS2D line, no newline
    block, colmap = colmap_text.read(_model(tmp_path, images=images))
    assert colmap["photos"]["third.jpg"]["position"] == [-1.0, 0.0, -5.0]
    assert [p["name"] for p in block["photos"]] == ["left.jpg", "right.jpg"]


def test_a_bad_pixel_among_many_is_named_itself(tmp_path):
    images = IMAGES.replace("340 210 2", "340 2l0 2")
    _refused(lambda: colmap_text.read(_model(tmp_path, images=images)), "images.txt line 3", "'2l0'")


# ---------------------------------------------------------------------------------------------------
# fSpy projects edited by hand or damaged


def _fspy(edit):
    raw = FSPY.read_bytes()
    _, size, _ = struct.unpack_from("<III", raw, 4)
    state, image = json.loads(raw[16 : 16 + size]), raw[16 + size :]
    text = edit(state) if callable(edit) else edit
    body = (json.dumps(state) if text is None else text).encode()
    return b"fspy" + struct.pack("<III", 1, len(body), len(image)) + body + image


@pytest.mark.parametrize("value", [1e308, -1e308, 1e5])
def test_an_origin_thousands_of_images_away_is_refused_by_name(value):
    # Before: fSpy's camera at infinity (1e308 times the width overflows), its origin pixel inf.
    def edit(state):
        state["controlPointsStateBase"]["origin"]["x"] = value

    project = _fspy(edit)
    _refused(
        lambda: fspy_input.convert(fspy_file.read_fspy(project)),
        "controlPointsStateBase.origin",
        "far outside",
    )


def test_an_integer_of_thousands_of_digits_in_the_state_is_damage_not_advice():
    message = _refused(lambda: fspy_file.read_fspy(_fspy('{"a": ' + "9" * 5000 + "}")), "not valid JSON")
    assert "set_int_max_str_digits" not in message


# ---------------------------------------------------------------------------------------------------
# The lines contract: tiny standard deviations


def _fspy_lines():
    return fspy_input.convert(fspy_file.load_fspy(FSPY), keep_default_scale=True).data


@pytest.mark.parametrize("where", ["principal_point", "origin", "reference", "line"])
def test_a_sigma_too_small_to_weigh_says_give_zero(where):
    # Before: 1e-320 gave an infinite weight and numpy's LinAlgError.
    data = _fspy_lines()
    (data["lines"][0] if where == "line" else data["priors"][where])["sigma"] = 1e-320
    _refused(lambda: solve_json(data), "too small to weigh", "give 0")


def test_undefined_correlations_of_a_pixel_principal_point_stay_null():
    # A principal point held by a prior of sigma 1e-90 px: its correlations are undefined (null). Before:
    # TypeError when the v axis of the pixel frame flipped their sign, and infinities in the JSON.
    data = _fspy_lines()
    data["priors"]["principal_point"]["sigma"] = 1e-90
    out = solve_json(data)
    flat = [c for row in out["correlation_all"] for c in row]
    assert None in flat and all(c is None or -1.0 <= c <= 1.0 for c in flat)
    json.dumps(out, allow_nan=False)  # no NaN or infinity anywhere
    assert out["principal_point"] == pytest.approx([993 / 2, 577 / 2], abs=1e-6)  # the image centre


@pytest.mark.parametrize("sigma", [1e-5, 1e-8, 1e-12, 1e-100])
@pytest.mark.parametrize("where", ["origin", "reference", "line"])
def test_an_extreme_sigma_beside_the_others_still_gives_fspys_camera(where, sigma):
    # fSpy's project has as many rows as unknowns (7), so any weights give fSpy's camera. Before: "the
    # focal length is undetermined" (or the position, or the lines on one image line) from the rank
    # test of normal equations whose weights differed by 1e10 and more.
    data = _fspy_lines()
    (data["lines"][0] if where == "line" else data["priors"][where])["sigma"] = sigma
    out = solve_json(data)
    assert_same(out, fspy_oracle(STATE, 993, 577), tol=1e-8)
    assert any("is held" in w and f"{sigma:.3g}" in w for w in out["warnings"]), out["warnings"]


@pytest.mark.parametrize("sigma", [1e-8, 1e-12, 1e-100])
def test_an_extreme_roll_sigma_holds_the_roll_fixed(sigma):
    # A roll prior at the roll of fSpy's camera (atan2(x_cam . up, y_cam . up), up = +Z) agrees with
    # the lines, so the camera stays fSpy's. Before: "the rotation is undetermined", at 1e-12 another
    # camera (focal length 738 px for 649), at 1e-100 a ValueError from the rotation update.
    oracle = fspy_oracle(STATE, 993, 577)
    r = oracle[2]
    data = _fspy_lines()
    data["priors"]["roll"] = {"value": math.degrees(math.atan2(r[2, 0], r[2, 1])), "sigma": sigma}
    out = solve_json(data)
    assert_same(out, oracle, tol=1e-8)
    assert any("roll's sigma" in w and "held fixed" in w for w in out["warnings"]), out["warnings"]


# ---------------------------------------------------------------------------------------------------
# The block contract: magnitudes the single photo already refuses


@pytest.fixture(scope="module")
def block():
    rng = np.random.default_rng(4)
    blk = block_scenes.building(rng, n_photos=3, n_ties=12)
    blk.project()
    return blk.to_json(rng, noise_px=0.3)


def _edited(data, path, value):
    data = copy.deepcopy(data)
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize(
    "path, value, words",
    [
        (["photos", 1, "points", 3, "image", 0], 1e308, ["photo IMG_1, point", "image is too large"]),
        (["photos", 0, "points", 0, "image", 1], -1e20, ["photo IMG_0, point", "too large"]),
        (["photos", 0, "points", 0, "image", 1], -5000.0, ["photo IMG_0: point", "far outside"]),
        (["lenses", 0, "focal_length"], 1e308, ["focal_length is too large"]),
        (["lenses", 0, "focal_length"], 1e-320, ["far too small", "check its units"]),
        (["lenses", 0, "principal_point", 1], 1e308, ["principal_point is too large"]),
        (["control_points", 0, "world", 2], 1e15, ["world is too large", "local origin"]),
        (["photos", 0, "image_size", 0], 1e300, ["image_size is too large"]),
    ],
)
def test_block_magnitudes_are_refused_with_their_field(block, path, value, words):
    # Before: numpy's "SVD did not converge" (LinAlgError) from the relative orientation.
    _refused(lambda: adjust_json(_edited(block, path, value)), *words)


@pytest.mark.parametrize("sigma", [1e-320, 1e300])
def test_a_weighted_control_sigma_beyond_any_survey_is_refused(block, sigma):
    data = _edited(block, ["control_points", 0, "sigma"], sigma)
    _refused(lambda: adjust_json(data), "control point", "sigma", "check its units")


# ---------------------------------------------------------------------------------------------------
# The command line


def test_the_command_line_reads_json_that_powershell_wrote_as_utf16(tmp_path):
    # PowerShell's "> input.json" writes UTF-16 with its byte-order mark. Before: "not UTF-8 text".
    casa = (ROOT / "examples" / "casa_grande.json").read_text()
    path = tmp_path / "input.json"
    path.write_bytes(casa.encode("utf-16"))
    proc = subprocess.run(
        [sys.executable, "-m", "core", "solve", str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert json.loads(proc.stdout) == solve_json(json.loads(casa))


def test_a_tab_separated_table_keeps_names_with_blanks():
    # Blanks (which include tabs) split "Corner 2" too and won the separator vote. Before: "5 values".
    text = "name\tu\tv\nCorner 1\t10.5\t20\nCorner 2\t30\t40.25\n"
    assert [(r.name, r.uv) for r in read_image_points(text)] == [
        ("Corner 1", (10.5, 20.0)),
        ("Corner 2", (30.0, 40.25)),
    ]


@pytest.mark.parametrize("jitter", [0.0, 1e-7])
def test_a_block_photo_with_every_pick_at_one_pixel_is_refused(block, jitter):
    # Before: numpy's "SVD did not converge" from the relative orientation of that photo.
    data = copy.deepcopy(block)
    for k, p in enumerate(data["photos"][1]["points"]):
        p["image"] = [600.0 + jitter * k, 400.0]
    _refused(lambda: adjust_json(data), "photo IMG_1", "image points lie within", "of each other")


@pytest.mark.parametrize("value", [1e13, 1e30, 3.4028234663852886e38])  # the last: float32's largest
def test_a_huge_pixel_is_named_as_a_pick_not_a_survey_far_off(value):
    # A pixel beyond any photo (a script's or a file's float32 infinity): the advice is the pick,
    # never a local origin, which is for world coordinates.
    scene = scenes.KINDS["general"](np.random.default_rng(1), 8)
    photo = scene.photo.copy()
    photo[2, 0] = value
    with pytest.raises(ResectionError) as err:
        solve(Problem(scene.world, photo, scene.principal_distance, image_size=(640, 480)))
    assert "point P3: the image coordinates are too large" in str(err.value)
    assert "no photo is that large" in str(err.value) and "local origin" not in str(err.value)


@pytest.mark.parametrize("reader", [read_control_points, read_image_points])
def test_reading_stops_after_a_thousand_bad_lines(reader):
    # A file of empty fields (8 MiB of them took 30 s to list): the first ten are named, and where
    # reading stopped.
    text = "name,x,y,z,u,v\n" + ",,,,,\n" * 5000
    with pytest.raises(ResectionError) as info:
        reader(text)
    message = str(info.value)
    assert "reading stopped at line 1002, after 1000 lines with problems" in message, message
    assert message.splitlines()[1].startswith("  line 2: ") and "and 990 more lines" in message
