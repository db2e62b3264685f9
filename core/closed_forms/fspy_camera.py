# SPDX-License-Identifier: GPL-3.0-or-later
"""The camera's position from an origin point and a reference distance, and fSpy projects solved.

Glossary and conventions: as in :mod:`core.closed_forms.vanishing` (pixels u right, v down, pixel
centre at 0.5; camera x right, y up, looking along -z; ``cam_to_world`` columns are the camera axes in
the world).

Position (fSpy's construction, from its published solver: facts, re-derived here). The world origin is
seen at the image point ``origin_px``, so it lies on that pixel's ray: in the camera frame it is
``depth * (x / f, y / f, -1)`` with (x, y) the pixel relative to the principal point (y up) and
``depth`` its distance in front of the camera along the optical axis; the station is then
``-cam_to_world @ (depth * ray)``. Everything else scales with ``depth``, so one known length fixes
it: ``depth = known / length_at_depth_1``. The known length can be

- fSpy's reference distance along an axis: an anchor point in the plane through the origin
  perpendicular to the axis, and two handles on the world line through the anchor along the axis
  (each handle's 3D point is the point of its ray nearest that line);
- the distance between two points in the plane through the origin perpendicular to an axis (say two
  points on the floor), a reference independent of the origin's axis line (fSpy issue 132);
- the camera's height above the plane through the origin perpendicular to the up axis.

Without a known length fSpy puts the origin 10 units in front of the camera (``depth = 10``).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ResectionError
from . import vanishing

FSPY_DEFAULT_DEPTH = 10.0


def station_from_origin(cam_to_world, focal_px, principal_point_px, origin_px, depth):
    """The camera station that puts the world origin at ``origin_px``, ``depth`` in front of the camera."""
    ray = vanishing.camera_ray(origin_px, focal_px, principal_point_px)
    return -np.asarray(cam_to_world, dtype=float) @ (depth * ray)


def _world_ray(cam_to_world, focal_px, principal_point_px, point_px):
    return np.asarray(cam_to_world, dtype=float) @ vanishing.camera_ray(
        point_px, focal_px, principal_point_px
    )


def _on_plane(station, ray, normal, what):
    """The point where the ray from the station meets the plane n.X = 0 (in front of the camera)."""
    denom = float(normal @ ray)
    if abs(denom) <= 1e-12 * np.linalg.norm(ray):
        raise ResectionError(f"{what} is on the horizon of its plane: its ray never meets the plane")
    t = -float(normal @ station) / denom
    if t <= 0:
        raise ResectionError(
            f"{what} is seen above the horizon of its plane (the plane through the origin): it cannot lie "
            "on that plane; move it or check the origin"
        )
    return station + t * ray


def _check_positive(value, what):
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ResectionError(f"{what} must be a positive number, got {value}")
    return v


def depth_from_axis_reference(
    cam_to_world, focal_px, principal_point_px, origin_px, axis, anchor_px, handles_px, distance
):
    """fSpy's reference distance: the depth that makes the two handles ``distance`` apart."""
    distance = _check_positive(distance, "the reference distance")
    n = vanishing.axis_vector(axis)
    c1 = station_from_origin(cam_to_world, focal_px, principal_point_px, origin_px, 1.0)
    anchor = _on_plane(
        c1, _world_ray(cam_to_world, focal_px, principal_point_px, anchor_px), n, "the reference anchor"
    )
    pts = []
    for k, h in enumerate(np.asarray(handles_px, dtype=float)):
        r = _world_ray(cam_to_world, focal_px, principal_point_px, h)
        # The point of the handle's ray nearest the line anchor + s n: least squares in (t, s).
        a = np.stack([r, -n], axis=1)
        if np.linalg.norm(np.cross(r, n)) <= 1e-12 * np.linalg.norm(r):
            raise ResectionError(f"reference handle {k + 1} is at the vanishing point of the {axis} axis")
        t, _ = np.linalg.lstsq(a, anchor - c1, rcond=None)[0]
        pts.append(c1 + t * r)
    length = float(np.linalg.norm(pts[1] - pts[0]))
    if not length > 0:
        raise ResectionError("the two reference handles coincide: drag them apart along the axis")
    return distance / length


