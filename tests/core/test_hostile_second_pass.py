# SPDX-License-Identifier: GPL-3.0-or-later
"""A second adversarial pass over the JSON contracts and the file readers: the right values or one
message. Each case failed before its fix: a traceback (IndexError, LinAlgError, OverflowError,
TypeError, UnicodeError, ValueError), an infinity in the output, a hang, or a wrong reading without a
word. Expected values are literals of the hand-written inputs or the same solve given otherwise.
"""

import copy
import json

import numpy as np
import pytest

from core import adjust_json, solve_json
from core.formats import colmap_text, fspy_file, fspy_input
from core.formats.survey_files import read_control_points, read_odm_gcp
from synth import block_scenes, line_scenes, scenes
from tests.core.test_hostile_inputs import FSPY, ROOT, _refused


def _points_input(seed=3, n=8, noise=0.5):
    """A pixel photo of a general scene, as the contract takes it."""
    rng = np.random.default_rng(seed)
    s = scenes.KINDS["general"](rng, n)
    photo = s.noisy(rng, noise) / s.pixel_size
    return {
        "image_units": "px",
        "image_size": [640.0, 480.0],
        "focal_length": s.principal_distance / s.pixel_size,
        "points": [
            {"name": f"P{i}", "world": w.tolist(), "image": [320.0 + u, 240.0 - v]}
            for i, (w, (u, v)) in enumerate(zip(s.world, photo))
        ],
    }


def _block():
    """The building block (synth), 6 photos, 40 tie points, 8 control points, as the contract takes it."""
    rng = np.random.default_rng(5)
    return block_scenes.building(rng, n_photos=6, n_ties=40, n_control=8).to_json()


def _room_lines():
    cam = line_scenes.room_camera()
    return line_scenes.lines_input(cam, line_scenes.segments(cam, line_scenes.room_edges())), cam


def _colmap_with(folder, name, column, edit):
    """The COLMAP text model of tests/data in `folder`, with field `column` of the first data line of
    file `name` replaced by edit(that field); returns the new field."""
    src = ROOT / "tests" / "data" / "colmap_binary" / "text"
    for file in ("cameras.txt", "images.txt", "points3D.txt"):
        (folder / file).write_text((src / file).read_text())
    lines = (src / name).read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    fields = lines[k].split()
    fields[column] = edit(fields[column])
    lines[k] = " ".join(fields)
    (folder / name).write_text("\n".join(lines) + "\n")
    return fields[column]


def _finite(value):
    json.dumps(value, allow_nan=False)  # raises on NaN or an infinity anywhere


# ---------------------------------------------------------------------------------------------------
# The single photo's contract


def test_a_disabled_line_of_a_photo_without_points_is_left_out():
    # Before: IndexError (the RMS of the lines took the enabled ones' mask for every line's).
    data, _ = _room_lines()
    off = copy.deepcopy(data)
    off["lines"][0]["enabled"] = False
    without = copy.deepcopy(data)
    del without["lines"][0]
    out, ref = solve_json(off), solve_json(without)
    _finite(out)
    assert out["position"] == pytest.approx(ref["position"], abs=1e-9)
    assert out["rms"] == pytest.approx(ref["rms"], rel=1e-9)


def test_a_point_weighted_far_above_the_others_is_held_and_the_solve_converges():
    # Weight 1 beside six of 1e-20. Before: numpy's LinAlgError from the blunder test's cofactors.
    data = _points_input()
    for k, p in enumerate(data["points"]):
        p["weight"] = 1.0 if k == 0 else 1e-20
    out = solve_json(data)
    _finite(out)
    assert out["converged"]
    held = [w for w in out["warnings"] if w.startswith("point P0's weight 1 is over 10000 times the median")]
    assert len(held) == 1 and "(1e-20)" in held[0] and "it is held at 1e-16" in held[0], out["warnings"]
    # The six light ones are the median: none of them is held.
    assert sum("'s weight" in w for w in out["warnings"]) == 1
    # Held means solved as if given at the bound: the same camera, bit for bit.
    at_bound = copy.deepcopy(data)
    at_bound["points"][0]["weight"] = 1e-16
    assert solve_json(at_bound)["position"] == out["position"]


