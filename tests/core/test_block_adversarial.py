# SPDX-License-Identifier: GPL-3.0-or-later
"""A block attacked as a demanding user would: contradicting lens priors, photos taken from one spot,
a pair oriented relatively. Each gives the true answer or one message naming what to change."""

import re

import numpy as np
import pytest

from core import ResectionError, adjust_json
from synth import block_scenes
from synth.scenes import look_at
from tests.core.test_lines_block import through_input


@pytest.fixture(scope="module")
def building():
    return block_scenes.building(np.random.default_rng(8), n_ties=60)


def _focal_free(building):
    return building.to_json(
        np.random.default_rng(1), noise_px=0.5, solve={"focal_length": True}, lens_focal=1000.0
    )


def test_two_photos_fixing_their_shared_lens_at_two_focal_lengths_are_refused(building):
    data = _focal_free(building)
    data["photos"][0]["priors"] = {"focal_length": {"value": 1100.0}}
    data["photos"][1]["priors"] = {"focal_length": {"value": 1200.0}}
    # The second value used to win silently: every camera about 1.7 m off the truth.
    with pytest.raises(
        ResectionError,
        match=r"photo IMG_1: priors.focal_length fixes lens cam at 1200, and photo IMG_0 fixes it at 1100",
    ):
        adjust_json(data)


def test_two_photos_fixing_their_shared_lens_at_one_focal_length_adjust_it(building):
    data = _focal_free(building)
    for photo in data["photos"][:2]:
        photo["priors"] = {"focal_length": {"value": 1100.0}}
    out = adjust_json(data)
    assert out["lenses"][0]["focal_length"] == 1100.0 and out["lenses"][0]["solved"] == []
    for photo, station in zip(out["photos"], building.stations):
        assert np.linalg.norm(np.array(photo["position"]) - station) < 0.1  # 0.5 px noise


def test_two_photos_fixing_their_shared_principal_point_at_two_places_are_refused(building):
    data = building.to_json(solve={"principal_point": True})
    data["photos"][0]["priors"] = {"principal_point": {"value": [612.0, 408.0]}}
    data["photos"][2]["priors"] = {"principal_point": {"value": [600.0, 400.0]}}
    with pytest.raises(
        ResectionError,
        match=r"photo IMG_2: priors.principal_point fixes lens cam at \(600, 400\), and photo IMG_0",
    ):
        adjust_json(data)


def _true_angle_deg(block, j):
    rays = [block.world[j] - s for s in block.stations]
    cos = rays[0] @ rays[1] / (np.linalg.norm(rays[0]) * np.linalg.norm(rays[1]))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def test_a_pair_oriented_relatively_gives_every_tie_point_its_intersection_angle():
    blk = block_scenes.relative_pair(np.random.default_rng(1))
    out = adjust_json(blk.to_json())
    assert [p["method"] for p in out["photos"]] == ["relative orientation"] * 2
    ties = [(j, p) for j, p in enumerate(out["points"]) if p["kind"] == "tie" and len(p["photos"]) == 2]
    assert len(ties) >= 30
    for j, p in ties:  # null before: the pair's angles were dropped
        assert p["intersection_angle"] == pytest.approx(_true_angle_deg(blk, j), abs=1e-6)


def _one_spot(noise=0.0):
    """The relative pair with its second photo taken from the first's station, turned."""
    blk = block_scenes.relative_pair(np.random.default_rng(1))
    blk.stations[1] = blk.stations[0]
    blk.rotations[1] = look_at(blk.stations[0], (0.5, 0.3, 0.0), up=(0.0, 1.0, 0.0))
    blk.seen = None
    blk.project()
    return blk.to_json(np.random.default_rng(2), noise_px=noise) if noise else blk.to_json()


def test_a_pair_taken_from_one_spot_is_refused_saying_so():
    # Before: "no two photos share 5 or more points", where they share 43.
    with pytest.raises(
        ResectionError, match=r"such as IMG_0 and IMG_1, 43 points\) could not be oriented relatively"
    ) as info:
        adjust_json(_one_spot())
    assert "taken from the same spot" in str(info.value)


def test_a_noisy_pair_taken_from_one_spot_warns_that_depth_is_weak():
    # The noise gives the pair a false baseline (0.19 m at 12 m): the cameras are placed with standard
    # errors of metres, and the rays meet at about 1 deg, which is now said (no warning before).
    out = adjust_json(_one_spot(noise=0.5))
    assert any("meet at a small angle" in w and "depth is weak" in w for w in out["warnings"]), out[
        "warnings"
    ]
    std = [max(p["std_errors"]["position"]) for p in out["photos"]]
    assert min(std) > 1.0


