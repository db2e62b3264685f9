# SPDX-License-Identifier: GPL-3.0-or-later
"""fSpy's closed form as the oracle: two lines per vanishing point give fSpy's camera in our least squares.

The oracle is fSpy's published two-vanishing-point construction (focal length from the two vanishing
points and the principal point, rotation from their directions, the origin 10 units in front of the
camera), written from its facts in tests/core/test_vanishing.py without importing anything from core.
With two segments per vanishing point, the origin's pixel and one reference distance, our adjustment
has exactly as many rows as unknowns (4 + 2 + 1 = 7), so its least squares must be fSpy's camera.
"""

import copy

import numpy as np
import pytest

from core import ResectionError
from core.contract import solve_json
from synth.line_scenes import house_camera, house_edges, room_camera, room_edges, segments
from tests.core.test_vanishing import STATE, fspy_oracle, rot_err

FSPY_AXES = {
    "x": "xPositive",
    "-x": "xNegative",
    "y": "yPositive",
    "-y": "yNegative",
    "z": "zPositive",
    "-z": "zNegative",
}


def fspy_state(lines_by_vp, axes, origin_px, w, h):
    """A copy of fSpy's default state with our two segments per vanishing point (relative coordinates)."""
    state = copy.deepcopy(STATE)

    def rel(seg):
        return [{"x": u / w, "y": v / h} for u, v in seg]

    state["controlPointsStateBase"]["firstVanishingPoint"]["lineSegments"] = [rel(s) for s in lines_by_vp[0]]
    state["controlPointsState2VP"]["secondVanishingPoint"]["lineSegments"] = [rel(s) for s in lines_by_vp[1]]
    state["controlPointsStateBase"]["origin"] = {"x": origin_px[0] / w, "y": origin_px[1] / h}
    state["calibrationSettingsBase"]["firstVanishingPointAxis"] = FSPY_AXES[axes[0]]
    state["calibrationSettingsBase"]["secondVanishingPointAxis"] = FSPY_AXES[axes[1]]
    state["calibrationSettingsBase"]["referenceDistanceAxis"] = None
    return state


def project(f, pp, cam_to_world, station, world):
    q = (np.atleast_2d(world) - station) @ cam_to_world
    return np.stack([pp[0] - f * q[:, 0] / q[:, 2], pp[1] + f * q[:, 1] / q[:, 2]], axis=1)


def ours(lines_by_vp, axes, origin_px, oracle, w, h, ref_axis="x"):
    """Our solve of the same lines and origin, with a reference distance measured on the oracle's camera
    (fSpy's default depth of 10 then holds for both)."""
    f, pp, r, c = oracle
    a = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}[ref_axis]
    ref_px = project(f, pp, r, c, np.array([0.7 * a, 2.2 * a]))
    lines = []
    for k, (segs, axis) in enumerate(zip(lines_by_vp, axes)):
        for i, s in enumerate(segs):
            lines.append(
                {
                    "name": f"vp{k + 1}_{i + 1}",
                    "endpoints": [list(map(float, e)) for e in s],
                    "direction": axis,
                }
            )
    data = {
        "image_units": "px",
        "image_size": [w, h],
        "lines": lines,
        "priors": {
            "origin": {"image": list(map(float, origin_px))},
            "reference": {"axis": ref_axis, "image": ref_px.tolist(), "length": 1.5},
        },
    }
    return solve_json(data)


def assert_same(out, oracle, tol=1e-9):
    f, pp, r, c = oracle
    assert abs(out["focal_length"] - f) / f < tol
    assert np.allclose(out["principal_point"], pp, atol=tol * f)
    assert rot_err(np.array(out["rotation"]), r) < tol
    assert np.linalg.norm(np.array(out["position"]) - c) < tol * np.linalg.norm(c)


