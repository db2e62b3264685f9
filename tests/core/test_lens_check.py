# SPDX-License-Identifier: GPL-3.0-or-later
"""A wrong focal length is named as the cause of a residual pattern; one wrong pair still is not."""

import numpy as np
import pytest

from core import solve_json
from core.geometry.interior import photo_to_pixel
from core.robustness import lens_check
from synth import scenes


def _problem(scene, photo, focal):
    px = photo_to_pixel(photo, (640, 480))
    return {
        "image_units": "px",
        "image_size": [640, 480],
        "focal_length": float(focal),
        "points": [
            {"name": f"P{i}", "world": list(map(float, w)), "image": list(map(float, p))}
            for i, (w, p) in enumerate(zip(scene.world, px))
        ],
    }


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("given", [560.0, 1100.0])  # true: 800 px, 30 % short or 37 % long
def test_a_wrong_focal_length_is_named_instead_of_a_pair(seed, given):
    rng = np.random.default_rng(seed)
    scene = scenes.epnp_scene(rng, 12)
    data = _problem(scene, scene.noisy(rng, 0.5), given)
    result = solve_json(data)
    assert result["rms"] > 2.0  # the fixed wrong lens leaves a visible error
    note = lens_check.explain(data, result)
    assert note is not None, (result["rms"], result["warnings"])
    assert "wrong focal length" in note and "not one wrong pair" in note
    # The focal length it quotes is near the true one, not the given one.
    quoted = float(note.split("(focal length ")[1].split(" instead")[0])
    assert abs(quoted - 800.0) < 0.05 * 800.0, note


def test_the_wrong_focal_length_of_a_deep_scene_is_found():
    # Depths from 4 to 8 m at 2 m width: a 30 % focal error leaves a pattern far above the noise.
    found = 0
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        scene = scenes.epnp_scene(rng, 12)
        data = _problem(scene, scene.noisy(rng, 0.5), 560.0)
        result = solve_json(data)
        found += lens_check.explain(data, result) is not None
    assert found >= 9, found


@pytest.mark.parametrize("seed", range(5))
def test_one_wrong_pair_with_the_right_lens_is_not_blamed_on_the_lens(seed):
    rng = np.random.default_rng(50 + seed)
    scene = scenes.epnp_scene(rng, 12)
    photo = scene.noisy(rng, 0.5)
    photo[0] += rng.choice([-1.0, 1.0], 2) * rng.uniform(30.0, 60.0, 2)
    data = _problem(scene, photo, 800.0)
    result = solve_json(data)
    assert "P0" in result["outliers"]
    assert lens_check.explain(data, result) is None


def test_a_clean_fit_or_a_solved_focal_length_needs_no_explanation():
    rng = np.random.default_rng(7)
    scene = scenes.epnp_scene(rng, 12)
    data = _problem(scene, scene.noisy(rng, 0.5), 800.0)
    assert lens_check.explain(data, solve_json(data)) is None
    data_free = {**_problem(scene, scene.noisy(rng, 0.5), 560.0), "solve": {"focal_length": True}}
    assert lens_check.explain(data_free, solve_json(data_free)) is None
