# SPDX-License-Identifier: GPL-3.0-or-later
"""What lines and priors cannot determine, said in plain words; a segment on the wrong axis named.

Each test builds an input a user could draw, and checks the one message (or warning) the user sees,
and that no camera comes back where none is determined: never a NaN, never a silently wrong camera.
"""

import copy
import json
import math

import numpy as np
import pytest

from core import ResectionError
from core.contract import solve_json
from synth.line_scenes import (
    SIZE,
    Camera,
    house_camera,
    house_edges,
    lines_input,
    look_at,
    room_camera,
    room_edges,
    segments,
)


def level_camera():
    """A level camera looking horizontally: vertical edges are parallel in the photo."""
    station = (-12.0, -14.0, 3.0)
    return Camera(station, look_at(station, (4.0, 4.0, 3.0)), 1500.0)


def test_parallel_vanishing_lines_leave_the_focal_length_undetermined_and_ask_for_a_prior():
    cam = level_camera()
    lines = [line for line in segments(cam, house_edges()) if line["direction"] != "y"]
    with pytest.raises(ResectionError, match=r"lines along z are parallel.*focal length.*prior"):
        solve_json(lines_input(cam, lines))
    # With the focal length given, the same lines give the camera.
    out = solve_json(lines_input(cam, lines, focal_length={"value": 1500.0, "sigma": 0}))
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)


def test_two_point_perspective_with_an_unknown_principal_point_asks_for_it():
    cam = house_camera()
    data = lines_input(cam, [line for line in segments(cam, house_edges()) if line["direction"] != "z"])
    del data["principal_point"]
    data["solve"] = {"principal_point": True}
    with pytest.raises(
        ResectionError, match=r"principal point is undetermined.*two-point perspective.*prior"
    ):
        solve_json(data)
    # The same with a principal point prior is solved (the prior holds it).
    data["priors"]["principal_point"] = {"sigma": 5.0}
    out = solve_json(data)
    assert all(math.isfinite(x) for x in out["principal_point"])


def test_directions_that_cannot_be_perpendicular_are_refused():
    cam = house_camera()
    lines = segments(cam, house_edges())
    # The front's horizontal edges assigned to y as well as x: the "two" directions are one.
    xs = [line for line in lines if line["direction"] == "x"]
    bad = [dict(line, direction="y") for line in xs[:2]] + xs[2:]
    with pytest.raises(ResectionError, match="perpendicular"):
        solve_json(lines_input(cam, bad))


def test_a_known_focal_length_that_makes_the_axes_oblique_is_warned_about():
    cam = house_camera()
    lines = [line for line in segments(cam, house_edges()) if line["direction"] != "z"]
    out = solve_json(lines_input(cam, lines, focal_length={"value": 900.0, "sigma": 0}))
    assert any("not perpendicular as assigned" in w for w in out["warnings"])


def test_axes_swapped_give_a_rolled_camera_and_a_warning():
    cam = house_camera()
    lines = [line for line in segments(cam, house_edges()) if line["direction"] != "z"]
    swapped = [dict(line, direction="z") if line["direction"] == "y" else line for line in lines]
    out = solve_json(lines_input(cam, swapped))
    assert any("rolled" in w and "swapped" in w for w in out["warnings"])


def test_without_a_reference_the_scale_is_undetermined():
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()))
    del data["priors"]["reference"]
    with pytest.raises(ResectionError, match=r"scale is undetermined: add a reference distance"):
        solve_json(data)


def test_without_an_origin_or_points_the_position_is_undetermined():
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()))
    data["priors"] = {}
    with pytest.raises(ResectionError, match=r"position is undetermined.*origin"):
        solve_json(data)


def test_lines_of_one_direction_alone_leave_the_rotation_undetermined():
    cam = house_camera()
    xs = [line for line in segments(cam, house_edges()) if line["direction"] == "x"]
    with pytest.raises(ResectionError, match="rotation"):
        solve_json(lines_input(cam, xs, focal_length={"value": 1500.0, "sigma": 0}))


