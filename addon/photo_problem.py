# SPDX-License-Identifier: GPL-3.0-or-later
"""From a photo-match camera to the core's input and back: the one place Blender meets the core.

`problem_input` reads the pairs (control points through matrix_world, so parented Empties work),
the photo's size and the camera's interior orientation into the core's JSON contract ("px" units),
with the lines drawn on the photo and the camera priors (`lines_input`, `priors_input`: the
contract's "lines" and "priors", issue 11). `apply_result` writes a solution to the camera:
matrix_world, lens and shift, so that Blender's own projection of every control point lands on its
picked pixel, and each line's residuals to the line.
"""

import json
import math

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Matrix

from ..core import ResectionError
from ..core.geometry.rotation import opk_from_world_to_image
from . import camera_model, focal_policy, georef, photo_size, placement, state


def camera_principal_distance(cam_obj, size):
    """The principal distance in pixels of the camera's lens and sensor on a photo of `size`."""
    cam = cam_obj.data
    return camera_model.principal_distance_px(
        cam.lens, cam.sensor_fit, cam.sensor_width, cam.sensor_height, *size
    )


def camera_interior(cam_obj, size):
    """The interior orientation of the camera as it is now: (principal distance, (u0, v0)) in pixels,
    from its lens and sensor, and from its shift (where Blender puts the principal point)."""
    cam = cam_obj.data
    pp = camera_model.principal_point_px(cam.shift_x, cam.shift_y, cam.sensor_fit, *size)
    return camera_principal_distance(cam_obj, size), pp


def camera_pose(cam_obj):
    """(station, cam_to_world) of the camera as it is now, in the scene's (local) coordinates.

    The axes are matrix_world's columns scaled to unit length: Blender's camera view ignores the
    object's scale too (a mirrored camera keeps its mirror)."""
    mw = cam_obj.matrix_world
    return tuple(mw.translation), [tuple(row) for row in mw.to_3x3().normalized()]


def principal_point(cam_obj, size):
    pm = cam_obj.photo_match
    if pm.use_image_centre:
        return size[0] / 2.0, size[1] / 2.0
    return float(pm.principal_point[0]), float(pm.principal_point[1])


def photo_size_px(cam_obj):
    """(width, height) in pixels of the photo of a photo match; ResectionError when it has no photo
    or the photo has no pixels (its file missing or moved)."""
    image = cam_obj.photo_match.image
    if image is None:
        raise ResectionError(
            rpt_("photo match '{}' has no photo: choose one in its panel").format(cam_obj.name)
        )
    return photo_size.pixel_size(image)


