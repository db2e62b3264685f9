# SPDX-License-Identifier: GPL-3.0-or-later
"""The quick check that spares the search for wrong pairs changes no result.

From 6 to 29 points the fit of all points is tested before the robust search (robust._clean_sigma);
when it passes, the search is skipped. Each photo here is solved both ways, with the check and with
the search always run, and the answers must be the same: the flagged pairs, the swaps and the camera.
"""

import numpy as np
import pytest

from core import Problem, solve
from core.robustness import robust
from synth import scenes


def _hostile(rng, kind, n):
    s, photo, wrong = scenes.hostile_photo(rng, kind, n)
    names = [f"P{i}" for i in range(n)]
    return Problem(s.world, photo, s.principal_distance, names=names), {names[i] for i in wrong}


def _answer(sol):
    return sol.outliers, sol.swaps, sol.station.tolist(), sol.cam_to_world.tolist()


@pytest.mark.parametrize("kind", sorted(scenes.KINDS))
def test_the_quick_check_gives_what_the_search_gives(kind, monkeypatch):
    """The same answer, except where the search flags only good points (a false flag spared)."""
    rng = np.random.default_rng(len(kind))
    photos = [_hostile(rng, kind, int(rng.integers(6, 30))) for _ in range(60)]
    taken = []
    check = robust._clean_sigma

    def counted(*args):
        sigma = check(*args)
        taken.append(sigma is not None)
        return sigma

    monkeypatch.setattr(robust, "_clean_sigma", counted)
    quick, spared = [], 0
    for prob, wrong in photos:
        taken.clear()
        quick.append(_answer(solve(prob)))
        spared += not wrong and taken[:1] == [True]
    # Below 30 points, the robust search on every photo (as before the quick check).
    monkeypatch.setattr(robust, "SMALL_QUICK_FROM", robust.QUICK_FROM)
    agree = 0
    for (prob, wrong), ours in zip(photos, quick):
        searched = _answer(solve(prob))
        agree += ours == searched
        if ours != searched:
            assert ours[0] == [] and not wrong & set(searched[0]), (ours[:2], searched[:2], wrong)
    assert agree >= len(photos) - 2, agree
    # The check must actually spare the search on most clean photos, or it is only a cost.
    clean = sum(not wrong for _, wrong in photos)
    assert spared >= 0.5 * clean, (spared, clean)


@pytest.mark.parametrize("seed", [1, 4, 82, 97])
def test_two_small_wrong_pairs_that_share_out_their_errors_still_get_the_search(seed, monkeypatch):
    """No residual of the fit of all points stands out, yet the search runs and finds both pairs."""
    rng = np.random.default_rng(seed)
    s = scenes.epnp_scene(rng, 10)
    photo = s.noisy(rng, 0.3)
    photo[[2, 6]] += rng.choice([-1.0, 1.0], (2, 2)) * rng.uniform(4.0, 10.0, (2, 2))
    rest_fits, calls = robust._rest_fits, []

    def recorded(*args):
        calls.append(rest_fits(*args))
        return calls[-1]

    monkeypatch.setattr(robust, "_rest_fits", recorded)
    sol = solve(Problem(s.world, photo, 800.0, names=[f"P{i}" for i in range(10)]))
    # _rest_fits runs only when nothing stood out in the fit of all points; it sends the photo on.
    assert calls == [False]
    assert sol.outliers == ["P2", "P6"]
