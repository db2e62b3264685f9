# SPDX-License-Identifier: GPL-3.0-or-later
"""Each diagnostic of a block, in the words a user reads."""

import copy

import numpy as np
import pytest

from core import ResectionError, adjust_json
from core.geometry.interior import photo_to_pixel
from synth import block_scenes


@pytest.fixture(scope="module")
def building():
    return block_scenes.building(np.random.default_rng(2))


def _project(blk, station, rot, world):
    q = (world - station) @ rot
    photo = np.asarray(blk.pp) - blk.focal * q[:, :2] / q[:, 2:3]
    return photo_to_pixel(photo, blk.size)


def test_a_photo_without_shared_points_is_not_connected(building):
    data = building.to_json()
    data["photos"].append(
        {
            "name": "stray",
            "lens": "cam",
            "image_units": "px",
            "image_size": list(building.size),
            "points": [{"name": f"X{i}", "image": [100.0 + 50 * i, 200.0 + 30 * i]} for i in range(6)],
        }
    )
    out = adjust_json(data)
    stray = out["photos"][-1]
    assert stray["oriented"] is False and "position" not in stray
    assert any("photo stray is not connected to the block" in w for w in out["warnings"])
    assert any("X0 (in stray)" in w and "seen in only one photo" in w for w in out["warnings"])
    assert all(p["oriented"] for p in out["photos"][:-1])


@pytest.mark.parametrize("kept", [0, 3])
def test_a_photo_with_its_points_disabled_is_told_to_enable_them(building, kept):
    # Before: only "not connected ... pick more tie points shared with the other photos", which
    # cannot help a photo whose points are there but disabled.
    data = copy.deepcopy(building.to_json())
    last = data["photos"][-1]
    for k, point in enumerate(last["points"]):
        point["enabled"] = k < kept
    out = adjust_json(data)
    assert out["photos"][-1]["oriented"] is False
    some = "none of its points takes part" if kept == 0 else f"only {kept} of its points take part"
    told = [w for w in out["warnings"] if f"photo {last['name']} is not connected" in w]
    assert len(told) == 1 and some in told[0] and "enable them" in told[0], out["warnings"]
    assert all(p["oriented"] for p in out["photos"][:-1])


def test_photos_with_their_points_disabled_are_named_in_one_warning(building):
    data = copy.deepcopy(building.to_json())
    names = [photo["name"] for photo in data["photos"][-2:]]
    for photo in data["photos"][-2:]:
        for point in photo["points"]:
            point["enabled"] = False
    out = adjust_json(data)
    told = [w for w in out["warnings"] if "not connected" in w]
    assert told == [
        f"photos {names[0]} and {names[1]} are not connected to the block: none of their points takes "
        "part (all are disabled or check points) and each needs 4 or more: enable them, or pick more"
    ]


def test_a_block_whose_control_pairs_are_all_disabled_is_told_to_enable_them(building):
    # Before: "no photo sees a control point ... pick at least 3 control points", though the photos
    # had them, disabled.
    data = copy.deepcopy(building.to_json())
    control = {c["name"] for c in data["control_points"]}
    for photo in data["photos"]:
        for point in photo["points"]:
            if point["name"] in control:
                point["enabled"] = False
    with pytest.raises(ResectionError) as info:
        adjust_json(data)
    assert str(info.value) == (
        "every control point picked in the photos is disabled or a check point there, so the block "
        "has no datum: enable at least 3 of them (not on one line)"
    )


def test_a_block_that_cannot_be_oriented_says_how_many_points_were_left_out(building):
    # Before: "... pick more control points or tie points", the disabled ones not mentioned.
    data = copy.deepcopy(building.to_json())
    control = {c["name"] for c in data["control_points"]}
    total = sum(len(photo["points"]) for photo in data["photos"])
    left = 0
    for photo in data["photos"]:
        seen = 0
        for point in photo["points"]:
            seen += point["name"] in control
            if point["name"] not in control or seen > 2:  # 2 control points a photo, no tie point
                point["enabled"] = False
                left += 1
    with pytest.raises(ResectionError) as info:
        adjust_json(data)
    message = str(info.value)
    assert message.startswith("no photo sees 4 or more control points")
    assert message.endswith(
        f"({left} of the {total} image points are disabled or check points and do not count)"
    )


