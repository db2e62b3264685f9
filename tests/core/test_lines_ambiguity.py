# SPDX-License-Identifier: GPL-3.0-or-later
"""Lines fit a camera and the same camera turned upside down (half a turn about a horizontal axis)
equally well: the data that tell them apart must choose, and when nothing does, one warning must say so.

Before, a camera looking steeply down with a large roll came out below the ground, looking up, with no
warning (or only "the lines' axes are probably swapped"); a roll or height prior did not choose either.
Every expected camera here is the one the scene was built with (synth/line_scenes.py).
"""

import numpy as np
import pytest

from core.contract import solve_json
from core.robustness import line_ambiguity
from synth.line_scenes import Camera, house_edges, lines_input, look_at, roll, segments

TARGET = (5.0, 4.0, 3.0)
AMBIGUOUS = "cannot tell"


def edges():
    """The house's edges with its roof's (seen from above)."""
    out = list(house_edges())
    for k in (2.0, 4.0, 6.0, 8.0):
        out.append((f"roof_x_{k}", "x", (0.0, k, 6.0), (10.0, k, 6.0)))
        out.append((f"roof_y_{k}", "y", (1.25 * k, 0.0, 6.0), (1.25 * k, 8.0, 6.0)))
    return out


def steep_camera(roll_deg, station=(-2.0, -1.0, 22.0)):
    """A camera 22 m up looking 66 deg down at the house, x and y running into the scene."""
    return Camera(station, roll(look_at(station, TARGET), roll_deg), 900.0)


def assert_is(out, cam):
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-6 * np.linalg.norm(cam.station)
    assert np.linalg.norm(np.array(out["rotation"]) - cam.cam_to_world) < 1e-6


def told(out):
    return [w for w in out["warnings"] if AMBIGUOUS in w]


@pytest.mark.parametrize("roll_deg", [120.0, 150.0, -150.0, 180.0])
def test_a_steep_camera_with_a_large_roll_is_not_put_below_the_ground(roll_deg):
    cam = steep_camera(roll_deg)
    out = solve_json(lines_input(cam, segments(cam, edges())))
    assert_is(out, cam)
    assert out["position"][2] > 0.0
    # Lines alone fit the camera below the ground as well: one warning says so, and how to settle it.
    (warning,) = told(out)
    assert "upside down" in warning and "give the roll, the camera height or a control point" in warning
    assert not any("rolled" in w for w in out["warnings"]), out["warnings"]


@pytest.mark.parametrize("roll_deg", [0.0, 30.0, -60.0])
def test_a_steep_camera_with_a_small_roll_needs_no_warning(roll_deg):
    cam = steep_camera(roll_deg)
    out = solve_json(lines_input(cam, segments(cam, edges())))
    assert_is(out, cam)
    assert not told(out), out["warnings"]


@pytest.mark.parametrize(
    "prior",
    [
        {"roll": {"value": 150.0, "sigma": 2.0}},
        {"height": {"value": 22.0, "sigma": 0.5}},
        {"height": {"value": 22.0, "sigma": 0}},
    ],
)
@pytest.mark.parametrize("roll_deg", [150.0, 100.0])
def test_a_roll_or_height_prior_chooses_the_camera(prior, roll_deg):
    cam = steep_camera(roll_deg)
    if "roll" in prior:
        prior = {"roll": {"value": roll_deg, "sigma": 2.0}}
    out = solve_json(lines_input(cam, segments(cam, edges()), **prior))
    assert_is(out, cam)
    assert not told(out), out["warnings"]


def test_two_control_points_choose_the_camera():
    cam = steep_camera(150.0)
    world = np.array([[10.0, 0.0, 6.0], [0.0, 8.0, 0.0]])
    pts = [{"name": n, "world": w.tolist(), "image": cam.project(w)[0].tolist()} for n, w in zip("AB", world)]
    data = lines_input(cam, segments(cam, edges()))
    data["points"] = pts
    data["priors"] = {}
    out = solve_json(data)
    assert_is(out, cam)
    assert not told(out), out["warnings"]