@pytest.mark.parametrize("scene", ["room", "house"])
@pytest.mark.parametrize("wrong", [1, 4])
def test_a_segment_on_the_wrong_axis_is_found_and_named(scene, wrong):
    rng = np.random.default_rng(wrong)
    cam, edges = (room_camera(), room_edges()) if scene == "room" else (house_camera(), house_edges())
    lines = segments(cam, edges, noise=0.5, rng=rng)
    for line in lines:
        line["sigma"] = 0.5
    lines = sorted(lines, key=lambda line: line["direction"].lstrip("-"))
    z = [i for i, line in enumerate(lines) if line["direction"] == "z"]
    victim = lines[z[wrong % len(z)]]
    true_axis = victim["direction"]
    victim["direction"] = "-y" if scene == "room" else "y"
    out = solve_json(lines_input(cam, lines))
    flagged = [line["name"] for line in out["lines"] if line["flag"] == "outlier"]
    assert flagged == [victim["name"]]
    message = next(w for w in out["warnings"] if victim["name"] in w)
    assert f"assign it to {true_axis.lstrip('-')}" in message
    # Left out on request, the others give the camera again.
    data = lines_input(cam, lines)
    data["remove_outliers"] = True
    again = solve_json(data)
    assert abs(again["focal_length"] - cam.focal) < abs(out["focal_length"] - cam.focal)
    assert abs(again["focal_length"] - cam.focal) / cam.focal < 0.01


def test_clean_noisy_lines_flag_nothing():
    cam = house_camera()
    for seed in range(5):
        lines = segments(cam, house_edges(), noise=1.0, rng=np.random.default_rng(100 + seed))
        out = solve_json(lines_input(cam, lines))
        assert not [line for line in out["lines"] if line["flag"]]


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d["lines"][0].update(endpoints=[[1, 2], [1, 2]]), "endpoints coincide"),
        (lambda d: d["lines"][0].update(direction="w"), "direction must be one of"),
        (lambda d: d["lines"][0].update(direction=["A", "B"]), "no control point named"),
        (lambda d: d["lines"][1].update(name=d["lines"][0]["name"]), "two lines are named"),
        (lambda d: d["lines"][0].update(sigma=0), "sigma must be positive"),
        (lambda d: d["lines"][0].update(endpoints=[[1, 2], [float("nan"), 2]]), "finite"),
        (lambda d: d["priors"].update(focal_length={"value": -3}), "must be positive"),
        (lambda d: d["priors"]["reference"].update(axis="q"), "axis must be"),
        (lambda d: d["priors"].update(distances=[{"from": "A", "to": "B", "value": 1.0}]), "for a block"),
        (lambda d: d.update(distortion={"k1": 0.1}), "without lens distortion"),
        (lambda d: d["lines"][0].pop("direction"), "give its direction"),
    ],
)
def test_bad_line_input_gets_one_clear_message(change, words):
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()))
    data = copy.deepcopy(data)
    change(data)
    with pytest.raises(ResectionError, match=words):
        solve_json(data)


def test_every_output_number_is_finite_json():
    cam = room_camera()
    out = solve_json(lines_input(cam, segments(cam, room_edges(), noise=0.5)))
    text = json.dumps(out, allow_nan=False)  # raises on NaN or infinity
    assert "lines" in json.loads(text)


def test_diagnose_json_of_lines_says_what_the_solve_would():
    from core.contract import diagnose_json

    cam = house_camera()
    lines = [line for line in segments(cam, house_edges()) if line["direction"] != "z"]
    warned = diagnose_json(lines_input(cam, lines, focal_length={"value": 900.0, "sigma": 0}))
    assert any("not perpendicular as assigned" in w for w in warned)
    data = lines_input(cam, lines)
    del data["priors"]["reference"]
    with pytest.raises(ResectionError, match="scale is undetermined"):
        diagnose_json(data)