def problem_input(cam_obj, scene, detect_outliers=True, update=True, ties=False, drag=None):
    """The core input dict for a photo-match camera; raises ResectionError naming what is wrong.

    detect_outliers=False skips the search for wrong pairs (for live solving while dragging);
    update=False reads matrix_world as it is (a panel's draw must not update the scene).
    Pairs with a tie point (position unknown) are left out of a single photo's input; ties=True
    keeps them, one entry per pair in the order of the pairs (block.py reads them by position).
    `drag`: a DragPoints of the drag in progress (live.DragSolver), whose control points' positions
    were read at its first step (the same entries as pair_points gives).
    """
    if not state.is_photo_match(cam_obj):
        raise ResectionError("select a photo-match camera first (Photo Match > New Photo Match)")
    pm = cam_obj.photo_match
    size = photo_size_px(cam_obj)
    if cam_obj.data.type != "PERSP":
        # A photo is a central projection: refused rather than switched, so the user's camera type
        # (and an orthographic scale or panorama set up on purpose) is never changed behind their back.
        kind = cam_obj.data.bl_rna.properties["type"].enum_items[cam_obj.data.type].name
        raise ResectionError(
            rpt_(
                "the camera '{camera}' is {kind}, but a photo is a perspective view: set its Type to "
                "Perspective (Camera properties > Lens), then solve"
            ).format(camera=cam_obj.name, kind=kind)
        )
    # matrix_world of objects created or moved by a script is only current after an update.
    if update:
        bpy.context.view_layer.update()
    cached = drag is not None and not ties
    points = drag.points(cam_obj, scene) if cached else pair_points(cam_obj, scene, ties)
    data = {
        "image_units": "px",
        "image_size": list(size),
        "focal_length": camera_principal_distance(cam_obj, size),
        "principal_point": list(principal_point(cam_obj, size)),
        "points": points,
        "solve": {
            "focal_length": focal_policy.solve_focal(cam_obj),
            "principal_point": bool(pm.solve_principal_point),
            "distortion": [k for k in ("k1", "k2", "k3") if getattr(pm, "solve_" + k)],
        },
        "distortion": {"k1": pm.k1, "k2": pm.k2, "k3": pm.k3},
        "remove_outliers": bool(pm.remove_outliers),
        "detect_outliers": bool(detect_outliers),
    }
    # Only photos with lines or priors carry the keys: the input of a point-only photo is unchanged.
    lines = lines_input(cam_obj)
    if lines:
        data["lines"] = lines
        if pm.signed_directions:
            data["signed_directions"] = True
    priors = priors_input(cam_obj, scene, size)
    if priors:
        data["priors"] = priors
        if "focal_length" in priors:
            data["solve"]["focal_length"] = True  # the prior weighs it (sigma 0: held at the value)
        if "principal_point" in priors:
            data["solve"]["principal_point"] = True
    return data


def _control_point(pair, in_scene):
    """The pair's control point; ResectionError when it has none or it is not in the scene."""
    cp = pair.control_point
    if cp is None:
        raise ResectionError(rpt_("pair '{}' has no control point: pair it or remove it").format(pair.name))
    if cp.name not in in_scene:
        if cp.users_collection:  # e.g. shown only through a collection instance, at the instance's place
            raise ResectionError(
                rpt_(
                    "the control point '{}' of pair '{}' is not in the scene: its collection '{}' is "
                    "not linked to it (a collection instance shows it moved by the instance): link "
                    "that collection to the scene, then solve"
                ).format(cp.name, pair.name, cp.users_collection[0].name)
            )
        raise ResectionError(
            rpt_("the control point '{}' of pair '{}' is not in the scene (deleted?)").format(
                cp.name, pair.name
            )
        )
    return cp


def _control_world(cp, scene, scene_origin, evaluated):
    """[x, y, z] of a control point (georef.world); ResectionError when Blender does not update it."""
    shown = cp.visible_get()  # once: a call costs about a microsecond, and a drag step reads 200
    stale = "" if shown else georef.unevaluated_note(cp, evaluated)
    if stale:
        raise ResectionError(stale)
    return list(georef.world(cp, scene, scene_origin, evaluated, shown))


def _entry(name, world, image, weight, enabled, check):
    return {
        "name": name,
        "world": world,
        "image": [float(image[0]), float(image[1])],
        "weight": float(weight),
        "enabled": enabled,
        "check": bool(check),
    }


def pair_points(cam_obj, scene, ties=False):
    """The contract's "points" of a photo match (problem_input's); raises ResectionError."""
    points = []
    # One set of names: scene.objects.get searches the whole scene at every call.
    in_scene = set(scene.objects.keys())
    scene_origin = georef.origin(scene)
    evaluated = georef.evaluated_objects()  # hidden control points: see georef.world_matrix
    for pair in cam_obj.photo_match.points:
        cp = _control_point(pair, in_scene)
        if not ties and state.is_tie_point(cp):
            continue  # its world position is unknown: only a block (block.py) can use it
        world = _control_world(cp, scene, scene_origin, evaluated)
        enabled = bool(pair.enabled) and not pair.held_out
        points.append(_entry(pair.name, world, pair.image, pair.weight, enabled, pair.is_check))
    return points


