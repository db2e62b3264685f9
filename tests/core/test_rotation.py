# SPDX-License-Identifier: GPL-3.0-or-later
"""Rotation conventions: omega-phi-kappa as Wolf and Dewitt (Boge's eqs. 1-2), and the round trips."""

import math

import numpy as np
import pytest

from core.geometry import rotation


def test_opk_matrix_elements_match_the_printed_collinearity_coefficients():
    """Boge's eqs. 1-2 print the elements of M; e.g. m31 = sin phi, m11 = cos phi cos kappa."""
    o, p, k = 0.3, -0.7, 1.1
    m = rotation.world_to_image_from_opk(o, p, k)
    so, co, sp, cp, sk, ck = (
        math.sin(o),
        math.cos(o),
        math.sin(p),
        math.cos(p),
        math.sin(k),
        math.cos(k),
    )
    expected = [
        [cp * ck, co * sk + so * sp * ck, so * sk - co * sp * ck],
        [-cp * sk, co * ck - so * sp * sk, so * ck + co * sp * sk],
        [sp, -so * cp, co * cp],
    ]
    assert np.allclose(m, expected, atol=1e-15)


@pytest.mark.parametrize("phi", [-90.0, -45.0, 0.0, 60.0, 90.0])
def test_opk_round_trip(phi):
    rng = np.random.default_rng(int(phi) + 100)
    for _ in range(50):
        o, k = rng.uniform(-180, 180, 2)
        m = rotation.world_to_image_from_opk(*np.radians([o, phi, k]))
        back = rotation.opk_from_world_to_image(m)
        assert np.allclose(rotation.world_to_image_from_opk(*back), m, atol=1e-12)


def test_partials_are_the_derivatives():
    angles = np.array([0.4, -1.2, 2.5])
    h = 1e-6
    for j, dm in enumerate(rotation.opk_partials(*angles)):
        e = np.zeros(3)
        e[j] = h
        num = (
            rotation.world_to_image_from_opk(*(angles + e)) - rotation.world_to_image_from_opk(*(angles - e))
        ) / (2 * h)
        assert np.allclose(dm, num, atol=1e-9)


def test_expm_is_a_rotation_for_small_and_large_angles():
    for v in ([1e-12, 0, 0], [0.1, -0.2, 0.3], [3.0, 0.1, -1.0]):
        r = rotation.expm_so3(np.array(v))
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0)


def test_tilt_swing_azimuth_of_a_vertical_photo():
    """Tilt 0, swing 180, azimuth 0 is the vertical photo (M = I) of Wolf and Dewitt."""
    assert np.allclose(rotation.world_to_image_from_tsa(0.0, math.pi, 0.0), np.eye(3), atol=1e-15)
    m = rotation.world_to_image_from_tsa(*np.radians([5.0, 180.0, 0.0]))
    assert np.allclose(np.degrees(rotation.opk_from_world_to_image(m)), [5.0, 0.0, 0.0], atol=1e-12)
