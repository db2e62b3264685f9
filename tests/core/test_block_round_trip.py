# SPDX-License-Identifier: GPL-3.0-or-later
"""Noise-free blocks come back exactly (poses, lens, tie points); units and offsets change nothing."""

import copy

import numpy as np
import pytest

from core import adjust_json
from synth import block_scenes


def _scenes():
    rng = np.random.default_rng(7)
    return {
        "building": block_scenes.building(rng),
        "strip": block_scenes.strip(rng),
        "relative pair": block_scenes.relative_pair(rng),
        "grid": block_scenes.grid(rng, 3, 4, 600, n_control=12),
    }


SCENES = _scenes()


def _check_exact(blk, out, tol_rel=1e-10):
    size = float(np.ptp(blk.world, axis=0).max())
    for i, photo in enumerate(out["photos"]):
        assert photo["oriented"], photo["name"]
        assert np.abs(np.array(photo["position"]) - blk.stations[i]).max() < tol_rel * size
        assert np.abs(np.array(photo["rotation"]) - blk.rotations[i]).max() < 1e-10
        assert photo["rms"] < 1e-8
    truth = dict(zip(blk.names, blk.world))
    ties = [p for p in out["points"] if p["kind"] == "tie" and p["world"] is not None]
    assert len(ties) > 20
    for p in ties:
        assert np.abs(np.array(p["world"]) - truth[p["name"]]).max() < tol_rel * size


@pytest.mark.parametrize("name", sorted(SCENES))
def test_noise_free_block_round_trip(name):
    blk = SCENES[name]
    out = adjust_json(blk.to_json())
    _check_exact(blk, out)
    assert out["converged"]
    assert out["outliers"] == []


def test_relative_start_is_used_when_no_photo_sees_four_control_points():
    blk = SCENES["relative pair"]
    assert blk.seen[:, blk.control].sum(axis=1).max() == 3
    out = adjust_json(blk.to_json())
    assert [p["method"] for p in out["photos"]] == ["relative orientation"] * 2


def test_lens_solved_with_the_block_from_a_wrong_focal_length():
    rng = np.random.default_rng(3)
    blk = block_scenes.building(rng, n_photos=8, n_ties=250)
    blk.k = (-0.08, 0.02, 0.0)
    blk.project()
    data = blk.to_json(
        solve={"focal_length": True, "principal_point": True, "distortion": ["k1", "k2"]}, lens_focal=1050.0
    )
    data["lenses"][0]["principal_point"] = [600.0, 400.0]
    out = adjust_json(data)
    lens = out["lenses"][0]
    assert lens["focal_length"] == pytest.approx(blk.focal, rel=1e-10)
    assert np.allclose(lens["principal_point"], [600.0 + blk.pp[0], 400.0 - blk.pp[1]], atol=1e-7)
    assert lens["distortion"]["k1"] == pytest.approx(blk.k[0], abs=1e-10)
    assert lens["distortion"]["k2"] == pytest.approx(blk.k[1], abs=1e-10)
    assert lens["solved"] == ["focal_length", "principal_point", "k1", "k2"]
    _check_exact(blk, out)


def test_utm_coordinates_give_the_same_block():
    blk = SCENES["strip"]
    offset = np.array([432000.0, 3633000.0, 1200.0])
    far = block_scenes.Block(
        blk.stations + offset, blk.rotations, blk.world + offset, blk.names, blk.control, focal=blk.focal
    )
    out = adjust_json(far.to_json())
    for i, photo in enumerate(out["photos"]):
        assert np.abs(np.array(photo["position"]) - far.stations[i]).max() < 1e-6


def test_two_lenses_each_solved_from_its_own_photos():
    rng = np.random.default_rng(13)
    blk = block_scenes.building(rng, n_photos=8, n_ties=250)
    data = blk.to_json(solve={"focal_length": True, "distortion": ["k1"]}, lens_focal=1060.0)
    tele = block_scenes.Block(
        blk.stations,
        blk.rotations,
        blk.world,
        blk.names,
        blk.control,
        focal=1400.0,
        pp=blk.pp,
        k=(0.03, 0.0, 0.0),
    )
    tele.seen = blk.seen & tele.seen
    tele_json = tele.to_json()
    data["lenses"].append(
        {
            "name": "tele",
            "focal_length": 1350.0,
            "principal_point": data["lenses"][0]["principal_point"],
            "solve": {"focal_length": True, "distortion": ["k1"]},
        }
    )
    for i in (1, 4, 6):
        data["photos"][i] = dict(tele_json["photos"][i], lens="tele")
    out = adjust_json(data)
    lenses = {ln["name"]: ln for ln in out["lenses"]}
    assert lenses["cam"]["focal_length"] == pytest.approx(blk.focal, rel=1e-10)
    assert lenses["tele"]["focal_length"] == pytest.approx(1400.0, rel=1e-10)
    assert lenses["tele"]["distortion"]["k1"] == pytest.approx(0.03, abs=1e-10)
    assert abs(lenses["cam"]["distortion"]["k1"]) < 1e-10
    _check_exact(blk, out)


def test_a_block_in_mm_gives_the_block_in_pixels():
    blk = SCENES["strip"]
    rng = np.random.default_rng(2)
    px = blk.to_json(rng, noise_px=0.5)
    pixel_mm = 0.012
    mm = copy.deepcopy(px)
    w, h = blk.size
    mm["lenses"][0]["focal_length"] = blk.focal * pixel_mm
    del mm["lenses"][0]["principal_point"]  # the centre: the fiducial origin in mm
    for photo in mm["photos"]:
        photo["image_units"] = "mm"
        del photo["image_size"]
        for pt in photo["points"]:
            u, v = pt["image"]
            pt["image"] = [(u - w / 2) * pixel_mm, (h / 2 - v) * pixel_mm]
    a, b = adjust_json(px), adjust_json(mm)
    assert b["sigma0"] == pytest.approx(a["sigma0"] * pixel_mm, rel=1e-9)
    for pa, pb in zip(a["photos"], b["photos"]):
        assert np.allclose(pa["position"], pb["position"], atol=1e-7)
        assert pb["image_units"] == "mm"
