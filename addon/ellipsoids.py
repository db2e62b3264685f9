# SPDX-License-Identifier: GPL-3.0-or-later
"""Error ellipsoids of the adjusted tie points, drawn in the 3D View.

A point's confidence ellipsoid is {x : (x - c)^T C^-1 (x - c) <= k^2}, C its covariance from Solve
Block or Measure, k the radius for the chosen confidence (properties.CONFIDENCE). With C = V L V^T
(eigen-decomposition), its surface is c + V sqrt(L) k u for unit vectors u: three rings, one in each
principal plane, show it. The geometry is computed apart from the GPU calls, so it is testable.
"""

import math

import bpy
import gpu
import numpy as np
from gpu_extras.batch import batch_for_shader

from . import state
from .properties import CONFIDENCE

COLOUR = (1.0, 0.55, 0.1, 0.9)
SEGMENTS = 48


def ellipsoid_lines(centre, covariance, radius):
    """Line-segment endpoints (2 per segment) of the three principal rings of the ellipsoid."""
    cov = 0.5 * (np.asarray(covariance, dtype=float) + np.asarray(covariance, dtype=float).T)
    values, vectors = np.linalg.eigh(cov)
    axes = vectors * (radius * np.sqrt(np.maximum(values, 0.0)))  # columns: the semi-axes
    t = np.linspace(0.0, 2.0 * math.pi, SEGMENTS + 1)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)
    out = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        pts = np.asarray(centre, dtype=float) + ring @ np.stack([axes[:, a], axes[:, b]])
        out += np.repeat(pts, 2, axis=0)[1:-1].tolist()
    return out


def scene_lines(scene):
    """Every drawn segment endpoint of the scene's solved tie points, in Blender's world frame."""
    display = scene.photo_block
    if not display.show_ellipsoids:
        return []
    radius = CONFIDENCE[display.confidence] * display.exaggeration
    out = []
    for obj in scene.objects:
        if state.is_tie_point(obj) and obj.photo_control.has_covariance and obj.visible_get():
            cov = np.array(obj.photo_control.covariance).reshape(3, 3)
            out += ellipsoid_lines(obj.matrix_world.translation, cov, radius)
    return out


def draw():
    coords = scene_lines(bpy.context.scene)
    if not coords:
        return
    shader = gpu.shader.from_builtin("POLYLINE_UNIFORM_COLOR")
    blend = gpu.state.blend_get()
    gpu.state.blend_set("ALPHA")
    _, _, width, height = gpu.state.viewport_get()
    batch = batch_for_shader(shader, "LINES", {"pos": coords})
    shader.uniform_float("viewportSize", (width, height))
    shader.uniform_float("lineWidth", 1.5)
    shader.uniform_float("color", COLOUR)
    batch.draw(shader)
    gpu.state.blend_set(blend)


_handles = []


def register():
    _handles.append(bpy.types.SpaceView3D.draw_handler_add(draw, (), "WINDOW", "POST_VIEW"))


def unregister():
    while _handles:
        bpy.types.SpaceView3D.draw_handler_remove(_handles.pop(), "WINDOW")
