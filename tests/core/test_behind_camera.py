# SPDX-License-Identifier: GPL-3.0-or-later
"""A wrong pair whose control point stands behind the camera is found, named and left out.

The user paired a click with the wrong Empty, one on the other side of the camera (inside a room).
Such a pair has no least-squares solution in front of the camera, so it must never crash the search,
never make the normal equations singular and never pull the camera away: the answer is the optimum
of the good pairs, with the wrong one named.
"""

import math
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core import Problem, ResectionError, solve
from core.robustness import robust
from synth import scenes


def _behind(rng, scene, index, how):
    """Control point `index` moved behind the true camera.

    'antipodal': through the station onto the same ray, so its image is unchanged (only the side of the
    camera is wrong); 'mirrored': reflected in the image plane's parallel through the station; 'random':
    anywhere behind, within the depth range of the scene.
    """
    world = scene.world.copy()
    q = (world[index] - scene.station) @ scene.cam_to_world
    if how == "antipodal":
        q = -q * rng.uniform(0.5, 2.0)
    elif how == "mirrored":
        q[2] = -q[2]
    else:
        depth = float(np.median(np.abs(((scene.world - scene.station) @ scene.cam_to_world)[:, 2])))
        q = np.array([*rng.uniform(-depth, depth, 2), rng.uniform(0.2, 2.0) * depth])
    world[index] = scene.station + scene.cam_to_world @ q
    return world


def _good_only(world, photo, scene, wrong, names):
    enabled = np.ones(len(world), dtype=bool)
    enabled[wrong] = False
    return solve(Problem(world, photo, scene.principal_distance, names=names, enabled=enabled))


def _same_camera(a, b, scene):
    spread = float(np.sqrt(np.mean(np.sum((scene.world - scene.world.mean(axis=0)) ** 2, axis=1))))
    assert np.linalg.norm(a.station - b.station) <= 1e-8 * spread
    assert np.abs(a.cam_to_world - b.cam_to_world).max() <= 1e-8


def _instances(seed, count):
    rng = np.random.default_rng(seed)
    kinds = sorted(scenes.KINDS)
    for trial in range(count):
        kind = kinds[trial % len(kinds)]
        n = int(rng.integers(7, 40))
        scene = scenes.KINDS[kind](rng, n)
        photo = scene.noisy(rng, 1.0)
        wrong = sorted(rng.choice(n, 1 if n < 12 else int(rng.integers(1, 3)), replace=False).tolist())
        world = scene.world
        for i in wrong:
            scene_i = scenes.Scene(scene.station, scene.cam_to_world, scene.principal_distance, world, photo)
            world = _behind(rng, scene_i, i, ("antipodal", "mirrored", "random")[trial % 3])
        yield kind, n, scene, world, photo, wrong


@pytest.mark.parametrize("remove", [False, True])
def test_pairs_behind_the_camera_are_named_and_the_camera_is_the_optimum_of_the_good_ones(remove):
    checked = 0
    for kind, n, scene, world, photo, wrong in _instances(17 + remove, 80):
        names = [f"P{i}" for i in range(n)]
        sol = solve(Problem(world, photo, scene.principal_distance, names=names, remove_outliers=remove))
        assert sol.outliers == [names[i] for i in wrong], (kind, n, wrong)
        assert all(sol.flags[i] == "outlier" for i in wrong)
        for i in wrong:
            assert any(
                f"the pair {names[i]} looks wrong: its control point is behind" in w for w in sol.warnings
            )
        assert np.all(np.isfinite(sol.station)) and np.all(np.isfinite(sol.cam_to_world))
        _same_camera(sol, _good_only(world, photo, scene, wrong, names), scene)
        checked += 1
    assert checked == 80


def test_six_points_with_one_behind_the_camera():
    rng = np.random.default_rng(23)
    for trial in range(40):
        kind = sorted(scenes.KINDS)[trial % 4]
        scene = scenes.KINDS[kind](rng, 6)
        photo = scene.noisy(rng, 1.0)
        world = _behind(rng, scene, trial % 6, ("antipodal", "mirrored", "random")[trial % 3])
        names = [f"P{i}" for i in range(6)]
        sol = solve(Problem(world, photo, scene.principal_distance, names=names))
        assert sol.outliers == [names[trial % 6]], (kind, trial)
        _same_camera(sol, _good_only(world, photo, scene, [trial % 6], names), scene)


