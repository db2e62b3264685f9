# SPDX-License-Identifier: GPL-3.0-or-later
"""Priors between points in a block (priors.distances, priors.axes): the building of block_scenes with
2 control points where the block needs 3, the scale and the last rotation from the priors."""

import copy

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core import ResectionError
from core.block.contract import adjust_json
from synth import block_scenes

FRONT = -4.0  # the building's wall y = -4 (block_scenes.building)


def building(seed=3, n_control=2):
    """The building with two tie points A, B on the front wall at one height (A-B along x)."""
    blk = block_scenes.building(np.random.default_rng(seed), n_photos=6, n_ties=40, n_control=n_control)
    front = [j for j in range(n_control, len(blk.names)) if np.isclose(blk.world[j, 1], FRONT)]
    a, b = front[0], front[1]
    blk.world[b, 2] = blk.world[a, 2]
    blk.project()
    return blk, a, b


def with_priors(data, distances=(), axes=()):
    data = copy.deepcopy(data)
    data["photos"][0]["priors"] = {"distances": list(distances), "axes": list(axes)}
    return data


def true_distance(blk, a, b):
    return float(np.linalg.norm(blk.world[b] - blk.world[a]))


def test_noise_free_two_control_points_and_priors_give_the_true_block():
    blk, a, b = building()
    A, B = blk.names[a], blk.names[b]
    data = with_priors(
        blk.to_json(),
        [{"from": A, "to": B, "value": true_distance(blk, a, b)}],
        [{"from": A, "to": B, "axis": "x"}],
    )
    out = adjust_json(data)
    for i, photo in enumerate(out["photos"]):
        assert photo["oriented"]
        assert np.max(np.abs(np.array(photo["position"]) - blk.stations[i])) < 1e-9
        assert np.max(np.abs(np.array(photo["rotation"]) - blk.rotations[i])) < 1e-9
    for p in out["points"]:
        if p["world"] is not None:
            assert np.max(np.abs(np.array(p["world"]) - blk.world[blk.names.index(p["name"])])) < 1e-9
    names = [(e["name"], e["from"], e["to"], e["photo"]) for e in out["priors"]]
    assert names == [("distance", A, B, "IMG_0"), ("axis", A, B, "IMG_0")]
    assert abs(out["priors"][0]["residual"]) < 1e-9
    assert out["priors"][0]["normalised"] is None  # fixed: given without sigma


def one_control_point(reverse_x=False):
    """The building with one control point, a distance A-B (the scale) and two axes (the rotation):
    A-B along x and C-D along z on the front wall, given from/to along +axis (or A-B reversed)."""
    blk = block_scenes.building(np.random.default_rng(3), n_photos=6, n_ties=40, n_control=1)
    front = [j for j in range(1, len(blk.names)) if np.isclose(blk.world[j, 1], FRONT)]
    a, b, c, d = front[:4]
    blk.world[b, 2] = blk.world[a, 2]
    blk.world[d, 0] = blk.world[c, 0]
    blk.project()
    if (blk.world[b, 0] < blk.world[a, 0]) != reverse_x:
        a, b = b, a
    if blk.world[d, 2] < blk.world[c, 2]:
        c, d = d, c
    n = blk.names
    data = with_priors(
        blk.to_json(),
        [{"from": n[a], "to": n[b], "value": true_distance(blk, a, b)}],
        [{"from": n[a], "to": n[b], "axis": "x"}, {"from": n[c], "to": n[d], "axis": "z"}],
    )
    return blk, data


def test_one_control_point_a_distance_and_two_axes_fix_the_block():
    blk, data = one_control_point()
    out = adjust_json(data)
    for i, photo in enumerate(out["photos"]):
        assert np.max(np.abs(np.array(photo["position"]) - blk.stations[i])) < 1e-9


def test_an_axis_given_the_other_way_round_turns_the_block_half_about_z():
    """The data cannot tell a block from its half turn about z (an axis has no sign in the residuals):
    the placement takes each axis from `from` to `to` along +axis (README)."""
    blk, data = one_control_point(reverse_x=True)
    out = adjust_json(data)
    control = blk.world[0]
    turn = np.diag([-1.0, -1.0, 1.0])
    for i, photo in enumerate(out["photos"]):
        expected = control + turn @ (blk.stations[i] - control)
        assert np.max(np.abs(np.array(photo["position"]) - expected)) < 1e-9


def test_two_control_points_and_a_distance_alone_leave_the_datum_open():
    blk, a, b = building()
    data = with_priors(
        blk.to_json(), [{"from": blk.names[a], "to": blk.names[b], "value": true_distance(blk, a, b)}]
    )
    with pytest.raises(ResectionError, match="datum is missing.*priors.distances and priors.axes"):
        adjust_json(data)