def test_a_segment_on_a_3d_line_chooses_the_camera():
    cam = steep_camera(150.0)
    lines = segments(cam, edges())
    # The vertical edge at (10, 8) as a segment on the 3D line through two control points (not picked).
    a, b = np.array([10.0, 8.0, 0.0]), np.array([10.0, 8.0, 6.0])
    ends = cam.project(np.array([a + 0.2 * (b - a), a + 0.8 * (b - a)]))
    lines.append({"name": "edge", "endpoints": ends.tolist(), "through": ["A", "B"]})
    data = lines_input(cam, lines)
    data["points"] = [
        {"name": n, "world": w.tolist(), "image": [0.0, 0.0], "enabled": False} for n, w in zip("AB", (a, b))
    ]
    out = solve_json(data)
    assert_is(out, cam)
    assert not told(out), out["warnings"]


def test_signed_directions_choose_the_camera():
    cam = steep_camera(150.0)
    data = lines_input(cam, segments(cam, edges()))
    # x and y run into the scene; z (up) runs away from the camera looking down: -z runs into it.
    for line in data["lines"]:
        if line["direction"] == "z":
            line["direction"] = "-z"
    data["signed_directions"] = True
    out = solve_json(data)
    assert_is(out, cam)
    assert not told(out), out["warnings"]


def test_an_upside_down_level_photo_is_named_as_ambiguous():
    # A level camera 6 m up with the photo turned upside down: lines alone fit equally the upright
    # camera 6 m below the ground. That one is taken (photos are seldom upside down), but not silently.
    station = (-30.0, -25.0, 6.0)
    cam = Camera(station, roll(look_at(station, TARGET), 175.0), 1200.0)
    out = solve_json(lines_input(cam, segments(cam, edges())))
    (warning,) = told(out)
    assert "below the origin" in warning and "if the camera was above the origin" in warning
    assert out["position"][2] < 0.0
    # The roll settles it.
    out = solve_json(lines_input(cam, segments(cam, edges()), roll={"value": 175.0, "sigma": 5.0}))
    assert_is(out, cam)
    assert not told(out)


def test_a_level_upright_camera_above_the_ground_gets_no_warning():
    station = (-30.0, -25.0, 6.0)
    cam = Camera(station, roll(look_at(station, TARGET), 3.0), 1200.0)
    out = solve_json(lines_input(cam, segments(cam, edges())))
    assert_is(out, cam)
    assert not out["warnings"], out["warnings"]


def test_choose_keeps_the_order_of_preference_between_tied_half_turns_about_z():
    # Two cameras half a turn apart about Z, both with Z rising, at equal cost: the first (the first
    # direction's sign as given) is taken, without a warning.
    level = look_at((-10.0, -10.0, 2.0), (0.0, 0.0, 1.0))
    half_z = np.diag([-1.0, -1.0, 1.0]) @ level
    index, warnings = line_ambiguity.choose([level, half_z], [(-10, -10, 2), (10, 10, 2)], [3.0, 3.0], False)
    assert (index, warnings) == (0, [])
    # A lead beyond the tie decides, whatever the order.
    index, warnings = line_ambiguity.choose([level, half_z], [(-10, -10, 2), (10, 10, 2)], [30.0, 3.0], False)
    assert (index, warnings) == (1, [])


@pytest.mark.parametrize("reverse", [False, True])
def test_a_first_axis_parallel_in_the_photo_is_named_as_ambiguous(reverse):
    # Looking along +Y, tilted down: the edges along x (the first direction) are parallel in the photo,
    # so nothing says whether +x runs left or right: the camera half a turn about Z (on the far side
    # of the house, facing back) fits alike. Before, the drawing order chose one without a word.
    station = (5.0, -20.0, 8.0)
    cam = Camera(station, look_at(station, TARGET), 1200.0)
    lines = segments(cam, edges())
    if reverse:
        for line in lines:
            line["endpoints"] = line["endpoints"][::-1]
    out = solve_json(lines_input(cam, lines))
    twin = np.diag([-1.0, -1.0, 1.0])
    found = np.array(out["position"])
    assert min(np.linalg.norm(found - cam.station), np.linalg.norm(found - twin @ cam.station)) < 1e-6
    (warning,) = told(out)
    assert "lines along x are parallel in the photo" in warning and "half a turn about Z" in warning
    # A control point settles it.
    world = np.array([10.0, 0.0, 6.0])
    data = lines_input(cam, lines)
    data["points"] = [{"name": "A", "world": world.tolist(), "image": cam.project(world)[0].tolist()}]
    out = solve_json(data)
    assert_is(out, cam)
    assert not told(out), out["warnings"]
