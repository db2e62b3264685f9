# SPDX-License-Identifier: GPL-3.0-or-later
"""Bad input raises ResectionError with a message that names the problem and the points."""

import math

import pytest

from core import ResectionError, solve_json


def _fails(data, *words):
    with pytest.raises(ResectionError) as info:
        solve_json(data)
    msg = str(info.value)
    for w in words:
        assert w in msg, msg
    assert "Traceback" not in msg
    return msg


def test_too_few_points(casa):
    casa["points"] = casa["points"][:3]
    _fails(casa, "4 enabled points are needed", "got 3", "AE-46", "initial approximation")


@pytest.mark.parametrize(
    "left_out, hint",
    [
        # Before: "pair 4 more points" for a photo whose points were all there, disabled.
        (
            {0: "off", 1: "off", 2: "off", 3: "off"},
            "got 0: enable the 4 disabled or check points, or pair 4 more points",
        ),
        (
            {1: "check", 2: "check", 3: "check"},
            "got 1 (AE-46): enable the 3 disabled or check points, or pair 3 more points",
        ),
        (
            {2: "off", 3: "check"},
            "got 2 (AE-46 and AF-46): enable the 2 disabled or check points, or pair 2 more points",
        ),
    ],
)
def test_too_few_points_taking_part_says_to_enable_those_left_out(casa, left_out, hint):
    for k, how in left_out.items():
        casa["points"][k]["enabled" if how == "off" else "check"] = how == "check"
    assert _fails(casa, "4 enabled points are needed").endswith(hint)


def test_too_few_points_and_fewer_left_out_says_to_enable_them_and_pair_more(casa):
    casa["points"] = casa["points"][:3]
    casa["points"][2]["enabled"] = False
    assert _fails(casa).endswith(
        "got 2 (AE-46 and AF-46): enable the disabled or check point and pair 1 more"
    )


def test_three_points_with_an_initial_approximation_solve(casa):
    full = solve_json(casa)
    three = dict(casa, points=casa["points"][:3])
    three["initial"] = {"position": full["position"], "omega_phi_kappa": full["omega_phi_kappa"]}
    out = solve_json(three)
    assert out["converged"]
    assert out["sigma0"] is None and out["std_errors"] is None  # 2n = 6: no redundancy
    assert out["rms"] < 1e-9  # three points are fitted exactly


def test_three_points_from_a_start_behind_them_name_the_start_not_the_pairs(casa):
    full = solve_json(casa)
    three = dict(casa, points=casa["points"][:3])
    centre = [sum(p["world"][k] for p in three["points"]) / 3.0 for k in range(3)]
    # The start mirrored through the points' centre: they are all behind it.
    behind = [2.0 * c - x for c, x in zip(centre, full["position"])]
    three["initial"] = {"position": behind, "omega_phi_kappa": full["omega_phi_kappa"]}
    msg = _fails(three, "from the initial approximation", "check its position and angles", "fourth point")
    assert "check these pairs" not in msg


def test_disabled_points_do_not_count(casa):
    casa["points"][0]["enabled"] = False
    _fails(casa, "got 3", "AF-46")


def test_non_finite_and_non_numeric_values(casa):
    bad = [("world", [1.0, math.nan, 2.0]), ("world", [1.0, math.inf, 2.0])]
    for key, value in bad:
        data = dict(casa, points=[dict(p) for p in casa["points"]])
        data["points"][1][key] = value
        _fails(data, "AF-46", "finite")
    data = dict(casa, points=[dict(p) for p in casa["points"]])
    data["points"][2]["image"] = ["1.0", 2.0]
    _fails(data, "AF-45", "image", "must be a number")
    data["points"][2]["image"] = [True, 2.0]
    _fails(data, "AF-45", "must be a number")
    data["points"][2]["image"] = [1.0]
    _fails(data, "AF-45", "list of 2 numbers")


