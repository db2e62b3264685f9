# SPDX-License-Identifier: GPL-3.0-or-later
"""The room sample (sample_blend/room.blend): a camera solved from lines, an origin and a reference
distance alone (issue 11), against the truth kept by make_room.py.

The true camera and the exact segments come from the generator script's constants
(make_room.true_matrix_world(), make_room.exact_lines()), never from a solve. The least-squares
optimum is checked independently: the lines' residuals are recomputed here with numpy from the
solved camera (distance of each endpoint from the image line through the segment's midpoint and
its vanishing point, README "Lines and priors") and must not fall when the camera is moved.
"""

import math
import os

import bpy
import numpy as np
import pytest

from tests.blender import helpers
from tests.blender.env import ROOT

ROOM = ROOT / "sample_blend" / "room.blend"
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _open():
    bpy.ops.wm.open_mainfile(filepath=str(ROOM))
    cams = [o for o in bpy.context.scene.objects if o.type == "CAMERA" and o.photo_match.is_photo_match]
    assert len(cams) == 1
    return cams[0]


def _free_principal_point(cam, free):
    pm = cam.photo_match
    pm.solve_principal_point = free
    pm.use_image_centre = not free


def _rotation_error_deg(a, b):
    ra, rb = np.asarray(a, float)[:3, :3], np.asarray(b, float)[:3, :3]
    return math.degrees(math.acos(np.clip((np.trace(ra.T @ rb) - 1.0) / 2.0, -1.0, 1.0)))


def _errors(room, result):
    """(focal px, rotation deg, position (3,) m) of a solve against the script's truth."""
    true_mw = np.array(room.true_matrix_world())
    return (
        abs(result["focal_length"] - room.true_principal_distance_px()),
        _rotation_error_deg(result["rotation"], true_mw),
        np.abs(np.array(result["position"]) - true_mw[:3, 3]),
    )


