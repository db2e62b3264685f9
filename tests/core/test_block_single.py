# SPDX-License-Identifier: GPL-3.0-or-later
"""A block of one photo gives the answer of solve: the single-photo resection is its special case."""

import numpy as np
import pytest

from core import adjust_json, solve_json
from core.geometry.interior import photo_to_pixel
from synth import scenes


def as_block(single):
    """The adjust_json input of a solve_json input: one lens, its control points, one photo."""
    lens = {"name": "lens", "focal_length": single["focal_length"]}
    if "principal_point" in single:
        lens["principal_point"] = single["principal_point"]
    if "solve" in single:
        lens["solve"] = single["solve"]
    photo = {"name": "photo", "lens": "lens", "image_units": single["image_units"], "points": []}
    if "image_size" in single:
        photo["image_size"] = single["image_size"]
    control = []
    for p in single["points"]:
        control.append({"name": p["name"], "world": p["world"]})
        photo["points"].append({k: v for k, v in p.items() if k != "world"})
    return {"lenses": [lens], "control_points": control, "photos": [photo]}


def _pixel_problem(n, solve=None, seed=4):
    scene = scenes.epnp_scene(np.random.default_rng(seed), n)
    rng = np.random.default_rng(seed + 1)
    px = photo_to_pixel(scene.noisy(rng, 0.5), (640, 480))
    data = {
        "image_units": "px",
        "image_size": [640, 480],
        "focal_length": 800.0 if solve is None else 760.0,
        "points": [
            {"name": f"P{i}", "world": list(map(float, w)), "image": list(map(float, p))}
            for i, (w, p) in enumerate(zip(scene.world, px))
        ],
    }
    if solve:
        data["solve"] = solve
    return data


def _compare(single):
    one = solve_json(single)
    block = adjust_json(as_block(single))
    photo = block["photos"][0]
    scale = float(np.ptp(np.array([p["world"] for p in single["points"]]), axis=0).max())
    assert np.abs(np.array(photo["position"]) - one["position"]).max() < 1e-9 * scale
    assert np.abs(np.array(photo["rotation"]) - one["rotation"]).max() < 1e-9
    assert np.allclose(photo["omega_phi_kappa"], one["omega_phi_kappa"], atol=1e-8)
    assert photo["rms"] == pytest.approx(one["rms"], rel=1e-7, abs=1e-12)
    assert block["sigma0"] == pytest.approx(one["sigma0"], rel=1e-7)
    assert np.allclose(photo["std_errors"]["position"], one["std_errors"]["position"], rtol=1e-6)
    assert np.allclose(
        photo["std_errors"]["omega_phi_kappa"], one["std_errors"]["omega_phi_kappa"], rtol=1e-6
    )
    assert np.allclose(photo["correlation"], one["correlation"], atol=1e-6)
    ours = {r["name"]: r["image"] for r in photo["residuals"]}
    for r in one["residuals"]:
        assert np.allclose(ours[r["name"]], r["image"], atol=1e-7 * single["focal_length"])
    return one, block


def test_casa_grande_as_a_block_of_one_photo(casa):
    _compare(casa)


def test_six_pixel_points_as_a_block_of_one_photo(six_points):
    _compare(six_points)


def test_twenty_points_with_the_focal_length_and_principal_point_solved():
    single = _pixel_problem(20, solve={"focal_length": True, "principal_point": True})
    one, block = _compare(single)
    lens = block["lenses"][0]
    assert lens["focal_length"] == pytest.approx(one["focal_length"], rel=1e-9)
    assert np.allclose(lens["principal_point"], one["principal_point"], atol=1e-6)
    assert lens["std_errors"]["focal_length"] == pytest.approx(one["std_errors"]["focal_length"], rel=1e-6)
    assert np.allclose(lens["std_errors"]["principal_point"], one["std_errors"]["principal_point"], rtol=1e-6)


def test_a_check_point_is_kept_out_and_reported_as_solve_does():
    single = _pixel_problem(12)
    single["points"][3]["check"] = True
    one, block = _compare(single)
    photo = block["photos"][0]
    flagged = [r for r in photo["residuals"] if r["flag"] == "check"]
    assert [r["name"] for r in flagged] == ["P3"]
    assert photo["check_rms"] == pytest.approx(one["check_rms"], rel=1e-7)
    assert block["check_rms"] == pytest.approx(one["check_rms"], rel=1e-7)
