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
            lambda p: p.update(priors={"reference": {"axis": "x", "image": [[1, 2], [1, 2]], "length": 1.0}}),
            "coincide",
        ),
        (
            lambda p: p.update(priors={"reference": {"axis": "w", "image": [[1, 2], [3, 4]], "length": 1.0}}),
            "axis must be",
        ),
        (lambda p: p.update(priors={"origin": {"image": [1, 2], "sigma": 0}}), "sigma must be positive"),
        (lambda p: p["lines"][0].update(through=["C1", "C3"], direction="x"), "not along the line through"),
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


THROUGH = [("t12", "C1", "C2"), ("t23", "C2", "C3"), ("t51", "C5", "C1"), ("t14", "C1", "C4")]


def through_input(noise=0.0, seed=0, points=True):
    """The block with, in each photo, segments on the 3D lines between control points (through)."""
    data = block_input(noise=noise, seed=seed)
    rng = np.random.default_rng(seed + 100)
    for photo, cam in zip(data["photos"], cameras()):
        edges = [(name, "x", CONTROL[a], CONTROL[b]) for name, a, b in THROUGH]
        segs = segments(cam, edges, noise=noise, rng=rng)
        pair = {name: [a, b] for name, a, b in THROUGH}
        for s in segs:
            del s["direction"]
            s["through"] = pair[s["name"]]
        photo["lines"] += segs
    return data


