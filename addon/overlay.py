# SPDX-License-Identifier: GPL-3.0-or-later
"""Overlays: picked points with names, reprojections and exaggerated residual vectors, and the
lines, origin and reference distance drawn on the photo (line_overlay.py).

Drawn in the Image Editor over the photo and in the 3D View's camera view of a photo-match camera.
The geometry (region coordinates of every mark) is computed separately from the GPU calls, so it is
testable; shaders are made inside the callback (never at register time), and GPU state is restored.
"""

import math

import bpy
import gpu
import numpy as np
from bpy_extras import view3d_utils
from gpu_extras.batch import batch_for_shader

from ..core.geometry import image_projection
from . import control_list, georef, line_overlay, photo_problem, photo_setup, picking, state

PICKED = (1.0, 0.85, 0.1, 1.0)  # yellow: where the user put the point
REPROJECTED = (0.2, 0.9, 1.0, 1.0)  # cyan: where the solved camera sees the control point
RESIDUAL = (1.0, 0.25, 0.2, 1.0)  # red: the residual, exaggerated
DISABLED = (0.6, 0.6, 0.6, 0.8)
OUTLIER = (1.0, 0.3, 1.0, 1.0)  # magenta: flagged as wrong or swapped
CHECK = (0.4, 1.0, 0.4, 1.0)  # green: a check point, not used in the solve
HELD_OUT = (1.0, 0.45, 0.0, 1.0)  # orange: looked wrong when picked, left out of the solve
NEXT = (1.0, 1.0, 1.0, 1.0)  # the "Next click" text
MARK = 6.0  # half size of a cross, screen pixels


def _interior(cam_obj, size, undistorted):
    """(principal distance, principal point, k) of the camera as it is now; no distortion for the
    undistorted photo."""
    c, pp = photo_problem.camera_interior(cam_obj, size)
    pm = cam_obj.photo_match
    return c, pp, (0.0, 0.0, 0.0) if undistorted else (pm.k1, pm.k2, pm.k3)


def _control_points(pairs):
    """Every pair's control point (or None) and whether it is a tie point: read once for a drawing."""
    points = [pair.control_point for pair in pairs]
    return points, [cp is not None and cp.photo_control.is_tie for cp in points]


def reprojections(cam_obj, scene, size, undistorted=False, controls=None):
    """Pixel (u, v) of every pair's control point through the camera as it is now, or None.

    Through the lens distortion for the original photo; without it for the undistorted one. The
    projection is the core's (core/geometry/image_projection.py), which also gives the solver's residuals.
    `controls`: _control_points of the pairs, when the caller has them.
    """
    pairs = cam_obj.photo_match.points
    in_scene = set(scene.objects.keys())  # scene.objects.get searches the scene at every call
    points, ties = controls if controls is not None else _control_points(pairs)
    live = [
        i
        for i, (cp, tie) in enumerate(zip(points, ties))
        if cp is not None
        and cp.name in in_scene
        # A tie point has no position to project until Solve Block has placed it.
        and (not tie or cp.photo_control.placed)
    ]
    out = [None] * len(pairs)
    if not live:
        return out
    evaluated = georef.evaluated_objects()  # hidden control points too, as the solve reads them
    world = [tuple(georef.world_matrix(points[i], evaluated).translation) for i in live]
    station, cam_to_world = photo_problem.camera_pose(cam_obj)
    c, pp, k = _interior(cam_obj, size, undistorted)
    pixels = image_projection.world_to_pixel(world, station, cam_to_world, c, pp, size, k)
    for i, (u, v) in zip(live, pixels.tolist()):
        if math.isfinite(u) and math.isfinite(v):  # NaN: behind the camera
            out[i] = (u, v)
    return out


def _images(pairs):
    """Every pair's picked pixel (u, v), in one foreach_get."""
    image = np.empty((len(pairs), 2))
    pairs.foreach_get("image", image.ravel())
    return [tuple(p) for p in image.tolist()]


def _flags(pairs, prop):
    values = np.empty(len(pairs), dtype=bool)
    pairs.foreach_get(prop, values)
    return values.tolist()


def undistorted_picks(cam_obj, size):
    """The picked pixels of every pair in the undistorted photo's coordinates
    (core/geometry/image_projection.py)."""
    picks = _images(cam_obj.photo_match.points)
    if not picks:
        return []
    c, pp, k = _interior(cam_obj, size, undistorted=False)
    return [tuple(p) for p in image_projection.pixel_to_undistorted(picks, c, pp, size, k).tolist()]