def test_missing_fields(casa):
    for key in ("image_units", "focal_length", "points"):
        data = dict(casa)
        del data[key]
        _fails(data, key, "missing")
    data = dict(casa, points=[dict(p) for p in casa["points"]])
    del data["points"][3]["world"]
    _fails(data, "AE-47", "world", "missing")
    del data["points"][3]["name"]
    _fails(data, "point #4", "name", "missing")


def test_focal_length(casa):
    for value in (0.0, -152.0):
        _fails(dict(casa, focal_length=value), "focal_length", "positive")
    _fails(dict(casa, focal_length="152"), "focal_length", "number")


def test_units(casa):
    _fails(dict(casa, image_units="inch"), "unknown image_units", "'inch'")
    _fails(dict(casa, image_units="px"), "image_size")
    _fails(dict(casa, image_units="px", image_size=[0, 100]), "image_size", "positive")


def test_degenerate_geometry(casa):
    data = dict(casa, points=[dict(p) for p in casa["points"]])
    data["points"][1]["world"] = list(data["points"][0]["world"])
    _fails(data, "AE-46", "AF-46", "same world coordinates")
    data = dict(casa, points=[dict(p) for p in casa["points"]])
    data["points"][2]["image"] = list(data["points"][3]["image"])
    _fails(data, "AF-45", "AE-47", "same image coordinates")
    line = dict(casa, points=[dict(p) for p in casa["points"]])
    for k, p in enumerate(line["points"]):
        p["world"] = [430000.0 + 100.0 * k, 3634000.0 + 50.0 * k, 400.0 + 2.0 * k]
    _fails(line, "lie on one line", "AE-46", "AE-47")


def test_duplicate_names(casa):
    casa["points"][2]["name"] = "AE-46"
    _fails(casa, "'AE-46'", "used twice")


def test_weights(casa):
    for w in (0.0, -1.0):
        data = dict(casa, points=[dict(p) for p in casa["points"]])
        data["points"][0]["weight"] = w
        _fails(data, "AE-46", "weight", "positive")


def test_unknown_keys_are_refused(casa):
    _fails(dict(casa, focal=152.0), "unknown key", "'focal'")
    data = dict(casa, points=[dict(p) for p in casa["points"]])
    data["points"][0]["wieght"] = 2.0
    _fails(data, "point #1", "'wieght'")


def test_structure(casa):
    _fails([], "the input must be an object")
    _fails(dict(casa, points={}), "points must be a list")
    _fails(dict(casa, points=[1, 2, 3, 4]), "point #1 must be an object")
    _fails(dict(casa, convergence={"position": -1}), "convergence.position", "positive")
    _fails(dict(casa, initial={"position": [0, 0, 0]}), "initial", "omega_phi_kappa")


def test_points_behind_the_camera(six_points):
    """Mirrored image points (x -> -x) have no camera with all points in front of it."""
    import numpy as np

    from synth import scenes

    scene = scenes.epnp_scene(np.random.default_rng(2), 6)
    data = {
        "image_units": "mm",
        "focal_length": 800.0,
        "points": [
            {"name": f"Q{i}", "world": list(map(float, w)), "image": [float(-p[0]), float(p[1])]}
            for i, (w, p) in enumerate(zip(scene.world, scene.photo))
        ],
    }
    # A mirror image is the photo of a mirrored world: no proper rotation fits it exactly, but the
    # solver must either find a camera with every point in front or say which are behind.
    try:
        out = solve_json(data)
    except ResectionError as exc:
        assert "behind the camera" in str(exc) or "did not converge" in str(exc)
    else:
        world = np.array([p["world"] for p in data["points"]])
        q = (world - out["position"]) @ np.array(out["rotation"])
        assert np.all(q[:, 2] < 0.0)
        assert all(all(math.isfinite(v) for v in r["image"]) for r in out["residuals"])


def test_focal_length_in_impossible_units(six_points):
    """Found by hypothesis: a focal length of 1e-82 px made every number overflow."""
    _fails(dict(six_points, focal_length=6.5e-82), "far too small", "check its units")
    _fails(dict(six_points, focal_length=1e15), "too large", "check its units")