def test_fspy_default_project_gives_fspy_camera():
    w, h = 993, 577
    cp = STATE["controlPointsStateBase"]
    segs = [
        [[(p["x"] * w, p["y"] * h) for p in s] for s in cp["firstVanishingPoint"]["lineSegments"]],
        [
            [(p["x"] * w, p["y"] * h) for p in s]
            for s in STATE["controlPointsState2VP"]["secondVanishingPoint"]["lineSegments"]
        ],
    ]
    origin = (cp["origin"]["x"] * w, cp["origin"]["y"] * h)
    oracle = fspy_oracle(STATE, w, h)
    out = ours(segs, ["x", "y"], origin, oracle, w, h)
    assert_same(out, oracle)
    # Zero redundancy: no standard deviation of unit weight, every line fitted exactly.
    assert out["sigma0"] is None
    assert max(abs(r) for line in out["lines"] for r in line["residuals"]) < 1e-9


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("scene", ["room", "house"])
def test_two_noisy_lines_per_vanishing_point_give_fspy_camera(scene, seed):
    rng = np.random.default_rng(seed)
    cam, edges = (room_camera(), room_edges()) if scene == "room" else (house_camera(), house_edges())
    lines = segments(cam, edges, noise=1.0, rng=rng)
    axes = ["-x", "-y"] if scene == "room" else ["x", "y"]
    picked = []
    for axis in axes:
        mine = [line["endpoints"] for line in lines if line["direction"] == axis]
        picked.append([mine[0], mine[-1]])  # two far-apart edges, as an fSpy user picks them
    origin = cam.project(np.zeros(3))[0] + rng.normal(0, 1.0, 2)
    w, h = cam.size
    oracle = fspy_oracle(fspy_state(picked, axes, origin, w, h), w, h)
    # The noisy fSpy camera is not the truth, but close to it.
    assert abs(oracle[0] - cam.focal) / cam.focal < 0.1
    out = ours(picked, axes, origin, oracle, w, h, ref_axis="z")
    assert_same(out, oracle)


# --- fSpy projects as our input: the same camera from the same clicks ------------------------------


@pytest.mark.parametrize("pp_mode", ["Default", "Manual", "FromThirdVanishingPoint"])
@pytest.mark.parametrize("seed", range(6))
def test_an_fspy_project_solved_as_lines_and_priors_gives_fspy_camera(seed, pp_mode):
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import pack, png_of_size, synthetic_state

    ref_axis = ["xPositive", "yPositive", "zPositive"][seed % 3]
    s, cam = synthetic_state(seed, pp_mode=pp_mode, ref_axis=ref_axis)
    w, h = cam.size
    data, warnings = input_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    assert not warnings
    try:
        out = solve_json(data)
    except ResectionError as error:
        # Two segments parallel within their noise (sigma 1 px): fSpy intersects them anyway, far off;
        # we say the focal length is undetermined. Only where the intersection is that far.
        assert "parallel in the photo" in str(error)
        assert far_intersection(data, w, h)
        return
    assert_same(out, fspy_oracle(s, w, h), tol=1e-8)
    assert any("scale: from the reference distance" in c for c in out["constraints"])


def far_intersection(data, w, h):
    """True when some axis's two segments meet more than 5 image diagonals from the centre."""
    by_axis = {}
    for line in data["lines"]:
        by_axis.setdefault(line["direction"], []).append(np.array(line["endpoints"]))
    for a, b in by_axis.values():
        la = np.cross(np.append(a[0], 1), np.append(a[1], 1))
        lb = np.cross(np.append(b[0], 1), np.append(b[1], 1))
        p = np.cross(la, lb)
        if abs(p[2]) < 1e-300 or np.linalg.norm(p[:2] / p[2] - [w / 2, h / 2]) > 5 * np.hypot(w, h):
            return True
    return False


@pytest.mark.parametrize("seed", range(6))
def test_an_fspy_one_vanishing_point_project_gives_fspy_camera(seed):
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import pack, png_of_size, synthetic_state

    s, cam = synthetic_state(seed, mode="OneVanishingPoint", pp_mode="Manual", ref_axis="zPositive")
    w, h = cam.size
    data, _ = input_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    out = solve_json(data)
    assert_same(out, fspy_oracle(s, w, h), tol=1e-8)


def test_an_fspy_project_without_a_reference_asks_for_the_scale():
    from core.formats.fspy_file import load_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import DEFAULTS

    data, warnings = input_from_fspy(load_fspy(DEFAULTS))
    assert any("no reference distance" in w for w in warnings)
    with pytest.raises(ResectionError, match="scale is undetermined"):
        solve_json(data)