def geometry(cam_obj, scene, to_region, undistorted=False):
    """Lines (pairs of 2D points) by colour and labels, in region coordinates.

    to_region maps photo pixels (u, v) to region (x, y). Returns {"lines": {colour: [p, q, ...]},
    "labels": [(x, y, text, colour)]}.
    """
    pm = cam_obj.photo_match
    size = state.image_size(pm.image)
    lines = {PICKED: [], OUTLIER: [], CHECK: [], REPROJECTED: [], RESIDUAL: [], DISABLED: [], HELD_OUT: []}
    labels = []
    if size is None:
        return {"lines": lines, "labels": labels}
    pairs = pm.points
    controls = _control_points(pairs)
    reproj = (
        reprojections(cam_obj, scene, size, undistorted, controls) if pm.has_result else [None] * len(pairs)
    )
    # The switches in one foreach_get each (a drag step draws 200 pairs).
    enabled, held_out, is_check = (_flags(pairs, prop) for prop in ("enabled", "held_out", "is_check"))
    picks = undistorted_picks(cam_obj, size) if undistorted else _images(pairs)
    scale = pm.residual_scale
    for pair, tie, rp, picked, on, held, check in zip(
        pairs, controls[1], reproj, picks, enabled, held_out, is_check
    ):
        x, y = to_region(*picked)
        colour = OUTLIER if pair.flag == "outlier" else CHECK if check else PICKED
        colour = HELD_OUT if held else colour if on else DISABLED
        if tie:  # a tie point: a diamond, not a cross
            top, right, bottom, left = (x, y + MARK), (x + MARK, y), (x, y - MARK), (x - MARK, y)
            lines[colour] += [top, right, right, bottom, bottom, left, left, top]
        else:
            lines[colour] += [(x - MARK, y), (x + MARK, y), (x, y - MARK), (x, y + MARK)]
        labels.append((x + MARK + 2, y + 2, pair.name + (" (held out)" if held else ""), colour))
        if rp is None:
            continue
        rx, ry = to_region(*rp)
        d = MARK * 0.7
        lines[REPROJECTED] += [(rx - d, ry - d), (rx + d, ry + d), (rx - d, ry + d), (rx + d, ry - d)]
        tip = to_region(rp[0] + scale * (picked[0] - rp[0]), rp[1] + scale * (picked[1] - rp[1]))
        lines[RESIDUAL] += [(rx, ry), tip]
    drawn = line_overlay.geometry(pm, to_region)  # the lines, origin and reference distance
    for c, coords in drawn["lines"].items():
        lines.setdefault(c, []).extend(coords)
    return {"lines": lines, "labels": labels + drawn["labels"]}


def draw_geometry(geo):
    """The GPU part: lines in their colours, then the labels; GPU state restored afterwards."""
    import blf

    shader = gpu.shader.from_builtin("POLYLINE_UNIFORM_COLOR")
    depth, blend = gpu.state.depth_test_get(), gpu.state.blend_get()
    # Marks are 2D and always on top (a depth test left on by a render would hide them).
    gpu.state.depth_test_set("NONE")
    gpu.state.blend_set("ALPHA")
    _, _, width, height = gpu.state.viewport_get()
    for colour, coords in geo["lines"].items():
        if not coords:
            continue
        batch = batch_for_shader(shader, "LINES", {"pos": [(x, y, 0.0) for x, y in coords]})
        shader.uniform_float("viewportSize", (width, height))
        shader.uniform_float("lineWidth", 2.0)
        shader.uniform_float("color", colour)
        batch.draw(shader)
    font = 0
    blf.size(font, 13)
    for x, y, text, colour in geo["labels"]:
        blf.color(font, *colour)
        blf.position(font, x, y, 0)
        blf.draw(font, text)
    gpu.state.blend_set(blend)
    gpu.state.depth_test_set(depth)


def draw_image_editor():
    context = bpy.context
    space = context.space_data
    cam = state.photo_match_for_image(context, space.image)
    if cam is None or not cam.photo_match.show_overlay:
        return
    size = state.image_size(space.image)
    region = context.region
    geo = geometry(cam, context.scene, lambda u, v: picking.pixel_to_region(region, size, u, v))
    geo["labels"] += next_labels(context, cam, region)
    draw_geometry(geo)


def visible_span(area, region):
    """The x range of the region left uncovered by the toolbar and the sidebar, which are drawn over
    it when the regions overlap (the default): text centred on the whole region is cut."""
    left, right = 0.0, float(region.width)
    for r in area.regions if area is not None else ():
        if r.type not in {"TOOLS", "UI"} or r.width <= 1:
            continue
        if r.x + r.width / 2 < region.x + region.width / 2:  # on the left
            left = max(left, min(r.x + r.width - region.x, region.width / 2))
        else:
            right = min(right, max(r.x - region.x, region.width / 2))
    return left, right


