# SPDX-License-Identifier: GPL-3.0-or-later
"""The block sample (sample_blend/block.blend): Solve Block against the truth kept by make_block.py.

The true cameras and the true corners come from the generator script's constants
(make_block.true_cameras(), house.FEATURES), never from a solve.
"""

import json
import math
import os
import subprocess
import sys

import bpy
import numpy as np
import pytest

from tests.blender import helpers
from tests.blender.env import ROOT, ZIP

BLOCK = ROOT / "sample_blend" / "block.blend"


def _rotation_error_deg(a, b):
    ra = np.array([[a[i][j] for j in range(3)] for i in range(3)])
    rb = np.array([[b[i][j] for j in range(3)] for i in range(3)])
    return math.degrees(math.acos(np.clip((np.trace(ra.T @ rb) - 1.0) / 2.0, -1.0, 1.0)))


def _photo_matches():
    return [o for o in bpy.context.scene.objects if o.type == "CAMERA" and o.photo_match.is_photo_match]


def _empties(kind):
    return [o for o in bpy.context.scene.objects if o.type == "EMPTY" and getattr(o.photo_control, kind)]


def _pinhole(truth, cam, xyz):
    """The true camera's pixel of a world point (top-left origin, v down), by plain numpy."""
    r = np.array(cam["rotation"])
    q = r.T @ (np.asarray(xyz) - cam["location"])
    u0, v0 = truth.principal_point()
    c = truth.principal_distance_px()
    return np.array([u0 + c * q[0] / -q[2], v0 - c * q[1] / -q[2]])


def test_the_block_sample_is_the_truth_plus_picking_noise(api):
    truth = helpers.sample_script("make_block")
    bpy.ops.wm.open_mainfile(filepath=str(BLOCK))
    cams = _photo_matches()
    true_cams = truth.true_cameras()
    assert len(cams) >= 5 and {c.name for c in cams} == set(true_cams)
    assert {c.photo_match.lens_group for c in cams} == {truth.LENS_GROUP}
    # One lens, its focal length unknown: every photo starts 2 mm off and solves it.
    assert {(c.data.lens, c.photo_match.solve_focal) for c in cams} == {(truth.START_LENS_MM, True)}
    assert abs(truth.START_LENS_MM - truth.LENS_MM) > 1.0
    controls, ties = _empties("is_control"), _empties("is_tie")
    assert {o.name for o in controls} == set(truth.CONTROL)
    assert len(ties) >= 30
    assert {o.name for o in bpy.data.collections["Tie Points"].objects} == {o.name for o in ties}
    # Three or more control points off one line, and photos with fewer than four of them.
    xyz = np.array([truth.house.FEATURES[o.name] for o in controls])
    assert np.linalg.matrix_rank(xyz[1:] - xyz[0], tol=0.5) >= 2
    n_control = [sum(p.control_point.photo_control.is_control for p in c.photo_match.points) for c in cams]
    assert min(n_control) < 4 <= max(n_control)
    diffs = []
    for cam in cams:
        assert cam.photo_match.image.packed_file is not None
        assert tuple(cam.photo_match.image.size) == truth.RESOLUTION
        true = true_cams[cam.name]
        assert math.dist(cam.matrix_world.translation, true["location"]) > 1.0  # never solved
        for pair in cam.photo_match.points:
            diffs.append(
                np.array(pair.image) - _pinhole(truth, true, truth.house.FEATURES[pair.control_point.name])
            )
    diffs = np.array(diffs)
    assert np.std(diffs) == pytest.approx(truth.NOISE_PX, rel=0.15)
    assert np.max(np.abs(diffs)) < 5 * truth.NOISE_PX
    for tie in ties:  # every tie point is picked in two or more photos
        assert sum(any(p.control_point == tie for p in c.photo_match.points) for c in cams) >= 2


def test_solve_block_recovers_the_true_cameras_and_corners(api):
    truth = helpers.sample_script("make_block")
    true_cams = truth.true_cameras()
    bpy.ops.wm.open_mainfile(filepath=str(BLOCK))
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
    scene = bpy.context.scene
    cams = _photo_matches()
    sigma0 = None
    for cam in cams:
        pm = cam.photo_match
        assert pm.has_result and not pm.error
        res = api.image_points(cam)
        assert all(p["residual"] is not None for p in res)
        result = json.loads(pm.result_json)
        sigma0 = result["sigma0"]
        true = true_cams[cam.name]
        pos_error = math.dist(cam.matrix_world.translation, true["location"])
        std = math.sqrt(sum(s * s for s in result["std_errors"]["position"]))
        assert pos_error < 0.1, (cam.name, pos_error)
        assert pos_error < 4.0 * std, (cam.name, pos_error, std)
        assert _rotation_error_deg(cam.matrix_world, true["rotation"]) < 0.4, cam.name
        assert 0.15 < result["rms"] < 0.6, (cam.name, result["rms"])
        # The shared focal length, from all photos at once (its standard error in pixels).
        assert result["solved"] == ["focal_length"]
        focal_std_mm = result["std_errors"]["focal_length"] * cam.data.sensor_width / truth.RESOLUTION[0]
        assert 0.0 < focal_std_mm < 0.2
        assert abs(cam.data.lens - truth.LENS_MM) < 4.0 * focal_std_mm, (cam.data.lens, focal_std_mm)
        # Blender's own projection through the solved camera lands on the picks, tie points included.
        assert helpers.max_reprojection_px(scene, cam, api) < 1.5, cam.name
    assert sigma0 == pytest.approx(truth.NOISE_PX, rel=0.3)
    assert len({cam.data.lens for cam in cams}) == 1  # one lens group: one focal length
    for tie in _empties("is_tie"):
        pc = tie.photo_control
        assert pc.placed and pc.has_std_error
        error = math.dist(tie.matrix_world.translation, truth.house.FEATURES[tie.name])
        std = math.sqrt(sum(s * s for s in pc.std_error))
        assert 0.0 < std < 0.05, (tie.name, std)
        assert error < 0.06, (tie.name, error)
        assert error < 4.0 * std, (tie.name, error, std)


def _demo(block, out):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "demo.py"), "--zip", ZIP]
        + ["--sample", str(ROOT / "sample_blend" / "sample.blend"), "--out", str(out), "--block", str(block)],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ),
    )


def test_demo_solves_the_block_and_fails_loudly_when_it_cannot(api, tmp_path):
    n = len(helpers.sample_script("make_block").TRUE_CAMERAS)
    proc = _demo(BLOCK, tmp_path / "demo")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"Solve Block: {n} of {n} photos oriented" in proc.stdout
    assert "Tie points: " in proc.stdout and "distance to the true corner" in proc.stdout
    assert (tmp_path / "demo" / "block_solved.blend").stat().st_size > 100_000
    # The same block without its control points has no datum: the demo says so and exits non-zero.
    bpy.ops.wm.open_mainfile(filepath=str(BLOCK))
    for cam in _photo_matches():
        points = cam.photo_match.points
        for i in reversed(range(len(points))):
            if points[i].control_point.photo_control.is_control:
                points.remove(i)
    broken = tmp_path / "no_control.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(broken), copy=True)
    proc = _demo(broken, tmp_path / "broken")
    assert proc.returncode != 0
    assert "error: Solve Block failed" in proc.stderr and "control" in proc.stderr, proc.stderr[-2000:]
    assert not (tmp_path / "broken" / "block_solved.blend").exists()