def test_a_pair_behind_the_camera_beside_a_swap_and_a_wrong_point():
    rng = np.random.default_rng(29)
    found = 0
    for trial in range(40):
        kind = sorted(scenes.KINDS)[trial % 4]
        scene = scenes.KINDS[kind](rng, 14)
        photo = scene.noisy(rng, 1.0)
        photo[0] += rng.choice([-1.0, 1.0], 2) * rng.uniform(20.0, 60.0, 2) * scene.pixel_size
        photo[[3, 7]] = photo[[7, 3]]
        world = _behind(rng, scene, 10, ("antipodal", "mirrored", "random")[trial % 3])
        names = [f"P{i}" for i in range(14)]
        sol = solve(Problem(world, photo, scene.principal_distance, names=names, remove_outliers=True))
        ok = sol.outliers == ["P0", "P3", "P7", "P10"] and [sorted(p) for p in sol.swaps] == [["P3", "P7"]]
        if ok:
            _same_camera(sol, _good_only(world, photo, scene, [0, 3, 7, 10], names), scene)
        found += ok
    assert found >= 39, found


def test_without_the_search_a_pair_behind_the_camera_is_an_error_or_a_camera_never_a_crash():
    for _kind, _n, scene, world, photo, _wrong in _instances(31, 40):
        try:
            sol = solve(Problem(world, photo, scene.principal_distance, detect_outliers=False))
        except ResectionError:
            continue
        assert np.all(np.isfinite(sol.station)) and math.isfinite(sol.rms)


@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.sampled_from(sorted(scenes.KINDS)),
    n=st.integers(4, 30),
    behind=st.integers(0, 6),
    remove=st.booleans(),
)
def test_random_pairs_behind_the_camera_never_crash_nor_give_nan(seed, kind, n, behind, remove):
    rng = np.random.default_rng(seed)
    scene = scenes.KINDS[kind](rng, n)
    photo = scene.noisy(rng, 1.0)
    world = scene.world
    for i in rng.choice(n, min(behind, n), replace=False):
        scene = scenes.Scene(scene.station, scene.cam_to_world, scene.principal_distance, world, photo)
        world = _behind(rng, scene, int(i), ("antipodal", "mirrored", "random")[int(i) % 3])
    try:
        sol = solve(Problem(world, photo, scene.principal_distance, remove_outliers=remove))
    except ResectionError as error:
        assert str(error)
        return
    assert np.all(np.isfinite(sol.station)) and np.all(np.isfinite(sol.cam_to_world))
    assert math.isfinite(sol.rms)
    # Every point the solution puts behind the camera is named (flagged, or its residual is None).
    q = (world - sol.station) @ sol.cam_to_world
    for i in np.flatnonzero(q[:, 2] >= 0.0):
        assert sol.flags[i] == "outlier" or np.isnan(sol.residuals[i]).all()


def _swaps_by_pairwise_tests(ctx, obs, state, inliers, sigma_s):
    """The swap search written as its definition: swap each pair of flagged points and test both."""
    flagged = [int(i) for i in np.flatnonzero(~inliers)]
    limit = robust.critical(len(obs), 2 * int(inliers.sum()) - 6)
    found, used = [], set()
    for a in flagged:
        for b in flagged:
            if b <= a or a in used or b in used:
                continue
            swapped = obs.copy()
            swapped[[a, b]] = obs[[b, a]]
            t, _ = robust._test_statistics(ctx.world, swapped, ctx.weights, state, inliers, sigma_s)
            if t[a] <= limit and t[b] <= limit:
                found.append((a, b))
                used.update((a, b))
    return found