@pytest.mark.parametrize("weight", [1e-301, 5e-324])
def test_a_weight_too_small_for_float64_is_refused(weight):
    # Before: LinAlgError (the normal equations of subnormal weights are zero).
    data = _points_input()
    for p in data["points"]:
        p["weight"] = weight
    _refused(lambda: solve_json(data), "the weight must be a positive number from 1e-300 up to 1e+12")
    blk = _block()
    blk["photos"][0]["points"][0]["weight"] = weight
    _refused(lambda: adjust_json(blk), "weight must be a positive number from 1e-300 up to 1e+12")


def test_the_smallest_weights_taken_give_the_same_block_as_weights_of_one():
    # Every weight 1e-300 (from 1e-306 down: OverflowError holding the weights, now refused above).
    blk = _block()
    tiny = copy.deepcopy(blk)
    for photo in tiny["photos"]:
        for p in photo["points"]:
            p["weight"] = 1e-300
    out, ref = adjust_json(tiny), adjust_json(blk)
    _finite(out)
    for a, b in zip(out["photos"], ref["photos"]):
        assert a["position"] == pytest.approx(b["position"], abs=1e-6)


def test_a_focal_length_prior_beyond_any_camera_is_refused():
    # Before: "SVD did not converge" in the block's relative orientation (1e200 mm).
    blk = _block()
    blk["photos"][0]["priors"] = {"focal_length": {"value": 1e200}}
    _refused(lambda: adjust_json(blk), "priors.focal_length: value must be positive and at most 1e+12")
    data, _ = _room_lines()
    data["priors"]["focal_length"] = {"value": 1e13, "sigma": 1.0}
    _refused(lambda: solve_json(data), "priors.focal_length: value must be positive and at most 1e+12")


@pytest.mark.parametrize("where", ["reference", "height"])
def test_lines_at_the_edge_of_double_precision_give_one_message_not_an_infinity(where):
    # Before: infinite correlations in the output (and `python -m core` printed "Infinity").
    data, _ = _room_lines()
    if where == "reference":
        data["priors"]["reference"]["length"] = 1e-99
    else:
        del data["priors"]["reference"]
        data["priors"]["height"] = {"value": 1e-100}
    _refused(lambda: solve_json(data), "the solve did not give finite numbers")


def test_keys_of_mixed_types_are_refused_as_unknown():
    # A Python caller's dict (JSON has string keys only). Before: TypeError sorting the unknown keys.
    _refused(lambda: solve_json({"image_units": "mm", 1: 0, "x": 0}), "unknown key(s)", "'x'", "1")
    _refused(lambda: adjust_json({"photos": [], 2: 0, "y": 0}), "unknown key(s)")


def test_lines_that_fit_far_worse_than_their_sigmas_say_the_camera_may_be_wrong():
    # The principal point given 120 and 90 px off: a camera 10 degrees wrong, sigma0 above 10. Before:
    # no warning that the camera may be wrong (the points' solve says so for large residuals).
    data, cam = _room_lines()
    data["principal_point"] = [p + d for p, d in zip(cam.pp.tolist(), (120.0, 90.0))]
    out = solve_json(data)
    assert out["sigma0"] > 5.0
    told = [w for w in out["warnings"] if "times worse than their sigmas allow" in w]
    assert len(told) == 1 and "this camera may be wrong" in told[0], out["warnings"]
    assert not any("times worse" in w for w in solve_json(_room_lines()[0])["warnings"])


def test_a_block_camera_prior_far_off_the_solution_is_said():
    # A roll prior of 90 +- 1 deg on an upright photo of the block. Before: no warning (the single
    # photo says it).
    blk = _block()
    blk["photos"][0]["priors"] = {"roll": {"value": 90.0, "sigma": 1.0}}
    out = adjust_json(blk)
    name = blk["photos"][0]["name"]
    told = [w for w in out["warnings"] if w.startswith(f"photo {name}: the roll prior is")]
    assert len(told) == 1 and "standard deviations off the solution" in told[0], out["warnings"]
    assert not any("prior is" in w for w in adjust_json(_block())["warnings"])


# ---------------------------------------------------------------------------------------------------
# The readers


def test_a_landxml_encoding_that_is_no_text_encoding_is_refused():
    # Before: UnicodeError ("undefined" is a codec that decodes nothing).
    _refused(
        lambda: read_control_points(b'<?xml version="1.0" encoding="undefined"?><LandXML/>'),
        "names the encoding 'undefined', which is not known here",
    )


