# SPDX-License-Identifier: GPL-3.0-or-later
"""Exports of a solved photo match, read back with the other tool's conventions."""

import json
from pathlib import Path

import bpy
import cv2
import numpy as np
import pytest

from tests.blender.env import ROOT


def _solved_sample(api):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    cam = bpy.context.scene.camera
    return cam, api.solve(cam)


def test_opencv_yaml_reprojects_the_control_points_onto_the_picks(api, tmp_path):
    cam, result = _solved_sample(api)
    path = tmp_path / "camera.yaml"
    assert api.export_camera(cam, str(path), "opencv-yaml") == [str(path)]
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    k = fs.getNode("camera_matrix").mat()
    dist = fs.getNode("distortion_coefficients").mat()
    rvec, tvec = fs.getNode("rvec").mat(), fs.getNode("tvec").mat()
    fs.release()
    points = api.image_points(cam)
    world = np.array([list(p["control_point"].matrix_world.translation) for p in points])
    picked = np.array([p["image"] for p in points])
    proj, _ = cv2.projectPoints(world, rvec, tvec, k, dist)
    # OpenCV's pixel (0, 0) is the centre of the top-left pixel, ours is (0.5, 0.5).
    res = np.array([r["image"] for r in result["residuals"]])
    assert np.abs(picked - 0.5 - proj.reshape(-1, 2) - res).max() < 2e-3


def test_json_and_colmap_exports(api, tmp_path):
    cam, result = _solved_sample(api)
    (report,) = api.export_camera(cam, str(tmp_path / "report.json"), "json")
    data = json.loads(Path(report).read_text(encoding="utf-8"))
    assert data["position"] == pytest.approx(result["position"])
    assert len(data["residuals"]) == 26
    written = api.export_camera(cam, str(tmp_path / "colmap"), "colmap")
    assert sorted(p.rsplit("/", 1)[1] for p in written) == ["cameras.txt", "images.txt", "points3D.txt"]
    cameras = (tmp_path / "colmap" / "cameras.txt").read_text(encoding="utf-8")
    assert "SIMPLE_PINHOLE 1200 800" in cameras


def test_export_before_solving_is_refused(api, tmp_path):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    cam = bpy.context.scene.camera
    with pytest.raises(api.ResectionError, match="not been solved"):
        api.export_camera(cam, str(tmp_path / "x.json"), "json")
    bpy.context.view_layer.objects.active = cam
    assert not bpy.ops.resect.export_camera.poll()


def test_exporting_a_photo_that_exif_turns_warns_that_the_camera_is_for_it_as_stored(api, tmp_path, capsys):
    """OpenCV's imread turns a photo by its EXIF Orientation: the exported camera is for the pixels as
    stored (as Blender shows them), so the export says so (before: no word)."""
    from tests.blender import helpers
    from tests.blender.test_exif import ORIENTATION, SHORT, camera_tags, write_tiff

    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 800, 600
    ifd0, exif_ifd = camera_tags(f35=26, make="Apple", model="iPhone 13")
    path = write_tiff(tmp_path / "side.tif", 800, 600, exif_ifd, ifd0_extra=[*ifd0, (ORIENTATION, SHORT, 6)])
    cam, _ = helpers.make_match(api, path, helpers.true_camera(), n=8)
    api.solve(cam)
    bpy.context.view_layer.objects.active = cam
    capsys.readouterr()
    assert bpy.ops.resect.export_camera(filepath=str(tmp_path / "cam.json"), format="opencv-json") == {
        "FINISHED"
    }
    out = capsys.readouterr().out
    assert "Warning: The camera is for the photo as stored, which its EXIF Orientation turns" in out
    assert "cv2.IMREAD_IGNORE_ORIENTATION" in out