def _pair_arrays(pairs, n):
    """(image (n, 2), weight, enabled, held_out, is_check) of every pair, one foreach_get each."""
    image, weight = np.empty(2 * n), np.empty(n)
    pairs.foreach_get("image", image)
    pairs.foreach_get("weight", weight)
    flags = []
    for prop in ("enabled", "held_out", "is_check"):
        values = np.empty(n, dtype=bool)
        pairs.foreach_get(prop, values)
        flags.append(values.tolist())
    return (image.reshape(n, 2).tolist(), weight.tolist(), *flags)


class DragPoints:
    """pair_points during one drag (live.DragSolver), for one photo match: a drag moves picked pixels
    (or lines) and the camera, nothing else, so each control point's position, visibility and tie
    state are read at the first step and reused. The pixels, weights and switches are read at every
    step (one foreach_get each). A control point whose position can follow the moved camera or the
    frame (georef.may_follow) is read again at every step, and everything once the pairs change.
    Holds no Blender data (a Python reference to it may not outlive an event)."""

    def __init__(self):
        self._names = None  # the pairs' names when scanned
        self._ties = []  # per pair: its control point is a tie point
        self._worlds = None  # (pair index, [x, y, z] or None: read at every step) per solved pair

    def _scan(self, pairs):
        n = len(pairs)
        if self._names is None or len(self._names) != n:
            self._names = [p.name for p in pairs]
            self._ties = [state.is_tie_point(p.control_point) for p in pairs]
            self._worlds = None

    def usable(self, cam_obj, include=""):
        """live.usable_pairs from the scanned tie states."""
        pairs = cam_obj.photo_match.points
        self._scan(pairs)
        _, _, enabled, held_out, _ = _pair_arrays(pairs, len(pairs))
        return sum(
            1
            for name, e, h, tie in zip(self._names, enabled, held_out, self._ties)
            if e and (not h or name == include) and not tie
        )

    def points(self, cam_obj, scene):
        """pair_points(cam_obj, scene): the same entries."""
        pairs = cam_obj.photo_match.points
        self._scan(pairs)
        scene_origin, evaluated = georef.origin(scene), georef.evaluated_objects()
        if self._worlds is None:
            in_scene, worlds = set(scene.objects.keys()), []
            for i, pair in enumerate(pairs):
                cp = _control_point(pair, in_scene)
                if not self._ties[i]:
                    world = _control_world(cp, scene, scene_origin, evaluated)
                    worlds.append((i, None if georef.may_follow(cp, cam_obj) else world))
            self._worlds = worlds
        image, weight, enabled, held_out, check = _pair_arrays(pairs, len(pairs))
        points = []
        for i, world in self._worlds:
            if world is None:
                world = _control_world(pairs[i].control_point, scene, scene_origin, evaluated)
            on = enabled[i] and not held_out[i]
            points.append(_entry(self._names[i], list(world), image[i], weight[i], on, check[i]))
        return points


def _point_name(cam_obj, empty, line, what):
    """The pair name of a control point a line refers to: the core knows points by their pairs."""
    if empty is None:
        raise ResectionError(
            rpt_("line '{line}' has no {what}: choose a control point or an axis").format(
                line=line.name, what=what
            )
        )
    pair = next((p for p in cam_obj.photo_match.points if p.control_point == empty), None)
    if pair is None:
        raise ResectionError(
            rpt_(
                "line '{line}': the control point '{point}' is not paired in this photo: pick it first"
            ).format(line=line.name, point=empty.name)
        )
    return pair.name


def lines_input(cam_obj):
    """The contract's "lines" of a photo match: endpoints in px, direction (axis or two points)."""
    out = []
    for line in cam_obj.photo_match.lines:
        entry = {
            "name": line.name,
            "endpoints": [[float(v) for v in line.endpoint_a], [float(v) for v in line.endpoint_b]],
            "sigma": float(line.sigma),
            "enabled": bool(line.enabled),
        }
        if line.use_through:
            entry["through"] = [
                _point_name(cam_obj, line.through_a, line, rpt_("first point to run through")),
                _point_name(cam_obj, line.through_b, line, rpt_("second point to run through")),
            ]
        elif line.direction == "POINTS":
            entry["direction"] = [
                _point_name(cam_obj, line.direction_from, line, rpt_("point its direction starts at")),
                _point_name(cam_obj, line.direction_to, line, rpt_("point its direction points to")),
            ]
        else:
            entry["direction"] = line.direction
        out.append(entry)
    return out


