# SPDX-License-Identifier: GPL-3.0-or-later
"""Showing the photo undistorted behind the camera: the solved distortion in a movie clip's camera.

Blender undistorts a movie clip's frames with the clip's camera model ('POLYNOMIAL' is Brown's k1,
k2, k3 in coordinates normalised by the focal length, the model the core solves), and a camera's
background can show a clip undistorted. A still photo loads as a one-frame clip.
"""

import os

import bpy
from bpy.app.translations import pgettext_rpt as rpt_

from . import state


def _clip_users(clip, cam_obj):
    """Other photo matches whose undistorted photo is `clip`."""
    return [
        o.name
        for o in bpy.data.objects
        if o != cam_obj and o.type == "CAMERA" and o.photo_match.is_photo_match and o.photo_match.clip == clip
    ]


def single_user_clip(cam_obj):
    """Give the photo match its own clip if another one uses it (its camera holds the distortion)."""
    pm = cam_obj.photo_match
    if pm.clip is None or not _clip_users(pm.clip, cam_obj):
        return None
    shared = pm.clip
    pm.clip = shared.copy()
    for bg in cam_obj.data.background_images:
        if bg.source == "MOVIE_CLIP" and bg.clip == shared:
            bg.clip = pm.clip
    return rpt_("The movie clip '{clip}' was shared: '{camera}' now has its own '{copy}'").format(
        clip=shared.name, camera=cam_obj.name, copy=pm.clip.name
    )


def show_undistorted(cam_obj, result):
    """Write the result's distortion to the photo's clip and show it; returns a message or None."""
    pm = cam_obj.photo_match
    dist = result.get("distortion") or {}
    k = [float(dist.get(name, 0.0)) for name in ("k1", "k2", "k3")]
    data = cam_obj.data
    clip_bg = next((bg for bg in data.background_images if bg.source == "MOVIE_CLIP"), None)
    image_bg = next((bg for bg in data.background_images if bg.source == "IMAGE"), None)
    if not any(k):
        if clip_bg is not None:
            clip_bg.show_background_image = False
        if image_bg is not None:
            image_bg.show_background_image = True
        return None
    path = bpy.path.abspath(pm.image.filepath, library=pm.image.library)
    if pm.image.packed_file is not None or not os.path.isfile(path):
        return (
            "the photo is packed in the .blend (or its file is missing), so it cannot be shown "
            "undistorted; unpack it (File > External Data > Unpack Resources) to see it"
        )
    clip = pm.clip
    if clip is None:
        clip = bpy.data.movieclips.load(path, check_existing=True)
        if _clip_users(clip, cam_obj):  # the same photo in another photo match: never share its camera
            clip = clip.copy()
    pm.clip = clip
    width, height = state.image_size(pm.image)
    camera = clip.tracking.camera
    camera.sensor_width = data.sensor_width
    camera.focal_length_pixels = result["focal_length"]
    u0, v0 = result["principal_point"]
    camera.principal_point_pixels = (u0, height - v0)  # the clip's pixels count from the bottom
    camera.distortion_model = "POLYNOMIAL"
    camera.k1, camera.k2, camera.k3 = k
    if clip_bg is None:
        clip_bg = data.background_images.new()
        clip_bg.source = "MOVIE_CLIP"
    clip_bg.clip = clip
    clip_bg.clip_user.use_render_undistorted = True
    clip_bg.frame_method = "FIT"
    clip_bg.show_background_image = True
    if image_bg is not None:
        image_bg.show_background_image = False
    return None
