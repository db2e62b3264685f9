# SPDX-License-Identifier: GPL-3.0-or-later
"""What a solved photo-match camera sees, as arrays: its view, the rays through its photo's pixels,
and a depth map of the scene from its station (for the photo on the model, project_photo.py and
bake_texture.py).

The view is read once from the camera as it is now (photo_problem.py: pose, principal distance and
point; the photo match's k1, k2, k3), the same numbers the overlay projects with. The depth map
holds, for each of its pixels, the distance from the station to the first surface the ray through
that photo position meets (ray casts on one BVH tree of the evaluated scene, so modifiers and
instances count); 0 where that surface turns its back to the camera (nothing of the photo lands
there), BEYOND where the ray meets nothing.
"""

from collections import namedtuple

import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Vector
from mathutils.bvhtree import BVHTree

from ..core import ResectionError
from ..core.geometry import interior
from ..core.geometry.image_projection import pixel_to_undistorted, world_to_pixel
from . import photo_problem, photo_size, state

View = namedtuple("View", "station cam_to_world principal_distance principal_point size k")
BEYOND = 1.0e9  # depth of a ray that meets nothing
# A point is seen when its distance is within this of the depth map's: a relative part (float
# precision of far scenes), an absolute part (metres) and the slope term of occlusion_tolerance.
DEPTH_RELATIVE = 2.0e-3
DEPTH_ABSOLUTE = 5.0e-3
MAX_SLOPE = 20.0  # tan of the steepest incidence given a slope allowance (87 deg)
OBJECT_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}


def solved_view(cam):
    """The View of a solved photo-match camera; ResectionError when it cannot project its photo."""
    if not state.is_photo_match(cam):
        raise ResectionError(rpt_("'{}' is not a photo-match camera").format(getattr(cam, "name", cam)))
    pm = cam.photo_match
    if not pm.has_result:
        raise ResectionError(
            rpt_("'{}' has not been solved yet: solve it first, so its photo can be projected").format(
                cam.name
            )
        )
    if pm.image is None:
        raise ResectionError(rpt_("'{}' has no photo to project").format(cam.name))
    size = photo_size.pixel_size(pm.image)  # its file missing: said so
    photo_size.same_photo(cam, size)  # a photo of another shape than the solve's: refused
    c, pp = photo_problem.camera_interior(cam, size)
    station, cam_to_world = photo_problem.camera_pose(cam)
    return View(
        np.array(station, dtype=float),
        np.array(cam_to_world, dtype=float),
        float(c),
        (float(pp[0]), float(pp[1])),
        size,
        (float(pm.k1), float(pm.k2), float(pm.k3)),
    )


def to_pixel(view, points_world):
    """Photo pixels (N, 2) of world points through the view: the overlay's projection
    (core/geometry/image_projection.py), lens distortion included; NaN behind the camera."""
    return world_to_pixel(
        points_world,
        view.station,
        view.cam_to_world,
        view.principal_distance,
        view.principal_point,
        view.size,
        view.k,
    )


def pixel_rays(view, pixels):
    """Unit directions (N, 3), world frame, of the rays through photo pixels (N, 2), the lens
    distortion removed first (the many-pixel form of mesh_points.camera_ray)."""
    c, pp = view.principal_distance, view.principal_point
    undistorted = pixel_to_undistorted(pixels, c, pp, view.size, view.k)
    xy = interior.pixel_to_photo(undistorted, view.size) - interior.pixel_to_photo(np.array([pp]), view.size)
    # The camera frame's ray (x, y, -c), turned into the world frame.
    cam_dirs = np.column_stack([xy, np.full(len(xy), -c)])
    dirs = cam_dirs @ view.cam_to_world.T
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def scene_tree(context):
    """One BVH tree of every visible surface of the evaluated scene, in world coordinates."""
    depsgraph = context.evaluated_depsgraph_get()
    verts, polys = [], []
    for inst in depsgraph.object_instances:
        obj = inst.object
        if obj.type not in OBJECT_TYPES:
            continue
        mesh = obj.to_mesh()
        if mesh is None:
            continue
        try:
            mesh.calc_loop_triangles()
            co = np.empty(len(mesh.vertices) * 3)
            mesh.vertices.foreach_get("co", co)
            tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
            mesh.loop_triangles.foreach_get("vertices", tris)
            mw = np.array(inst.matrix_world, dtype=float)
            verts.append(co.reshape(-1, 3) @ mw[:3, :3].T + mw[:3, 3])
            # A mirroring matrix (a negative scale) reverses the winding, so the BVH's normals would
            # point inwards: the triangles are wound back, as Blender shades them.
            order = [0, 2, 1] if np.linalg.det(mw[:3, :3]) < 0.0 else [0, 1, 2]
            polys.append(tris.reshape(-1, 3)[:, order] + sum(len(v) for v in verts[:-1]))
        finally:
            obj.to_mesh_clear()
    if not polys:
        return None
    return BVHTree.FromPolygons(
        np.concatenate(verts).tolist(), np.concatenate(polys).tolist(), all_triangles=True
    )


def depth_map(view, tree, width, progress=None):
    """(height, width) distances from the station along the rays through a grid of the photo
    (pixel centres of a width-wide image of the photo's aspect): see the module docstring."""
    w_photo, h_photo = view.size
    height = max(1, round(width * h_photo / w_photo))
    ju, iv = np.meshgrid(
        (np.arange(width) + 0.5) * w_photo / width, (np.arange(height) + 0.5) * h_photo / height
    )
    dirs = pixel_rays(view, np.column_stack([ju.ravel(), iv.ravel()]))
    depth = np.full(len(dirs), BEYOND)
    if tree is None:
        return depth.reshape(height, width)
    origin = Vector(view.station)
    cast = tree.ray_cast
    rows = dirs.reshape(height, width, 3)
    for r in range(height):
        for col, d in enumerate(rows[r].tolist()):
            location, normal, _index, dist = cast(origin, Vector(d))
            if location is not None:
                # A surface seen from behind shows nothing of the photo (the front of the model does).
                depth[r * width + col] = dist if normal.dot(d) < 0.0 else 0.0
        if progress is not None and r % 16 == 0:
            progress(r / height)
    return depth.reshape(height, width)


def occlusion_tolerance(distance, cos_incidence, pixel_angle):
    """How much farther than the depth map a point may be and still count as seen: the depth of a
    neighbouring ray on the same oblique surface differs by distance * pixel angle * tan(incidence)."""
    cos = np.clip(cos_incidence, 1e-6, 1.0)
    slope = np.minimum(np.sqrt(1.0 - cos * cos) / cos, MAX_SLOPE)
    return distance * (DEPTH_RELATIVE + 1.5 * pixel_angle * slope) + DEPTH_ABSOLUTE