def focal_mm_to_px(cam_obj, size, mm):
    """A focal length in mm as pixels of this photo, with the camera's sensor (camera_model.py)."""
    cam = cam_obj.data
    return camera_model.principal_distance_px(mm, cam.sensor_fit, cam.sensor_width, cam.sensor_height, *size)


def priors_input(cam_obj, scene, size):
    """The contract's "priors" of a photo match: only those switched on (world units as the points')."""
    pm = cam_obj.photo_match
    pr, ref = pm.priors, pm.reference
    out = {}
    if pr.use_focal:
        out["focal_length"] = {
            "value": focal_mm_to_px(cam_obj, size, pr.focal_mm),
            "sigma": focal_mm_to_px(cam_obj, size, pr.focal_sigma_mm),
        }
    if pr.use_centre:
        out["principal_point"] = {"value": [size[0] / 2.0, size[1] / 2.0], "sigma": float(pr.centre_sigma_px)}
    if pr.use_roll:
        out["roll"] = {"value": float(pr.roll_deg), "sigma": float(pr.roll_sigma_deg)}
    if pr.use_height:
        # The plane is given in the scene's coordinates; the core works in the original ones.
        out["height"] = {
            "value": float(pr.height),
            "sigma": float(pr.height_sigma),
            "plane": float(pr.height_plane) + georef.origin(scene)[2],
        }
    if ref.use_origin:
        out["origin"] = {"image": [float(v) for v in ref.origin]}
    if ref.use_distance:
        out["reference"] = {
            "axis": ref.axis,
            "image": [[float(v) for v in ref.point_a], [float(v) for v in ref.point_b]],
            "length": float(ref.length),
            "sigma": float(ref.sigma),
        }
        if ref.use_anchor:
            out["reference"]["anchor"] = [float(v) for v in ref.anchor]
    return out


def camera_matrix(result, scene=None):
    """matrix_world of the solved camera: rotation columns are its axes, translation the station
    (moved to the scene's local origin, see georef.py)."""
    r = result["rotation"]
    t = georef.to_local(scene, result["position"]) if scene is not None else result["position"]
    return Matrix(
        (
            (r[0][0], r[0][1], r[0][2], t[0]),
            (r[1][0], r[1][1], r[1][2], t[1]),
            (r[2][0], r[2][1], r[2][2], t[2]),
            (0.0, 0.0, 0.0, 1.0),
        )
    )


def initial_from_pose(cam_obj, scene):
    """The camera's current pose as the core's initial approximation (README: `initial`).

    matrix_world's rotation is the camera-to-world matrix of the result (camera_matrix above), so
    omega, phi, kappa are those of its transpose, the world-to-image matrix M = R3 R2 R1
    (core/geometry/rotation.py); the position goes back to the original system (georef.py)."""
    rotation = cam_obj.matrix_world.to_quaternion().to_matrix()  # without the object's scale
    world_to_image = [[rotation[j][i] for j in range(3)] for i in range(3)]
    omega, phi, kappa = opk_from_world_to_image(world_to_image)
    o = georef.origin(scene)
    t = cam_obj.matrix_world.translation
    return {
        "position": [t.x + o[0], t.y + o[1], t.z + o[2]],
        "omega_phi_kappa": [math.degrees(omega), math.degrees(phi), math.degrees(kappa)],
    }