def test_noise_free_block_with_through_lines_gives_the_cameras():
    out = adjust_json(through_input())
    for photo, cam in zip(out["photos"], cameras()):
        assert np.linalg.norm(np.array(photo["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
        through = [line for line in photo["lines"] if line["name"].startswith("t")]
        assert len(through) >= 3
        assert max(abs(r) for line in through for r in line["residuals"]) < 1e-6


def test_through_lines_count_two_rows_each():
    with_through = adjust_json(through_input(noise=0.5, seed=2))
    without = adjust_json(block_input(noise=0.5, seed=2))
    n = sum(1 for p in with_through["photos"] for line in p["lines"] if line["name"].startswith("t"))
    assert with_through["redundancy"] == without["redundancy"] + 2 * n


def _line_oracle(data):
    """The residuals of scipy's least squares of the block written out from the contract in pixels (v down):
    points weight 1; a direction segment one row sqrt(2) d(e1) / sigma, d the distance of its first
    endpoint from the line through its midpoint and the direction's vanishing point; a through
    segment two rows, the distances of both endpoints from the line through the projections of its
    two control points, over sigma. Unknowns: the poses, the focal length, the tie points."""
    from scipy.spatial.transform import Rotation

    pp = np.array(data["lenses"][0]["principal_point"], float)
    obs = [(i, p["name"], np.array(p["image"])) for i, ph in enumerate(data["photos"]) for p in ph["points"]]
    ties = sorted({n for _, n, _ in obs if n not in CONTROL})
    index = {n: k for k, n in enumerate(ties)}
    axes = {"x": [1.0, 0, 0], "y": [0, 1.0, 0], "z": [0, 0, 1.0]}

    def hom(f, q):
        return np.array([f * q[0] - pp[0] * q[2], -f * q[1] - pp[1] * q[2], -q[2]])

    def dist(line, e):
        return (line[0] * e[0] + line[1] * e[1] + line[2]) / np.hypot(line[0], line[1])

    def ray_parameters(c, rot, f, image, axis):
        """s of the points of the line s * axis (through the origin) nearest the rays of two pixels."""
        out = []
        for u, v in image:
            r = rot @ np.array([u - pp[0], -(v - pp[1]), -f])
            (t, s), *_ = np.linalg.lstsq(np.c_[r, -np.asarray(axis)], -c, rcond=None)
            out.append(s)
        return out

    def residuals(x):
        n = len(data["photos"])
        poses, f, pts = x[: 6 * n].reshape(n, 6), x[6 * n], x[6 * n + 1 :].reshape(-1, 3)
        rot = Rotation.from_rotvec(poses[:, :3]).as_matrix()  # cam_to_world
        out = []
        for i, name, uv in obs:
            w = np.array(CONTROL[name], float) if name in CONTROL else pts[index[name]]
            h = hom(f, rot[i].T @ (w - poses[i, 3:]))
            out += list(uv - h[:2] / h[2])
        for i, ph in enumerate(data["photos"]):
            for s in ph["lines"]:
                e = np.array(s["endpoints"], float)
                if "through" in s:
                    a, b = (
                        hom(f, rot[i].T @ (np.array(CONTROL[k], float) - poses[i, 3:])) for k in s["through"]
                    )
                    line = np.cross(a, b)
                    out += [dist(line, e[0]) / s["sigma"], dist(line, e[1]) / s["sigma"]]
                else:
                    vp = hom(f, rot[i].T @ np.array(axes[s["direction"].lstrip("-")]))
                    line = np.cross(np.r_[e.mean(axis=0), 1.0], vp)
                    out.append(np.sqrt(2.0) * dist(line, e[0]) / s["sigma"])
            pri = ph.get("priors", {})
            if "origin" in pri:
                h = hom(f, rot[i].T @ -poses[i, 3:])
                out += list(
                    (np.array(pri["origin"]["image"]) - h[:2] / h[2]) / pri["origin"].get("sigma", 1.0)
                )
            if "reference" in pri:
                ref = pri["reference"]
                s1, s2 = ray_parameters(poses[i, 3:], rot[i], f, ref["image"], axes[ref["axis"]])
                out.append((ref["length"] - abs(s2 - s1)) / ref["sigma"])
        return np.array(out)

    cams = cameras()
    start = np.concatenate(
        [
            np.ravel([np.r_[Rotation.from_matrix(c.cam_to_world).as_rotvec(), c.station] for c in cams]),
            [1500.0],
        ]
    )
    return residuals, start, ties


def _assert_at_the_oracle(data):
    """The block's solution of `data` (no outlier search) against scipy's least squares of _line_oracle:
    the same redundancy, cost and positions. Returns both (adjust_json's output, scipy's result)."""
    from scipy.optimize import least_squares

    data["detect_outliers"] = False
    out = adjust_json(data)
    residuals, start, ties = _line_oracle(data)
    world = {p["name"]: p["world"] for p in out["points"]}
    # The tie points start from the block's solution, the cameras from the truth.
    start = np.concatenate([start, np.ravel([world[n] for n in ties])])
    res = least_squares(residuals, start, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    cost = out["sigma0"] ** 2 * out["redundancy"]
    oracle = float(res.fun @ res.fun)
    assert out["redundancy"] == len(res.fun) - len(res.x)
    assert abs(cost - oracle) <= 1e-8 * oracle
    for i, photo in enumerate(out["photos"]):
        assert np.allclose(photo["position"], res.x[6 * i + 3 : 6 * i + 6], rtol=0, atol=1e-6)
    return out, res


def test_noisy_block_with_through_lines_reaches_the_independent_optimum():
    out, res = _assert_at_the_oracle(through_input(noise=0.5, seed=4))
    assert out["lenses"][0]["focal_length"] == pytest.approx(res.x[12], rel=1e-8)


@pytest.mark.parametrize(
    "control, words",
    [
        ({"name": "C6", "world": [5, 0, 3], "sigma": 0.01}, "weighted control point"),
    ],
)
def test_a_through_line_needs_fixed_control_points(control, words):
    data = through_input()
    data["control_points"] = [c if c["name"] != control["name"] else control for c in data["control_points"]]
    data["photos"][0]["lines"].append(
        {"name": "bad", "endpoints": [[100, 100], [200, 120]], "through": ["C1", "C6"]}
    )
    with pytest.raises(ResectionError, match=words):
        adjust_json(data)


def test_a_through_line_naming_a_tie_point_is_refused():
    data = through_input()
    data["photos"][0]["lines"].append(
        {"name": "bad", "endpoints": [[100, 100], [200, 120]], "through": ["C1", "T0"]}
    )
    with pytest.raises(ResectionError, match="no control point named 'T0'"):
        adjust_json(data)


def origin_reference(noise=0.0, seed=0):
    """The block with, in each photo, the world origin's pixel and a reference distance along x."""
    data = block_input(noise=noise, seed=seed)
    rng = np.random.default_rng(seed + 200)
    for photo, cam in zip(data["photos"], cameras()):
        image = cam.project(np.array([[0.0, 0, 0], [2.0, 0, 0], [7.0, 0, 0]])) + noise * rng.normal(
            0, 1, (3, 2)
        )
        photo["priors"] = {
            "origin": {"image": image[0].tolist(), "sigma": 2.0},
            "reference": {"axis": "x", "image": image[1:].tolist(), "length": 5.0, "sigma": 0.05},
        }
    return data


def test_noise_free_block_with_origin_and_reference_gives_the_cameras():
    out = adjust_json(origin_reference())
    for photo, cam in zip(out["photos"], cameras()):
        assert np.linalg.norm(np.array(photo["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
        pri = {p["name"]: p for p in photo["priors"]}
        assert set(pri) == {"origin", "reference"}
        assert max(abs(r) for r in pri["origin"]["residual"]) < 1e-6
        assert abs(pri["reference"]["residual"]) < 1e-9


def test_origin_and_reference_rows_in_the_redundancy():
    with_priors = adjust_json(origin_reference(noise=0.5, seed=5))
    without = adjust_json(block_input(noise=0.5, seed=5))
    assert with_priors["redundancy"] == without["redundancy"] + 3 * len(without["photos"])


def test_noisy_block_with_origin_and_reference_reaches_the_independent_optimum():
    out, _ = _assert_at_the_oracle(origin_reference(noise=0.5, seed=6))
    for photo in out["photos"]:
        ref = [p for p in photo["priors"] if p["name"] == "reference"][0]
        assert ref["normalised"] == pytest.approx(ref["residual"] / 0.05)


def test_an_origin_behind_a_camera_is_one_clear_error():
    """The control given in a frame whose origin is behind the first camera: its origin pixel cannot be."""
    cam = cameras()[0]
    shift = 10.0 * -cam.cam_to_world[:, 2] - cam.station  # world (0, 0, 0) 10 units behind the camera
    data = block_input()
    for c in data["control_points"]:
        c["world"] = (np.array(c["world"]) + shift).tolist()
    data["photos"][0]["priors"] = {"origin": {"image": [500, 500]}}
    with pytest.raises(ResectionError, match="photo P0: the world origin .* is behind the camera"):
        adjust_json(data)


def test_a_segment_on_the_wrong_3d_line_is_found():
    data = through_input(noise=0.5, seed=4)
    bad = next(s for s in data["photos"][0]["lines"] if s.get("through") == ["C1", "C2"])
    bad["through"] = ["C1", "C4"] if bad["through"] != ["C1", "C4"] else ["C1", "C2"]
    out = adjust_json(data)
    assert out["outliers"] == [{"photo": "P0", "name": bad["name"], "kind": "line"}]
    a, b = bad["through"]
    words = f"line {bad['name']} in P0 does not fit the 3D line through {a} and {b}"
    assert any(words in w for w in out["warnings"])