def next_labels(context, cam, region):
    """The "Next click: NAME" line at the top of the photo, and the name beside the cursor."""
    import blf

    tool = context.workspace.tools.from_space_image_mode("VIEW", create=False)
    if tool is None or tool.idname != picking.TOOL:
        return []
    text = control_list.next_text(context, cam)
    left, right = visible_span(context.area, region)
    blf.size(0, 13)  # draw_geometry's label size
    width = blf.dimensions(0, text)[0]
    # Centred in what is visible; from its left edge when wider, so that the name is never hidden.
    out = [(max(left + 6.0, (left + right - width) / 2), region.height - 24.0, text, NEXT)]
    hover = control_list.hover(context)
    cp = control_list.next_control_point(context, cam)
    if hover.area == str(context.area.as_pointer()) and cp is not None and not hover.pair:
        x, y = hover.x - region.x, hover.y - region.y
        if 0 <= x < region.width and 0 <= y < region.height:
            out.append((x + 14.0, y - 18.0, cp.name, NEXT))
    return out


def camera_frame_mapper(scene, cam_obj, region, rv3d):
    """A function photo pixel -> region point in the 3D View's camera view, or None."""
    size = state.image_size(cam_obj.photo_match.image)
    if size is None:
        return None
    corners = [cam_obj.matrix_world @ v for v in cam_obj.data.view_frame(scene=scene)]
    pts = [view3d_utils.location_3d_to_region_2d(region, rv3d, c) for c in corners]
    if any(p is None for p in pts):
        return None
    # view_frame's corners: top-right, bottom-right, bottom-left, top-left.
    tr, br, _, tl = pts
    # The photo where its background image draws it in the frame (Fit: with a margin when the frame
    # has another shape), so that the marks sit on it.
    across, drop = photo_setup.photo_part(scene.render, cam_obj, size)
    origin = tl + (tr - tl) * ((1.0 - across) / 2) + (br - tr) * ((1.0 - drop) / 2)
    right, down = (tr - tl) * (across / size[0]), (br - tr) * (drop / size[1])

    def to_region(u, v):
        p = origin + right * u + down * v
        return p.x, p.y

    return to_region


def hovered_empty(context):
    """The control point of the image point under the mouse in an Image Editor, or None."""
    hover = control_list.hover(context)
    cam = context.scene.objects.get(hover.camera) if hover.pair else None
    if not state.is_photo_match(cam):
        return None
    pair = cam.photo_match.points.get(hover.pair)
    cp = pair.control_point if pair is not None else None
    return cp if cp is not None and context.scene.objects.get(cp.name) is cp else None


def highlight_geometry(context, region, rv3d):
    """A ring and the name around the hovered image point's Empty, in region coordinates."""
    cp = hovered_empty(context)
    if cp is None or rv3d is None:
        return None
    p = view3d_utils.location_3d_to_region_2d(region, rv3d, cp.matrix_world.translation)
    if p is None:
        return None
    ring, r, n = [], 12.0, 24
    for k in range(n):
        a, b = 2 * math.pi * k / n, 2 * math.pi * (k + 1) / n
        ring += [(p.x + r * math.cos(t), p.y + r * math.sin(t)) for t in (a, b)]
    return {"lines": {NEXT: ring}, "labels": [(p.x + r + 3, p.y - 4, cp.name, NEXT)]}


def draw_view3d():
    context = bpy.context
    rv3d = context.region_data
    scene = context.scene
    highlight = highlight_geometry(context, context.region, rv3d)
    if highlight is not None:
        draw_geometry(highlight)
    cam = scene.camera
    if rv3d is None or rv3d.view_perspective != "CAMERA" or not state.is_photo_match(cam):
        return
    if not cam.photo_match.show_overlay:
        return
    mapper = camera_frame_mapper(scene, cam, context.region, rv3d)
    if mapper is not None:
        pm = cam.photo_match
        shown = any(
            bg.source == "MOVIE_CLIP" and bg.show_background_image for bg in cam.data.background_images
        )
        draw_geometry(geometry(cam, scene, mapper, undistorted=shown and any((pm.k1, pm.k2, pm.k3))))


_handles = []


def register():
    _handles.append(
        (
            bpy.types.SpaceImageEditor,
            bpy.types.SpaceImageEditor.draw_handler_add(draw_image_editor, (), "WINDOW", "POST_PIXEL"),
        )
    )
    _handles.append(
        (
            bpy.types.SpaceView3D,
            bpy.types.SpaceView3D.draw_handler_add(draw_view3d, (), "WINDOW", "POST_PIXEL"),
        )
    )


def unregister():
    while _handles:
        space, handle = _handles.pop()
        space.draw_handler_remove(handle, "WINDOW")
