# SPDX-License-Identifier: GPL-3.0-or-later
"""Properties of the solve with lines: honest standard errors, and no NaN or crash on any input.

- The standard errors are those of the noise: over many noisy copies of one scene, the spread of the
  solved focal length and position matches the reported standard errors, and sigma0 is about 1 when
  each segment's sigma is its true noise (the model of a segment as one observation of variance
  sigma^2 / 2 is checked by this).
- Whatever a user draws (random endpoints, directions, priors), the answer is a camera whose JSON has
  no NaN or infinity, or one ResectionError: never another exception.
"""

import copy
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from core import ResectionError
from core.contract import solve_json
from synth import line_scenes
from synth.line_scenes import house_camera, house_edges, room_camera, room_edges, segments


def lines_input(cam, lines):
    """line_scenes.lines_input with the origin's pixel weighted (sigma 0.5 px), no outlier search."""
    data = line_scenes.lines_input(cam, lines)
    data["priors"]["origin"]["sigma"] = 0.5
    data["detect_outliers"] = False
    return data


@pytest.mark.parametrize("scene", ["room", "house"])
def test_standard_errors_match_the_spread_of_noisy_solutions(scene):
    cam, edges = (room_camera(), room_edges()) if scene == "room" else (house_camera(), house_edges())
    rng = np.random.default_rng(11)
    truth = lines_input(cam, segments(cam, edges))
    focal, z, std_f, std_z, sigma0 = [], [], [], [], []
    for _ in range(150):
        data = copy.deepcopy(truth)
        for line in data["lines"]:
            line["endpoints"] = (np.array(line["endpoints"]) + rng.normal(0, 0.5, (2, 2))).tolist()
            line["sigma"] = 0.5
        for key in ("origin",):
            data["priors"][key]["image"] = (
                np.array(data["priors"][key]["image"]) + rng.normal(0, 0.5, 2)
            ).tolist()
        out = solve_json(data)
        focal.append(out["focal_length"])
        z.append(out["position"][2])
        std_f.append(out["std_errors"]["focal_length"] / out["sigma0"])  # the a-priori standard error
        std_z.append(out["std_errors"]["position"][2] / out["sigma0"])
        sigma0.append(out["sigma0"])
    # 150 samples: the spread's own relative error is about 6 %; 20 % leaves room for the nonlinearity.
    assert np.std(focal) == pytest.approx(np.median(std_f), rel=0.2)
    assert np.std(z) == pytest.approx(np.median(std_z), rel=0.2)
    assert np.sqrt(np.mean(np.square(sigma0))) == pytest.approx(1.0, rel=0.1)
    assert abs(np.mean(focal) - cam.focal) < 4 * np.std(focal) / np.sqrt(len(focal)) + 1e-3 * cam.focal


AXES = ["x", "-x", "y", "-y", "z", "-z"]
coordinate = st.floats(-500.0, 2500.0, allow_nan=False)
endpoint = st.tuples(coordinate, coordinate)
line = st.fixed_dictionaries(
    {"endpoints": st.tuples(endpoint, endpoint), "direction": st.sampled_from(AXES)},
    optional={"sigma": st.floats(0.01, 50.0)},
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# Found by this test: the refinement walked to a negative focal length (now refused as no camera).
@example(
    drawn=[
        {"endpoints": ((0.0, 0.0), (3.0, 0.0)), "direction": "z"},
        {"endpoints": ((0.0, 0.0), (841.0, 0.0)), "direction": "y"},
        {"endpoints": ((0.0, 3.0), (0.0, 0.0)), "direction": "z"},
        {"endpoints": ((0.0, 991.0), (31.0, 988.0)), "direction": "y"},
        {"endpoints": ((0.0, 698.0), (290.0, 0.0)), "direction": "x"},
    ],
    keep=0,
    focal=None,
    roll=None,
    free_pp=False,
)
@given(
    drawn=st.lists(line, min_size=0, max_size=9),
    keep=st.integers(0, 20),
    focal=st.one_of(st.none(), st.floats(1.0, 1e5)),
    roll=st.one_of(st.none(), st.floats(-180.0, 180.0)),
    free_pp=st.booleans(),
)
def test_any_drawing_gives_a_finite_camera_or_one_clear_error(drawn, keep, focal, roll, free_pp):
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges())[:keep])
    data["detect_outliers"] = True
    for i, d in enumerate(drawn):
        data["lines"].append({"name": f"drawn{i}", "endpoints": [list(e) for e in d["endpoints"]], **d})
        data["lines"][-1]["endpoints"] = [list(e) for e in d["endpoints"]]
    if focal is not None:
        data["priors"]["focal_length"] = {"value": focal, "sigma": 0.0}
    if roll is not None:
        data["priors"]["roll"] = {"value": roll, "sigma": 1.0}
    if free_pp:
        data["solve"] = {"principal_point": True}
    try:
        out = solve_json(data)
    except ResectionError as error:
        assert str(error) and "nan" not in str(error).lower()
        return
    json.dumps(out, allow_nan=False)
    assert out["focal_length"] > 0
