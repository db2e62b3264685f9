# SPDX-License-Identifier: GPL-3.0-or-later
"""The pieces of the block adjustment against their definitions: derivatives, closed forms, Schur."""

import numpy as np
import pytest

from core.block import contract, lm, model, schur
from core.block.observations import participating
from core.closed_forms import fivepoint, relative, similarity, triangulate
from core.geometry import collinearity
from synth import block_scenes
from synth.scenes import random_rotation


def _pair(rng, n, rotation):
    t = rng.normal(size=3)
    t /= np.linalg.norm(t)
    pa = np.c_[rng.uniform(-1, 1, (n, 2)), -rng.uniform(3, 6, n)]
    qb = pa @ rotation.T + t
    return pa / np.linalg.norm(pa, axis=1)[:, None], qb / np.linalg.norm(qb, axis=1)[:, None], t


def _essential(r, t):
    e = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ r
    return e / np.linalg.norm(e)


@pytest.mark.parametrize("seed", range(6))
def test_five_point_finds_the_true_essential_matrix(seed):
    rng = np.random.default_rng(seed)
    r = random_rotation(rng) if seed % 2 else np.eye(3)
    da, db, t = _pair(rng, 5, r)
    es = fivepoint.essential_matrices(da, db)
    true = _essential(r, t)
    assert 1 <= len(es) <= 10
    assert min(min(np.linalg.norm(e - true), np.linalg.norm(e + true)) for e in es) < 1e-9
    for e in es:  # every candidate satisfies the constraints it was built from
        assert np.abs(np.einsum("oi,ij,oj->o", db, e, da)).max() < 1e-9
        assert abs(np.linalg.det(e)) < 1e-9


@pytest.mark.parametrize("n", [6, 7, 8, 20])
def test_relative_pose_scores_the_candidates(n):
    rng = np.random.default_rng(n)
    r = random_rotation(rng) @ np.diag([1, 1, 1])
    r = np.linalg.qr(np.eye(3) + 0.2 * rng.normal(size=(3, 3)))[0]
    r *= np.sign(np.linalg.det(r))
    da, db, t = _pair(rng, n, r)
    pose = relative.relative_pose(da, db)
    assert pose is not None
    assert np.abs(pose[0] - r).max() < 1e-8 and np.abs(pose[1] - t).max() < 1e-8


def test_eight_point_is_exact_without_noise():
    rng = np.random.default_rng(1)
    r = random_rotation(rng)
    da, db, t = _pair(rng, 30, r)
    e = relative.eight_point(da, db)
    e /= np.linalg.norm(e)
    true = _essential(r, t)
    assert min(np.linalg.norm(e - true), np.linalg.norm(e + true)) < 1e-10


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(10, 3))
    r = random_rotation(rng)
    y = 2.5 * x @ r.T + np.array([10.0, -3.0, 7.0])
    s, rr, t = similarity.umeyama(x, y)
    assert s == pytest.approx(2.5, rel=1e-13)
    assert np.abs(rr - r).max() < 1e-13 and np.allclose(t, [10.0, -3.0, 7.0], atol=1e-12)


def test_linear_triangulation_is_exact_for_exact_rays():
    rng = np.random.default_rng(2)
    points = rng.normal(size=(40, 3))
    centres = rng.normal(scale=10.0, size=(3, 3)) + [0, 0, 30]
    index = np.repeat(np.arange(40), 3)
    c = np.tile(centres, (40, 1))
    d = points[index] - c
    d /= np.linalg.norm(d, axis=1)[:, None]
    assert np.abs(triangulate.linear(c, d, index, 40) - points).max() < 1e-12
    angles = triangulate.angles(d, index, 40)
    pairwise = [
        max(np.arccos(np.clip(d[3 * j + a] @ d[3 * j + b], -1, 1)) for a in range(3) for b in range(3))
        for j in range(40)
    ]
    assert np.allclose(angles, pairwise, atol=1e-12)


def _small_block(two_lenses=False):
    rng = np.random.default_rng(9)
    blk = block_scenes.building(rng, n_photos=5, n_ties=60)
    blk.k = (0.05, -0.01, 0.002)
    blk.project()
    solve = {"focal_length": True, "principal_point": True, "distortion": ["k1"]}
    data = blk.to_json(rng, noise_px=0.5, solve=solve)
    if two_lenses:  # photos 3 and 4 with a second lens of the same values, solving k2 as well
        second = dict(
            data["lenses"][0], name="cam2", solve={"focal_length": True, "distortion": ["k1", "k2"]}
        )
        data["lenses"].append(second)
        for photo in data["photos"][3:]:
            photo["lens"] = "cam2"
    block, _ = contract.block_from_json(data)
    return blk, block


def _true_state(blk, block):
    frame = lm.Frame(blk.world[blk.control].mean(axis=0), 7.0)
    index = [blk.names.index(n) for n in block.point_names]
    state = model.State(
        frame.to_scaled(blk.stations),
        blk.rotations.copy(),
        np.full(len(block.lenses), blk.focal),
        np.tile(blk.pp, (len(block.lenses), 1)),
        np.tile(blk.k, (len(block.lenses), 1)),
        frame.to_scaled(blk.world[index]),
    )
    return frame, state


