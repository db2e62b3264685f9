# SPDX-License-Identifier: GPL-3.0-or-later
"""Lines and camera priors in the block adjustment: the same rows as in one photo, in the block's model."""

import copy

import numpy as np
import pytest

from core import ResectionError
from core.block.contract import adjust_json
from core.contract import solve_json
from synth.line_scenes import SIZE, Camera, house_camera, house_edges, look_at, segments

CONTROL = {
    "C1": [0, 0, 0],
    "C2": [10, 0, 0],
    "C3": [10, 0, 6],
    "C4": [0, 8, 6],
    "C5": [0, 8, 0],
    "C6": [5, 0, 3],
}


def cameras():
    station = (-4.0, -18.0, 2.0)
    return [house_camera(), Camera(station, look_at(station, (5.0, 4.0, 3.0)), 1500.0)]


def block_input(noise=0.0, seed=0, lines=True, prior=None):
    rng = np.random.default_rng(seed)
    ties = {f"T{i}": rng.uniform([0, 0, 0], [10, 0, 6]).tolist() for i in range(6)}
    photos = []
    for k, cam in enumerate(cameras()):
        pts = []
        for name, w in {**CONTROL, **ties}.items():
            w = np.array(w, float)
            if cam.visible(w[None]):
                pts.append(
                    {"name": name, "image": (cam.project(w)[0] + noise * rng.normal(0, 1, 2)).tolist()}
                )
        photo = {"name": f"P{k}", "lens": "L", "image_units": "px", "image_size": list(SIZE), "points": pts}
        if lines:
            photo["lines"] = segments(cam, house_edges(), noise=noise, rng=rng)
        if prior:
            photo["priors"] = copy.deepcopy(prior)
        photos.append(photo)
    return {
        "lenses": [
            {
                "name": "L",
                "focal_length": 1400.0,
                "principal_point": [960, 540],
                "solve": {"focal_length": True},
            }
        ],
        "control_points": [{"name": n, "world": w} for n, w in CONTROL.items()],
        "photos": photos,
    }


