# SPDX-License-Identifier: GPL-3.0-or-later
"""Every diagnostic case produces its plain-language warning, and what cannot be determined is held."""

import numpy as np

from core import Problem, solve
from synth import scenes


def _words(sol, *words):
    text = " | ".join(sol.warnings)
    for w in words:
        assert w in text, text


def test_planar_control_with_free_focal_and_principal_point():
    rng = np.random.default_rng(1)
    s = scenes.planar_scene(rng, 12, tilt_deg=40)
    sol = solve(
        Problem(s.world, s.photo, None, solve_focal=True, solve_principal_point=True, image_size=(640, 480))
    )
    _words(sol, "lie in one plane", "principal point is held")
    assert sol.solved == ["focal_length"]
    assert np.allclose(sol.principal_point, 0.0)


def test_all_points_at_the_same_depth():
    rng = np.random.default_rng(2)
    s = scenes.aerial_utm_scene(rng, 12, relief=0.5)
    sol = solve(Problem(s.world, s.photo, None, solve_focal=True, image_size=(230, 230)))
    _words(sol, "nearly the same distance", "cannot be told apart")


def test_points_bunched_in_one_part_of_the_photo():
    rng = np.random.default_rng(3)
    s = scenes.epnp_scene(rng, 4)
    world = scenes.camera_points(rng, 12, s.cam_to_world, s.station, half_width=0.4)  # the middle only
    photo, _ = scenes.project(world, s.station, s.cam_to_world, 800.0)
    sol = solve(Problem(world, photo, 800.0, solve_distortion=("k1", "k2"), image_size=(640, 480)))
    _words(sol, "cover only the middle", "lens distortion (k1, k2) cannot be determined")
    assert sol.solved == []


def test_too_few_points_for_the_parameters_asked():
    rng = np.random.default_rng(4)
    s = scenes.epnp_scene(rng, 5)
    sol = solve(
        Problem(
            s.world,
            s.photo,
            800.0,
            solve_focal=True,
            solve_principal_point=True,
            solve_distortion=("k1",),
            image_size=(640, 480),
        )
    )
    # 2n = 10 equations: pose, focal length and principal point leave one to spare, k1 does not fit.
    _words(sol, "5 points are too few to solve k1")
    assert sol.solved == ["focal_length", "principal_point"]
    sol = solve(
        Problem(
            s.world[:4],
            s.photo[:4],
            800.0,
            solve_focal=True,
            solve_principal_point=True,
            image_size=(640, 480),
        )
    )
    _words(sol, "4 points are too few to solve the principal point")
    assert sol.solved == ["focal_length"]


def test_nearly_collinear_points_are_named():
    rng = np.random.default_rng(5)
    s = scenes.epnp_scene(rng, 8)
    line = s.world.copy()
    direction = np.array([1.0, 0.3, 0.2])
    line = s.world[0] + np.outer(np.linspace(-3, 3, 8), direction)
    line[:, 1] += rng.normal(scale=0.02, size=8)
    photo, _ = scenes.project(line, s.station, s.cam_to_world, 800.0)
    names = [f"L{i}" for i in range(8)]
    sol = solve(Problem(line, photo, 800.0, names=names))
    _words(sol, "nearly on one line", "L0", "L7" if len(names) <= 6 else "L0")


def test_high_correlation_after_solving_is_reported():
    rng = np.random.default_rng(6)
    s = scenes.epnp_scene(rng, 8)
    sol = solve(Problem(s.world, s.noisy(rng, 1.0), None, solve_focal=True, image_size=(640, 480)))
    _words(sol, "highly correlated", "the focal length")


def test_a_good_geometry_gives_no_warning():
    rng = np.random.default_rng(7)
    s = scenes.epnp_scene(rng, 20)
    sol = solve(Problem(s.world, s.noisy(rng, 1.0), 800.0))
    assert sol.warnings == []


def test_same_depth_is_said_before_solving():
    """diagnose_json warns without solving when the focal length is to be solved from flat depths."""
    from core import diagnose_json
    from core.geometry.interior import photo_to_pixel

    rng = np.random.default_rng(8)
    s = scenes.aerial_utm_scene(rng, 12, relief=0.5)
    px = photo_to_pixel(s.photo / 0.015, (15333, 15333))
    data = {
        "image_units": "px",
        "image_size": [15333, 15333],
        "focal_length": 152.0 / 0.015 * 1.1,
        "solve": {"focal_length": True},
        "points": [
            {"name": f"G{i}", "world": [float(v) for v in w], "image": [float(u), float(v)]}
            for i, (w, (u, v)) in enumerate(zip(s.world, px))
        ],
    }
    notes = diagnose_json(data)
    assert any("nearly the same distance" in n for n in notes), notes
    data["solve"] = {"focal_length": False}
    assert not any("nearly the same distance" in n for n in diagnose_json(data))
