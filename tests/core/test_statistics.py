# SPDX-License-Identifier: GPL-3.0-or-later
"""Standard errors and correlations agree with the scatter of repeated noisy solves."""

import numpy as np
import pytest

from core import Problem, solve
from synth import scenes


@pytest.mark.parametrize("kind", ["general", "oblique", "aerial-utm"])
def test_standard_errors_match_monte_carlo_scatter(kind):
    rng = np.random.default_rng(42)
    scene = scenes.KINDS[kind](rng, 12)
    sigma_px = 1.0
    sols = [
        solve(Problem(scene.world, scene.noisy(rng, sigma_px), scene.principal_distance)) for _ in range(400)
    ]
    params = np.array([np.r_[s.station, s.omega_phi_kappa_deg] for s in sols])
    params[:, 3:] = (params[:, 3:] - params[0, 3:] + 180.0) % 360.0 - 180.0  # unwrap the angles
    empirical = params.std(axis=0, ddof=1)
    # Predicted with the true noise level: sigma0 is an estimate, the cofactor matrix is the model.
    sigma = sigma_px * scene.pixel_size
    predicted = [
        np.sqrt(np.diag(s.covariance)) / s.sigma0 * sigma * np.r_[1, 1, 1, [180 / np.pi] * 3] for s in sols
    ]
    predicted = np.median(predicted, axis=0)
    assert np.allclose(empirical, predicted, rtol=0.15), (empirical, predicted)
    # sigma0 estimates the noise: its mean over the trials is close to the true sigma.
    assert np.mean([s.sigma0 for s in sols]) == pytest.approx(sigma, rel=0.05)
    # The correlation matrix matches the empirical one.
    emp_corr = np.corrcoef(params.T)
    model_corr = np.median([np.array(s.correlation) for s in sols], axis=0)
    assert np.abs(emp_corr - model_corr).max() < 0.15


def test_std_errors_are_none_without_redundancy():
    """Three points with an initial approximation: 2n - 6 = 0, no sigma0 and no standard errors."""
    from core.geometry.rotation import opk_from_world_to_image

    scene = scenes.epnp_scene(np.random.default_rng(1), 3)
    opk = np.degrees(opk_from_world_to_image(scene.cam_to_world.T)) + 0.5
    sol = solve(
        Problem(
            scene.world,
            scene.photo,
            scene.principal_distance,
            initial_station=scene.station + 0.05,
            initial_opk_deg=opk,
        )
    )
    assert sol.converged
    assert sol.sigma0 is None and sol.std_position is None and sol.std_opk_deg is None
    assert sol.correlation is not None and len(sol.correlation) == 6
