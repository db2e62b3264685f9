# SPDX-License-Identifier: GPL-3.0-or-later
"""Slant distances of three points (core/closed_forms/three_point.py): the true distances are among
the solutions.

Noise-free triples seen from the origin, so the truth is known: the distances from the origin to
the three points. Besides random triples, the special cases each take their own way through the
solution: rays at right angles (zero coefficients of the quartic, solved one at a time), a root
where the two quadratics in u coincide (Dn(v) = 0: both roots of p are candidates), and a triangle
with a side of zero length (no solution).
"""

import math

import numpy as np
import pytest

from core.closed_forms import three_point


def _truth_found(world, tolerance=1e-12):
    world = np.asarray(world, dtype=float)
    truth = np.linalg.norm(world, axis=1)
    rays = world / truth[:, None]
    found = three_point.slant_distances(rays, world)
    assert found.ndim == 2 and found.shape[1] == 3 and len(found) and np.all(found > 0.0)
    return min(np.abs(s - truth).max() / truth.max() for s in found) <= tolerance


def test_random_triples_give_back_their_distances():
    rng = np.random.default_rng(21)
    for _ in range(300):
        world = rng.normal(size=(3, 3)) * rng.uniform(0.1, 10.0)
        world[:, 2] -= rng.uniform(2.0, 50.0)
        assert _truth_found(world, 1e-9)


@pytest.mark.parametrize(
    "world",
    [
        [[3.0, 0.0, 0.0], [0.0, 2.0, -1.0], [0.0, -1.0, -2.0]],  # three mutually perpendicular rays
        [[-3.0, 0.0, -3.0], [3.0, 0.0, -3.0], [-1.0, -2.0, -5.0]],  # rays 1 and 2 perpendicular
    ],
)
def test_perpendicular_rays(world):
    assert _truth_found(world)


def test_a_camera_on_the_axis_of_an_equilateral_triangle():
    a, z = 2.0, -10.0
    world = [[a, 0.0, z], [-a / 2, a * math.sqrt(3) / 2, z], [-a / 2, -a * math.sqrt(3) / 2, z]]
    assert _truth_found(world)


def test_a_side_of_zero_length_has_no_solution():
    world = np.array([[1.0, 0.0, -5.0], [1.0, 0.0, -5.0], [0.0, 1.0, -6.0]])
    rays = world / np.linalg.norm(world, axis=1)[:, None]
    assert three_point.slant_distances(rays, world).shape == (0, 3)
    owner, dist = three_point.slant_distances_batch(np.stack([rays, rays]), np.stack([world, world]))
    assert owner.shape == (0,) and dist.shape == (0, 3)