def test_a_long_chain_of_landxml_references_reads_every_point():
    # 10,000 points each taking the previous one's coordinates (pntRef). Before: every name walked
    # the whole chain (quadratic: 11-13 s here; now each point is walked once, 0.4 s).
    n = 10000
    text = (
        "<LandXML><CgPoints><CgPoint name='P0'>5000000.0 400000.0 100.0</CgPoint>"
        + "".join(f"<CgPoint name='P{i + 1}' pntRef='P{i}'/>" for i in range(n))
        + "</CgPoints></LandXML>"
    )
    rows = read_control_points(text, notes=[])
    assert len(rows) == n + 1 and {r.xyz for r in rows} == {(400000.0, 5000000.0, 100.0)}


def test_a_colmap_track_index_of_thousands_of_digits_is_refused(tmp_path):
    # Before: ValueError (Python refuses to convert integers of 4300 digits and more).
    _colmap_with(tmp_path, "points3D.txt", 9, lambda _: "9" * 4400)  # the first POINT2D_IDX
    message = _refused(lambda: colmap_text.read(tmp_path), "names observation 99999999999999999999 of")
    assert "9" * 30 not in message


def test_a_sigma_beyond_float64_in_its_unit_is_refused():
    # 1e308 km. Before: OverflowError converting it to metres.
    _refused(
        lambda: read_control_points("Name,X,Y,Z,Sigma (km)\nP1,1,2,3,1e308\n"),
        "line 2: sigma 1e+308 is too large in its unit",
    )


@pytest.mark.parametrize(
    "edit, words",
    [
        ({"referenceDistanceHandleOffsets": [1e306, 0.0]}, "referenceDistanceHandleOffsets are 1e+306, 0"),
        ({"absoluteFocalLength": 1e-310}, "absoluteFocalLength is 1e-310 mm, shorter than any lens"),
    ],
)
def test_fspy_numbers_no_drawing_gives_are_refused(edit, words):
    # Before: LinAlgError ("SVD did not converge") building fSpy's camera from them.
    raw = FSPY.read_bytes()
    state_size = int.from_bytes(raw[8:12], "little")
    state = json.loads(raw[16 : 16 + state_size])
    image = raw[16 + state_size :]
    if "absoluteFocalLength" in edit:
        state["globalSettings"]["calibrationMode"] = "OneVanishingPoint"
        state["calibrationSettings1VP"]["absoluteFocalLength"] = edit["absoluteFocalLength"]
    else:
        state["calibrationSettingsBase"]["referenceDistanceAxis"] = "xPositive"
        state["controlPointsStateBase"]["referenceDistanceHandleOffsets"] = edit[
            "referenceDistanceHandleOffsets"
        ]
    body = json.dumps(state).encode()
    packed = b"fspy" + (1).to_bytes(4, "little") + len(body).to_bytes(4, "little")
    packed += len(image).to_bytes(4, "little") + body + image
    _refused(lambda: fspy_input.convert(fspy_file.read_fspy(packed)), words)


def test_a_run_of_blanks_in_a_table_reads():
    # Before: quadratic (the unit pattern's leading blanks backtracked): 26 s for 40,000 blanks, now
    # about 5 ms (measured; speed is make bench's, so no timing here).
    rows = read_control_points("P1" + " " * 40000 + "1 2 3\n", notes=[])
    assert [(r.name, r.xyz) for r in rows] == [("P1", (1.0, 2.0, 3.0))]


def test_a_header_name_with_a_blank_in_a_table_split_at_blanks_is_refused():
    # "Grid Easting" unquoted: the easting was read as a left-out column 'Grid', every value after it
    # one column to the left (Y the easting, Z the northing) with a note naming the wrong columns.
    text = "Name Grid Easting Northing Z Sigma\nP1 648014.15 3271273.53 1675.113 0.04\n"
    _refused(
        lambda: read_control_points(text, notes=[]),
        "the header names 6 columns but no point has more than 5 values",
        "'Grid' is no column name",
    )


