# SPDX-License-Identifier: GPL-3.0-or-later
"""Noisy blocks: the adjustment reaches the least-squares optimum that scipy finds independently.

The oracle (tests/block_oracle.py) writes the model out from the documented conventions and solves
it with scipy.optimize.least_squares (trf, jac_sparsity) from the true block; the two optimum costs
agree to 1e-9 relative, and so do the poses.
"""

import numpy as np
import pytest

from core import adjust_json
from synth import block_oracle, block_scenes


def _our_cost(out):
    return out["sigma0"] ** 2 * out["redundancy"]


def _oracle(blk, data, out, free_lens=()):
    control = {c["name"] for c in data["control_points"] if "sigma" not in c}
    start = {n: w for n, w in zip(blk.names, blk.world) if n not in control}
    used = {p["name"] for p in out["points"] if p["world"] is not None and p["name"] in start}
    start = {n: start[n] for n in used}
    return block_oracle.solve(data, blk.stations, blk.rotations, start, free_lens=free_lens)


CASES = {
    "building": lambda rng: block_scenes.building(rng),
    "strip": lambda rng: block_scenes.strip(rng),
    "grid": lambda rng: block_scenes.grid(rng, 3, 4, 600, n_control=12),
    "relative pair": lambda rng: block_scenes.relative_pair(rng),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_noisy_block_at_the_independent_optimum(name):
    rng = np.random.default_rng(21)
    blk = CASES[name](rng)
    data = blk.to_json(rng, noise_px=0.5, sigma=None)
    out = adjust_json(data)
    assert out["converged"] and out["outliers"] == []
    cost, _, (pose, _, _), _ = _oracle(blk, data, out)
    ours = _our_cost(out)
    assert abs(ours - cost) <= 1e-9 * cost, (ours, cost)
    scale = float(np.ptp(blk.world, axis=0).max())
    for i, photo in enumerate(out["photos"]):
        assert np.abs(np.array(photo["position"]) - pose[i, :3]).max() < 1e-6 * scale
    assert out["sigma0"] == pytest.approx(0.5, rel=0.15)


def test_weighted_control_and_a_free_lens_at_the_independent_optimum():
    rng = np.random.default_rng(5)
    blk = block_scenes.building(rng, n_photos=8, n_ties=200)
    data = blk.to_json(rng, noise_px=0.5, sigma=0.01, solve={"focal_length": True, "principal_point": True})
    out = adjust_json(data)
    assert out["converged"]
    cost, _, (_, lens, pts), names = _oracle(blk, data, out, free_lens=("focal_length", "ppx", "ppy"))
    ours = _our_cost(out)
    assert abs(ours - cost) <= 1e-9 * cost, (ours, cost)
    assert out["lenses"][0]["focal_length"] == pytest.approx(lens[0], rel=1e-8)
    adjusted = {p["name"]: p for p in out["points"]}
    for n, xyz in zip(names, pts):
        assert np.abs(np.array(adjusted[n]["world"]) - xyz).max() < 1e-6
    weighted = [p for p in out["points"] if p["kind"] == "weighted control"]
    assert weighted and all(p["std_errors"] is not None and max(p["std_errors"]) < 0.01 for p in weighted)
