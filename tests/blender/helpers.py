# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic photo matches made with Blender itself: a true camera, control points, picked pixels."""

import importlib.util

import bpy
import numpy as np
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Euler, Vector

from tests.blender.env import ROOT


def sample_script(name):
    """sample_blend/NAME.py imported afresh: the truth it keeps as plain values (importing builds nothing)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "sample_blend" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def true_camera(
    lens=35.0, sensor_fit="AUTO", shift=(0.0, 0.0), location=(4.0, -9.0, 3.0), rotation=(1.25, 0.0, 0.4)
):
    data = bpy.data.cameras.new("True Camera")
    data.lens = lens
    data.sensor_fit = sensor_fit
    data.sensor_width, data.sensor_height = 36.0, 24.0
    data.shift_x, data.shift_y = shift
    cam = bpy.data.objects.new("True Camera", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.location = location
    cam.rotation_euler = Euler(rotation)
    bpy.context.view_layer.update()
    return cam


def pixel_of(scene, cam, world):
    """Blender's own projection of a world point to photo pixels (top-left origin, v down)."""
    v = world_to_camera_view(scene, cam, Vector(world))
    w, h = scene.render.resolution_x, scene.render.resolution_y
    return v.x * w, (1.0 - v.y) * h


def visible_points(scene, cam, n, rng):
    """n random points in front of the camera and inside the frame."""
    out = []
    inv = cam.matrix_world.inverted()
    while len(out) < n:
        p = Vector(rng.uniform(-3.0, 3.0, 3))
        if (inv @ p).z > -1.0:
            continue
        u, v = pixel_of(scene, cam, p)
        if 20 < u < scene.render.resolution_x - 20 and 20 < v < scene.render.resolution_y - 20:
            out.append(tuple(p))
    return out


def make_match(api, image_path, truth, n=10, seed=0, noise=0.0, parent=None):
    """A photo match of `truth` (a camera object) with n pairs; returns (camera, control points)."""
    scene = bpy.context.scene
    cam = api.new_photo_match(image_path)
    cam.data.lens = truth.data.lens
    cam.data.sensor_fit = truth.data.sensor_fit
    cam.data.sensor_width, cam.data.sensor_height = truth.data.sensor_width, truth.data.sensor_height
    w, h = scene.render.resolution_x, scene.render.resolution_y
    from importlib import import_module

    camera_model = import_module(api.__name__.rsplit(".", 1)[0] + ".camera_model")
    u0, v0 = camera_model.principal_point_px(
        truth.data.shift_x, truth.data.shift_y, truth.data.sensor_fit, w, h
    )
    cam.photo_match.use_image_centre = False
    cam.photo_match.principal_point = (u0, v0)
    rng = np.random.default_rng(seed)
    points = []
    for i, p in enumerate(visible_points(scene, truth, n, rng)):
        empty = api.add_control_point(f"CP{i:02d}", p)
        if parent is not None:
            empty.parent = parent
            empty.matrix_parent_inverse.identity()
            empty.location = parent.matrix_world.inverted() @ Vector(p)
        u, v = pixel_of(scene, truth, p)
        if noise:
            u, v = u + rng.normal(0.0, noise), v + rng.normal(0.0, noise)
        api.add_image_point(cam, empty, (u, v))
        points.append(empty)
    bpy.context.view_layer.update()
    return cam, points


def max_reprojection_px(scene, cam, api):
    """Largest distance between a picked pixel and Blender's projection of its control point."""
    bpy.context.view_layer.update()
    worst = 0.0
    for p in api.image_points(cam):
        u, v = pixel_of(scene, cam, p["control_point"].matrix_world.translation)
        worst = max(worst, float(np.hypot(u - p["image"][0], v - p["image"][1])))
    return worst


def seen_pixel(scene, cam, world, size, method="FIT"):
    """Where a world point shows on the photo (size: its pixels) when looking through `cam`: Blender's
    projection into the camera frame of the scene's render settings (resolution, pixel aspect, shift,
    sensor fit), with the photo drawn into that frame as a background image set to `method` (Fit:
    fitted inside it, Crop: filling it, Stretch: stretched to its shape)."""
    v = world_to_camera_view(scene, cam, Vector(world))
    r = scene.render
    frame = (r.resolution_x * r.pixel_aspect_x) / (r.resolution_y * r.pixel_aspect_y)
    photo = size[0] / size[1]
    wf, hf = (photo / frame, 1.0) if frame > photo else (1.0, frame / photo)  # the photo's part of the frame
    if method == "CROP":  # the other side spans the frame: the part is over 1 along the other
        wf, hf = (1.0, frame / photo) if frame > photo else (photo / frame, 1.0)
    elif method == "STRETCH":
        wf = hf = 1.0
    return ((v.x - 0.5) / wf + 0.5) * size[0], (0.5 - (v.y - 0.5) / hf) * size[1]


def max_seen_error_px(scene, cam, api, size, method="FIT"):
    """Largest distance between a picked pixel and where its control point shows through `cam`."""
    bpy.context.view_layer.update()
    worst = 0.0
    for p in api.image_points(cam):
        u, v = seen_pixel(scene, cam, p["control_point"].matrix_world.translation, size, method)
        worst = max(worst, float(np.hypot(u - p["image"][0], v - p["image"][1])))
    return worst


def matrix_close(a, b, tol):
    return all(abs(a[i][j] - b[i][j]) <= tol for i in range(4) for j in range(4))


def image_editor(image):
    """Context override keys for an Image Editor showing `image` (the first area turned into one)."""
    window = bpy.context.window
    area = window.screen.areas[0]
    area.type = "IMAGE_EDITOR"
    area.spaces.active.image = image
    region = next(r for r in area.regions if r.type == "WINDOW")
    return dict(window=window, area=area, region=region)
