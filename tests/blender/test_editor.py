# SPDX-License-Identifier: GPL-3.0-or-later
"""The Image Editor side: the picking operator in a real Image Editor area, the panel, the overlay."""

import importlib

import bpy
import numpy as np
import pytest

from tests.blender import helpers
from tests.blender.env import MODULE


def test_pick_tool_adds_pairs_for_the_next_unpaired_control_point_and_solves_live(api, tmp_image):
    path = tmp_image(800, 600)
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, path, truth, n=6)
    scene = bpy.context.scene
    # Remove two pairs: the tool must re-pair those control points, in name order.
    removed = [cam.photo_match.points[1].control_point, cam.photo_match.points[4].control_point]
    cam.photo_match.points.remove(4)
    cam.photo_match.points.remove(1)
    bpy.context.view_layer.objects.active = cam
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        assert bpy.ops.resect.pick_point.poll()
        for cp in sorted(removed, key=lambda o: o.name):
            u, v = helpers.pixel_of(scene, truth, cp.matrix_world.translation)
            assert bpy.ops.resect.pick_point("EXEC_DEFAULT", pixel=(u, v)) == {"FINISHED"}
    pairs = {p["control_point"].name: p for p in api.image_points(cam)}
    assert set(pairs) == {e.name for e in empties}
    # Live solve ran after the last pick: the camera is now the true one.
    assert cam.photo_match.has_result
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-4)
    # With every control point paired, a further click is refused with a message.
    with (
        bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)),
        pytest.raises(RuntimeError) as info,
    ):
        bpy.ops.resect.pick_point("EXEC_DEFAULT", pixel=(10.0, 10.0))
    assert "Every control point is paired" in str(info.value)


def test_pick_tool_polls_false_without_a_photo_match_image(api, tmp_image):
    img = bpy.data.images.load(tmp_image(64, 64, "other.png"))
    with bpy.context.temp_override(**helpers.image_editor(img)):
        assert not bpy.ops.resect.pick_point.poll()
        with pytest.raises(RuntimeError) as info:
            bpy.ops.resect.pick_point("EXEC_DEFAULT", pixel=(1.0, 1.0))
    assert "Show the photo of a photo match" in str(info.value)


class _Recorder:
    """A stand-in for UILayout that records labels, props and operators (panels don't draw headless)."""

    def __init__(self, log):
        self.log = log
        self.alert = False

    def _child(self, *args, **kwargs):
        return _Recorder(self.log)

    row = column = box = split = _child

    def label(self, text="", **kwargs):
        self.log.append(("label", text))

    def prop(self, data, prop, **kwargs):
        self.log.append(("prop", prop))

    def operator(self, idname, **kwargs):
        self.log.append(("operator", idname))
        return type("Props", (), {})()

    def template_list(self, *args, **kwargs):
        self.log.append(("list", args[0]))

    def separator(self, **kwargs):
        pass


def _draw_panel(context_cam=None):
    ui = importlib.import_module(f"{MODULE}.addon.ui")
    log = []
    from types import SimpleNamespace

    ui.PhotoMatchPanel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    return log


def test_panel_shows_pairs_and_the_result(api, tmp_image):
    log = _draw_panel()
    assert ("operator", "resect.new_photo_match") in log
    assert ("label", "No photo match selected") in log
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=8, noise=0.4)
    bpy.context.view_layer.objects.active = cam
    log = _draw_panel()
    assert ("list", "PR_UL_pairs") in log and ("operator", "resect.solve") in log
    assert not any(kind == "label" and text.startswith("RMS") for kind, text in log)
    api.solve(cam)
    labels = [text for kind, text in _draw_panel() if kind == "label"]
    assert any(t.startswith("RMS ") and "sigma0" in t for t in labels)
    assert any(t.startswith("X0 ") and "+-" in t for t in labels)
    assert any(t.startswith("omega ") for t in labels)
    assert any("iterations, seed:" in t for t in labels)


def test_overlay_draws_points_reprojections_and_residuals_offscreen(api, tmp_image):
    scene = bpy.context.scene
    truth = helpers.true_camera()
    w, h = 400, 300
    cam, _ = helpers.make_match(api, tmp_image(w, h), truth, n=8, noise=0.6, seed=5)
    api.solve(cam)
    cam.photo_match.residual_scale = 30.0
    # In background mode every gpu call raises "not available in background mode" until one render
    # has run; a 4 x 4 Workbench render (under a second) makes offscreen drawing work (bpy 4.2-5.3).
    scene.render.engine = "BLENDER_WORKBENCH"
    rx, ry = scene.render.resolution_x, scene.render.resolution_y
    scene.render.resolution_x = scene.render.resolution_y = 4
    bpy.ops.render.render()
    scene.render.resolution_x, scene.render.resolution_y = rx, ry

    # The overlay's own drawing code, run into an offscreen buffer (what report images use too).
    overlay = importlib.import_module(f"{MODULE}.addon.overlay")
    report_image = importlib.import_module(f"{MODULE}.addon.report_image")
    layer = report_image.overlay_pixels(cam, scene)
    pixels = np.zeros_like(layer)
    pixels[..., :3] = layer[..., :3] * layer[..., 3:4] * 255.0  # over black, as 8-bit values

    def colour_near(x, y, rgb, radius=2):
        patch = pixels[int(y) - radius : int(y) + radius + 1, int(x) - radius : int(x) + radius + 1, :3]
        return np.any(np.all(np.abs(patch - np.array(rgb) * 255) < 60, axis=2))

    picked = [p["image"] for p in api.image_points(cam)]
    for u, v in picked:
        assert colour_near(u, h - v, overlay.PICKED[:3], radius=6), (u, v)  # the arms of its cross
    reproj = overlay.reprojections(cam, scene, (w, h))
    for (u, v), (ru, rv) in zip(picked, reproj):
        assert colour_near(ru, h - rv, overlay.REPROJECTED[:3], radius=3), (ru, rv)
        tip = (ru + 30 * (u - ru), rv + 30 * (v - rv))
        mid = ((ru + tip[0]) / 2, h - (rv + tip[1]) / 2)
        if np.hypot(tip[0] - ru, tip[1] - rv) > 8:  # long enough to be told apart from the marks
            assert colour_near(*mid, overlay.RESIDUAL[:3]), (u, v)
    # Nothing is drawn where there are no points: the corners stay empty.
    assert pixels[:5, :5, :3].max() == 0 and pixels[-5:, -5:, :3].max() == 0
