# SPDX-License-Identifier: GPL-3.0-or-later
"""core/block/measure.py: tie points intersected from photos whose poses are held."""

import numpy as np
import pytest

from core.block.measure import intersect_held
from synth import block_scenes


def _poses(blk, data):
    return {p["name"]: (blk.stations[i], blk.rotations[i]) for i, p in enumerate(data["photos"])}


def test_noise_free_tie_points_are_found_where_they_are():
    blk = block_scenes.building(np.random.default_rng(3), n_photos=4, n_ties=40)
    data = blk.to_json()
    out = intersect_held(data, _poses(blk, data))
    truth = dict(zip(blk.names, blk.world))
    ties = [n for n, c in zip(blk.names, blk.control) if not c]
    seen_twice = [n for j, n in enumerate(blk.names) if not blk.control[j] and blk.seen[:, j].sum() >= 2]
    assert set(out) == set(seen_twice) and len(out) > 20 and set(out) <= set(ties)
    size = float(np.ptp(blk.world, axis=0).max())
    for name, (world, _std, angle, _cov) in out.items():
        assert np.abs(np.array(world) - truth[name]).max() < 1e-9 * size
        assert angle > 0.0


def test_standard_errors_follow_the_noise():
    """At 0.5 px the spread of the intersected points over noisy trials matches the reported errors."""
    blk = block_scenes.building(np.random.default_rng(5), n_photos=4, n_ties=30)
    truth = dict(zip(blk.names, blk.world))
    errors, stds, mahalanobis = [], [], []
    for trial in range(40):
        data = blk.to_json(rng=np.random.default_rng(100 + trial), noise_px=0.5)
        out = intersect_held(data, _poses(blk, data))
        for name, (world, std, _, cov) in out.items():
            e = np.array(world) - truth[name]
            errors.append(e)
            stds.append(std)
            cov = np.array(cov)
            assert np.sqrt(np.diag(cov)) == pytest.approx(std, rel=1e-12)
            mahalanobis.append(e @ np.linalg.solve(cov, e))
    errors, stds = np.array(errors), np.array(stds, dtype=float)
    ratio = np.sqrt(np.mean((errors / stds) ** 2))
    assert 0.8 < ratio < 1.25
    # The full covariance (the error ellipsoid) fits too: squared Mahalanobis distances are chi-square
    # with 3 degrees of freedom, mean 3, and about 95 % of the points lie inside the 95 % ellipsoid.
    mahalanobis = np.array(mahalanobis)
    assert 2.4 < mahalanobis.mean() < 3.75
    assert 0.92 < np.mean(mahalanobis < 7.815) < 0.98