def _line_cost(lines, cam_to_world, focal, pp):
    """Sum of the squared endpoint distances from the line through each segment's midpoint and its
    vanishing point (the homogeneous image of the direction through K R^T), in px^2."""
    r = np.asarray(cam_to_world, float)
    total = 0.0
    for direction, a, b in lines:
        d = r.T @ np.array(AXES[direction.lstrip("-")])  # the direction in the camera frame
        # Blender's camera looks down -z with y up; pixels have v down (the extension's pinhole).
        vp = np.array([pp[0] * -d[2] + focal * d[0], pp[1] * -d[2] - focal * d[1], -d[2]])
        mid = np.array([(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, 1.0])
        line = np.cross(mid, vp)
        for u, v in (a, b):
            total += (line @ np.array([u, v, 1.0])) ** 2 / (line[0] ** 2 + line[1] ** 2)
    return total


def _turn(r, axis, angle):
    k = np.zeros(3)
    k[axis] = 1.0
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return (np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx) @ r


def test_the_room_sample_is_its_truth_plus_line_noise(api):
    room = helpers.sample_script("make_room")
    assert os.path.getsize(ROOM) < 2_000_000
    cam = _open()
    pm = cam.photo_match
    assert pm.image.packed_file is not None and tuple(pm.image.size) == room.RESOLUTION
    assert len(pm.points) == 0 and pm.solve_focal
    exact = room.exact_lines()
    assert [(ln.name, ln.direction) for ln in pm.lines] == [(n, d) for n, d, _, _ in exact]
    assert sorted({d.lstrip("-") for _, d, _, _ in exact}) == ["x", "y", "z"]
    noise = np.array(
        [[*ln.endpoint_a, *ln.endpoint_b] for ln in pm.lines] - np.array([[*a, *b] for _, _, a, b in exact])
    )
    # 68 draws of N(0, 0.3 px): their RMS is within 0.3 px +- 30 % (about 3.5 sigma of its spread).
    assert 0.2 < float(np.sqrt(np.mean(noise**2))) < 0.4 and np.abs(noise).max() < 5 * room.NOISE_PX
    ref = pm.reference
    assert ref.use_origin and ref.use_distance and ref.axis == "x"
    assert ref.length == pytest.approx(room.REFERENCE_LENGTH)
    assert tuple(ref.origin) == pytest.approx(room.project(room.ORIGIN), abs=1e-4)
    assert tuple(ref.point_b) == pytest.approx(room.project(room.REFERENCE_END), abs=1e-4)
    # Not solved: a wrong pose and a wrong lens.
    true_mw = np.array(room.true_matrix_world())
    assert np.linalg.norm(np.array(cam.matrix_world.translation) - true_mw[:3, 3]) > 0.5
    assert cam.data.lens != pytest.approx(room.TRUE_LENS_MM, rel=0.05)


@pytest.mark.parametrize("free_pp", [False, True], ids=["pp-at-centre", "pp-free"])
def test_noise_free_lines_give_the_true_camera(api, free_pp):
    room = helpers.sample_script("make_room")
    cam = _open()
    _free_principal_point(cam, free_pp)
    for line, (_, _, a, b) in zip(cam.photo_match.lines, room.exact_lines()):
        line.endpoint_a, line.endpoint_b = a, b
    result = api.solve(cam)
    assert result["converged"], result["warnings"]
    focal, rot, pos = _errors(room, result)
    # The endpoints are stored as float32 (about 3e-5 px at 640 px): that, not the solve, limits
    # (measured: 1e-5 px, 1e-5 deg, 1e-6 m).
    assert focal < 1e-4 and rot < 5e-5 and pos.max() < 5e-6, (focal, rot, pos)
    if free_pp:
        assert "principal_point" in result["solved"]
        assert np.allclose(result["principal_point"], room.true_principal_point(), atol=5e-4)
    assert max(abs(r) for line in result["lines"] for r in line["residuals"]) < 1e-4


@pytest.mark.parametrize("free_pp", [False, True], ids=["pp-at-centre", "pp-free"])
def test_noisy_lines_give_the_least_squares_camera_within_its_standard_errors(api, free_pp):
    room = helpers.sample_script("make_room")
    cam = _open()
    _free_principal_point(cam, free_pp)
    result = api.solve(cam)
    assert result["converged"], result["warnings"]
    assert not [ln["name"] for ln in result["lines"] if ln["flag"]]
    std = result["std_errors"]
    focal, rot, pos = _errors(room, result)
    # The lines carry all the noise (sigma 0.3 px, as drawn); origin and reference are exact. A
    # camera within 4 standard errors of the truth (each parameter) is what that noise allows.
    assert focal < 4 * std["focal_length"], (focal, std["focal_length"])
    assert rot < 4 * math.hypot(*std["omega_phi_kappa"]), (rot, std["omega_phi_kappa"])
    assert np.all(pos < 4 * np.array(std["position"])), (pos, std["position"])
    # Consistent standard errors: sigma0 (the a-posteriori unit weight) near 1 with the true sigma,
    # inside the 99 % band of its chi-square spread for about 25 redundant observations.
    assert 0.55 < result["sigma0"] < 1.45, result["sigma0"]
    # The solved camera is where the lines fit best (computed here, not by the core): every small
    # turn of the camera, change of focal length (and of principal point) fits them worse.
    lines = [(ln.direction, tuple(ln.endpoint_a), tuple(ln.endpoint_b)) for ln in cam.photo_match.lines]
    r, f, pp = np.array(result["rotation"]), result["focal_length"], np.array(result["principal_point"])
    best = _line_cost(lines, r, f, pp)
    truth_cost = _line_cost(
        lines,
        np.array(room.true_matrix_world())[:3, :3],
        room.true_principal_distance_px(),
        room.true_principal_point(),
    )
    assert best < truth_cost
    step = 0.2 * math.radians(min(std["omega_phi_kappa"]))
    moved = [_turn(r, k, s * step) for k in range(3) for s in (-1, 1)]
    costs = [_line_cost(lines, m, f, pp) for m in moved]
    costs += [_line_cost(lines, r, f + s * 0.2 * std["focal_length"], pp) for s in (-1, 1)]
    if free_pp:
        costs += [_line_cost(lines, r, f, pp + s * np.eye(2)[k] * 0.2) for k in range(2) for s in (-1, 1)]
    else:
        assert np.allclose(pp, room.true_principal_point())
    assert min(costs) > best, (best, costs)


def test_freeing_the_principal_point_widens_the_standard_errors(api):
    stds = []
    for free in (False, True):
        cam = _open()
        _free_principal_point(cam, free)
        stds.append(api.solve(cam)["std_errors"])
    assert stds[1]["focal_length"] > stds[0]["focal_length"]
    assert all(b >= a for a, b in zip(stds[0]["omega_phi_kappa"], stds[1]["omega_phi_kappa"]))


def test_a_line_on_the_wrong_axis_is_flagged_by_name(api):
    cam = _open()
    wrong = cam.photo_match.lines["Door back jamb"]
    assert wrong.direction == "z"
    wrong.direction = "-y"  # a vertical edge assigned to Y
    result = api.solve(cam)
    flagged = [ln.name for ln in cam.photo_match.lines if ln.flag == "outlier"]
    assert flagged == ["Door back jamb"]
    assert [ln["name"] for ln in result["lines"] if ln["flag"] == "outlier"] == flagged
    message = next(w for w in result["warnings"] if "Door back jamb" in w)
    assert "assign it to z" in message