def test_control_whose_rays_do_not_meet_is_named_when_the_datum_is_missing():
    blk = block_scenes.relative_pair(np.random.default_rng(1))
    blk.stations[1] = blk.stations[0] + [1e-3, 0.0, 0.0]  # a baseline of 1 mm at 12 m
    blk.seen = None
    blk.project()
    with pytest.raises(ResectionError, match="the datum is missing") as info:
        adjust_json(blk.to_json(np.random.default_rng(2), noise_px=0.5))
    assert "A and C are seen in the oriented photos, but the rays do not meet" in str(info.value)


def _mirrored(data, photo):
    width = data["photos"][photo]["image_size"][0]
    for point in data["photos"][photo]["points"]:
        point["image"] = [width - point["image"][0], point["image"][1]]
    return data


@pytest.mark.parametrize("remove", [False, True])
def test_a_mirrored_photo_is_named_as_not_fitting_the_block(building, remove):
    data = _mirrored(building.to_json(), 4)
    data["remove_outliers"] = remove
    out = adjust_json(data)
    # 23 of its 26 picks are flagged (24 with numpy 1.24: the last few of a mirrored photo fit by
    # chance, so round-off decides); the 3 left place its camera 36 m from the truth, exactly (no
    # redundancy), or the 2 left place none: before, only "fewer than 6 points" said anything.
    camera = out["photos"][4]
    if "position" in camera:
        assert np.linalg.norm(np.array(camera["position"]) - building.stations[4]) > 10.0
    else:
        assert camera["oriented"] is False
    said = [w for w in out["warnings"] if w.startswith("photo IMG_4: ")]
    assert len(said) == 1, out["warnings"]
    flagged = re.fullmatch(
        r"photo IMG_4: (\d+) of its 26 points look wrong, so the photo itself does not fit the block and"
        r" its camera is not to be trusted: check that it is not mirrored or turned \(as a scan or an"
        r" EXIF Orientation can leave it\) and that its points were picked on this photo",
        said[0],
    )
    assert flagged and 13 <= int(flagged.group(1)) <= 26, said[0]
    for photo, station in zip(out["photos"][:4], building.stations[:4]):
        if remove:
            assert np.linalg.norm(np.array(photo["position"]) - station) < 1e-9


def test_two_swapped_tie_points_flag_the_picks_not_the_photo(building):
    data = building.to_json()
    ties = [p for p in data["photos"][1]["points"] if p["name"].startswith("T")]
    ties[0]["name"], ties[1]["name"] = ties[1]["name"], ties[0]["name"]
    data["remove_outliers"] = True
    out = adjust_json(data)
    assert sorted(o["name"] for o in out["outliers"]) == sorted([ties[0]["name"], ties[1]["name"]])
    assert not any("does not fit the block" in w for w in out["warnings"])
    for photo, station in zip(out["photos"], building.stations):
        assert np.linalg.norm(np.array(photo["position"]) - station) < 1e-9


def test_a_block_slowed_by_a_flagged_line_says_that_leaving_it_out_converges():
    data = through_input(noise=0.5, seed=0)
    bad = next(s for s in data["photos"][1]["lines"] if s.get("through") == ["C1", "C2"])
    bad["through"] = ["C1", "C4"]  # the segment of P1 on C1-C2 said to be on C1-C4, focal length held
    name = bad["name"]
    data["lenses"][0]["solve"] = {}
    data["lenses"][0]["focal_length"] = 1500.0
    out = adjust_json(data)
    assert out["outliers"] == [{"photo": "P1", "name": name, "kind": "line"}]
    # Before: "... the result may not be the least-squares optimum", with nothing on why or what to do.
    assert not out["converged"] and out["iterations"] == 100
    assert (
        "the adjustment with the flagged observations stopped after 100 iterations before the changes fell "
        "below the checking values (they pull against the rest), so the result may not be its least-squares "
        "optimum; without them it converged in 7: leaving them out (remove_outliers) gives that solution"
    ) in out["warnings"]
    assert not any("the result may not be the least-squares optimum" in w for w in out["warnings"])
    left_out = adjust_json({**data, "remove_outliers": True})
    assert left_out["converged"] and left_out["iterations"] == 7
    assert not any("stopped after" in w for w in left_out["warnings"])


def _with_priors(building, priors, photo=0):
    data = building.to_json(np.random.default_rng(1), noise_px=0.5)
    data["photos"][photo]["priors"] = priors
    return data