def _oracle(data, blk, a, b, distance, axis_sigma_deg):
    """The least-squares optimum of the same observations by scipy: image residuals in pixels (weight
    1), the distance row (d - |X_B - X_A|) / sigma and the axis rows (the y and z components of the
    unit vector A->B) / sigma (radians), written out here from the contract."""
    size = np.array(blk.size)
    pp = np.array(data["lenses"][0]["principal_point"])
    focal = data["lenses"][0]["focal_length"]
    control = {c["name"]: np.array(c["world"]) for c in data["control_points"]}
    obs = [
        (i, pt["name"], np.array(pt["image"])) for i, ph in enumerate(data["photos"]) for pt in ph["points"]
    ]
    counts = {}
    for _, name, _ in obs:
        counts[name] = counts.get(name, 0) + 1
    ties = sorted({n for _, n, _ in obs if n not in control and counts[n] >= 2})
    obs = [o for o in obs if o[1] in control or o[1] in ties]
    tie_index = {n: k for k, n in enumerate(ties)}
    n_photos = len(data["photos"])
    names_a, names_b = blk.names[a], blk.names[b]

    def unpack(x):
        poses = x[: 6 * n_photos].reshape(-1, 6)
        pts = x[6 * n_photos :].reshape(-1, 3)
        return poses, pts

    def residuals(x):
        poses, pts = unpack(x)
        rots = Rotation.from_rotvec(poses[:, :3]).as_matrix()  # cam_to_world
        out = []
        for i, name, uv in obs:
            world = control[name] if name in control else pts[tie_index[name]]
            q = rots[i].T @ (world - poses[i, 3:])
            # Camera looking along -z, photo frame y up; pixels v down from the top-left corner.
            x_ph = focal * -q[0] / q[2]
            y_ph = focal * -q[1] / q[2]
            u = pp[0] + x_ph
            v = pp[1] - y_ph
            out += [uv[0] - u, uv[1] - v]
        xa, xb = pts[tie_index[names_a]], pts[tie_index[names_b]]
        d = xb - xa
        out.append((distance[0] - np.linalg.norm(d)) / distance[1])
        e = d / np.linalg.norm(d)
        sigma = np.radians(axis_sigma_deg)
        out += [-e[1] / sigma, -e[2] / sigma]
        return np.array(out)

    start = np.concatenate(
        [
            np.hstack([Rotation.from_matrix(blk.rotations).as_rotvec(), blk.stations]).ravel(),
            np.array([blk.world[blk.names.index(n)] for n in ties]).ravel(),
        ]
    )
    assert size is not None
    # trf with central differences, as the other line tests (MINPACK's forward differences stop
    # early on these scales with scipy 1.11).
    res = least_squares(
        residuals,
        start,
        method="trf",
        jac="3-point",
        x_scale="jac",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
        max_nfev=20000,
    )
    poses, pts = unpack(res.x)
    return float(res.fun @ res.fun), poses[:, 3:], dict(zip(ties, pts)), len(res.fun) - len(res.x)


def test_noisy_block_reaches_the_independent_least_squares_optimum():
    blk, a, b = building()
    A, B = blk.names[a], blk.names[b]
    rng = np.random.default_rng(11)
    distance = (true_distance(blk, a, b) + 0.02, 0.01)  # a measured tape distance, 1 cm
    data = with_priors(
        blk.to_json(rng, noise_px=0.5),
        [{"from": A, "to": B, "value": distance[0], "sigma": distance[1]}],
        [{"from": A, "to": B, "axis": "x", "sigma": 0.1}],
    )
    data["detect_outliers"] = False
    out = adjust_json(data)
    cost = out["sigma0"] ** 2 * out["redundancy"]
    oracle_cost, stations, points, redundancy = _oracle(data, blk, a, b, distance, 0.1)
    assert out["redundancy"] == redundancy
    assert abs(cost - oracle_cost) <= 1e-8 * oracle_cost
    for i, photo in enumerate(out["photos"]):
        assert np.max(np.abs(np.array(photo["position"]) - stations[i])) < 1e-6
    for p in out["points"]:
        if p["name"] in points:
            assert np.max(np.abs(np.array(p["world"]) - points[p["name"]])) < 1e-6
    dist, axis = out["priors"]
    world = {p["name"]: np.array(p["world"]) for p in out["points"] if p["world"] is not None}
    assert dist["residual"] == pytest.approx(distance[0] - np.linalg.norm(world[B] - world[A]), abs=1e-12)
    assert dist["normalised"] == pytest.approx(dist["residual"] / distance[1])
    assert axis["axis"] == "x" and len(axis["residual"]) == 2