def depth_from_plane_points(
    cam_to_world, focal_px, principal_point_px, origin_px, normal_axis, points_px, distance
):
    """The depth that puts two image points of the plane through the origin ``distance`` apart."""
    distance = _check_positive(distance, "the distance between the two points")
    n = vanishing.axis_vector(normal_axis)
    c1 = station_from_origin(cam_to_world, focal_px, principal_point_px, origin_px, 1.0)
    pts = [
        _on_plane(
            c1, _world_ray(cam_to_world, focal_px, principal_point_px, p), n, f"reference point {k + 1}"
        )
        for k, p in enumerate(np.asarray(points_px, dtype=float))
    ]
    length = float(np.linalg.norm(pts[1] - pts[0]))
    if not length > 0:
        raise ResectionError("the two reference points coincide: pick two distinct points")
    return distance / length


def depth_from_camera_height(cam_to_world, focal_px, principal_point_px, origin_px, up_axis, height):
    """The depth that puts the camera ``height`` above the plane through the origin normal to up_axis."""
    height = _check_positive(height, "the camera height")
    c1 = station_from_origin(cam_to_world, focal_px, principal_point_px, origin_px, 1.0)
    h1 = float(vanishing.axis_vector(up_axis) @ c1)
    if not h1 > 1e-12 * np.linalg.norm(c1):
        raise ResectionError(
            "the origin is seen above the horizon (or on it), so the camera would not be above the "
            "ground through the origin: put the origin on the ground, below the horizon"
        )
    return height / h1


@dataclass(frozen=True)
class FspyCamera:
    """The camera of an fSpy project, from its lines by :mod:`core.closed_forms.vanishing` and the
    construction above."""

    image_size: tuple[int, int]
    focal_px: float
    principal_point_px: np.ndarray
    cam_to_world: np.ndarray
    station: np.ndarray
    depth: float
    vanishing_points: tuple  # the fitted VanishingPoint of each set of lines, in fSpy's order
    warnings: tuple[str, ...] = field(default=())


def fspy_focal_px(project, size):
    """fSpy's 1-VP focal length: relative f = 2 F / (the sensor's longer side), in units of half the
    image's longer side (its 'image plane' frame)."""
    sw, sh = project.sensor.width_mm, project.sensor.height_mm
    rel = 2.0 * project.focal_length_mm / (sw if sw / sh > 1 else sh)
    w, h = size
    return rel * (0.5 * w if w / h > 1 else 0.5 * h)


def _infinite(direction, label):
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return vanishing.VanishingPoint(np.array([d[0], d[1], 0.0]), None, d, True, np.zeros(0), 0, 0.0, label)


def _finite_vp(point, label):
    h = np.array([point[0], point[1], 1.0])
    return vanishing.VanishingPoint(
        h / np.linalg.norm(h),
        np.asarray(point, float),
        np.array([1.0, 0.0]),
        False,
        np.zeros(0),
        0,
        0.0,
        label,
    )


