# SPDX-License-Identifier: GPL-3.0-or-later
"""Four of the solver's warnings (core/solver.py), each on an input that should give it, by its text,
with what the warning claims checked beside it."""

import re

import numpy as np
import pytest

from core import Problem, solve
from core.geometry import rotation
from synth import scenes


def _scene(seed, n):
    return scenes.epnp_scene(np.random.default_rng(seed), n)


def _true_opk(s):
    return np.degrees(rotation.opk_from_world_to_image(s.cam_to_world.T))


def _has(solution, words):
    return [w for w in solution.warnings if words in w]


def test_an_initial_approximation_with_the_focal_length_solved_is_said_to_be_unused():
    s = _scene(7, 10)
    common = dict(solve_focal=True, image_size=(640, 480))
    # The true pose as the start: had it been used, the solve would start at the answer.
    started = solve(
        Problem(s.world, s.photo, 700.0, initial_station=s.station, initial_opk_deg=_true_opk(s), **common)
    )
    assert _has(started, "the initial approximation is not used when interior parameters are solved")
    plain = solve(Problem(s.world, s.photo, 700.0, **common))
    assert not _has(plain, "initial approximation")
    # Not used, as it says: the same camera and the same path to it as without it.
    assert started.seed_method == plain.seed_method != "initial"
    assert np.array_equal(started.station, plain.station) and started.iterations == plain.iterations


@pytest.mark.parametrize(
    "station_offset,opk_offset",
    [((0.0, 0.0, 0.0), (180.0, 0.0, 0.0)), ((100.0, 100.0, 100.0), (0.0, 0.0, 0.0))],
    ids=["turned-over", "100-m-off"],
)
def test_a_start_that_fails_gives_the_closed_form_seed_and_says_so(station_offset, opk_offset):
    s = _scene(7, 10)
    bad = solve(
        Problem(
            s.world,
            s.photo,
            800.0,
            initial_station=s.station + station_offset,
            initial_opk_deg=_true_opk(s) + opk_offset,
        )
    )
    assert _has(bad, "the refinement from the initial approximation failed; the closed-form seed was used")
    assert bad.seed_method != "initial"
    assert np.linalg.norm(bad.station - s.station) < 1e-6  # the seed found the true camera
    good = solve(Problem(s.world, s.photo, 800.0, initial_station=s.station, initial_opk_deg=_true_opk(s)))
    assert good.seed_method == "initial" and not _has(good, "closed-form seed")


def test_a_wrong_pair_comes_with_the_noise_of_the_other_points():
    s = _scene(7, 10)
    photo = s.noisy(np.random.default_rng(1), 1.0)
    others = np.arange(10) != 0
    without = solve(Problem(s.world, photo, 800.0, enabled=others))  # the nine right pairs alone
    photo[0] += (40.0, -30.0)
    sol = solve(Problem(s.world, photo, 800.0))
    assert sol.outliers == ["P1"]
    (said,) = _has(sol, "the noise of the other points is about")
    noise = float(re.search(r"about ([0-9.e+-]+) image units", said).group(1))
    # The others' noise, as their own solve measures it (sigma0, said to 3 figures; 0.51 here).
    assert noise == pytest.approx(without.sigma0, rel=5e-3)
    assert not _has(without, "the noise of the other points")


def test_a_pair_far_off_with_which_no_camera_is_determined_is_left_out_and_said_so():
    # Nine points with 0.5 px of noise; P1's image point 2250 px off, far outside the photo: the
    # least squares of all nine ends where no camera is determined (found among 200 random scenes).
    rng = np.random.default_rng(58)
    rng.integers(6, 12)  # the draws of the search that found it: nine points
    s = scenes.epnp_scene(rng, 9)
    photo = s.noisy(rng, 0.5)
    photo[0] += (-1710.92294535, -1461.79611559)
    sol = solve(Problem(s.world, photo, 800.0))  # leave-out not asked for
    assert _has(sol, "with the flagged pairs no camera is determined: they were left out")
    assert sol.outliers == ["P1"] and sol.flags[0] == "outlier"
    # Left out, as it says: the camera of the eight others (the true one, to the noise).
    assert np.linalg.norm(sol.station - s.station) < 0.05
    enabled = np.ones(9, dtype=bool)
    enabled[0] = False
    without = solve(Problem(s.world, photo, 800.0, enabled=enabled))
    assert np.allclose(sol.station, without.station, atol=1e-8)
