# SPDX-License-Identifier: GPL-3.0-or-later
"""The sample scene: its solve against the true camera kept by make_sample.py, and `make demo`."""

import math
import os
import subprocess
import sys

import bpy
import numpy as np
import pytest

from tests.blender import helpers
from tests.blender.env import ROOT, ZIP

SAMPLE = ROOT / "sample_blend" / "sample.blend"


def _rotation_error_deg(a, b):
    ra = np.array([[a[i][j] for j in range(3)] for i in range(3)])
    rb = np.array([[b[i][j] for j in range(3)] for i in range(3)])
    chord = np.linalg.norm(ra - rb) / (2.0 * math.sqrt(2.0))
    return math.degrees(2.0 * math.asin(min(1.0, chord)))


def test_sample_solves_to_the_true_camera(api):
    truth = helpers.sample_script("make_sample")
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLE))
    scene = bpy.context.scene
    cam = scene.camera
    assert cam.photo_match.is_photo_match and len(cam.photo_match.points) >= 10
    assert cam.photo_match.image.packed_file is not None  # the photo travels with the file
    true_mw = truth.true_matrix_world()
    # The true pose is not stored in the sample: the camera starts far from it.
    start_error = math.dist(cam.matrix_world.translation, [row[3] for row in true_mw[:3]])
    assert start_error > 1.0
    result = api.solve(cam)
    assert result["converged"]
    pos_error = math.dist(result["position"], [row[3] for row in true_mw[:3]])
    std = result["std_errors"]["position"]
    assert pos_error < 4.0 * math.sqrt(sum(s * s for s in std)), (pos_error, std)
    assert pos_error < 0.05
    assert _rotation_error_deg(cam.matrix_world, true_mw) < 0.1
    # The picks carry 0.3 px of noise per coordinate: the RMS (per point, 2D) is about 0.42 px.
    assert 0.2 < result["rms"] < 0.7
    assert result["sigma0"] == pytest.approx(truth.NOISE_PX, rel=0.35)
    assert cam.data.lens == pytest.approx(truth.TRUE_LENS_MM)
    assert (cam.data.shift_x, cam.data.shift_y) == pytest.approx(truth.TRUE_SHIFT, abs=1e-9)
    # Blender's own projection through the solved camera lands on the picks to within the residuals.
    assert helpers.max_reprojection_px(scene, cam, api) < 1.5


def test_demo_writes_the_solved_file_and_the_overlay(tmp_path):
    out = tmp_path / "demo"
    env = dict(os.environ)
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "demo.py"),
            "--zip",
            ZIP,
            "--sample",
            str(SAMPLE),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "RMS " in proc.stdout and "X0" in proc.stdout and "+-" in proc.stdout
    assert (out / "solved.blend").stat().st_size > 100_000
    overlay = bpy.data.images.load(str(out / "overlay.png"))
    truth = helpers.sample_script("make_sample")
    assert tuple(overlay.size) == tuple(truth.RESOLUTION)
    # Nothing of the demo is written to the user's home or outside its folder.
    assert (out / "user" / "extensions" / "user_default" / "photo_resection").is_dir()


def test_casa_grande_sample_reproduces_the_core(api):
    import json

    from core import solve_json

    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "casa_grande.blend"))
    scene = bpy.context.scene
    cam = scene.camera
    assert tuple(cam.photo_match.image.size) == (9200, 9200)  # 230 mm at 25 um
    assert cam.photo_match.image.packed_file is not None
    # Stored beside the .blend: no folder of the machine that built the sample.
    assert cam.photo_match.image.filepath == "//casa_grande_frame_80.png"
    assert "photo_resection_origin" in scene  # UTM coordinates: a local origin keeps float32 exact
    result = api.solve(cam)
    core = solve_json(json.loads((ROOT / "examples" / "casa_grande.json").read_text()))
    assert result["position"] == pytest.approx(core["position"], abs=1e-3)
    # Picks are stored as float32 pixels (about 2e-4 px here, 6 nm on the film): angles agree to 1e-5 deg.
    assert result["omega_phi_kappa"] == pytest.approx(core["omega_phi_kappa"], abs=1e-5)
    # Residuals in pixels are the core's in mm over the 25 um pixel (v down).
    for ours, theirs in zip(result["residuals"], core["residuals"]):
        assert ours["image"][0] * 0.025 == pytest.approx(theirs["image"][0], abs=2e-5)
        assert -ours["image"][1] * 0.025 == pytest.approx(theirs["image"][1], abs=2e-5)
