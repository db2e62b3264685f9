# SPDX-License-Identifier: GPL-3.0-or-later
"""The overlay draws through the core's one projection (core/geometry/image_projection.py), as it drew before.

The sample scene is shown through its true camera (make_sample.py), once without and once with a
radial distortion. tests/data/overlay_sample.json holds what the overlay drew there before it used
the core's projection (its own copy of the projection and of the distortion's inverse, commit
212ad98, recorded with bpy 5.0.1): the reprojections, the picks on the undistorted photo, and every
line and label of the drawing in photo pixels (v up, as the report image maps them).
"""

import importlib
import json

import bpy
import numpy as np
import pytest

from tests.blender import helpers
from tests.blender.env import MODULE, ROOT

SAMPLE = ROOT / "sample_blend" / "sample.blend"
RECORDED = ROOT / "tests" / "data" / "overlay_sample.json"
SIZE = (1200, 800)
# Blender keeps matrices and locations in float32, which the old and the new code round differently
# (at most 1.0e-4 px here): 1e-3 px is far below what a screen shows and ten times that rounding.
TOL_PX = 1e-3


@pytest.fixture
def sample(api):
    """The sample scene with its camera at the true pose and lens, shown as solved."""
    truth = helpers.sample_script("make_sample")
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLE))
    scene = bpy.context.scene
    cam = scene.camera
    cam.location = truth.TRUE_LOCATION
    cam.rotation_euler = truth.TRUE_ROTATION_EULER
    cam.data.lens = truth.TRUE_LENS_MM
    cam.data.shift_x, cam.data.shift_y = truth.TRUE_SHIFT
    cam.photo_match.has_result = True
    cam.photo_match.residual_scale = 20.0
    bpy.context.view_layer.update()
    return truth, scene, cam, json.loads(RECORDED.read_text())


def _module(name):
    return importlib.import_module(f"{MODULE}.{name}")


def _max_difference(a, b):
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    assert a.shape == b.shape
    return float(np.abs(a - b).max())


def test_the_overlay_shows_the_cores_projection_and_blenders(sample):
    truth, scene, cam, recorded = sample
    overlay, projection = _module("addon.overlay"), _module("core.geometry.image_projection")
    world = [tuple(p.control_point.matrix_world.translation) for p in cam.photo_match.points]
    mw = np.array(truth.true_matrix_world())
    c, pp = truth.true_principal_distance_px(), truth.true_principal_point()
    for k in ((0.0, 0.0, 0.0), tuple(recorded["k"])):
        cam.photo_match.k1, cam.photo_match.k2, cam.photo_match.k3 = k
        shown = overlay.reprojections(cam, scene, SIZE)
        core = projection.world_to_pixel(world, mw[:3, 3], mw[:3, :3], c, pp, SIZE, k)
        assert _max_difference(shown, core) < TOL_PX
        if not any(k):  # Blender's own projection of the camera (bpy_extras) agrees
            blender = [helpers.pixel_of(scene, cam, p) for p in world]
            assert _max_difference(shown, blender) < TOL_PX
        else:  # and the distortion is large enough here for a missing step to show
            assert _max_difference(shown, overlay.reprojections(cam, scene, SIZE, undistorted=True)) > 5.0


def test_the_overlay_draws_what_it_drew_before(sample):
    _, scene, cam, recorded = sample
    overlay = _module("addon.overlay")
    pm = cam.photo_match
    assert [p.name for p in pm.points] == recorded["names"]
    pm.k1 = pm.k2 = pm.k3 = 0.0
    assert _max_difference(overlay.reprojections(cam, scene, SIZE), recorded["reprojections"]) < TOL_PX
    drawn = {"geometry": overlay.geometry(cam, scene, lambda u, v: (u, SIZE[1] - v))}
    pm.k1, pm.k2, pm.k3 = recorded["k"]
    now = {
        "reprojections_distorted": overlay.reprojections(cam, scene, SIZE),
        "reprojections_undistorted": overlay.reprojections(cam, scene, SIZE, undistorted=True),
        "picks_undistorted": overlay.undistorted_picks(cam, SIZE),
    }
    for key, value in now.items():
        assert _max_difference(value, recorded[key]) < TOL_PX, key
    drawn["geometry_distorted"] = overlay.geometry(cam, scene, lambda u, v: (u, SIZE[1] - v))
    drawn["geometry_undistorted"] = overlay.geometry(
        cam, scene, lambda u, v: (u, SIZE[1] - v), undistorted=True
    )
    # The residual vectors are drawn exaggerated: their tips carry the rounding times the scale.
    tolerance = {_key(colour): TOL_PX for colour in drawn["geometry"]["lines"]}
    tolerance[_key(overlay.RESIDUAL)] = TOL_PX * pm.residual_scale
    for key, geo in drawn.items():
        old = recorded[key]
        lines = {_key(colour): pts for colour, pts in geo["lines"].items()}
        assert lines.keys() == old["lines"].keys(), key
        for colour, pts in lines.items():
            assert len(pts) == len(old["lines"][colour]), (key, colour)
            if pts:
                assert _max_difference(pts, old["lines"][colour]) < tolerance[colour], (key, colour)
        assert [t for _, _, t, _ in geo["labels"]] == [t for _, _, t, _ in old["labels"]]
        assert _max_difference([xy[:2] for xy in geo["labels"]], [xy[:2] for xy in old["labels"]]) < TOL_PX


def _key(colour):
    return ",".join(f"{c:g}" for c in colour)