def test_a_direction_with_one_segment_is_named_when_the_focal_length_is_undetermined():
    cam = house_camera()
    lines = segments(cam, house_edges())
    few = [line for line in lines if line["direction"] == "x"] + [
        next(line for line in lines if line["direction"] == "y")
    ]
    with pytest.raises(ResectionError, match=r"focal length is undetermined.*lines along y: one segment"):
        solve_json(lines_input(cam, few))


def test_reference_points_off_the_axis_line_are_warned_about():
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()))
    ref = np.array(data["priors"]["reference"]["image"])
    data["priors"]["reference"]["image"] = (ref + [0.0, 40.0]).tolist()  # 40 px below the x axis
    out = solve_json(data)
    assert any("off the x axis through the origin" in w for w in out["warnings"])
    clean = solve_json(lines_input(cam, segments(cam, house_edges())))
    assert not any("off the x axis" in w for w in clean["warnings"])


def test_a_prior_that_contradicts_the_lines_is_warned_about():
    cam = house_camera()
    lines = segments(cam, house_edges(), noise=0.5, rng=np.random.default_rng(2))
    out = solve_json(lines_input(cam, lines, focal_length={"value": 1300.0, "sigma": 5.0}))
    assert any("focal length prior is" in w and "contradicts" in w for w in out["warnings"])
    fits = solve_json(lines_input(cam, lines, focal_length={"value": 1500.0, "sigma": 5.0}))
    assert not any("contradicts" in w for w in fits["warnings"])


@pytest.mark.parametrize(
    "where, words",
    [
        ("endpoint", "endpoint lies far outside"),
        ("origin", "priors.origin lies far outside"),
        ("focal", "no lens for this photo"),
        ("roll", "from -180 to 180"),
        ("nothing", "nothing to solve from"),
        # Before: "no camera fits these lines and points with the points in front of it" (no points).
        ("reference", r"priors.reference: the length 1e\+300 is beyond"),
        ("tiny reference", "priors.reference: the length 1e-300 is beyond"),
        ("height", r"priors.height: the plane 1e\+300 is beyond"),
    ],
)
def test_impossible_values_are_refused_in_words(where, words):
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()))
    if where == "endpoint":
        data["lines"][0]["endpoints"][0] = [1e300, 5.0]
    elif where == "origin":
        data["priors"]["origin"]["image"] = [960.0, -30000.0]  # 10 times the longer side is the limit
    elif where == "focal":
        data["priors"]["focal_length"] = {"value": 1e-9, "sigma": 0}
    elif where == "roll":
        data["priors"]["roll"] = {"value": 1e308, "sigma": 1.0}
    elif where.endswith("reference"):
        data["priors"]["reference"]["length"] = 1e-300 if where.startswith("tiny") else 1e300
    elif where == "height":
        data["priors"]["height"] = {"value": 1.7, "sigma": 0.1, "plane": 1e300}
    else:
        data["lines"] = [dict(line, enabled=False) for line in data["lines"]]
    with pytest.raises(ResectionError, match=words):
        solve_json(data)


def test_a_wrong_control_point_among_lines_is_named():
    cam = house_camera()
    rng = np.random.default_rng(4)
    world = {"A": [10.0, 0, 6], "B": [0, 8, 0], "C": [5, 0, 3], "D": [0, 4, 5]}
    world.update({"E": [2, 0, 1], "F": [0, 6, 2]})
    pts = []
    for name, w in world.items():
        image = cam.project(np.array(w))[0] + rng.normal(0, 0.5, 2)
        if name == "C":
            image = image + [25.0, -18.0]
        pts.append({"name": name, "world": w, "image": image.tolist()})
    lines = segments(cam, house_edges(), noise=0.5, rng=rng)
    for line in lines:
        line["sigma"] = 0.5
    data = {"image_units": "px", "image_size": list(SIZE), "principal_point": cam.pp.tolist(), "points": pts}
    data["lines"] = lines
    out = solve_json(data)
    assert out["outliers"] == ["C"]
    assert any("the pair C looks wrong" in w for w in out["warnings"])
    assert not [line for line in out["lines"] if line["flag"]]


