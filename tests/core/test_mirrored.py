# SPDX-License-Identifier: GPL-3.0-or-later
"""Mirrored input (v up, u mirrored, a left-handed world, pixels given as mm) is said in plain words.

Such input solves to a camera tens of metres (or, for aerial photos, kilometres) off with residuals
far above the noise; the warning names the likely cause. Clean photos must never get it.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import Problem, ResectionError, solve, solve_json
from core.geometry.interior import photo_to_pixel
from synth import scenes

MIRROR_WORDS = ("look mirrored", "look like pixels")


def _mirror_warnings(solution):
    return [w for w in solution.warnings if any(word in w for word in MIRROR_WORDS)]


@st.composite
def clean_photos(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    kind = draw(st.sampled_from(sorted(scenes.KINDS)))
    n = draw(st.integers(4, 25))
    noise = draw(st.floats(0.0, 2.0))
    rng = np.random.default_rng(seed)
    scene = scenes.KINDS[kind](rng, n)
    photo = scene.noisy(rng, noise)
    size = (640, 480) if kind != "aerial-utm" and draw(st.booleans()) else None
    return scene, photo, size, draw(st.booleans())


@settings(max_examples=60)
@given(clean_photos())
def test_clean_photos_are_never_called_mirrored(case):
    scene, photo, size, focal_free = case
    problem = Problem(
        scene.world,
        photo,
        scene.principal_distance * (1.1 if focal_free else 1.0),
        image_size=size,
        solve_focal=focal_free and len(photo) >= 5,
    )
    try:
        solution = solve(problem)
    except ResectionError:
        return  # e.g. the focal length of a near-vertical aerial photo: not this test's concern
    assert _mirror_warnings(solution) == []


@settings(max_examples=40)
@given(st.integers(0, 2**32 - 1), st.integers(1, 3))
def test_clean_photos_with_wrong_pairs_are_not_called_mirrored(seed, wrong):
    """Blunders raise the residuals too, but a mirror image explains them no better."""
    rng = np.random.default_rng(seed)
    scene = scenes.epnp_scene(rng, 12)
    photo = scene.noisy(rng, 0.5)
    photo[:wrong] += rng.uniform(20.0, 80.0, (wrong, 2)) * rng.choice([-1.0, 1.0], (wrong, 2))
    assert _mirror_warnings(solve(Problem(scene.world, photo, 800.0))) == []


def _mirror(scene, photo, how):
    world = scene.world.copy()
    photo = photo.copy()
    if how == "v up":
        photo[:, 1] *= -1.0
    elif how == "u mirrored":
        photo[:, 0] *= -1.0
    else:  # a left-handed world: one axis flipped
        world[:, "xyz".index(how[-1])] *= -1.0
    return world, photo


@settings(max_examples=60)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(5, 25),
    st.floats(0.0, 1.0),
    st.sampled_from(["v up", "u mirrored", "world x", "world y", "world z"]),
)
def test_mirrored_general_scenes_are_named(seed, n, noise, how):
    """Non-planar control (the EPnP protocol): every mirrored input gets the warning."""
    rng = np.random.default_rng(seed)
    scene = scenes.epnp_scene(rng, n)
    world, photo = _mirror(scene, scene.noisy(rng, noise), how)
    solution = solve(Problem(world, photo, 800.0, image_size=(640, 480)))
    found = _mirror_warnings(solution)
    assert len(found) == 1 and "v measured upward" in found[0], solution.warnings
    assert solution.warnings[0] == found[0]  # first: the flagged pairs that follow are its symptoms


@pytest.mark.parametrize("kind", ["oblique", "aerial-utm"])
def test_mirrored_oblique_and_aerial_photos_are_mostly_named(kind):
    """Shallow relief makes a mirror image fit better than a general scene's: measured rate >= 80 %.

    (Measured while writing: 33/40 oblique, 38/40 aerial at 0.2-1.5 px noise.)
    """
    rng = np.random.default_rng(7)
    named = 0
    for trial in range(20):
        scene = scenes.KINDS[kind](rng, int(rng.integers(8, 20)))
        world, photo = _mirror(scene, scene.noisy(rng, 0.5), ["v up", "world z"][trial % 2])
        named += bool(_mirror_warnings(solve(Problem(world, photo, scene.principal_distance))))
    assert named >= 16


def test_planar_control_cannot_be_told_and_says_nothing():
    """One view of a plane: the mirror image is the view from the other side; nothing to detect."""
    rng = np.random.default_rng(3)
    scene = scenes.planar_scene(rng, 12)
    world, photo = _mirror(scene, scene.noisy(rng, 0.5), "v up")
    assert _mirror_warnings(solve(Problem(world, photo, 800.0))) == []


def _json_points(world, image):
    return [
        {"name": f"P{i}", "world": [float(c) for c in w], "image": [float(c) for c in p]}
        for i, (w, p) in enumerate(zip(world, image))
    ]


@settings(max_examples=30)
@given(st.integers(0, 2**32 - 1), st.integers(8, 20))
def test_v_measured_upward_in_pixels(seed, n):
    """The JSON contract: pixel v counted up from the bottom edge (h - v) is named as such."""
    rng = np.random.default_rng(seed)
    scene = scenes.epnp_scene(rng, n)
    px = photo_to_pixel(scene.noisy(rng, 0.5), (640, 480))
    px[:, 1] = 480.0 - px[:, 1]
    data = {"image_units": "px", "image_size": [640, 480], "focal_length": 800.0}
    out = solve_json(dict(data, points=_json_points(scene.world, px)))
    assert any("v measured upward" in w for w in out["warnings"]), out["warnings"]
    # The warning is right: the same data with v down solves to the true camera, without it.
    px[:, 1] = 480.0 - px[:, 1]
    fixed = solve_json(dict(data, points=_json_points(scene.world, px)))
    assert np.linalg.norm(np.array(fixed["position"]) - scene.station) < 0.05
    assert not any("mirror" in w for w in fixed["warnings"])


@pytest.mark.parametrize("kind", ["general", "oblique", "planar"])
def test_pixels_given_as_mm_are_named(kind):
    """Pixels (top-left origin, v down) declared 'mm': named for every kind, even planar control."""
    rng = np.random.default_rng(21)
    named = 0
    for _ in range(10):
        scene = scenes.KINDS[kind](rng, 30)
        px = photo_to_pixel(scene.noisy(rng, 0.5), (640, 480))
        inside = np.flatnonzero(np.all((px > 0.0) & (px < [640.0, 480.0]), axis=1))[:12]
        points = _json_points(scene.world[inside], px[inside])
        out = solve_json({"image_units": "mm", "focal_length": 800.0, "points": points})
        named += any("pixels given as 'mm'" in w and "image_units 'px'" in w for w in out["warnings"])
    assert named >= 8


def test_the_mirrored_search_cut_short_says_what_the_full_search_says(monkeypatch):
    """The mirrored pose search stops after its best triple's rivals when they fit no better than
    the camera found (diagnostics.MIRROR_GIVE_UP): the same warnings as refining every seed."""
    from core.robustness import diagnostics

    rng = np.random.default_rng(17)
    cases = []
    for trial in range(40):
        kind = sorted(scenes.KINDS)[trial % 4]
        scene = scenes.KINDS[kind](rng, int(rng.integers(6, 25)))
        photo = scene.noisy(rng, float(rng.uniform(0.2, 2.0)))
        how = ["v up", "world z", "u mirrored", None][trial // 4 % 4]
        world, photo = _mirror(scene, photo, how) if how else (scene.world, photo)
        if trial % 8 == 7:
            photo[:2] += rng.uniform(20.0, 60.0, (2, 2)) * scene.pixel_size
        cases.append(Problem(world, photo, scene.principal_distance))
    cut = [solve(p).warnings for p in cases]
    monkeypatch.setattr(diagnostics, "MIRROR_GIVE_UP", float("inf"))
    full = [solve(p).warnings for p in cases]
    assert cut == full
    named = sum(any(word in x for x in w for word in MIRROR_WORDS) for w in full)
    assert named >= 15, named
