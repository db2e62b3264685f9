# SPDX-License-Identifier: GPL-3.0-or-later
"""The block's correlation matrix on request (``correlations: true``), against the inverse of scipy's
J^T J at its own optimum (synth/block_oracle.py: another model, another parametrisation)."""

import numpy as np
import pytest

from core import ResectionError, adjust_json
from synth import block_oracle, block_scenes


@pytest.fixture(scope="module")
def block():
    rng = np.random.default_rng(31)
    blk = block_scenes.building(rng, n_photos=8, n_ties=150)
    data = blk.to_json(rng, noise_px=0.5, solve={"focal_length": True, "principal_point": True})
    data["correlations"] = True
    return blk, data, adjust_json(data)


def test_positions_and_lens_correlations_match_scipys_inverse_normal_matrix(block):
    blk, data, out = block
    names = out["parameters"]
    assert names[:6] == ["IMG_0.X0", "IMG_0.Y0", "IMG_0.Z0", "IMG_0.omega", "IMG_0.phi", "IMG_0.kappa"]
    assert names[-3:] == ["cam.focal_length", "cam.x0", "cam.y0"]
    assert len(names) == 6 * 8 + 3
    ours = np.array(out["correlation_all"], dtype=float)
    control = {c["name"] for c in data["control_points"]}
    start = {
        p["name"]: p["world"] for p in out["points"] if p["world"] is not None and p["name"] not in control
    }
    _, res, _, _ = block_oracle.solve(
        data, blk.stations, blk.rotations, start, free_lens=("focal_length", "ppx", "ppy")
    )
    jac = res.jac.toarray()
    q = np.linalg.inv(jac.T @ jac)
    # Positions and lens columns do not depend on how rotations and points are parametrised; the
    # oracle's principal point is in pixels (v down), as ours is reported.
    theirs_cols = [6 * p + a for p in range(8) for a in range(3)] + [48, 49, 50]
    ours_cols = [6 * p + a for p in range(8) for a in range(3)] + [48, 49, 50]
    d = np.sqrt(np.diag(q))
    theirs = q / np.outer(d, d)
    a = ours[np.ix_(ours_cols, ours_cols)]
    b = theirs[np.ix_(theirs_cols, theirs_cols)]
    assert np.abs(a - b).max() < 1e-6
    # Not a trivial comparison: the photos and the lens are correlated.
    assert np.abs(b - np.eye(len(b))).max() > 0.3


def test_matrix_is_a_correlation_matrix_with_each_photos_block(block):
    _, _, out = block
    corr = np.array(out["correlation_all"], dtype=float)
    assert np.allclose(corr, corr.T, atol=1e-12)
    assert np.allclose(np.diag(corr), 1.0, atol=1e-12)
    assert np.linalg.eigvalsh(corr).min() > -1e-9
    for i, photo in enumerate(out["photos"]):
        assert np.allclose(
            corr[6 * i : 6 * i + 6, 6 * i : 6 * i + 6], np.array(photo["correlation"]), atol=1e-9
        )


def test_left_out_by_default_and_refused_when_not_a_flag(block):
    _, data, _ = block
    plain = {k: v for k, v in data.items() if k != "correlations"}
    out = adjust_json(plain)
    assert "correlation_all" not in out and "parameters" not in out
    with pytest.raises(ResectionError, match="correlations"):
        adjust_json({**plain, "correlations": "yes"})


def test_tie_point_covariances_are_scipys_inverse_normal_matrix_blocks(block):
    """Each tie point's reported covariance (its error ellipsoid) is sigma0^2 times the 3x3 block of
    the inverse normal matrix J^T J of the independent model, at its own optimum."""
    blk, data, out = block
    control = {c["name"] for c in data["control_points"]}
    start = {
        p["name"]: p["world"] for p in out["points"] if p["world"] is not None and p["name"] not in control
    }
    _, res, _, free_names = block_oracle.solve(
        data, blk.stations, blk.rotations, start, free_lens=("focal_length", "ppx", "ppy")
    )
    jac = res.jac.toarray()
    q = np.linalg.inv(jac.T @ jac)
    first = 6 * 8 + 3
    ours = {p["name"]: p for p in out["points"]}
    worst = 0.0
    for i, name in enumerate(free_names):
        theirs = out["sigma0"] ** 2 * q[first + 3 * i : first + 3 * i + 3, first + 3 * i : first + 3 * i + 3]
        cov = np.array(ours[name]["covariance"])
        assert cov == pytest.approx(cov.T, abs=0.0)
        assert np.sqrt(np.diag(cov)) == pytest.approx(ours[name]["std_errors"], rel=1e-12)
        worst = max(worst, np.abs(cov - theirs).max() / np.abs(theirs).max())
    assert worst < 1e-6
    # Not a trivial comparison: the ellipsoids are elongated and tilted (off-diagonal terms).
    cov = np.array(ours[free_names[0]]["covariance"])
    assert np.abs(cov[0, 1]) + np.abs(cov[0, 2]) + np.abs(cov[1, 2]) > 1e-3 * np.trace(cov)
    assert all(p["covariance"] is None for p in out["points"] if p["name"] in control)
