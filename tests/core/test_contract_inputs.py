# SPDX-License-Identifier: GPL-3.0-or-later
"""Inputs that used to pass unwarned: pixels outside the photo, image_size with mm, absurd distortion."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import Problem, ResectionError, diagnose_json, solve, solve_json
from core.geometry.interior import photo_to_pixel
from synth import scenes

W, H = 640, 480


def _pixel_problem(seed, n=10):
    """A pixel problem whose points all lie inside the 640 x 480 photo."""
    rng = np.random.default_rng(seed)
    scene = scenes.planar_scene(rng, n) if seed % 2 else scenes.oblique_scene(rng, n)
    px = photo_to_pixel(scene.noisy(rng, 0.3), (W, H))
    px = np.clip(px, 0.5, [W - 0.5, H - 0.5])
    points = [
        {"name": f"P{i}", "world": [float(c) for c in w], "image": [float(c) for c in p]}
        for i, (w, p) in enumerate(zip(scene.world, px))
    ]
    return {"image_units": "px", "image_size": [W, H], "focal_length": 800.0, "points": points}


def _moved(data, index, du, dv):
    points = [dict(p) for p in data["points"]]
    u, v = points[index]["image"]
    points[index]["image"] = [u + du, v + dv]
    return dict(data, points=points)


def _outside(u, v, past, side):
    """(du, dv) that puts pixel (u, v) `past` pixels beyond one edge."""
    return {
        "left": (-u - past, 0.0),
        "right": (W - u + past, 0.0),
        "top": (0.0, -v - past),
        "bottom": (0.0, H - v + past),
    }[side]


SIDES = st.sampled_from(["left", "right", "top", "bottom"])


def test_points_inside_the_photo_get_no_warning():
    data = _pixel_problem(4)
    assert not any("outside" in w for w in solve_json(data)["warnings"])


@settings(max_examples=40)
@given(st.integers(0, 10_000), st.integers(0, 9), st.floats(2.0, 0.99 * H), SIDES)
def test_a_point_outside_the_photo_is_named(seed, index, past, side):
    data = _pixel_problem(seed)
    u, v = data["points"][index]["image"]
    moved = _moved(data, index, *_outside(u, v, past, side))
    name = f"P{index}"
    notes = [w for w in diagnose_json(moved) if "outside the 640 x 480 pixel photo" in w]
    assert len(notes) == 1 and name in notes[0]
    try:
        out = solve_json(moved)
    except ResectionError as exc:  # the moved point may make the geometry unsolvable: said, not NaN
        assert str(exc)
    else:
        assert any(name in w and "outside" in w for w in out["warnings"])


@settings(max_examples=40)
@given(st.integers(0, 10_000), st.integers(0, 9), st.floats(1.01, 1e6), SIDES)
def test_a_point_far_outside_the_photo_is_refused(seed, index, widths, side):
    """More than one image width (height) past an edge: image_size or the units are wrong."""
    data = _pixel_problem(seed)
    u, v = data["points"][index]["image"]
    past = widths * (W if side in ("left", "right") else H)
    moved = _moved(data, index, *_outside(u, v, past, side))
    for call in (solve_json, diagnose_json):
        with pytest.raises(ResectionError, match=rf"point P{index}: .* far outside .* check image_size"):
            call(moved)


def test_a_disabled_point_far_outside_is_not_refused():
    data = _pixel_problem(6)
    moved = _moved(data, 0, 1e5, 0.0)
    moved["points"][0]["enabled"] = False
    out = solve_json(moved)
    assert out["residuals"][0]["enabled"] is False
    assert not any("outside" in w for w in out["warnings"])


@given(st.lists(st.floats(1.0, 1e5), min_size=2, max_size=2))
def test_image_size_with_mm_is_refused(size):
    data = _pixel_problem(3)
    data = dict(data, image_units="mm", image_size=size)
    with pytest.raises(ResectionError, match="image_size is given with image_units 'mm'"):
        solve_json(data)


@settings(max_examples=60)
@given(st.sampled_from(["k1", "k2", "k3"]), st.floats(100.001, 1e300), st.booleans())
def test_absurd_known_distortion_is_refused(term, size, negative):
    k = -size if negative else size
    data = dict(_pixel_problem(5), distortion={term: k})
    with pytest.raises(ResectionError, match=rf"the distortion {term} = .* far beyond any lens"):
        solve_json(data)
    rng = np.random.default_rng(0)
    scene = scenes.epnp_scene(rng, 6)
    dist = [0.0, 0.0, 0.0]
    dist[int(term[1]) - 1] = k
    with pytest.raises(ResectionError, match="far beyond any lens"):
        solve(Problem(scene.world, scene.photo, 800.0, distortion=dist))


def test_distortion_at_the_bound_is_accepted():
    """A real wide-angle lens (k1 = -0.3) and the bound itself are solved, not refused."""
    data = _pixel_problem(8)
    for k in (-0.3, 100.0):
        out = solve_json(dict(data, distortion={"k1": k}))
        assert out["distortion"]["k1"] == k


def test_plain_points_and_points_checked_one_by_one_give_the_same_problem():
    """Floats, lists and booleans are read in whole columns; anything else (integers, tuples, a
    numpy scalar, a point without optional keys) field by field: the same Problem either way."""
    from core.contract import problem_from_json

    data = _pixel_problem(3, n=8)
    for p in data["points"]:
        p.update(weight=1.0, enabled=True, check=False)
    plain, _ = problem_from_json(data)
    other = dict(data, points=[dict(p) for p in data["points"]])
    other["points"][0]["world"] = tuple(other["points"][0]["world"])
    other["points"][1]["image"] = [int(round(c)) for c in other["points"][1]["image"]]
    other["points"][2]["weight"] = np.float64(1.0)
    for key in ("weight", "enabled", "check"):
        del other["points"][3][key]
    checked, _ = problem_from_json(other)
    for field in ("points_world", "weights", "enabled", "check"):
        assert np.array_equal(getattr(plain, field), getattr(checked, field))
    expected = plain.points_photo.copy()
    expected[1] = problem_from_json(dict(data, points=[other["points"][1]]))[0].points_photo[0]
    assert np.array_equal(checked.points_photo, expected) and plain.names == checked.names


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"world": [1.0, 2.0, True]}, "point P0: world must be a number, got True"),
        ({"image": [1.0, float("nan")]}, "point P0: image must be a finite number, got nan"),
        ({"enabled": 1}, "point P0: enabled must be true or false, got 1"),
        ({"name": ""}, "point #1: name must be a non-empty string, got ''"),
    ],
)
def test_a_bad_field_among_plain_points_is_named_as_before(bad, message):
    data = _pixel_problem(4, n=6)
    data["points"][0] = dict(data["points"][0], **bad)
    with pytest.raises(ResectionError, match="^" + message.replace("(", r"\(").replace(")", r"\)") + "$"):
        solve_json(data)