def test_noise_free_block_with_lines_gives_the_cameras():
    out = adjust_json(block_input())
    assert abs(out["lenses"][0]["focal_length"] - 1500.0) < 1e-7
    for photo, cam in zip(out["photos"], cameras()):
        assert np.linalg.norm(np.array(photo["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
        assert max(abs(r) for line in photo["lines"] for r in line["residuals"]) < 1e-6


def test_a_one_photo_block_is_the_single_photo_solve():
    """The block's camera rows (numeric derivatives in its parameters) and the single photo's model
    give the same optimum for the same points, lines and priors."""
    data = block_input(noise=0.7, seed=3, prior={"focal_length": {"value": 1480.0, "sigma": 15.0}})
    data["photos"] = data["photos"][:1]
    photo = data["photos"][0]
    photo["points"] = [p for p in photo["points"] if p["name"] in CONTROL]
    block = adjust_json(data)
    single = solve_json(
        {
            "image_units": "px",
            "image_size": list(SIZE),
            "focal_length": 1400.0,
            "principal_point": [960, 540],
            "solve": {"focal_length": True},
            "points": [
                {"name": p["name"], "world": CONTROL[p["name"]], "image": p["image"]} for p in photo["points"]
            ],
            "lines": photo["lines"],
            "priors": photo["priors"],
        }
    )
    b = block["photos"][0]
    assert abs(b["focal_length"] - single["focal_length"]) < 1e-7 * single["focal_length"]
    assert np.allclose(b["position"], single["position"], atol=1e-8)
    assert np.allclose(b["rotation"], single["rotation"], atol=1e-10)
    assert block["sigma0"] == pytest.approx(single["sigma0"], rel=1e-6)
    assert block["lenses"][0]["std_errors"]["focal_length"] == pytest.approx(
        single["std_errors"]["focal_length"], rel=1e-4
    )
    assert b["priors"][0]["residual"] == pytest.approx(single["priors"][0]["residual"], abs=1e-6)


def test_lines_add_their_rows_to_the_redundancy():
    with_lines = adjust_json(block_input(noise=0.5, seed=1))
    without = adjust_json(block_input(noise=0.5, seed=1, lines=False))
    n_lines = sum(len(p["lines"]) for p in with_lines["photos"])
    assert with_lines["redundancy"] == without["redundancy"] + n_lines


def test_a_fixed_focal_prior_locks_the_lens():
    out = adjust_json(block_input(noise=0.5, prior={"focal_length": {"value": 1500.0, "sigma": 0}}))
    assert out["lenses"][0]["focal_length"] == 1500.0
    assert "focal_length" not in out["lenses"][0]["solved"]


@pytest.mark.parametrize(
    "change, words",
    [
        (
            lambda p: p.update(priors={"reference": {"axis": "x", "image": [[1, 2], [3, 4]], "length": 1.0}}),
            "not supported in a block",
        ),
        (lambda p: p.update(priors={"origin": {"image": [1, 2]}}), "not supported in a block"),
        (lambda p: p["lines"][0].update(through=["C1", "C2"], direction="x"), "through"),
        (lambda p: p["lines"][0].update(direction=["C1", "Q"]), "no control point named"),
    ],
)
def test_unsupported_block_lines_and_priors_are_refused(change, words):
    data = block_input()
    change(data["photos"][0])
    with pytest.raises(ResectionError, match=words):
        adjust_json(data)


def test_lines_on_a_distorted_lens_are_refused():
    data = block_input()
    data["lenses"][0]["distortion"] = {"k1": 0.01}
    with pytest.raises(ResectionError, match="without distortion"):
        adjust_json(data)


def _wrong_axis(data, photo=1, index=0):
    """Assign a segment of one photo to another axis than its own; returns its name and true axis."""
    line = data["photos"][photo]["lines"][index]
    true = line["direction"].lstrip("-")
    line["direction"] = "z" if true != "z" else "x"
    return line["name"], true


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_clean_block_flags_no_line(seed):
    out = adjust_json(block_input(noise=0.5, seed=seed))
    assert out["outliers"] == []
    assert all(line["flag"] is None for p in out["photos"] for line in p["lines"])
    assert not [w for w in out["warnings"] if "line" in w]


def test_a_segment_on_the_wrong_axis_is_found_and_named_with_its_photo():
    data = block_input(noise=0.5, seed=1)
    name, true = _wrong_axis(data)
    out = adjust_json(data)
    assert out["outliers"] == [{"photo": "P1", "name": name, "kind": "line"}]
    flags = {(p["name"], line["name"]): line["flag"] for p in out["photos"] for line in p["lines"]}
    assert flags[("P1", name)] == "outlier"
    assert [f for f in flags.values() if f] == ["outlier"]
    assert any(f"line {name} in P1" in w and f"assign it to {true}" in w for w in out["warnings"])


def test_a_removed_line_outlier_leaves_the_block_without_it():
    """With remove_outliers the solution is the block's without the segment (given so by hand)."""
    data = block_input(noise=0.5, seed=1)
    name, _ = _wrong_axis(data)
    out = adjust_json({**data, "remove_outliers": True})
    clean = copy.deepcopy(data)
    clean["photos"][1]["lines"] = [line for line in clean["photos"][1]["lines"] if line["name"] != name]
    ref = adjust_json(clean)
    assert ref["outliers"] == []
    assert out["sigma0"] == pytest.approx(ref["sigma0"], rel=1e-8)
    assert out["redundancy"] == ref["redundancy"]
    for a, b in zip(out["photos"], ref["photos"]):
        assert np.allclose(a["position"], b["position"], rtol=0, atol=1e-8)
    flagged = [line for line in out["photos"][1]["lines"] if line["name"] == name][0]
    assert flagged["flag"] == "outlier"
    assert max(abs(r) for r in flagged["residuals"]) > 20.0  # its residuals at the clean solution
