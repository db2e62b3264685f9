# SPDX-License-Identifier: GPL-3.0-or-later
"""Putting a solved camera exactly where it was solved, and keeping it there.

Blender shows an object at its evaluated matrix_world, which is more than the matrix a script sets:

- a **parent** multiplies the object's own transform (location, rotation, scale) by the parent's
  matrix_world and the parent inverse. A parent scaled unevenly and rotated relative to the camera
  turns the wanted local matrix into one with shear, which an object's transform cannot hold: Blender
  would decompose it and show the camera turned. That case is refused, every other one is exact;
- **constraints** (Track To, Child Of, ...) and **drivers** recompute the transform on every update:
  refused, since the camera would not stay where it was solved;
- **keyframes**: the next frame change re-evaluates the action. An animated camera gets its solved
  pose (and lens, shift) keyframed on the current frame, on the channels that are animated; F-curve
  modifiers and NLA strips, which a keyframe cannot override, are refused;
- **scale**: the camera view ignores the object's scale, but the camera's Scale and its children
  do not: the solved pose is written at the camera's present world scale (kept_scale);
- **shared camera data**: lens and shift live in the camera data, which several objects can use.
  A photo match never writes into data another object uses: it gets its own copy first.

`check(cam)` raises before anything is written; `write_pose(cam, matrix)` and `keyframe(cam)` do
the writing (solving.py calls them in that order, after the solve succeeded).
"""

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Matrix

from ..core import ResectionError
from . import georef, state

# The object channels that make its transform, and the camera-data channels a solve writes.
POSE_PATHS = ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")
DELTA_PATHS = ("delta_location", "delta_rotation_euler", "delta_rotation_quaternion", "delta_scale")
LENS_PATHS = ("lens", "shift_x", "shift_y", "sensor_width", "sensor_height")
# Off-diagonal terms of the local matrix's A^T A (columns normalised) above this are shear.
SHEAR_TOLERANCE = 1e-6


def _fcurves(id_data):
    """(F-curves of the active action for this ID, drivers) of an ID; empty lists without animation."""
    ad = id_data.animation_data
    if ad is None:
        return [], []
    fcurves = []
    action = ad.action
    if action is not None:
        try:  # Blender 4.4+: layered actions, the channels of the ID's slot
            from bpy_extras import anim_utils

            bag = anim_utils.action_get_channelbag_for_slot(action, ad.action_slot)
            fcurves = list(bag.fcurves) if bag is not None else []
        except (ImportError, AttributeError):
            fcurves = list(action.fcurves)
    return fcurves, list(ad.drivers)


def _nla_strips(id_data):
    ad = id_data.animation_data
    if ad is None:
        return []
    return [s for t in ad.nla_tracks if not t.mute for s in t.strips if not s.mute]