def camera_from_fspy(project, sigma_px=0.0):
    """Solve an :class:`~core.formats.fspy_file.FspyProject` as fSpy does, with our closed forms.

    The vanishing points are least-squares fits (for fSpy's two segments: their intersection), the
    principal point follows the project's mode, the focal length comes from the two vanishing points
    (mode 2) or the lens and sensor (mode 1, with fSpy's second vanishing point on the horizon), and the
    position from the origin and the reference distance (depth 10 without one, as in fSpy).
    ``sigma_px`` (endpoint noise) decides when segments count as parallel; 0 follows fSpy.
    """
    size = project.image_size
    if size is None:
        project.to_pixels(np.zeros(2))  # raises the message about the unknown image size
    w, h = size
    warnings = list(project.warnings)
    names = {1: "first", 2: "second"}
    vps = [
        vanishing.fit_vanishing_point(
            project.to_pixels(lines.segments),
            sigma_px=sigma_px,
            label=f"the {names[i + 1]} vanishing point's lines ({lines.axis})",
        )
        for i, lines in enumerate(project.vanishing_points)
    ]
    axes = [lines.axis for lines in project.vanishing_points]
    if project.principal_point_mode == "manual":
        p = project.to_pixels(project.principal_point)
    elif project.principal_point_mode == "third-vanishing-point":
        third = project.third_vanishing_point
        vp3 = vanishing.fit_vanishing_point(
            project.to_pixels(third.segments),
            sigma_px=sigma_px,
            label=f"the third vanishing point's lines ({third.axis})",
        )
        p = vanishing.orthocentre(*(vanishing.finite_point(v, "the principal point") for v in (*vps, vp3)))
    else:
        p = np.array([0.5 * w, 0.5 * h])

    if project.calibration_mode == 2:
        cal = vanishing.calibrate_two(vps[0], axes[0], vps[1], axes[1], p, image_size=size)
    else:
        f = fspy_focal_px(project, size)
        sensor_aspect = project.sensor.width_mm / project.sensor.height_mm
        if abs(sensor_aspect - w / h) >= 0.01 and abs(sensor_aspect - h / w) >= 0.01:
            warnings.append("the photo's proportions differ from the sensor's: the focal length may be off")
        v1 = vanishing.finite_point(
            vps[0], "the rotation", "in fSpy's one-point mode they must converge; draw edges that do"
        )
        hd = project.to_pixels(project.horizon[1]) - project.to_pixels(project.horizon[0])
        if not np.linalg.norm(hd) > 0:
            raise ResectionError("the fSpy project's horizon has two identical points")
        hd = hd / np.linalg.norm(hd)
        # fSpy's second vanishing point: on the horizon through v1, with (v2 - p).(v1 - p) = -f^2.
        fup = v1 - p
        along = float(fup @ hd)
        label2 = f"the horizon's vanishing point ({project.vanishing_points[0].axis} x up)"
        if abs(along) <= 1e-12 * (np.linalg.norm(fup) + f):
            vp2 = _infinite(hd, label2)
        else:
            vp2 = _finite_vp(v1 - (fup @ fup + f * f) / along * hd, label2)
        vps.append(vp2)
        axes.append(project.horizon_axis)
        cal = vanishing.calibrate_two(vps[0], axes[0], vp2, axes[1], p, focal_px=f, image_size=size)
    warnings.extend(cal.warnings)

    origin = project.to_pixels(project.origin)
    ref = project.reference
    if ref.axis is None:
        depth = FSPY_DEFAULT_DEPTH
    else:
        handles = fspy_handles(project, cal, vps, axes, size)
        depth = depth_from_axis_reference(
            cal.cam_to_world,
            cal.focal_px,
            p,
            origin,
            ref.axis,
            project.to_pixels(ref.anchor),
            handles,
            ref.distance,
        )
    station = station_from_origin(cal.cam_to_world, cal.focal_px, p, origin, depth)
    return FspyCamera(size, cal.focal_px, p, cal.cam_to_world, station, depth, tuple(vps), tuple(warnings))


def fspy_handles(project, cal, vps, axes, size):
    """fSpy's handles: anchor + offset * (unit vector towards the axis's vanishing point), both in
    relative coordinates (0..1), then to pixels."""
    ref = project.reference
    w, h = size
    line = ref.axis.lstrip("-")
    world = vanishing.axis_vector(line)
    d = cal.cam_to_world.T @ world  # the axis's camera direction; the sign does not matter below
    # Its vanishing point in homogeneous pixels: K d, with K for y up in the camera, v down in pixels.
    hom = np.array(
        [
            cal.principal_point_px[0] * -d[2] + cal.focal_px * d[0],
            cal.principal_point_px[1] * -d[2] - cal.focal_px * d[1],
            -d[2],
        ]
    )
    for vp, axis in zip(vps, axes):
        if axis.lstrip("-") == line and vp.point is not None:
            hom = np.array([vp.point[0], vp.point[1], 1.0])
    anchor = ref.anchor
    if abs(hom[2]) > 1e-12 * np.linalg.norm(hom[:2]):
        towards = hom[:2] / hom[2] / np.array([w, h]) - anchor
    else:
        towards = hom[:2] / np.array([w, h])
    norm = np.linalg.norm(towards)
    if not norm > 0:
        raise ResectionError("the reference anchor is at the vanishing point of its axis: move it")
    unit = towards / norm
    rel = anchor + ref.handle_offsets[:, None] * unit
    return project.to_pixels(rel)
