# SPDX-License-Identifier: GPL-3.0-or-later
"""Property-based tests: random valid problems never crash or give NaN; invalid ones raise cleanly."""

import json
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core import ResectionError, solve_json
from synth import scenes

finite = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False, allow_infinity=False)
anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
    st.lists(st.floats(allow_nan=True), max_size=4),
)


def _all_finite(obj):
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_all_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_all_finite(v) for v in obj)
    return True


@st.composite
def valid_problems(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    kind = draw(st.sampled_from(sorted(scenes.KINDS)))
    n = draw(st.integers(4, 30))
    noise = draw(st.sampled_from([0.0, 0.5, 3.0, 20.0]))
    rng = np.random.default_rng(seed)
    scene = scenes.KINDS[kind](rng, n)
    photo = scene.noisy(rng, noise) if noise else scene.photo
    units = "mm" if kind == "aerial-utm" else "px"
    points = []
    for i, (w, p) in enumerate(zip(scene.world, photo)):
        image = [float(p[0]), float(p[1])] if units == "mm" else [float(p[0] + 320), float(240 - p[1])]
        points.append({"name": f"p{i}", "world": [float(x) for x in w], "image": image})
    data = {"image_units": units, "focal_length": scene.principal_distance, "points": points}
    if units == "px":
        data["image_size"] = [640, 480]
    return data


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(valid_problems())
def test_valid_problems_solve_without_nan(data):
    try:
        out = solve_json(data)
    except ResectionError as exc:
        # Allowed only as a clear message (e.g. heavy noise on four points can leave no camera with
        # every point in front of it); never a crash.
        assert str(exc)
        return
    assert _all_finite(out)
    assert out["rms"] >= 0.0
    json.dumps(out, allow_nan=False)  # the output is strict JSON


@st.composite
def broken_problems(draw):
    data = draw(valid_problems())
    what = draw(st.sampled_from(["top", "point", "drop", "units", "duplicate", "few"]))
    if what == "top":
        data[draw(st.sampled_from(["focal_length", "image_units", "image_size", "points"]))] = draw(anything)
    elif what == "point":
        p = draw(st.sampled_from(data["points"]))
        p[draw(st.sampled_from(["name", "world", "image", "weight", "enabled"]))] = draw(anything)
    elif what == "drop":
        p = draw(st.sampled_from(data["points"]))
        del p[draw(st.sampled_from(["name", "world", "image"]))]
    elif what == "units":
        data["image_units"] = draw(st.sampled_from(["MM", "pixel", "", "inch"]))
    elif what == "duplicate":
        data["points"][1]["name"] = data["points"][0]["name"]
    else:
        data["points"] = data["points"][:3]
    return data


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(broken_problems())
def test_broken_problems_raise_the_project_exception_or_solve(data):
    """Every broken input either raises ResectionError or (when the change was harmless) solves."""
    try:
        out = solve_json(data)
    except ResectionError as exc:
        assert str(exc)
    else:
        assert _all_finite(out)
