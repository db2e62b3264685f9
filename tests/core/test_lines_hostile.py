# SPDX-License-Identifier: GPL-3.0-or-later
"""Hostile line input: the right camera or one clear message, never a crash, NaN or a silent wrong one.

The house of synth/line_scenes.py, its edges projected exactly through the known camera, then broken
one way each. Only the cases marked "Before" failed before this file (session 11); the others guard
behaviour found right by the same adversarial pass.
"""

import copy
import math

import numpy as np
import pytest

from core import ResectionError
from core.contract import solve_json
from synth.line_scenes import SIZE, house_camera, house_edges, lines_input, segments

CAM = house_camera()


def base():
    return lines_input(CAM, segments(CAM, house_edges()))


def assert_true_camera(out):
    assert np.linalg.norm(np.array(out["position"]) - CAM.station) < 1e-6 * np.linalg.norm(CAM.station)
    assert all(math.isfinite(v) for v in out["position"]) and math.isfinite(out["focal_length"])


def _endpoint(data, value):
    data["lines"][0]["endpoints"][0] = value


def _through_one_point(data):
    rng = np.random.default_rng(1)
    for line in data["lines"]:
        a = rng.uniform(0.0, 2.0 * np.pi)
        u = np.array([np.cos(a), np.sin(a)])
        line["endpoints"] = [(np.array([900.0, 500.0]) + k * u).tolist() for k in (50.0, 300.0)]


def _one_image_line(data):
    for line in data["lines"]:
        if line["direction"] == "y":
            line["endpoints"] = [[100.0, 100.0], [300.0, 100.0]]


def _one_axis(data):
    data["lines"] = [line for line in data["lines"] if line["direction"] == "x"]
    data["priors"]["focal_length"] = {"value": CAM.focal, "sigma": 0}


def _huge_mm(data):
    data["image_units"] = "mm"
    del data["image_size"]
    data["lines"][0]["endpoints"][0] = [2e6, 0.0]


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: _endpoint(d, list(d["lines"][0]["endpoints"][1])), "its two endpoints coincide"),
        (
            lambda d: _endpoint(
                d, [d["lines"][0]["endpoints"][1][0] + 1e-9, d["lines"][0]["endpoints"][1][1]]
            ),
            "have no length",
        ),
        (lambda d: _endpoint(d, [float("nan"), 5.0]), "must be a finite number"),
        (lambda d: _endpoint(d, [float("inf"), 5.0]), "must be a finite number"),
        (lambda d: _endpoint(d, [1e6, 1e6]), "far outside the 1920 x 1080 pixel photo"),
        (_huge_mm, "beyond 1e+06 image units"),
        (_through_one_point, "cannot be along perpendicular directions"),
        (_one_image_line, "all lie on one image line"),
        (_one_axis, "the rotation is undetermined"),
    ],
)
def test_broken_segments_get_one_clear_message(edit, words):
    data = base()
    edit(data)
    with pytest.raises(ResectionError) as error:
        solve_json(data)
    assert words in str(error.value)


def test_duplicated_segments_give_the_camera():
    data = base()
    data["lines"] += [dict(line, name=f"{line['name']} again") for line in copy.deepcopy(data["lines"])]
    out = solve_json(data)
    assert_true_camera(out)
    assert not out["warnings"], out["warnings"]


def test_one_axis_with_the_focal_length_and_the_roll_gives_the_camera():
    data = base()
    _one_axis(data)
    data["priors"]["roll"] = {"value": 0.0, "sigma": 1.0}
    assert_true_camera(solve_json(data))


@pytest.mark.parametrize("sigma", [1.0, 1e-3])
def test_lines_on_a_photo_of_4_pixels(sigma):
    # The photo scaled down 480 times: with 1 px of noise its edges are parallel (said so); drawn to
    # 1e-3 px they give the camera, the focal length scaled alike.
    s = 4.0 / SIZE[0]
    data = base()
    for line in data["lines"]:
        line["endpoints"] = [[u * s, v * s] for u, v in line["endpoints"]]
        line["sigma"] = sigma
    data["image_size"] = [4.0, SIZE[1] * s]
    data["principal_point"] = [c * s for c in data["principal_point"]]
    data["priors"]["origin"] = {"image": [c * s for c in data["priors"]["origin"]["image"]], "sigma": sigma}
    data["priors"]["reference"]["image"] = [[u * s, v * s] for u, v in data["priors"]["reference"]["image"]]
    if sigma == 1.0:
        with pytest.raises(ResectionError, match="parallel in the photo"):
            solve_json(data)
        return
    out = solve_json(data)
    assert_true_camera(out)
    assert out["focal_length"] == pytest.approx(CAM.focal * s, rel=1e-9)


def test_a_roll_of_180_deg_held_fixed_gives_the_camera_it_describes():
    # The prior says the photo is upside down: of the cameras the lines allow, the one rolled by 180 deg
    # (the true camera half a turn about a horizontal axis). Before: a camera 139 m off, focal 96 px.
    data = base()
    data["priors"]["roll"] = {"value": 180.0, "sigma": 0}
    out = solve_json(data)
    r = np.array(out["rotation"])
    assert abs(abs(math.degrees(math.atan2(r[2, 0], r[2, 1]))) - 180.0) < 1e-6
    assert out["focal_length"] == pytest.approx(CAM.focal, rel=1e-9)
    assert all(max(map(abs, line["residuals"])) < 1e-6 for line in out["lines"])