def rotation_path(cam):
    mode = cam.rotation_mode
    return {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(
        mode, "rotation_euler"
    )


def _animated(id_data, paths):
    """The data paths among `paths` that the active action animates."""
    fcurves, _ = _fcurves(id_data)
    return sorted({fc.data_path for fc in fcurves if fc.data_path in paths})


def _constraints(obj):
    """The object's constraints that move it (not muted, some influence), named for a message, or ""."""
    active = [c for c in obj.constraints if not c.mute and c.influence > 0.0]
    return ", ".join(f"'{c.name}' ({c.type.replace('_', ' ').title()})" for c in active)


def _overriding(id_data, paths):
    """(driven, modified): the data paths among `paths` with a driver, and those whose F-curve has a
    modifier, that a keyframe cannot override (muted ones left aside)."""
    fcurves, drivers = _fcurves(id_data)
    driven = sorted({d.data_path for d in drivers if d.data_path in paths and not d.mute})
    modified = sorted(
        {
            fc.data_path
            for fc in fcurves
            if fc.data_path in paths and not fc.mute and any(not m.mute for m in fc.modifiers)
        }
    )
    return driven, modified


def check(cam):
    """Raise ResectionError if a solved pose written to `cam` would not be what Blender shows.

    Called before solving, so nothing is changed when it raises."""
    linked = state.linked_note(cam)
    if linked:
        raise ResectionError(linked)
    names = _constraints(cam)
    if names:
        raise ResectionError(
            rpt_(
                "the camera '{}' has constraints ({names}) that would move it away from the "
                "solved pose: delete or mute them in its Object Constraint Properties, then solve"
            ).format(cam.name, names=names)
        )
    for id_data, paths, what in (
        (cam, POSE_PATHS + DELTA_PATHS, "transform"),
        (cam.data, LENS_PATHS, "lens"),
    ):
        driven, modified = _overriding(id_data, paths)
        if driven:
            raise ResectionError(
                rpt_(
                    "the camera '{camera}' has drivers on its {what} ({paths}) that would "
                    "override the solve: remove them (right-click > Delete Drivers), then solve"
                ).format(camera=cam.name, what=what, paths=", ".join(driven))
            )
        if modified:
            raise ResectionError(
                rpt_(
                    "the camera '{}' has F-curve modifiers on {} that a keyframe "
                    "cannot override: remove or mute them in the Graph Editor, then solve"
                ).format(cam.name, ", ".join(modified))
            )
        if _nla_strips(id_data):
            raise ResectionError(
                rpt_(
                    "the camera '{}' is animated by NLA strips, which the solved pose cannot be "
                    "keyframed over: remove the strips (or solve a copy of the camera without them)"
                ).format(cam.name)
            )


def parent_matrix(cam):
    """The matrix (float64) that Blender multiplies the camera's own transform by.

    Of a shown camera: its matrix_world with its own transform divided out, which holds whatever the
    parent does (an object and the parent inverse, a bone, vertices, a curve's path: a camera on a
    rail with Path Animation), constraints being refused by check(). A hidden camera's matrix_world
    can be stale: an object parent is then composed (georef.world_matrix)."""
    if cam.parent is None:
        return np.eye(4)
    basis = np.array(cam.matrix_basis, dtype=np.float64)
    singular = abs(np.linalg.det(basis[:3, :3])) < 1e-12
    if cam.parent_type == "OBJECT" and (singular or cam not in georef.evaluated_objects()):
        return np.array(georef.world_matrix(cam.parent), dtype=np.float64) @ np.array(
            cam.matrix_parent_inverse, dtype=np.float64
        )
    if singular:
        raise ResectionError(
            rpt_("the camera '{}' has a zero scale: set its scale to 1, then solve").format(cam.name)
        )
    return np.array(cam.matrix_world, dtype=np.float64) @ np.linalg.inv(basis)


def _sheared(local):
    a = local[:3, :3]
    norms = np.linalg.norm(a, axis=0)
    gram = (a / norms).T @ (a / norms)
    return np.max(np.abs(gram - np.eye(3))) > SHEAR_TOLERANCE


def kept_scale(cam, world):
    """`world` (the solved rotation and station) scaled as the camera is now in the world: Blender's
    camera view ignores an object's scale, but the camera's Scale and its children do not, so a
    solve leaves them as they were. A zero scale gives `world` itself."""
    world = np.array(world, dtype=np.float64)
    norms = np.linalg.norm(np.array(cam.matrix_world, dtype=np.float64)[:3, :3], axis=0)
    if not np.all(np.isfinite(norms)) or np.min(norms) < 1e-12:
        return world
    world[:3, :3] = world[:3, :3] * norms
    return world


def placed_matrix(cam, world):
    """(matrix_world to write, the camera's own transform giving it) for the solved pose `world`
    (a 4x4 camera-to-world), through the camera's parent, the camera's scale kept (kept_scale).

    Raises ResectionError if the parent makes that pose unrepresentable (singular, or shear)."""
    parent = parent_matrix(cam)
    if not np.all(np.isfinite(parent)) or abs(np.linalg.det(parent[:3, :3])) < 1e-12:
        raise ResectionError(
            rpt_("the camera's parent '{}' has a zero scale: the camera cannot be placed under it").format(
                cam.parent.name
            )
        )
    for target in (kept_scale(cam, world), np.array(world, dtype=np.float64)):
        # The second, at unit scale, for a scale that only a parent scaled unevenly can show.
        local = np.linalg.solve(parent, target)
        if not _sheared(local):
            return target, local
    scale = tuple(round(s, 3) for s in cam.parent.matrix_world.to_scale())
    raise ResectionError(
        rpt_(
            "the camera's parent '{}' is scaled unevenly {scale} and rotated relative to "
            "the solved camera, so Blender cannot show the camera at the solved pose under it (it would "
            "be sheared): clear the parent keeping the transform (Alt+P), or apply the parent's scale "
            "(Ctrl+A), then solve"
        ).format(cam.parent.name, scale=scale)
    )


def local_matrix(cam, world):
    """The camera's own transform that puts it at the solved pose `world` (placed_matrix)."""
    return placed_matrix(cam, world)[1]


def single_user_data(cam):
    """Give `cam` its own camera data if another object uses it; returns a message or None."""
    data = cam.data
    others = [o.name for o in bpy.data.objects if o.data == data and o != cam]
    if not others:
        return None
    cam.data = data.copy()
    return rpt_(
        "The camera data '{data}' was shared with {others}: "
        "'{camera}' now has its own copy '{copy}', so the solve changes no other camera"
    ).format(
        data=data.name, others=", ".join(repr(n) for n in others[:4]), camera=cam.name, copy=cam.data.name
    )


def write_pose(cam, world):
    """Set the camera's transform so that Blender shows it at `world`, through its parent.

    matrix_world is set (it updates at once, unlike matrix_basis), then the own transform from
    placed_matrix (called first, so an unrepresentable pose raises before anything changes): the
    matrix_world setter divides out only the parent's matrix_world, stale for a hidden parent and
    without a curve's path. The camera's scale is kept."""
    target, local = placed_matrix(cam, world)
    cam.matrix_world = Matrix(target.tolist())
    if cam.parent is not None:
        cam.matrix_basis = Matrix(local.tolist())  # matrix_world stays as just set


def keyframe(cam, frame):
    """Keyframe the animated pose and lens channels at `frame`; returns a message or None."""
    keyed = []
    pose = _animated(cam, ("location", rotation_path(cam), "scale"))
    for path in pose:
        cam.keyframe_insert(path, frame=frame)
    lens = _animated(cam.data, LENS_PATHS)
    for path in lens:
        cam.data.keyframe_insert(path, frame=frame)
    keyed = pose + lens
    if not keyed:
        return None
    return rpt_(
        "'{camera}' is animated: the solved {paths} are keyframed at frame {frame}, "
        "so a frame change keeps the solve there"
    ).format(camera=cam.name, paths=", ".join(keyed), frame=frame)


# Points (tie points' Empties) that Solve Block or Measure Tie Points moves: the same rules as for a
# camera, on the location alone.
POINT_PATHS = ("location", "delta_location")


def check_point(empty):
    """Raise ResectionError if an adjusted position written to a tie point's `empty` would not be
    where Blender shows it (constraints, drivers, F-curve modifiers or NLA strips on its location,
    a parent scaled to zero). Called before anything is written."""
    names = _constraints(empty)
    if names:
        raise ResectionError(
            rpt_(
                "the tie point '{point}' has constraints ({names}) that would move it away from its "
                "adjusted position: delete or mute them in its Object Constraint Properties, then solve"
            ).format(point=empty.name, names=names)
        )
    driven, modified = _overriding(empty, POINT_PATHS)
    if driven or modified or _nla_strips(empty):
        raise ResectionError(
            rpt_(
                "the tie point '{point}' has drivers, F-curve modifiers or NLA strips on its location that "
                "a solve cannot override: remove them, then solve"
            ).format(point=empty.name)
        )
    if empty.parent is not None:
        parent = np.array(georef.world_matrix(empty.parent), dtype=np.float64)
        if not np.all(np.isfinite(parent)) or abs(np.linalg.det(parent[:3, :3])) < 1e-12:
            raise ResectionError(
                rpt_(
                    "the tie point '{point}''s parent '{parent}' has a zero scale: the point cannot be "
                    "placed under it (clear the parent keeping the transform, Alt+P)"
                ).format(point=empty.name, parent=empty.parent.name)
            )


def keyframe_point(empty, frame):
    """Keyframe a tie point's animated location channels at `frame`; returns their names."""
    keyed = _animated(empty, ("location",))
    for path in keyed:
        empty.keyframe_insert(path, frame=frame)
    return keyed