def test_one_distance_given_twice_is_refused(building):
    twice = [{"from": "T1", "to": "T2", "value": 3.0}, {"from": "T2", "to": "T1", "value": 4.0}]
    # Before: 96 iterations (35 s here), sigma0 139 and a warning blaming the pick T2 in IMG_2.
    with pytest.raises(
        ResectionError, match=r"photo IMG_0: priors.distances T2-T1 is given twice in its priors"
    ):
        adjust_json(_with_priors(building, {"distances": twice}))
    data = _with_priors(building, {"axes": [{"from": "T1", "to": "T2", "axis": "z"}]})
    data["photos"][3]["priors"] = {"axes": [{"from": "T2", "to": "T1", "axis": "z"}]}
    with pytest.raises(
        ResectionError, match=r"photo IMG_3: priors.axes T2-T1 along z is given twice \(also in photo"
    ):
        adjust_json(data)


def _true_distance(building, a, b):
    names = list(building.names)
    return float(np.linalg.norm(building.world[names.index(b)] - building.world[names.index(a)]))


@pytest.mark.parametrize(
    "sigma, times", [(None, "3.33e+03 times its fixed sigma"), (0.01, "265 times its sigma")]
)
def test_a_distance_that_contradicts_the_control_is_named(building, sigma, times):
    true = _true_distance(building, "C0", "C1")
    prior = {"from": "C0", "to": "C1", "value": true * 1.5} | ({} if sigma is None else {"sigma": sigma})
    out = adjust_json(_with_priors(building, {"distances": [prior]}))
    # Two fixed control points cannot move: the cameras stay right, the prior is simply not met, and
    # nothing said so before (its residual only, in "priors").
    for photo, station in zip(out["photos"], building.stations):
        assert np.linalg.norm(np.array(photo["position"]) - station) < 0.1
    said = [w for w in out["warnings"] if w.startswith("priors.distances C0-C1")]
    assert said == [
        f"priors.distances C0-C1 (photo IMG_0): the block gives {true:.6g} for {true * 1.5:.6g}, {times}: "
        "the prior contradicts the control points or the other priors; check its value and its points"
    ]


def test_an_axis_that_contradicts_the_control_is_named_and_a_true_one_is_not(building):
    names = list(building.names)
    d = building.world[names.index("C1")] - building.world[names.index("C0")]
    off = float(np.degrees(np.arccos(abs(d[2]) / np.linalg.norm(d))))
    out = adjust_json(_with_priors(building, {"axes": [{"from": "C0", "to": "C1", "axis": "z"}]}))
    said = [w for w in out["warnings"] if w.startswith("priors.axes")]
    assert len(said) == 1 and f"the line is {off:.3g} deg from z" in said[0], said
    true = _true_distance(building, "T1", "T2")
    met = adjust_json(_with_priors(building, {"distances": [{"from": "T1", "to": "T2", "value": true}]}))
    assert not [w for w in met["warnings"] if w.startswith("priors.")]


def test_photos_turned_about_one_spot_are_not_connected_by_their_tie_points():
    """Four photos from one station, turned to four sides, sharing tie points; only the first sees
    control: the tie points cannot be intersected (no baseline), so the others stay unoriented."""
    rng = np.random.default_rng(3)
    world = rng.uniform([-10, -10, 0], [10, 10, 6], (200, 3))
    stations = np.array([[0.0, 0.0, 20.0]] * 4)
    rotations = np.array(
        [look_at(stations[0], t, up=(0, 1, 0)) for t in [(3, 0, 0), (0, 3, 0), (-3, 0, 0), (0, -3, 0)]]
    )
    names = [f"C{j}" for j in range(12)] + [f"T{j}" for j in range(188)]
    blk = block_scenes.Block(stations, rotations, world, names, np.arange(200) < 12, focal=1000.0)
    data = blk.to_json()
    for photo in data["photos"][1:]:
        photo["points"] = [p for p in photo["points"] if not p["name"].startswith("C")]
    out = adjust_json(data)
    assert [p["oriented"] for p in out["photos"]] == [True, False, False, False]
    assert np.linalg.norm(np.array(out["photos"][0]["position"]) - stations[0]) < 1e-9
    # Before: "... or tie points seen in oriented photos", which these are.
    assert (
        "photos IMG_1, IMG_2 and IMG_3 are not connected to the block: each needs 4 or more points that are "
        "control points or tie points intersected from the oriented photos (seen in 2 or more of them, taken "
        "from different spots); pick more tie points shared with the other photos"
    ) in out["warnings"]
