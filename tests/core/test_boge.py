# SPDX-License-Identifier: GPL-3.0-or-later
"""Boge's fictitious photography (seed 001, Tables 3-5): convergence and iteration counts."""

import numpy as np
import pytest

from core import Problem, solve
from synth import scenes

EPS_FT, EPS_ARCSEC = 0.01, 1.0  # Boge's checking values


def _problem(scene, **kw):
    return Problem(
        scene.world,
        scene.photo,
        scene.principal_distance,
        eps_position=EPS_FT,
        eps_rotation_arcsec=EPS_ARCSEC,
        **kw,
    )


@pytest.mark.parametrize("test", sorted(scenes.BOGE_TESTS))
def test_converges_from_the_seed(test):
    (t, s, a), boge_iterations, _ = scenes.BOGE_TESTS[test]
    scene = scenes.boge_scene(t, s, a)
    sol = solve(_problem(scene))
    assert sol.converged
    assert sol.seed_method != "initial"
    # The closed-form seed is exact on error-free data, so one normal-equation solution confirms it;
    # Boge needed 4 to 13 from rough approximations.
    assert 1 <= sol.iterations <= boge_iterations
    assert np.linalg.norm(sol.station - scene.station) < EPS_FT
    assert scenes.rotation_error_deg(sol.cam_to_world, scene.cam_to_world) < EPS_ARCSEC / 3600


@pytest.mark.parametrize("test", sorted(scenes.BOGE_TESTS))
def test_converges_from_boges_approximations(test):
    (t, s, a), _, _ = scenes.BOGE_TESTS[test]
    scene = scenes.boge_scene(t, s, a)
    position, opk = scenes.boge_initial(test)
    sol = solve(_problem(scene, initial_station=position, initial_opk_deg=np.array(opk)))
    assert sol.converged
    assert sol.seed_method == "initial"
    assert np.linalg.norm(sol.station - scene.station) < EPS_FT
    assert scenes.rotation_error_deg(sol.cam_to_world, scene.cam_to_world) < EPS_ARCSEC / 3600
    # The counts beside Boge's are printed by `make bench` and listed in README.md; where his
    # approximate angles are close to the truth (all tests but 32, whose kappa is 60 deg off in our
    # reading of his angles) the undamped steps converge in at most 5 iterations.
    if test != 32:
        assert sol.iterations <= 5


@pytest.mark.parametrize(
    "offset_ft,angle_error_deg",
    [(1000.0, 2.0), (1000.0, 1.0), (100.0, 2.0), (0.0, 1.0), (0.0, 0.0)],
)
def test_table5_initial_approximations(offset_ft, angle_error_deg):
    """Test 30 (tilt 20, swing 30, azimuth 150) from the starts of Boge's Table 5."""
    (t, s, a), _, _ = scenes.BOGE_TESTS[30]
    scene = scenes.boge_scene(t, s, a)
    m = scene.cam_to_world.T
    from core.geometry.rotation import opk_from_world_to_image

    opk = np.degrees(opk_from_world_to_image(m)) + angle_error_deg
    sol = solve(_problem(scene, initial_station=scene.station + offset_ft, initial_opk_deg=np.array(opk)))
    assert sol.converged and sol.seed_method == "initial"
    assert np.linalg.norm(sol.station - scene.station) < EPS_FT
    if offset_ft == 0.0 and angle_error_deg == 0.0:
        assert sol.iterations == 1  # Boge's Test 40: one iteration from the exact values
