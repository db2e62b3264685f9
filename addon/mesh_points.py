# SPDX-License-Identifier: GPL-3.0-or-later
"""Control points on a model: ray casts into the evaluated scene, vertex snapping, derived points.

A ray is cast with ``Scene.ray_cast`` on the evaluated depsgraph, so modifiers are applied and
instanced geometry is hit; Blender answers from its own BVH of each mesh. A point placed on an
object is parented to it (its world position kept), so it follows when the object moves; every
reader takes world positions through matrix_world (georef.world). A "derived" control point was
cast through a solved camera from a pick on its photo (Project Picks onto Mesh): it carries
that camera in the DERIVED custom property, is cast again after each solve of it, and its
pair starts out of that camera's solve (it adds nothing to that pose, see project_picks).
"""

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_
from bpy_extras import view3d_utils
from mathutils import Matrix, Vector

from ..core import ResectionError
from ..core.geometry import interior
from ..core.geometry.image_projection import pixel_to_undistorted
from . import georef, photo_problem, photo_setup, state

# Ctrl-click snaps to a vertex or edge midpoint of the hit face within this many screen pixels.
SNAP_RADIUS = 8.0
# Custom property of a derived control point: the camera it was cast through (an ID property
# pointing to the object, so renaming the camera keeps the link).
DERIVED = "photo_resection_derived"
# Object types a ray cast can hit (their evaluated form is a mesh).
SURFACE_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}


def has_surface(context):
    """True when some visible object of the view layer has a surface a ray can hit (or instances one)."""
    return any(
        o.visible_get() and (o.type in SURFACE_TYPES or o.instance_type != "NONE")
        for o in context.view_layer.objects
    )


def cast(context, origin, direction):
    """(location, object, face index, matrix) of the first surface hit along the ray, or None.

    Cameras, lights and Empties have no surface: a ray passes through them."""
    depsgraph = context.evaluated_depsgraph_get()
    hit, location, _normal, index, obj, matrix = context.scene.ray_cast(
        depsgraph, Vector(origin), Vector(direction).normalized()
    )
    return (location, obj, index, matrix.copy()) if hit else None


def face_snap_points(context, obj, index, matrix):
    """(world position, vertex index or None) of the vertices, then the edge midpoints, of face
    `index` of the evaluated `obj`."""
    evaluated = obj.evaluated_get(context.evaluated_depsgraph_get())
    # A mesh object's evaluated data is its evaluated mesh: read in place (no copy of a large scan);
    # curves, text and metaballs are turned into a temporary mesh.
    mesh = evaluated.data if evaluated.type == "MESH" else evaluated.to_mesh()
    try:
        if mesh is None or not 0 <= index < len(mesh.polygons):
            return []
        ids = list(mesh.polygons[index].vertices)
        corners = [matrix @ mesh.vertices[i].co for i in ids]
    finally:
        if evaluated.type != "MESH":
            evaluated.to_mesh_clear()
    midpoints = [(a + b) / 2.0 for a, b in zip(corners, corners[1:] + corners[:1], strict=True)]
    return list(zip(corners, ids, strict=True)) + [(m, None) for m in midpoints]


def snap(context, region, rv3d, mouse, hit):
    """(location, vertex index or None): the hit location, or the nearest vertex or edge midpoint of
    its face drawn within SNAP_RADIUS of the mouse (region pixels), if there is one."""
    location, obj, index, matrix = hit
    best, best_d = (location, None), SNAP_RADIUS
    for point, vertex in face_snap_points(context, obj, index, matrix):
        xy = view3d_utils.location_3d_to_region_2d(region, rv3d, point)
        if xy is None:  # behind the view
            continue
        d = (xy - Vector(mouse)).length
        if d <= best_d:
            best, best_d = (point, vertex), d
    return best


def view_ray(region, rv3d, mouse):
    """(origin, direction) of the view ray through region pixel `mouse` of a 3D View."""
    origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, mouse)
    return origin, view3d_utils.region_2d_to_vector_3d(region, rv3d, mouse)


def unique_name(scene, base):
    """`base` if no object or control point holds it, else base.001, base.002, ... (Blender's style)."""
    taken = set(photo_setup.control_points_by_name(scene)) | set(bpy.data.objects.keys())
    name, k = base, 0
    while name in taken:
        k += 1
        name = f"{base}.{k:03d}"
    return name


