# SPDX-License-Identifier: GPL-3.0-or-later
"""The whole JSON contract under random input: a finite result or one ResectionError, nothing else.

Random valid problems carry every option (weights, disabled and check points, an initial
approximation, interior parameters to solve, known distortion, any scale of coordinates) and up to
a few wrong pairs, pairs behind the camera and mirrored images. Wrong pairs are the robust search's
domain: here they must only never crash and never give NaN. Random invalid structures must raise
ResectionError. No call may emit a Python or numpy warning.
"""

import copy
import json
import math
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core import ResectionError, diagnose_json, solve_json
from core.geometry.interior import photo_to_pixel
from synth import scenes

SIZE = (640, 480)


def _finite(obj):
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    return True


def _call(function, data):
    """function(data) with every warning recorded; returns (result or the ResectionError, warnings)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return function(data), caught
        except ResectionError as exc:
            return exc, caught


@st.composite
def valid_problems(draw, behind=False):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(sorted(scenes.KINDS)))
    n = draw(st.integers(4, 24))
    scene = scenes.KINDS[kind](rng, n)
    photo = scene.noisy(rng, draw(st.sampled_from([0.0, 0.3, 1.0, 5.0])))
    world = scene.world.copy()
    # Up to three wrong pairs: a far-off pixel or a swap; with `behind`, one or two control points
    # moved behind the camera (mirrored through the station) as well.
    for _ in range(draw(st.integers(0, 3))):
        i, j = rng.integers(0, n, 2)
        if draw(st.booleans()):
            photo[i] += rng.uniform(-80, 80, 2) * scene.pixel_size
        else:
            photo[[i, j]] = photo[[j, i]]
    if behind:
        for i in rng.choice(n, size=min(n - 4, draw(st.integers(1, 2))), replace=False):
            world[i] = 2.0 * scene.station - world[i]
    if draw(st.booleans()) and kind == "general":
        photo[:, 1] *= -1.0  # a mirrored image
    scale = draw(st.sampled_from([1.0, 1.0, 1e-3, 1e3, 1e-6]))
    offset = draw(st.sampled_from([0.0, 0.0, 5e5, -1e6]))
    world = world * scale + offset
    px = kind != "aerial-utm" and draw(st.booleans())
    image = photo_to_pixel(photo, SIZE) if px else photo
    points = []
    for i, (w, p) in enumerate(zip(world, image)):
        point = {"name": f"p{i}", "world": [float(c) for c in w], "image": [float(c) for c in p]}
        extra = draw(st.sampled_from(["", "", "weight", "disabled", "check"]))
        if extra == "weight":
            point["weight"] = draw(st.floats(0.01, 100.0))
        elif extra == "disabled":
            point["enabled"] = False
        elif extra == "check":
            point["check"] = True
        points.append(point)
    data = {"image_units": "px" if px else "mm", "focal_length": scene.principal_distance, "points": points}
    if px:
        data["image_size"] = list(SIZE)
    if draw(st.booleans()):
        data["initial"] = {
            "position": [float(c) for c in scene.station * scale + offset + rng.normal(0, scale, 3)],
            "omega_phi_kappa": [float(a) for a in rng.uniform(-180, 180, 3)],
        }
    solve = draw(st.sampled_from([None, {"focal_length": True}, {"distortion": ["k1"]}]))
    if solve:
        data["solve"] = solve
    if draw(st.booleans()):
        data["distortion"] = {"k1": draw(st.floats(-0.5, 0.5))}
    if draw(st.booleans()):
        data["remove_outliers"] = True
    if draw(st.booleans()):
        data["detect_outliers"] = False
    return data


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(valid_problems())
def test_random_valid_problems_give_a_finite_result_or_one_error(data):
    out, caught = _call(solve_json, copy.deepcopy(data))
    assert caught == [], [str(w.message) for w in caught]
    if isinstance(out, ResectionError):
        assert str(out) and "\n" not in str(out)
        return
    assert _finite(out)
    json.dumps(out, allow_nan=False)
    assert np.allclose(np.array(out["rotation"]) @ np.array(out["rotation"]).T, np.eye(3), atol=1e-9)
    used = [r for r in out["residuals"] if r.get("enabled", True) and r["flag"] not in ("check", "outlier")]
    assert all(r["image"] is not None for r in used)
    notes, caught = _call(diagnose_json, copy.deepcopy(data))
    assert caught == [] and (isinstance(notes, list) or str(notes))


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(valid_problems(behind=True))
def test_pairs_behind_the_camera_never_crash(data):
    test_random_valid_problems_give_a_finite_result_or_one_error.hypothesis.inner_test(data)


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.floats(-1e-300, 1e-300)
    | st.text(max_size=6),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=3)
    ),
    max_leaves=12,
)
TOP = ["image_units", "image_size", "focal_length", "principal_point", "points", "convergence", "initial"]
TOP += ["solve", "distortion", "remove_outliers", "detect_outliers", "unknown"]
POINT = ["name", "world", "image", "weight", "enabled", "check", "wieght"]


@st.composite
def invalid_problems(draw):
    data = draw(valid_problems())
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(["top", "point", "nested", "whole", "delete"]))
        points = data.get("points")
        if where in ("point", "delete") and not (
            isinstance(points, list) and points and all(isinstance(p, dict) for p in points)
        ):
            continue
        if where == "top":
            data[draw(st.sampled_from(TOP))] = draw(json_values)
        elif where == "point":
            data["points"][draw(st.integers(0, len(data["points"]) - 1))][draw(st.sampled_from(POINT))] = (
                draw(json_values)
            )
        elif where == "nested":
            key = draw(st.sampled_from(["initial", "solve", "distortion", "convergence"]))
            data[key] = {draw(st.text(max_size=12)): draw(json_values)}
        elif where == "whole":
            return draw(json_values)
        else:
            data["points"][draw(st.integers(0, len(data["points"]) - 1))].pop("world", None)
    return data


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(invalid_problems())
def test_random_invalid_structures_raise_only_resection_error(data):
    for function in (solve_json, diagnose_json):
        out, caught = _call(function, copy.deepcopy(data))
        assert caught == [], [str(w.message) for w in caught]
        if isinstance(out, ResectionError):
            assert 0 < len(str(out)) < 2000
        elif function is solve_json:  # the change happened to leave a valid problem
            assert _finite(out)


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(valid_problems(), st.sampled_from(["world", "image", "focal_length"]), st.floats(1e-320, 1e-100))
def test_coordinates_at_the_edge_of_double_precision(data, what, factor):
    """Scaled to 1e-300: refused with the real cause, never 'same coordinates' or a NaN."""
    if what == "focal_length":
        data["focal_length"] *= factor
    else:
        for p in data["points"]:
            p[what] = [c * factor for c in p[what]]
    # Below the smallest subnormal (~5e-324) distinct values can round to the same number: the input
    # then really holds coincident points, and any clear refusal is right.
    collapsed = what != "focal_length" and len({tuple(p[what]) for p in data["points"]}) < len(data["points"])
    out, caught = _call(solve_json, data)
    assert caught == []
    if collapsed:
        assert isinstance(out, ResectionError)
    elif isinstance(out, ResectionError):
        assert "same world coordinates" not in str(out) and "same image coordinates" not in str(out)
    else:
        assert _finite(out)