def test_block_jacobians_match_collinearity_and_finite_differences():
    blk, block = _small_block()
    frame, state = _true_state(blk, block)
    o = np.flatnonzero(block.obs_photo == 2)
    photos = block.obs_photo[o]
    lenses = block.photo_lens[photos]
    pts = state.points[block.obs_point[o]]
    q = model.camera_coordinates(state, photos, pts)
    assert np.allclose(
        q, collinearity.camera_coordinates(pts, state.stations[2], state.rotations[2]), atol=1e-14
    )
    pose, lens, point = model.jacobians(state, photos, lenses, q)
    # Without distortion the pose block is c times collinearity.jacobian.
    plain = state.copy()
    plain.k[:] = 0.0
    pose0, _, _ = model.jacobians(plain, photos, lenses, q)
    assert np.allclose(pose0, blk.focal * collinearity.jacobian(q, state.rotations[2]), rtol=1e-13, atol=1e-9)
    h = 1e-6

    def pred(s):
        return model.predicted(s, lenses, model.camera_coordinates(s, photos, s.points[block.obs_point[o]]))

    for k in range(6):
        up, down = state.copy(), state.copy()
        up.stations[2, k % 3] += h if k < 3 else 0.0
        down.stations[2, k % 3] -= h if k < 3 else 0.0
        if k >= 3:
            e = np.zeros(3)
            e[k - 3] = h
            up.rotations[2] = model.update_rotation(state.rotations[2], e)
            down.rotations[2] = model.update_rotation(state.rotations[2], -e)
        assert np.allclose((pred(up) - pred(down)) / (2 * h), pose[:, :, k], rtol=1e-6, atol=1e-4)
    for k, (field, idx) in enumerate(
        [("focal", 0), ("pp", (0, 0)), ("pp", (0, 1)), ("k", (0, 0)), ("k", (0, 1))]
    ):
        up, down = state.copy(), state.copy()
        getattr(up, field)[idx] += h
        getattr(down, field)[idx] -= h
        assert np.allclose((pred(up) - pred(down)) / (2 * h), lens[:, :, k], rtol=1e-6, atol=1e-4)
    assert np.allclose(point, -pose[:, :, :3])


@pytest.mark.parametrize("two_lenses", [False, True])
def test_the_pair_and_chunk_eliminations_agree_with_the_dense_normal_equations(monkeypatch, two_lenses):
    blk, block = _small_block(two_lenses)
    frame, state = _true_state(blk, block)
    active = participating(block, block.usable())
    prior = frame.to_scaled(block.point_world)
    steps = []
    for short in (8, 0):
        monkeypatch.setattr(schur, "SHORT_TRACK", short)
        lay = schur.layout(block, np.flatnonzero(active), np.ones(block.n_photos, bool), frame.scale)
        ev = lm.evaluate(block, lay, state, prior)
        normal = schur.assemble(
            lay, ev.residuals, ev.cam_jac, ev.point_jac, block.obs_weight[lay.obs], ev.prior_res
        )
        steps.append(schur.step(lay, normal, 1e-3))
    # The dense normal equations of the same linearisation.
    n_c, n_f = lay.n_c, lay.n_free
    jac = np.zeros((2 * len(lay.obs), n_c + 1 + 3 * n_f + 3))
    for o in range(len(lay.obs)):
        jac[2 * o : 2 * o + 2, lay.cam_cols[lay.obs_local_photo[o]]] += ev.cam_jac[o]
        f = lay.obs_fp[o]
        jac[2 * o : 2 * o + 2, n_c + 1 + 3 * f : n_c + 4 + 3 * f] += ev.point_jac[o]
    keep = np.r_[np.arange(n_c), n_c + 1 + np.arange(3 * n_f)]
    jac = jac[:, keep]
    w = np.repeat(block.obs_weight[lay.obs], 2)
    n = jac.T @ (jac * w[:, None])
    g = jac.T @ (w * ev.residuals.ravel())
    dense = np.linalg.solve(n + 1e-3 * np.diag(np.diag(n)), g)
    for dc, dp in steps:
        assert np.allclose(dc, dense[:n_c], rtol=1e-7, atol=1e-12)
        assert np.allclose(dp.ravel(), dense[n_c:], rtol=1e-7, atol=1e-12)
    # The recovered covariances are the inverse of the dense normal matrix.
    cov = schur.covariance(lay, normal)
    inv = np.linalg.inv(n)
    assert np.allclose(cov.q_cc[:-1, :-1], inv[:n_c, :n_c], rtol=1e-6, atol=1e-14)
    blocks = np.array([inv[n_c + 3 * j : n_c + 3 * j + 3, n_c + 3 * j : n_c + 3 * j + 3] for j in range(n_f)])
    assert np.allclose(cov.q_pp, blocks, rtol=1e-6, atol=1e-14)