def _level_error(out, A, B):
    world = {p["name"]: np.array(p["world"]) for p in out["points"] if p["world"] is not None}
    d = world[B] - world[A]
    return float(np.linalg.norm(d[1:]) / np.linalg.norm(d))


def test_an_axis_prior_pulls_two_tie_points_level():
    blk, a, b = building(seed=5, n_control=8)
    A, B = blk.names[a], blk.names[b]
    data = blk.to_json(np.random.default_rng(2), noise_px=1.0)
    free = adjust_json(data)
    held = adjust_json(with_priors(data, axes=[{"from": A, "to": B, "axis": "x"}]))
    before, after = _level_error(free, A, B), _level_error(held, A, B)
    assert before > 1e-4  # the noise leaves them off level by some 0.1 mm per metre or more
    assert after < 1e-5 and after < before / 100.0
    assert held["redundancy"] == free["redundancy"] + 2


def test_a_prior_with_a_huge_sigma_changes_nothing():
    """The dense solve (priors coupling two points) and the Schur elimination give the same block."""
    blk, a, b = building(seed=5, n_control=8)
    data = blk.to_json(np.random.default_rng(2), noise_px=1.0)
    plain = adjust_json(data)
    prior = {"from": blk.names[a], "to": blk.names[b], "value": 1.0, "sigma": 1e9}
    dense = adjust_json(with_priors(data, [prior]))
    assert dense["redundancy"] == plain["redundancy"] + 1  # the prior's row counts
    # The standard errors over sigma0 (which the extra row changes by its redundancy alone).
    ratio = plain["sigma0"] / dense["sigma0"]
    for p, q in zip(plain["photos"], dense["photos"]):
        assert np.allclose(p["position"], q["position"], rtol=0, atol=1e-9)
        assert np.allclose(
            p["std_errors"]["position"], ratio * np.array(q["std_errors"]["position"]), rtol=1e-6
        )
    for p, q in zip(plain["points"], dense["points"]):
        if p["std_errors"] is not None:
            assert np.allclose(p["std_errors"], ratio * np.array(q["std_errors"]), rtol=1e-6)
    assert plain["outliers"] == dense["outliers"]


@pytest.mark.parametrize(
    ("prior", "message"),
    [
        ({"distances": [{"from": "T0", "to": "NOPE", "value": 1.0}]}, "no point named NOPE in the block"),
        ({"distances": [{"from": "T0", "to": "T1", "value": -2.0}]}, "value must be positive"),
        ({"distances": [{"from": "T0", "to": "T1", "value": float("nan")}]}, "value"),
        ({"distances": [{"from": "T0", "to": "T0", "value": 1.0}]}, "two different point names"),
        ({"distances": [{"from": "T0", "to": "T1", "value": 1.0, "sigma": -1}]}, "sigma"),
        ({"axes": [{"from": "T0", "to": "T1", "axis": "w"}]}, "axis must be"),
        ({"axes": [{"from": "T0", "to": "GONE", "axis": "z"}]}, "no point named GONE in the block"),
    ],
)
def test_bad_priors_between_points_are_refused_with_one_message(prior, message):
    blk, _, _ = building(seed=5, n_control=8)
    data = blk.to_json()
    data["photos"][1]["priors"] = prior
    with pytest.raises(ResectionError, match=message) as error:
        adjust_json(data)
    assert "IMG_1" in str(error.value)  # the photo whose priors hold it


def test_a_camera_height_prior_holds_the_station_at_that_height():
    blk, _, _ = building(seed=5, n_control=8)
    data = blk.to_json(np.random.default_rng(2), noise_px=1.0)
    free = adjust_json(data)
    plane = 0.5
    height = float(blk.stations[0, 2]) - plane
    data["photos"][0]["priors"] = {"height": {"value": height, "plane": plane}}
    held = adjust_json(data)
    z_free, z_held = free["photos"][0]["position"][2], held["photos"][0]["position"][2]
    assert abs(z_free - blk.stations[0, 2]) > 1e-3  # the noise moves it by millimetres or more
    assert abs(z_held - blk.stations[0, 2]) < 1e-4 * height  # fixed: a row of sigma 1e-4 of the height
    (prior,) = held["photos"][0]["priors"]
    assert prior["name"] == "height" and prior["normalised"] is None
    assert prior["residual"] == pytest.approx(height - (z_held - plane), abs=1e-12)
    assert held["redundancy"] == free["redundancy"] + 1