@pytest.mark.parametrize(
    ("first", "second"),
    [
        ("xPositive", "zPositive"),
        ("xNegative", "zPositive"),
        ("yNegative", "zPositive"),
        ("xPositive", "zNegative"),
    ],
)
@pytest.mark.parametrize("seed", range(4))
def test_one_vanishing_point_with_any_horizontal_axis_pair_gives_fspy_camera(seed, first, second):
    """fSpy's one-point mode turns its camera so that the horizon runs as drawn for any pair of axes
    (here Z on the horizon, so Y or X is up): the roll of fSpy's camera fixes the same rotation."""
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import pack, png_of_size, synthetic_state

    s, cam = synthetic_state(seed, mode="OneVanishingPoint", pp_mode="Manual", ref_axis="xPositive")
    base = s["calibrationSettingsBase"]
    base["firstVanishingPointAxis"], base["secondVanishingPointAxis"] = first, second
    base["referenceDistanceAxis"] = "zPositive" if "z" not in second else "yPositive"
    w, h = cam.size
    data, warnings = input_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    assert not warnings
    assert_same(solve_json(data), fspy_oracle(s, w, h), tol=1e-8)


def test_one_vanishing_point_along_z_says_the_roll_cannot_fix_the_turn():
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import pack, png_of_size, synthetic_state

    s, cam = synthetic_state(1, mode="OneVanishingPoint", pp_mode="Manual", ref_axis="xPositive")
    s["calibrationSettingsBase"]["firstVanishingPointAxis"] = "zNegative"
    w, h = cam.size
    data, warnings = input_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    assert "roll" not in data["priors"]
    assert any("along -Z" in w and "second axis" in w for w in warnings)
    with pytest.raises(ResectionError, match="rotation is undetermined"):
        solve_json(data)


def test_an_fspy_project_without_a_reference_can_keep_fspys_scale():
    """fSpy's default scale (the origin 10 units in front of its camera) kept as a reference distance:
    the least squares then gives fSpy's camera, station included."""
    from core.formats.fspy_file import load_fspy
    from core.formats.fspy_input import convert
    from tests.core.test_vanishing import DEFAULTS

    converted = convert(load_fspy(DEFAULTS), keep_default_scale=True)
    assert converted.default_scale_axis == "x"
    assert converted.warnings == (
        "the fSpy project has no reference distance: its scale is fSpy's default (fSpy put the origin 10 "
        "units in front of the camera), kept as a reference distance of 1 along X",
    )
    reference = converted.data["priors"]["reference"]
    assert reference["length"] == 1.0 and "anchor" not in reference
    assert reference["image"][0] == converted.data["priors"]["origin"]["image"]
    assert_same(solve_json(converted.data), fspy_oracle(STATE, 993, 577), tol=1e-8)


def test_a_reference_along_an_axis_pointing_back_at_the_camera_uses_fspys_handles():
    """First vanishing point along -X: +X comes towards the camera. fSpy's handles run from the anchor
    towards the vanishing point, 3 m apart and in view; the same 3 m from the origin along +X would end
    behind the camera. The input holds fSpy's own handles and anchor, and the camera is fSpy's."""
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import IMAGE, pack

    s = copy.deepcopy(STATE)
    base, cp = s["calibrationSettingsBase"], s["controlPointsStateBase"]
    base["firstVanishingPointAxis"], base["secondVanishingPointAxis"] = "xNegative", "yNegative"
    base["referenceDistanceAxis"], base["referenceDistance"] = "xPositive", 3.0
    cp["referenceDistanceHandleOffsets"] = [0.0, 0.6]
    data, warnings = input_from_fspy(read_fspy(pack(s, IMAGE)))
    assert not warnings
    oracle = fspy_oracle(s, 993, 577)
    f, pp, r, c = oracle
    far = r.T @ (np.array([3.0, 0.0, 0.0]) - c)
    assert far[2] > 0  # behind the camera (which looks along -z)
    reference = data["priors"]["reference"]
    anchor = [cp["referenceDistanceAnchor"]["x"] * 993, cp["referenceDistanceAnchor"]["y"] * 577]
    assert reference["anchor"] == pytest.approx(anchor) and reference["image"][0] == pytest.approx(anchor)
    assert 0 < reference["image"][1][0] < 993 and 0 < reference["image"][1][1] < 577
    assert_same(solve_json(data), oracle, tol=1e-8)


