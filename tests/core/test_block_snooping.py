# SPDX-License-Identifier: GPL-3.0-or-later
"""Data snooping over the whole block: a mistaken image point is found and named with its photo."""

import numpy as np
import pytest

from core import adjust_json
from synth import block_scenes


def _block(seed=11):
    rng = np.random.default_rng(seed)
    blk = block_scenes.building(rng, n_photos=6, n_ties=150)
    return blk, blk.to_json(rng, noise_px=0.3)


def _move(data, photo_name, point_name, du, dv):
    photo = next(p for p in data["photos"] if p["name"] == photo_name)
    pt = next(p for p in photo["points"] if p["name"] == point_name)
    pt["image"] = [pt["image"][0] + du, pt["image"][1] + dv]


def _tie_seen_three_times(blk):
    ties = [j for j in np.flatnonzero(~blk.control) if blk.seen[:, j].sum() >= 3]
    j = ties[len(ties) // 2]
    photo = int(np.flatnonzero(blk.seen[:, j])[1])
    return f"IMG_{photo}", blk.names[j]


def test_a_clean_block_has_no_outliers():
    _, data = _block()
    assert adjust_json(data)["outliers"] == []


def test_a_mistaken_tie_point_is_found_and_named_with_its_photo():
    blk, data = _block()
    photo, name = _tie_seen_three_times(blk)
    _move(data, photo, name, 9.0, -7.0)
    out = adjust_json(data)
    assert out["outliers"] == [{"photo": photo, "name": name}]
    assert any(f"{name} in {photo}" in w and "looks wrong" in w for w in out["warnings"])
    residual = next(
        r for r in next(p for p in out["photos"] if p["name"] == photo)["residuals"] if r["name"] == name
    )
    assert residual["flag"] == "outlier"


def test_a_wrong_control_pick_is_found():
    blk, data = _block()
    j = int(np.flatnonzero(blk.control & (blk.seen.sum(axis=0) >= 2))[0])
    photo = f"IMG_{int(np.flatnonzero(blk.seen[:, j])[0])}"
    _move(data, photo, blk.names[j], -6.0, 8.0)
    out = adjust_json(data)
    assert out["outliers"] == [{"photo": photo, "name": blk.names[j]}]


def test_remove_outliers_gives_the_block_without_the_mistake():
    blk, data = _block()
    photo, name = _tie_seen_three_times(blk)
    clean = adjust_json(data)
    _move(data, photo, name, 9.0, -7.0)
    data["remove_outliers"] = True
    out = adjust_json(data)
    assert out["outliers"] == [{"photo": photo, "name": name}]
    # Without the wrong observation the block is the clean one, less that observation's share.
    for a, b in zip(out["photos"], clean["photos"]):
        assert np.allclose(a["position"], b["position"], atol=5e-3)
    assert out["redundancy"] == clean["redundancy"] - 2
    assert out["sigma0"] == pytest.approx(clean["sigma0"], rel=0.05)


def test_detect_outliers_off_reports_none():
    blk, data = _block()
    photo, name = _tie_seen_three_times(blk)
    _move(data, photo, name, 9.0, -7.0)
    data["detect_outliers"] = False
    assert adjust_json(data)["outliers"] == []


def test_two_mistakes_in_two_photos_are_both_found():
    blk, data = _block()
    ties = [j for j in np.flatnonzero(~blk.control) if blk.seen[:, j].sum() >= 3]
    wrong = []
    for j, k in ((ties[3], 0), (ties[-4], 2)):
        photo = f"IMG_{int(np.flatnonzero(blk.seen[:, j])[k])}"
        _move(data, photo, blk.names[j], 8.0, 6.0)
        wrong.append({"photo": photo, "name": blk.names[j]})
    out = adjust_json(data)
    assert sorted(out["outliers"], key=str) == sorted(wrong, key=str)