def test_a_small_intersection_angle_is_named(building):
    data = building.to_json()
    station = building.stations[0] + np.array([0.15, 0.0, 0.0])
    rot = building.rotations[0]
    world = np.array([[0.0, -4.0, 3.0]])  # on the wall facing photo 0
    # A second photo 0.15 m beside photo 0 (about 20 m from the wall) sees what photo 0 sees, and W.
    seen = np.flatnonzero(building.seen[0])
    pixels = _project(building, station, rot, np.concatenate([building.world[seen], world]))
    names = [building.names[j] for j in seen] + ["W"]
    data["photos"].append(
        {
            "name": "beside",
            "lens": "cam",
            "image_units": "px",
            "image_size": list(building.size),
            "points": [{"name": n, "image": list(map(float, p))} for n, p in zip(names, pixels)],
        }
    )
    w0 = _project(building, building.stations[0], rot, world)[0]
    data["photos"][0]["points"].append({"name": "W", "image": list(map(float, w0))})
    out = adjust_json(data)
    warning = next(w for w in out["warnings"] if "meet at a small angle" in w)
    assert " W" in warning and "further to the side" in warning
    w = next(p for p in out["points"] if p["name"] == "W")
    assert w["intersection_angle"] < 1.0 and sorted(w["photos"]) == ["IMG_0", "beside"]


def test_datum_missing_with_two_control_points():
    blk = block_scenes.relative_pair(np.random.default_rng(1))
    data = blk.to_json()
    data["control_points"] = data["control_points"][:2]
    with pytest.raises(ResectionError, match="the datum is missing: the block needs 3 control points"):
        adjust_json(data)


def test_datum_missing_with_collinear_control():
    blk = block_scenes.relative_pair(np.random.default_rng(1))
    blk.world[2] = 0.5 * (blk.world[0] + blk.world[1])
    blk.seen = None
    blk.project()
    data = blk.to_json()
    with pytest.raises(ResectionError, match="on one line"):
        adjust_json(data)


def test_no_control_in_any_photo():
    blk = block_scenes.relative_pair(np.random.default_rng(1))
    data = blk.to_json()
    data["control_points"] = []
    with pytest.raises(ResectionError, match="no photo sees a control point, so the block has no datum"):
        adjust_json(data)


def test_nothing_to_start_from():
    blk = block_scenes.relative_pair(np.random.default_rng(1), n_ties=1)
    data = blk.to_json()
    with pytest.raises(
        ResectionError, match="no photo sees 4 or more control points, and no two photos share"
    ):
        adjust_json(data)


def test_a_photo_with_few_points_is_weak(building):
    data = building.to_json()
    photo = copy.deepcopy(data["photos"][0])
    photo["name"] = "few"
    controls = {c["name"] for c in data["control_points"]}
    photo["points"] = [p for p in photo["points"] if p["name"] in controls][:4]
    data["photos"].append(photo)
    out = adjust_json(data)
    assert any("photo few is oriented from fewer than 6 points" in w for w in out["warnings"])


def test_a_lens_the_block_cannot_determine():
    blk = block_scenes.strip(np.random.default_rng(3), n_photos=1, n_points=0, n_control=12, relief=0.0)
    data = blk.to_json(solve={"focal_length": True, "principal_point": True})
    with pytest.raises(ResectionError, match="free interior parameters of lens cam cannot be determined"):
        adjust_json(data)


def test_a_check_point_seen_in_two_photos_is_intersected_and_compared(building):
    data = building.to_json(np.random.default_rng(4), noise_px=0.3)
    j = int(np.flatnonzero(building.control & (building.seen.sum(axis=0) >= 2))[0])
    name = building.names[j]
    for photo in data["photos"]:
        for pt in photo["points"]:
            if pt["name"] == name:
                pt["check"] = True
    out = adjust_json(data)
    point = next(p for p in out["points"] if p["name"] == name)
    assert point["photos"] == []  # not used by the adjustment
    assert 0.0 < max(abs(e) for e in point["check_error"]) < 0.05  # 0.3 px picks, about 25 m away
    flagged = [r for p in out["photos"] for r in p["residuals"] if r["name"] == name]
    assert len(flagged) >= 2 and all(r["flag"] == "check" for r in flagged)
    assert out["check_rms"] is not None