def attach(empty, obj, matrix, vertex=None):
    """Parent `empty` to the hit object, keeping its world position, so it follows the object; to
    the vertex it sits on (vertex parenting) when given one, so it follows edits of the mesh too.

    Instanced geometry is hit with the instance's matrix, not the object's: such a point stays
    unparented (returns False), as there is no object of that instance to follow. A vertex of a
    mesh with modifiers is not followed: their vertices need not be the object's own."""
    mw = obj.matrix_world
    if any(abs(mw[i][j] - matrix[i][j]) > 1e-6 for i in range(4) for j in range(4)):
        empty.parent = None
        return False
    if vertex is not None and obj.type == "MESH" and not obj.modifiers and vertex < len(obj.data.vertices):
        empty.parent = obj
        empty.parent_type = "VERTEX"
        empty.parent_vertices[0] = vertex
        # The parent's matrix is then a translation to the vertex (world): the Empty sits on it.
        empty.matrix_parent_inverse.identity()
        empty.matrix_basis = Matrix.Identity(4)
        return True
    world = empty.matrix_world.copy()
    empty.parent = obj
    empty.matrix_parent_inverse = mw.inverted_safe()
    empty.matrix_world = world
    return True


def place(context, name, location, obj, matrix, vertex=None):
    """A control point named `name` at a hit `location` (scene coordinates), attached to `obj` (to
    its vertex `vertex` when it sits on one)."""
    scene = context.scene
    o = georef.origin(scene)
    empty = photo_setup.add_control_point(context, name, [location[k] + o[k] for k in range(3)])
    empty.matrix_world = Matrix.Translation(location)
    attach(empty, obj, matrix, vertex)
    return empty


def camera_ray(cam, pixel):
    """(station, direction) in scene coordinates of the ray through a photo pixel (u, v) of the
    solved camera, the lens distortion of its photo match removed first
    (core/geometry/image_projection.py)."""
    pm = cam.photo_match
    size = state.image_size(pm.image)
    c, pp = photo_problem.camera_interior(cam, size)
    station, cam_to_world = photo_problem.camera_pose(cam)
    undistorted = pixel_to_undistorted([pixel], c, pp, size, (pm.k1, pm.k2, pm.k3))
    # Photo frame (x right, y up) relative to the principal point: the camera frame's ray (x, y, -c).
    x, y = (interior.pixel_to_photo(undistorted, size) - interior.pixel_to_photo(np.array([pp]), size))[0]
    direction = np.asarray(cam_to_world) @ np.array([x, y, -c])
    return Vector(station), Vector(direction)


def is_derived(empty, cam):
    return empty is not None and empty.get(DERIVED) == cam


def project_picks(context, cam):
    """Control points for the pairs of `cam` without one, cast through the solved camera.

    Returns (placed names, missed pair names); raises ResectionError, changing nothing, when the
    camera was never solved, no pair lacks a control point, or no ray hits the model."""
    pm = cam.photo_match
    if not pm.has_result or state.image_size(pm.image) is None:
        raise ResectionError(
            rpt_("'{}' has not been solved yet: solve it from a few control points first").format(cam.name)
        )
    open_pairs = [p for p in pm.points if p.control_point is None]
    if not open_pairs:
        raise ResectionError(
            rpt_("every image point of '{}' has a control point: there is no pick to project").format(
                cam.name
            )
        )
    hits, missed = [], []
    for pair in open_pairs:
        hit = cast(context, *camera_ray(cam, tuple(pair.image)))
        (hits.append((pair, hit)) if hit else missed.append(pair.name))
    if not hits:
        raise ResectionError(
            rpt_("no ray through the picks of '{}' hits a surface: {}").format(
                cam.name, ", ".join(missed[:6])
            )
        )
    placed = []
    for pair, (location, obj, _index, matrix) in hits:
        empty = place(context, unique_name(context.scene, pair.name), location, obj, matrix)
        empty[DERIVED] = cam
        pair.control_point = empty
        # Out of this photo's solve: cast through its camera, the point reprojects onto its pick
        # whatever the pose, so it would only hold the camera where it is and shrink its standard
        # errors. It is control for other photos of the model ("Use" puts it in anyway).
        pair.enabled = False
        placed.append(empty.name)
    return placed, missed


def reproject_derived(context, cam):
    """Cast the derived control points of `cam` again through the camera as it is now (after a solve).

    A point whose ray now misses the model stays where it was; returns a note naming them, or None."""
    derived = [p for p in cam.photo_match.points if is_derived(p.control_point, cam)]
    if derived:
        context.view_layer.update()  # the camera's matrix_world as the solve has just placed it
    missed = []
    for pair in derived:
        empty = pair.control_point
        hit = cast(context, *camera_ray(cam, tuple(pair.image)))
        if hit is None:
            missed.append(empty.name)
            continue
        location, obj, _index, matrix = hit
        empty.parent = None
        empty.matrix_parent_inverse.identity()
        empty.matrix_world = Matrix.Translation(location)
        o = georef.origin(context.scene)
        empty[georef.EXACT] = [location[k] + o[k] for k in range(3)]
        attach(empty, obj, matrix)
    if not missed:
        return None
    return rpt_(
        "{n} derived control point(s) no longer hit the model and were left in place: {names}"
    ).format(n=len(missed), names=", ".join(missed[:6]))
