# SPDX-License-Identifier: GPL-3.0-or-later
"""The one Levenberg-Marquardt driver: its two models agree, and the normal matrix is J^T W J."""

import numpy as np
import pytest

from core.adjustment import fit, refine, selfcal, statistics
from core.geometry import collinearity
from core.problem import Problem
from synth import scenes


def _scaled(rng, kind, n):
    """A noisy scene in the solver's centred, scaled frame, with a start near the truth."""
    s = scenes.KINDS[kind](rng, n)
    photo = s.noisy(rng, 1.0)
    ctx = fit.context(Problem(s.world, photo, s.principal_distance), np.ones(n, bool))
    reduced = photo / s.principal_distance
    station = (s.station - ctx.centroid) / ctx.scale + rng.normal(scale=0.02, size=3)
    start = s.cam_to_world @ selfcal.rotation.expm_so3(rng.normal(scale=0.02, size=3))
    return ctx, reduced, station, start


@pytest.mark.parametrize("kind", sorted(scenes.KINDS))
def test_pose_model_and_self_calibration_model_reach_the_same_optimum(kind):
    rng = np.random.default_rng(11)
    for n in (4, 10, 60):
        ctx, reduced, station, start = _scaled(rng, kind, n)
        weights = rng.uniform(0.5, 2.0, n)
        pose = refine.refine(ctx.world, reduced, weights, station, start, ctx.eps_pos, ctx.eps_rot)
        state = selfcal.State(station, start, 1.0)
        full = selfcal.refine_state(
            ctx.world, reduced, weights, state, selfcal.POSE, ctx.eps_pos, ctx.eps_rot
        )
        assert pose.converged and full.converged
        # The same optimum; its rounding differs (the two models sum in another order), and for four
        # points on a near-critical geometry the optimum is flat enough that this moves it by 1e-9.
        assert np.abs(pose.station - full.station).max() < 1e-7
        assert np.abs(pose.cam_to_world - full.cam_to_world).max() < 1e-7
        assert full.state.f == 1.0 and not np.any(full.state.k)
        assert pose.cost == pytest.approx(full.cost, rel=1e-10)


def test_the_normal_matrix_is_the_sum_over_points_of_their_weighted_products():
    rng = np.random.default_rng(12)
    ctx, reduced, station, start = _scaled(rng, "general", 25)
    weights = rng.uniform(0.5, 2.0, 25)
    q = collinearity.camera_coordinates(ctx.world, station, start)
    jac = collinearity.jacobian(q, start)
    v = reduced - collinearity.project(q)
    normal, rhs = refine.normal_equations(jac.reshape(-1, 6), refine.pair_weights(weights), v.reshape(-1))
    want_n = sum(w * a.T @ a for w, a in zip(weights, jac))
    want_r = sum(w * a.T @ r for w, a, r in zip(weights, jac, v))
    assert np.allclose(normal, want_n, rtol=1e-13, atol=1e-13 * np.abs(want_n).max())
    assert np.allclose(rhs, want_r, rtol=1e-12, atol=1e-12 * np.abs(want_r).max())


def test_statistics_normal_matrix_is_the_same_for_the_pose_and_the_self_calibration_jacobian():
    rng = np.random.default_rng(13)
    ctx, _, station, start = _scaled(rng, "oblique", 30)
    pose_fit = fit.Fit(station, start, 800.0, np.zeros(2), np.zeros(3), 0, True, 0.0, "", None, None)
    fast = statistics.normal_matrix(ctx, pose_fit, selfcal.POSE)
    # A distortion of exactly zero through the self-calibration Jacobian (the chain rule path).
    tiny = fit.Fit(
        station, start, 800.0, np.zeros(2), np.array([0.0, 0.0, 1e-300]), 0, True, 0.0, "", None, None
    )
    general = statistics.normal_matrix(ctx, tiny, selfcal.POSE)
    assert np.allclose(fast, general, rtol=1e-12, atol=1e-12 * np.abs(fast).max())
    focal = statistics.normal_matrix(ctx, tiny, list(selfcal.POSE) + [selfcal.FOCAL])
    assert np.allclose(focal[:6, :6], general, rtol=1e-12, atol=1e-12 * np.abs(fast).max())