def lens_settings(cam_obj, result):
    """(lens, sensor_width, sensor_height, note) of the solved principal distance within Blender's
    limits (camera_model.fit_lens); raises ResectionError if no Blender camera can show it."""
    size = result["image_size"] if "image_size" in result else state.image_size(cam_obj.photo_match.image)
    cam = cam_obj.data
    minimum = bpy.types.Camera.bl_rna.properties["lens"].hard_min
    try:
        return camera_model.fit_lens(
            result["focal_length"],
            cam.sensor_fit,
            cam.sensor_width,
            cam.sensor_height,
            *size,
            minimum=minimum,
        )
    except ValueError as exc:
        raise ResectionError(str(exc)) from None


def shift_note(cam_obj, result):
    """Before apply_result: a note when the camera's lens shift (set in its Camera properties, say)
    put the principal point elsewhere than the solve used, which apply_result then replaces; or None.
    The photo match's principal point is the one solved with (Camera Model panel)."""
    if "principal_point" in result.get("solved", []):
        return None
    size = result["image_size"] if "image_size" in result else state.image_size(cam_obj.photo_match.image)
    _, shifted = camera_interior(cam_obj, size)
    last = last_result(cam_obj)
    # The shift the add-on wrote itself: the last solve's, else none (a new photo match's).
    own = (last or {}).get("principal_point") or (size[0] / 2.0, size[1] / 2.0)
    u0, v0 = result["principal_point"]
    if min(math.dist(shifted, own), math.dist(shifted, (u0, v0))) <= 0.5:  # pixels
        return None
    cam = cam_obj.data
    return rpt_(
        "The lens shift of '{camera}' ({shift_x:.3f}, {shift_y:.3f}) was not used: the solve takes the "
        "principal point of the photo match ({u0:.1f}, {v0:.1f} px) and the shift now follows it. For "
        "a photo off its centre, set the principal point in the Camera Model panel (or solve it)"
    ).format(camera=cam_obj.name, shift_x=cam.shift_x, shift_y=cam.shift_y, u0=u0, v0=v0)


def apply_result(cam_obj, result):
    """Place the camera and store the result on its photo match (pairs get their residuals).

    The pose goes through placement.write_pose (parents); solving.py checks first that it can.
    Returns a note when the lens had to be fitted into Blender's limits, else None."""
    pm = cam_obj.photo_match
    size = result["image_size"] if "image_size" in result else state.image_size(pm.image)
    cam = cam_obj.data
    lens, sensor_width, sensor_height, note = lens_settings(cam_obj, result)
    placement.write_pose(cam_obj, camera_matrix(result, bpy.context.scene))
    cam.sensor_width, cam.sensor_height = sensor_width, sensor_height
    cam.lens = lens
    u0, v0 = result["principal_point"]
    cam.shift_x, cam.shift_y = camera_model.shift_from_principal_point(u0, v0, cam.sensor_fit, *size)
    if "principal_point" in result.get("solved", []):
        pm.use_image_centre = False
        pm.principal_point = (u0, v0)
    pm.k1, pm.k2, pm.k3 = (result["distortion"][k] for k in ("k1", "k2", "k3"))
    by_name = {r["name"]: r for r in result["residuals"]}
    for pair in pm.points:
        res = by_name.get(pair.name)
        pair.has_residual = bool(res and res["image"] is not None)
        if pair.has_residual:
            pair.residual = res["image"]
        pair.flag = (res.get("flag") or "") if res else ""
    lines = {r["name"]: r for r in result.get("lines", [])}
    for line in pm.lines:
        res = lines.get(line.name)
        line.has_residual = bool(res and res.get("residuals") is not None)
        if line.has_residual:
            line.residual = res["residuals"]
            line.rms = float(res.get("rms") or 0.0)
        line.flag = (res.get("flag") or "") if res else ""
    pm.result_json = json.dumps(result)
    pm.has_result = True
    pm.error = ""
    return note


def last_result(cam_obj):
    """The stored result dict of a photo match, or None (also for text that is not one, e.g. edited
    by hand: the panel must still draw, and Solve stores a new one)."""
    pm = cam_obj.photo_match
    if not pm.has_result or not pm.result_json:
        return None
    try:
        result = json.loads(pm.result_json)
    except ValueError:
        return None
    return result if isinstance(result, dict) else None