def test_the_swap_search_finds_what_the_pairwise_definition_finds(monkeypatch):
    calls = []
    original = robust._swaps

    def both(ctx, obs, state, inliers, sigma_s, t):
        fast = original(ctx, obs, state, inliers, sigma_s, t)
        calls.append((fast, _swaps_by_pairwise_tests(ctx, obs, state, inliers, sigma_s)))
        return fast

    monkeypatch.setattr(robust, "_swaps", both)
    rng = np.random.default_rng(37)
    for trial in range(30):
        n = int(rng.integers(12, 60))
        scene = scenes.KINDS[sorted(scenes.KINDS)[trial % 4]](rng, n)
        photo = scene.noisy(rng, 1.0)
        k = int(rng.integers(1, n // 6 + 1))
        pairs = rng.choice(n, 2 * k, replace=False).reshape(k, 2)
        for a, b in pairs:
            photo[[a, b]] = photo[[b, a]]
        photo[pairs[0, 0]] += 30 * scene.pixel_size  # a swap spoiled by a wrong click: not a swap
        solve(Problem(scene.world, photo, scene.principal_distance))
    assert len(calls) == 30
    assert all(fast == slow for fast, slow in calls)
    assert sum(len(fast) for fast, _ in calls) > 30


def test_thousands_of_points_with_hundreds_of_wrong_pairs_take_seconds_not_minutes():
    rng = np.random.default_rng(41)
    scene = scenes.epnp_scene(rng, 5000)
    photo = scene.noisy(rng, 1.0)
    bad = rng.choice(5000, 260, replace=False)
    photo[bad[:250]] += rng.choice([-1.0, 1.0], (250, 2)) * rng.uniform(20.0, 60.0, (250, 2))
    pairs = bad[250:].reshape(5, 2)
    for a, b in pairs:
        photo[[a, b]] = photo[[b, a]]
    start = time.perf_counter()
    sol = solve(Problem(scene.world, photo, 800.0))
    elapsed = time.perf_counter() - start
    assert sorted(int(name[1:]) - 1 for name in sol.outliers) == sorted(bad.tolist())
    assert sorted(sorted(int(x[1:]) - 1 for x in p) for p in sol.swaps) == sorted(
        sorted(p) for p in pairs.tolist()
    )
    # Before the swap search was bounded this took 150-450 s on the benchmark machine.
    assert elapsed < 30.0, elapsed


@pytest.mark.parametrize(
    "start, options, least",
    [
        (800.0, {"solve_distortion": ("k1",)}, 40),  # known focal, k1 solved
        (900.0, {"solve_focal": True}, 40),  # focal solved from a start 12 % off
        (None, {"solve_focal": True}, 34),  # focal solved from nothing: the closed forms
    ],
)
def test_a_self_calibration_does_not_absorb_a_pair_behind_the_camera(start, options, least):
    # Without the second search under the given interior, k1 took values of 8 to 57 (or the normal
    # equations became singular) and the pair was not flagged in about half of these scenes.
    rng = np.random.default_rng(43)
    flagged = 0
    for trial in range(40):
        kind = ("general", "oblique", "planar")[trial % 3]
        n = int(rng.integers(8, 20))
        scene = scenes.KINDS[kind](rng, n)
        photo = scene.noisy(rng, 1.0)
        world = _behind(rng, scene, 0, ("antipodal", "mirrored", "random")[trial % 3])
        names = [f"P{i}" for i in range(n)]
        sol = solve(Problem(world, photo, start, names=names, image_size=(640, 480), **options))
        assert np.all(np.isfinite(sol.station)) and math.isfinite(sol.principal_distance)
        flagged += "P0" in sol.outliers
        # Never a silently wrong camera: a pair that the free lens absorbed is named by leaving each
        # pair out in turn.
        assert "P0" in sol.outliers or any(w.startswith("the pair P0 looks wrong") for w in sol.warnings)
    assert flagged >= least, flagged


def test_clean_pixel_photos_get_no_large_residual_warning():
    rng = np.random.default_rng(7)
    for trial in range(60):
        kind = ("general", "oblique", "planar")[trial % 3]
        scene = scenes.KINDS[kind](rng, int(rng.integers(6, 40)))
        photo = scene.noisy(rng, float(rng.uniform(0.1, 2.0)))
        for options in ({}, {"solve_focal": True}):
            sol = solve(
                Problem(scene.world, photo, scene.principal_distance, image_size=(640, 480), **options)
            )
            assert not any("residuals are large" in w for w in sol.warnings), (trial, options)