@pytest.mark.parametrize("wrong, given", [(0, "y"), (7, "y")])
def test_a_wrong_segment_among_three_per_direction_is_named_with_its_axis(wrong, given):
    """Few segments: the wrong one holds the whole misfit (the others fit exactly without it)."""
    cam = house_camera()
    lines = segments(cam, house_edges(), noise=0.5, rng=np.random.default_rng(1))
    for line in lines:
        line["sigma"] = 0.5
    by = {a: [line for line in lines if line["direction"] == a] for a in "xyz"}
    chosen = copy.deepcopy(by["x"][:3] + by["y"][:3] + by["z"][:4])
    true_axis = chosen[wrong]["direction"]
    chosen[wrong]["direction"] = given
    data = lines_input(cam, chosen)
    out = solve_json(data)
    assert [line["name"] for line in out["lines"] if line["flag"]] == [chosen[wrong]["name"]]
    assert any(f"assign it to {true_axis}" in w for w in out["warnings"])
    data["remove_outliers"] = True
    again = solve_json(data)
    assert abs(again["focal_length"] - cam.focal) / cam.focal < 0.03


def _house_points(cam):
    """The house's corners as control points seen by `cam` (no lines)."""
    corners = [(x, y, z) for x in (0.0, 10.0) for y in (0.0, 8.0) for z in (0.0, 6.0)]
    corners += [(5.0, 0.0, 2.5), (0.0, 4.0, 4.0)]
    image = cam.project(np.array(corners, dtype=float))
    return [
        {"name": f"C{i}", "world": list(w), "image": uv.tolist()}
        for i, (w, uv) in enumerate(zip(corners, image))
    ]


@pytest.mark.parametrize("lines", [None, []])
def test_a_photo_taken_on_its_side_with_points_and_a_prior_is_not_said_to_have_swapped_axes(lines):
    # Points alone fix the roll, whatever it is: a portrait photo's camera is rolled by 90 degrees,
    # and no line can have a swapped axis. (Before, a focal length prior with points only, or an
    # empty list of lines, warned that "the lines' axes are probably swapped".)
    cam = house_camera(roll_deg=90.0)
    data = {
        "image_units": "px",
        "image_size": list(SIZE),
        "principal_point": cam.pp.tolist(),
        "points": _house_points(cam),
        "priors": {"focal_length": {"value": 1500.0, "sigma": 1.0}},
    }
    if lines is not None:
        data["lines"] = lines
    out = solve_json(data)
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-6 * np.linalg.norm(cam.station)
    assert not any("rolled" in w for w in out["warnings"]), out["warnings"]


def test_a_vertical_aerial_photo_with_a_focal_prior_is_not_said_to_be_rolled():
    # Looking straight down, the "roll" is the direction the photo's top faces (here about -113 deg).
    with open("examples/casa_grande.json") as f:
        data = json.load(f)
    plain = solve_json(copy.deepcopy(data))
    data["priors"] = {"focal_length": {"value": 152.01, "sigma": 1.0}}
    out = solve_json(data)
    assert np.allclose(out["position"], plain["position"], rtol=0, atol=1e-3)
    assert not any("rolled" in w for w in out["warnings"]), out["warnings"]


@pytest.mark.parametrize("behind", [6.0, 30.0, 60.0])
def test_exact_lines_seen_from_above_with_a_known_focal_length_give_no_oblique_axes_warning(behind):
    # A drone's view of the house, looking down 45-80 deg: the edges along y meet far above the photo
    # (parallel within their noise), so the angle to that point is not measured. Before, the warning
    # said the y and z lines were 79, 45 or 28 deg apart on lines that fit to 1e-13 px.
    station = (5.0, 4.0 - behind, 30.0)
    cam = Camera(station, look_at(station, (5.0, 4.0, 0.0)), 1500.0)
    data = lines_input(cam, segments(cam, house_edges()), focal_length={"value": 1500.0, "sigma": 0})
    out = solve_json(data)
    assert np.linalg.norm(np.array(out["position"]) - station) < 1e-9 * np.linalg.norm(station)
    assert not any("perpendicular" in w for w in out["warnings"]), out["warnings"]
