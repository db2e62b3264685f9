# SPDX-License-Identifier: GPL-3.0-or-later
"""The report image: the photo with the marks and a caption with RMS, sigma0 and standard errors."""

import bpy
import numpy as np
import pytest

from tests.blender.env import ROOT


def test_report_image_of_the_sample(api, tmp_path):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    cam = bpy.context.scene.camera
    with pytest.raises(api.ResectionError, match="not been solved"):
        api.write_report_image(cam, tmp_path / "early.png")
    api.solve(cam)
    path = api.write_report_image(cam, tmp_path / "report.png")
    img = bpy.data.images.load(str(path))
    assert tuple(img.size) == (1200, 800)
    px = np.empty(1200 * 800 * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    px = px.reshape(800, 1200, 4)  # rows bottom-up
    photo = np.empty_like(px.ravel())
    cam.photo_match.image.pixels.foreach_get(photo)
    photo = photo.reshape(800, 1200, 4)
    band = px[:40, :, :3]
    # The caption band darkens the bottom of the photo and carries white text.
    assert band.mean() < 0.6 * photo[:40, :, :3].mean()
    assert (band.min(axis=2) > 0.9).sum() > 200
    # Above the band the photo is unchanged except at the marks (yellow crosses at the picks).
    changed = np.abs(px[200:, :, :3] - photo[200:, :, :3]).max(axis=2) > 0.05
    assert 0.001 < changed.mean() < 0.2
    for p in api.image_points(cam)[:5]:
        u, v = p["image"]
        row = 800 - int(v)
        patch = px[row - 6 : row + 7, int(u) - 6 : int(u) + 7, :3]
        assert np.any((patch[..., 0] > 0.8) & (patch[..., 1] > 0.6) & (patch[..., 2] < 0.35)), p["name"]


def test_report_image_memory_is_bounded(api, tmp_path):
    """The report image of a 4 MP photo peaks under 48 bytes a pixel above baseline (about 30; it was ~165:
    float64 copies of the photo and the overlay, and a float32 Blender image to save)."""
    from scripts.report_memory import measure

    width, height, peak, _ = measure(4, str(tmp_path))
    assert peak / (width * height) < 48.0
    img = bpy.data.images.load(str(tmp_path / "report_4mp.png"))
    assert tuple(img.size) == (width, height)


def test_a_render_through_the_camera_leaves_the_scene_settings_as_they_were(api, tmp_path):
    from importlib import import_module

    report_image = import_module(api.__name__.rsplit(".", 1)[0] + ".report_image")
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    scene = bpy.context.scene
    cam = scene.camera
    other = bpy.data.objects.new("Other", bpy.data.cameras.new("Other"))
    scene.collection.objects.link(other)
    scene.camera = other
    render = scene.render
    render.engine, render.resolution_x, render.resolution_y = "CYCLES", 320, 200
    render.resolution_percentage, render.film_transparent = 50, True
    scene.view_settings.view_transform = "AgX"

    def settings():
        return (
            scene.camera,
            render.engine,
            render.resolution_x,
            render.resolution_y,
            render.resolution_percentage,
            render.filepath,
            render.image_settings.file_format,
            render.film_transparent,
            scene.view_settings.view_transform,
        )

    before = settings()
    pixels = report_image.render_through(scene, cam, str(tmp_path / "render.png"))
    assert pixels.shape == (800, 1200, 4)
    assert settings() == before