def test_whole_numbers_after_names_that_may_hold_a_blank_are_read_with_a_note_saying_so():
    notes = []
    text = "North 1 1000 2000 100\nSouth 2 1010 2000 101\nEast 3 1000 2015 102\n"
    rows = read_control_points(text, notes=notes)
    assert [(r.name, r.xyz) for r in rows][0] == ("North", (1.0, 1000.0, 2000.0))
    assert len(notes) == 1 and "if the names hold a blank (such as 'North 1'), put them in quotes" in notes[0]


@pytest.mark.parametrize(
    "crs, words",
    [
        ("EPSG:0", "EPSG:0 names no coordinate system"),
        ("WGS84 UTM 99N", "UTM zones are 1 to 60"),
        ("+proj=ob_tran +o_proj=longlat +o_lon_p=0 +o_lat_p=30", "geographic coordinates"),
    ],
)
def test_a_gcp_list_coordinate_system_that_names_none_or_degrees_is_refused(crs, words):
    # Before: read as metres without a word. A system in feet is kept in feet, as tables keep theirs.
    _refused(lambda: read_odm_gcp(f"{crs}\n1680000.5 14500000.2 760.1 1000 800 a.jpg g1\n"), words)
    feet = "+proj=utm +zone=17 +datum=WGS84 +units=us-ft +no_defs"
    assert read_odm_gcp(f"{feet}\n1680000.5 14500000.2 760.1 1000 800 a.jpg g1\n").points[0].xyz == (
        1680000.5,
        14500000.2,
        760.1,
    )


def test_colmap_numbers_with_underscores_are_refused(tmp_path):
    # float() reads "3_07" as 307 (Python's digit grouping). Before: a point 100 times too far.
    x = _colmap_with(tmp_path, "points3D.txt", 1, lambda x: x[0] + "_" + x[1:].replace(".", ""))  # grouped
    _refused(lambda: colmap_text.read(tmp_path), "expected numbers, got", x[:10])


def test_a_colmap_focal_length_no_lens_has_is_refused(tmp_path):
    # 1e-3 px for a 1200 px image. Before: read (1e-320 too), and Blender clamped the lens unsaid.
    _colmap_with(tmp_path, "cameras.txt", 4, lambda _: "1e-3")  # the focal length
    _refused(lambda: colmap_text.read(tmp_path), "has the focal length 0.001 px, far too short")


def test_a_landxml_file_with_two_units_that_differ_is_refused():
    # Before: the first <Units> was taken and the second, in feet, ignored without a word.
    point = "<CgPoints><CgPoint name='A'>5000000.0 400000.0 10.0</CgPoint></CgPoints>"
    two = "<Units><Metric linearUnit='meter'/></Units>\n<Units><Imperial linearUnit='foot'/></Units>"
    _refused(
        lambda: read_control_points(f"<LandXML>{two}{point}</LandXML>"),
        "line 2: the <Imperial> units give 'foot' where line 1's <Metric> gave 'meter'",
    )
    same = two.replace("Imperial linearUnit='foot'", "Metric linearUnit='meter'")
    assert [r.xyz for r in read_control_points(f"<LandXML>{same}{point}</LandXML>", notes=[])] == [
        (400000.0, 5000000.0, 10.0)
    ]


def test_a_lens_of_no_photo_that_asks_to_be_solved_is_refused():
    # Before: "the adjustment did not give finite numbers" (nothing reaches its focal length).
    blk = _block()
    spare = copy.deepcopy(blk)
    spare["lenses"].append({"name": "spare", "solve": {"focal_length": True}})
    _refused(lambda: adjust_json(spare), "the lens spare is used by no photo, so nothing can solve it")
    kept = copy.deepcopy(blk)
    kept["lenses"].append({"name": "spare", "focal_length": 30.0})  # given back as it came
    out = adjust_json(kept)
    assert [ln["name"] for ln in out["lenses"]][-1] == "spare"


def test_a_focal_length_or_a_point_in_other_units_is_named_not_called_a_coincidence():
    # Before: "points P1 and P4 have the same image (world) coordinates": the tolerance of a
    # coincidence grows with the focal length and the spread, which one wrong number inflated.
    data = _points_input()
    data["focal_length"] = 1e11
    _refused(lambda: solve_json(data), "the focal length 1e+11 is far too large for image points")
    data = _points_input()
    data["points"][3]["world"] = [1e12, 0.0, 0.0]
    _refused(lambda: solve_json(data), "the world coordinates of point P3 are 1e+12 from the others'")
