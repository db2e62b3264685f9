# SPDX-License-Identifier: GPL-3.0-or-later
"""Round trips on synthetic cameras: the truth back to machine precision, and never worse than OpenCV."""

import math

import numpy as np
import pytest

from core import Problem, solve
from core.geometry.rotation import world_to_image_from_opk
from synth import scenes

REL = 1e-9


def _errors(sol, scene):
    scale = float(np.mean(np.linalg.norm(scene.world - scene.station, axis=1)))
    pos = float(np.linalg.norm(sol.station - scene.station)) / scale
    rot = math.radians(scenes.rotation_error_deg(sol.cam_to_world, scene.cam_to_world))
    return pos, rot


def _assert_exact(scene):
    sol = solve(Problem(scene.world, scene.photo, scene.principal_distance))
    pos, rot = _errors(sol, scene)
    assert sol.converged
    assert pos < REL and rot < REL, (pos, rot)
    return sol


def _assert_not_worse_than_opencv(scene, rng, sigma_px=1.0):
    photo = scene.noisy(rng, sigma_px)
    sol = solve(Problem(scene.world, photo, scene.principal_distance))
    ours = float(np.sum(sol.residuals**2))
    cv = scenes.opencv_refined(scene.world, photo, scene.principal_distance)
    if cv is not None:
        assert ours <= cv[2] * (1.0 + 1e-9), (ours, cv[2])
    return sol


ATTITUDES = [
    (o, p, k)
    for o in (-180.0, -135.0, -90.0, -30.0, 0.0, 45.0, 90.0, 150.0)
    for p in (-90.0, -60.0, 0.0, 30.0, 89.999, 90.0)
    for k in (-120.0, 0.0, 75.0)
]


@pytest.mark.parametrize("omega,phi,kappa", ATTITUDES)
def test_every_attitude_noise_free(omega, phi, kappa):
    """The whole sphere, including the gimbal lock of omega-phi-kappa at phi = +-90 deg."""
    rng = np.random.default_rng(abs(hash((omega, phi, kappa))) % 2**32)
    rot = world_to_image_from_opk(*np.radians([omega, phi, kappa])).T
    scene = scenes.epnp_scene(rng, 8, cam_to_world=rot)
    sol = _assert_exact(scene)
    # omega-phi-kappa reproduce the rotation (at the lock only omega -+ kappa is defined).
    m = world_to_image_from_opk(*np.radians(sol.omega_phi_kappa_deg))
    assert np.allclose(m.T, scene.cam_to_world, atol=1e-9)


@pytest.mark.parametrize("n", [4, 5, 6, 10, 50, 300])
@pytest.mark.parametrize("kind", sorted(scenes.KINDS))
def test_random_scenes_noise_free(kind, n):
    rng = np.random.default_rng(1000 + n)
    for _ in range(20):
        _assert_exact(scenes.KINDS[kind](rng, n))


@pytest.mark.parametrize("n", [4, 6, 10, 100])
@pytest.mark.parametrize("kind", sorted(scenes.KINDS))
def test_random_scenes_noisy_not_worse_than_opencv(kind, n):
    rng = np.random.default_rng(2000 + n)
    for _ in range(20):
        _assert_not_worse_than_opencv(scenes.KINDS[kind](rng, n), rng)


def test_horizontal_terrestrial_view():
    """A camera looking along the horizon at a facade (the world Z is up)."""
    rng = np.random.default_rng(3)
    station = np.array([10.0, -30.0, 1.7])
    rot = scenes.look_at(station, station + np.array([0.2, 1.0, 0.0]))
    scene = scenes.epnp_scene(rng, 10, cam_to_world=rot)
    scene.station = station
    scene.world = scenes.camera_points(rng, 10, rot, station, depth=(10.0, 40.0), half_width=8.0)
    scene.photo, _ = scenes.project(scene.world, station, rot, scene.principal_distance)
    sol = _assert_exact(scene)
    assert abs(sol.omega_phi_kappa_deg[0]) == pytest.approx(90.0, abs=15.0)
    _assert_not_worse_than_opencv(scene, rng)


def test_upward_view():
    """A camera looking straight up at a ceiling, and tilted up at a tower."""
    rng = np.random.default_rng(4)
    for target in ([0.0, 0.0, 10.0], [3.0, 1.0, 20.0]):
        station = np.array([0.0, 0.0, 0.0])
        rot = scenes.look_at(station, target, up=(0.0, 1.0, 0.0))
        assert rot[2, 2] < 0.0  # the camera's backward axis points down: it looks up
        world = scenes.camera_points(rng, 8, rot, station, depth=(8.0, 12.0), half_width=3.0)
        photo, _ = scenes.project(world, station, rot, 800.0)
        scene = scenes.Scene(station, rot, 800.0, world, photo)
        _assert_exact(scene)
        _assert_not_worse_than_opencv(scene, rng)


def test_exactly_planar_control_at_four_points():
    rng = np.random.default_rng(5)
    for _ in range(50):
        scene = scenes.planar_scene(rng, 4)
        assert np.all(scene.world[:, 2] == 0.0)
        _assert_exact(scene)


def test_utm_and_centred_coordinates_agree():
    rng = np.random.default_rng(6)
    scene = scenes.aerial_utm_scene(rng, 12)
    photo = scene.noisy(rng, 1.0)
    raw = solve(Problem(scene.world, photo, scene.principal_distance))
    offset = np.round(scene.world.mean(axis=0), -3)
    local = solve(Problem(scene.world - offset, photo, scene.principal_distance))
    assert np.allclose(local.station + offset, raw.station, atol=1e-6, rtol=0)
    assert np.allclose(local.cam_to_world, raw.cam_to_world, atol=1e-12)
    assert np.allclose(local.std_position, raw.std_position, rtol=1e-6)


def test_weights_change_the_solution_as_least_squares_should():
    """Down-weighting a disturbed point moves the answer towards the solution without it."""
    rng = np.random.default_rng(7)
    scene = scenes.epnp_scene(rng, 10)
    photo = scene.photo.copy()
    photo[0] += 5.0
    w = np.ones(10)
    full = solve(Problem(scene.world, photo, 800.0, weights=w))
    w[0] = 1e-6
    light = solve(Problem(scene.world, photo, 800.0, weights=w))
    enabled = np.ones(10, dtype=bool)
    enabled[0] = False
    without = solve(Problem(scene.world, photo, 800.0, enabled=enabled))
    assert np.linalg.norm(light.station - without.station) < 1e-3 * np.linalg.norm(
        full.station - without.station
    )
    # The disabled point still gets a residual: the 5 px it was moved by.
    assert np.linalg.norm(without.residuals[0]) == pytest.approx(math.hypot(5, 5), rel=1e-6)


def test_points_behind_the_camera_are_never_accepted():
    rng = np.random.default_rng(8)
    for _ in range(20):
        scene = scenes.epnp_scene(rng, 6)
        sol = solve(Problem(scene.world, scene.noisy(rng, 2.0), 800.0))
        q = (scene.world - sol.station) @ sol.cam_to_world
        assert np.all(q[:, 2] < 0.0)