@pytest.mark.parametrize(
    ("first", "second"),
    [
        ("xNegative", "yPositive"),  # X into the scene reversed: fSpy's +Z falls in the photo
        ("yPositive", "xPositive"),  # the axes swapped, as many fSpy users do
        ("xPositive", "zNegative"),  # a Y-up project (Z horizontal)
        ("zNegative", "xPositive"),
    ],
)
def test_any_axis_signs_give_fspys_camera_not_a_mirror_image(first, second):
    """fSpy's rule: each vanishing point's axis, as chosen, points towards it. The lines alone fit
    fSpy's camera and its half-turned images equally; the conversion's signed_directions (fSpy's
    camera) must choose fSpy's by its rule, even where world +Z does not rise in the photo."""
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import IMAGE, pack

    s = copy.deepcopy(STATE)
    base = s["calibrationSettingsBase"]
    base["firstVanishingPointAxis"], base["secondVanishingPointAxis"] = first, second
    base["referenceDistanceAxis"], base["referenceDistance"] = (
        "yPositive" if "y" not in first + second else "zPositive",
        2.0,
    )
    oracle = fspy_oracle(s, 993, 577)
    data, warnings = input_from_fspy(read_fspy(pack(s, IMAGE)))
    assert not warnings
    out = solve_json(data)
    assert_same(out, oracle, tol=1e-8)
    assert any("each axis as signed" in c for c in out["constraints"])


@pytest.mark.parametrize("seed", range(4))
def test_one_vanishing_point_with_the_camera_upside_down_to_z_gives_fspys_camera(seed):
    """One-point mode with the horizon along -Y: fSpy's +Z falls in the photo (its roll about +Z is
    near 180 deg). The closed-form start must keep that roll, not the level camera half a turn away."""
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import pack, png_of_size, synthetic_state

    s, cam = synthetic_state(seed, mode="OneVanishingPoint", pp_mode="Manual", ref_axis="zPositive")
    base = s["calibrationSettingsBase"]
    base["firstVanishingPointAxis"], base["secondVanishingPointAxis"] = "xPositive", "yNegative"
    w, h = cam.size
    data, warnings = input_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    assert not warnings and abs(data["priors"]["roll"]["value"]) > 150
    assert_same(solve_json(data), fspy_oracle(s, w, h), tol=1e-8)


AXIS_NAMES = ["xPositive", "xNegative", "yPositive", "yNegative", "zPositive", "zNegative"]
AXIS_PAIRS = [(a, b) for a in AXIS_NAMES for b in AXIS_NAMES if a[0] != b[0]]


@pytest.mark.parametrize("mode", ["TwoVanishingPoints", "OneVanishingPoint"])
@pytest.mark.parametrize(("first", "second"), AXIS_PAIRS)
def test_every_choice_of_axes_gives_fspys_camera(mode, first, second):
    """All 24 signed axis pairs fSpy offers, in both modes: fSpy's camera, or (one-point mode with the
    vanishing point along Z, where a roll about Z fixes nothing) a warning and one clear error."""
    from core.formats.fspy_file import read_fspy
    from core.formats.fspy_input import input_from_fspy
    from tests.core.test_vanishing import pack, png_of_size, synthetic_state

    s, cam = synthetic_state(2, mode=mode, pp_mode="Manual", ref_axis="yPositive")
    base = s["calibrationSettingsBase"]
    base["firstVanishingPointAxis"], base["secondVanishingPointAxis"] = first, second
    w, h = cam.size
    data, warnings = input_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    if mode == "OneVanishingPoint" and first[0] == "z":
        assert any("second axis" in w for w in warnings)
        with pytest.raises(ResectionError, match="rotation is undetermined"):
            solve_json(data)
        return
    assert not warnings
    assert_same(solve_json(data), fspy_oracle(s, w, h), tol=1e-8)
