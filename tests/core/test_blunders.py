# SPDX-License-Identifier: GPL-3.0-or-later
"""Wrong and swapped pairs are found and named; they can be left out; good points are not flagged."""

import numpy as np
import pytest

from core import Problem, solve, solve_json
from synth import scenes


def _corrupt(rng, photo):
    """One grossly wrong point (P0) and one swapped pair (P3, P7)."""
    photo = photo.copy()
    photo[0] += rng.choice([-1.0, 1.0], 2) * rng.uniform(20.0, 60.0, 2)
    photo[[3, 7]] = photo[[7, 3]]
    return photo


@pytest.mark.parametrize("kind", sorted(scenes.KINDS))
def test_one_swap_and_one_wrong_point_among_twelve_are_found(kind):
    rng = np.random.default_rng(100 + len(kind))
    runs, found = 50, 0
    for _ in range(runs):
        s = scenes.KINDS[kind](rng, 12)
        names = [f"P{i}" for i in range(12)]
        noise_px = 1.0
        photo = s.noisy(rng, noise_px)
        photo = s.photo + (_corrupt(rng, photo / s.pixel_size) * s.pixel_size - s.photo)
        sol = solve(Problem(s.world, photo, s.principal_distance, names=names))
        ok = sol.outliers == ["P0", "P3", "P7"] and [sorted(p) for p in sol.swaps] == [["P3", "P7"]]
        found += ok
    assert found >= 0.98 * runs, found


def test_the_warnings_name_the_pairs_in_plain_words():
    rng = np.random.default_rng(3)
    s = scenes.epnp_scene(rng, 12)
    names = [f"P{i}" for i in range(12)]
    sol = solve(Problem(s.world, _corrupt(rng, s.noisy(rng, 1.0)), 800.0, names=names))
    text = " | ".join(sol.warnings)
    assert "P3 and P7 look swapped" in text or "P7 and P3 look swapped" in text
    assert "the pair P0 looks wrong" in text and "check it, or disable it" in text
    assert sol.flags[0] == sol.flags[3] == sol.flags[7] == "outlier"
    assert sol.flags[1] is None


def test_remove_outliers_solves_without_them():
    rng = np.random.default_rng(4)
    s = scenes.epnp_scene(rng, 12)
    photo = _corrupt(rng, s.noisy(rng, 1.0))
    names = [f"P{i}" for i in range(12)]
    removed = solve(Problem(s.world, photo, 800.0, names=names, remove_outliers=True))
    enabled = np.ones(12, dtype=bool)
    enabled[[0, 3, 7]] = False
    by_hand = solve(Problem(s.world, photo, 800.0, names=names, enabled=enabled))
    assert np.allclose(removed.station, by_hand.station, atol=1e-10)
    assert removed.outliers == ["P0", "P3", "P7"]
    assert "it was left out" in " | ".join(removed.warnings)
    kept = solve(Problem(s.world, photo, 800.0, names=names))
    assert np.linalg.norm(kept.station - s.station) > 5 * np.linalg.norm(removed.station - s.station)


def test_good_points_are_not_flagged():
    rng = np.random.default_rng(5)
    flagged = 0
    for n in (6, 8, 12, 30, 100):
        for _ in range(20):
            s = scenes.epnp_scene(rng, n)
            flagged += bool(solve(Problem(s.world, s.noisy(rng, 1.0), 800.0)).outliers)
    assert flagged <= 1  # the test's level is 0.001 per photo


def test_contract_flags_and_options(six_points):
    data = dict(six_points)
    data["points"] = [dict(p) for p in data["points"]]
    data["points"][2]["check"] = True
    out = solve_json(data)
    assert [r["flag"] for r in out["residuals"]].count("check") == 1
    assert out["outliers"] == [] and out["swaps"] == []
    assert out["check_rms"] is not None
    out = solve_json(dict(data, detect_outliers=False, remove_outliers=True))
    assert out["outliers"] == []
