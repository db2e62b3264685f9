# SPDX-License-Identifier: GPL-3.0-or-later
"""The closed-form start of a photo with lines: vanishing points, then interior, rotation, position.

No initial values. The chain (each step says in plain words what fixed what, for the result's
"constraints"):

1. each world direction's vanishing point by least squares from all its segments
   (vanishing.fit_vanishing_point; segments on a 3D line count with their line's direction);
2. the principal point: given (fixed or a prior), or the orthocentre of three perpendicular
   directions' vanishing points (vanishing.orthocentre);
3. the focal length: given, or from two perpendicular directions' finite vanishing points
   (vanishing.focal_from_two);
4. the rotation: the nearest rotation to the back-projected directions of two or more directions
   (vanishing.rotation_from_directions), or one horizontal direction with the roll prior's horizon
   (vanishing.calibrate_one);
5. the position: from control points with the rotation known (linear: each point's ray through the
   station, (P - C) x r = 0, stacked in least squares), or fSpy's constructions from the origin's
   pixel and the reference distance or the camera height (fspy_camera.py).

A vanishing point fixes its direction only up to sign (a segment has no arrow), so two directions
give four rotations that explain the lines equally. They are ordered here: world +Z rising in the
photo (not upside down) first, and of the two such, the one with fSpy's sign (the first direction, as
given, points into the scene, towards its vanishing point); every one that can be placed is kept
(Start.alternatives), and line_solver lets all the data choose (robustness/line_ambiguity.py).

Coordinates here are the photo frame's (x right, y up, image units) turned to vanishing.py's
convention (v down) by (x, -y); the results go back to the photo frame.
"""

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ResectionError
from ..line_input import roll_horizon
from . import fspy_camera, vanishing

# World directions closer than this (|sin| of their angle) count as one; |cos| below as perpendicular.
SAME_DIRECTION = 1e-9
PERPENDICULAR = 1e-9


def v_down(photo):
    return np.asarray(photo, dtype=float) * np.array([1.0, -1.0])


@dataclass
class Direction:
    """A world direction with its segments and their vanishing point (None for a single segment)."""

    vector: np.ndarray
    label: str
    members: list
    vp: vanishing.VanishingPoint | None = None


@dataclass
class Start:
    cam_to_world: np.ndarray | None = None
    focal: float | None = None
    principal_point: np.ndarray | None = None  # photo frame
    station: np.ndarray | None = None  # world
    constraints: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    directions: list = field(default_factory=list)
    # Every rotation the lines allow that places the camera, with its station, this one first:
    # line_solver lets the least squares of all the data choose (line_ambiguity.py).
    alternatives: list = field(default_factory=list)


def directions(segments):
    """The enabled segments grouped by world direction (up to sign), each group's vanishing point."""
    groups = []
    for i, s in enumerate(segments):
        if not s.enabled:
            continue
        for g in groups:
            if np.linalg.norm(np.cross(g.vector, s.direction)) <= SAME_DIRECTION:
                g.members.append(i)
                break
        else:
            groups.append(Direction(s.direction.copy(), s.label, [i]))
    for g in groups:
        if len(g.members) >= 2:
            g.vp = _robust_vp(segments, g)
    return groups


def _chi2_999(k):
    """The 99.9 % quantile of chi-square with k degrees of freedom (Wilson & Hilferty 1931)."""
    c = 2.0 / (9.0 * k)
    return k * (1.0 - c + 3.090232306167813 * math.sqrt(c)) ** 3


def _robust_vp(segments, group):
    """The vanishing point of a group, without the segments that do not fit it (for the start only).

    A segment drawn on the wrong axis would throw the start far off (or make two directions look
    oblique); while the fit fails the chi-square test of its residuals (each r_i = (e_a - e_b) / 2 of
    the endpoint errors, variance sigma^2 / 2, n - 2 degrees of freedom), the segment whose removal
    fits the others best is left out. The least squares then has every segment, and data snooping
    names the wrong one (line_checks.py).
    """
    members = list(group.members)
    while True:
        ends = np.array([v_down(segments[i].ends) for i in members])
        sig = np.array([segments[i].sigma for i in members])
        label = f"the lines along {group.label}"
        # The weights 1 / sigma^2 already carry each segment's noise: the parallel test's sigma for
        # weight 1 is then 1 (a median sigma there too divided the chi-square by it squared again).
        fit = {"weights": 1.0 / sig**2, "sigma_px": 1.0, "label": label}
        vp = vanishing.fit_vanishing_point(ends, leave_one_out=False, **fit)
        if len(members) < 4 or vp.at_infinity:
            return vp
        chi2 = float(np.sum(2.0 * (vp.residuals / sig) ** 2))
        if chi2 <= _chi2_999(len(members) - 2):
            return vp
        # The segment to leave out: the one whose removal fits the others best (leave-one-out fits).
        del members[vanishing.fit_vanishing_point(ends, **fit).worst]


def _perpendicular(a, b):
    return abs(float(a.vector @ b.vector)) <= PERPENDICULAR


def _finite(groups):
    return [g for g in groups if g.vp is not None and not g.vp.at_infinity]


def principal_point(groups, known):
    """(photo-frame principal point, how) from the known value or three perpendicular directions."""
    if known is not None:
        return np.asarray(known[0], dtype=float), known[1]
    fin = _finite(groups)
    for a, b, c in itertools.combinations(fin, 3):
        if _perpendicular(a, b) and _perpendicular(a, c) and _perpendicular(b, c):
            cal = vanishing.calibrate_three([a.vp, b.vp, c.vp], ["x", "y", "z"])
            return v_down(cal.principal_point_px), (
                "principal point: the orthocentre of the vanishing points of "
                f"{a.label}, {b.label} and {c.label}"
            )
    return None, None


def focal_length(groups, pp):
    """(focal, how) from two perpendicular directions' finite vanishing points, or (None, None)."""
    fin = [g for g in groups if g.vp is not None]
    pairs = [(a, b) for a, b in itertools.combinations(fin, 2) if _perpendicular(a, b)]
    failure = None
    for a, b in pairs:
        if not (a.vp.at_infinity or b.vp.at_infinity):
            try:
                f = vanishing.focal_from_two(a.vp, b.vp, v_down(pp))
            except ResectionError as error:
                failure = failure or error  # another pair may fit; else this is the message
                continue
            return f, f"focal length: from the vanishing points of {a.label} and {b.label}"
    if failure is not None:
        raise failure
    if pairs:
        # Every perpendicular pair has a vanishing point at infinity: say which and ask for a prior.
        a, b = pairs[0]
        vanishing.finite_point(a.vp if a.vp.at_infinity else b.vp, "the focal length")
    return None, None


def orthogonality_warnings(groups, focal, pp):
    """Plain words for perpendicular directions whose vanishing points, with this focal length, are not
    90 deg apart (more than vanishing.ORTHOGONALITY_WARNING_DEG): the axes assigned are probably wrong.

    Only pairs of vanishing points placed by their segments: one parallel within the noise may lie
    anywhere far out, and its direction is then known only up to an angle of about f / distance
    (the tilt of a camera looking down at a building, where the horizontal edges' point is far away)."""
    out = []
    fin = [g for g in groups if g.vp is not None]
    for a, b in itertools.combinations(fin, 2):
        if not _perpendicular(a, b) or a.vp.at_infinity or b.vp.at_infinity:
            continue
        da, db = (g.vp.camera_direction(focal, v_down(pp)) for g in (a, b))
        angle = float(np.degrees(np.arccos(min(1.0, abs(float(da @ db))))))
        if abs(angle - 90.0) > vanishing.ORTHOGONALITY_WARNING_DEG:
            out.append(
                f"with the focal length {focal:.6g}, {a.vp.label} and {b.vp.label} are {angle:.1f} deg "
                "apart, not "
                "90: they are not perpendicular as assigned; check the axis of each line and the focal length"
            )
    return out


def _camera_direction(vp, focal, p):
    """A vanishing point's camera direction for the start: its least-squares point even when the test
    counts it at infinity within the noise (a far point is a better start than the parallel
    direction, which is off by f / distance), the segments' direction only when there is no point."""
    if vp.point is None:
        return vp.camera_direction(focal, p)
    d = np.array([vp.point[0] - p[0], -(vp.point[1] - p[1]), -focal])
    return d / np.linalg.norm(d)


def rotations(groups, focal, pp, roll=None, signed=False):
    """Candidate cam_to_world matrices and how they were found, or ([], None): those with world +Z
    rising in the photo first, then fSpy's signs; with ``signed``, the directions' signs as given first."""
    usable = [g for g in groups if g.vp is not None]
    p = v_down(pp)
    if len(usable) >= 2:
        cams = [_camera_direction(g.vp, focal, p) for g in usable]
        worlds = [g.vector for g in usable]
        out = []
        for signs in itertools.product((1.0, -1.0), repeat=min(len(cams), 2)):
            signs = list(signs) + [1.0] * (len(cams) - 2)
            c = [s * d for s, d in zip(signs, cams)]
            if len(cams) > 2:
                # The other directions take the sign that agrees with the first two's rotation.
                r0 = vanishing.rotation_from_directions(c[:2], worlds[:2])
                c = c[:2] + [d if (r0 @ d) @ w >= 0 else -d for d, w in zip(c[2:], worlds[2:])]
            out.append(vanishing.rotation_from_directions(c, worlds))
        labels = " and ".join(g.label for g in usable)
        if signed:
            # The signs as given (the order generated): each direction towards its vanishing point.
            return out, f"rotation: from the vanishing points of {labels}, each axis as signed"
        # Lines alone cannot tell these apart: first those with world +Z up in the photo (the camera's
        # y axis rising), then fSpy's signs (the order generated).
        out.sort(key=lambda r: not r[2, 1] > 0.0)
        return out, f"rotation: from the vanishing points of {labels}"
    if len(usable) == 1 and roll is not None and usable[0].label in vanishing.AXIS_NAMES:
        g = usable[0]
        out = []
        # calibrate_one makes its up axis rise in the photo; a roll past 90 deg has +Z falling, -Z rising.
        up = "z" if abs(roll[0]) <= 90.0 else "-z"
        for axis in (g.label, "-" + g.label if not g.label.startswith("-") else g.label[1:]):
            out.append(vanishing.calibrate_one(g.vp, axis, focal, p, up, roll_horizon(roll[0])).cam_to_world)
        return out, f"rotation: from the vanishing point of {g.label} and the roll (the horizon)"
    return [], None


def rays_world(cam_to_world, focal, pp, photo):
    """Unit world directions of the rays of photo points (n, 2)."""
    rel = np.asarray(photo, dtype=float) - pp
    cam = np.c_[rel, -focal * np.ones(len(rel))]
    cam /= np.linalg.norm(cam, axis=1)[:, None]
    return cam @ cam_to_world.T


def station_from_points(cam_to_world, focal, pp, world, photo):
    """The station with the rotation known, linear: [r]x C = [r]x P for every point (least squares)."""
    rays = rays_world(cam_to_world, focal, pp, photo)
    rows, rhs = [], []
    for r, p in zip(rays, world):
        k = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        rows.append(k)
        rhs.append(k @ p)
    a, b = np.concatenate(rows), np.concatenate(rhs)
    if np.linalg.matrix_rank(a, tol=1e-9 * np.abs(a).max()) < 3:
        return None
    return np.linalg.lstsq(a, b, rcond=None)[0]


def _in_front(cam_to_world, station, world):
    return bool(np.all((world - station) @ cam_to_world[:, 2] < 0.0))


def _cost(cam_to_world, focal, pp, station, world, photo):
    q = (world - station) @ cam_to_world
    pred = pp - focal * q[:, :2] / q[:, 2:3]
    return float(np.sum((photo - pred) ** 2))


def placements(cands, focal, pp, priors, world, photo):
    """[(cam_to_world, station, how, cost)] of every candidate rotation that places the camera, in the
    candidates' order, or raise when none does. With control points (and the origin): those that put
    them in front, with the cost of their reprojection; else fSpy's constructions from the origin (cost
    0)."""
    if priors.origin is not None:
        world = np.r_[world, np.zeros((1, 3))]
        photo = np.r_[photo, priors.origin[0][None]]
    if len(world) >= 2:
        placed = []
        for r in cands:
            c = station_from_points(r, focal, pp, world, photo)
            if c is None or not _in_front(r, c, world):
                continue
            placed.append((_cost(r, focal, pp, c, world, photo), r, c))
        if placed:
            what = "the control points" + (" and the origin" if priors.origin is not None else "")
            return [(r, c, f"position: from {what}", cost) for cost, r, c in placed]
    if priors.origin is None:
        raise ResectionError(
            "the camera's position is undetermined: mark the world origin in the photo and give a reference "
            "distance or the camera height, or add control points"
        )
    o = v_down(priors.origin[0])
    p = v_down(pp)
    errors, placed = [], []
    for r in cands:
        try:
            if priors.reference is not None:
                ref = priors.reference
                image = v_down(ref["image"])
                anchor = o if ref.get("anchor") is None else v_down(ref["anchor"])
                depth = fspy_camera.depth_from_axis_reference(
                    r, focal, p, o, ref["axis"], anchor, image, ref["length"]
                )
                how = "position: from the origin; scale: from the reference distance"
            elif priors.height is not None:
                value, _, plane = priors.height
                depth = fspy_camera.depth_from_camera_height(r, focal, p, o, "z", value + plane)
                how = "position: from the origin; scale: from the camera height"
            else:
                raise ResectionError(
                    "the scale is undetermined: add a reference distance, the camera height or a control "
                    "point"
                )
            placed.append((r, fspy_camera.station_from_origin(r, focal, p, o, depth), how, 0.0))
        except ResectionError as error:
            errors.append(error)
            if "undetermined" in str(error) and not placed:
                raise
    if not placed:
        raise errors[0]
    return placed


def position(cands, focal, pp, priors, world, photo):
    """(cam_to_world, station, how) of the candidate rotation that places the camera (with control
    points the one of least cost, else the first), or raise."""
    return min(placements(cands, focal, pp, priors, world, photo), key=lambda p: p[3])[:3]


def start(segments, priors, known_focal, known_pp, world, photo, signed=False):
    """The closed-form Start of a photo, or a Start without rotation when the lines cannot give one
    (the caller then starts from the control points). Raises ResectionError with plain words when the
    lines contradict themselves (directions not perpendicular as assigned, parallel lines).

    ``signed``: every direction's sign is meant (each, as given, runs into the scene towards its
    vanishing point: fSpy's rule), so the rotation with all of them so comes first, +Z rising or not."""
    groups = directions(segments)
    out = Start(directions=groups)
    pp, how_pp = principal_point(groups, known_pp)
    if pp is None:
        return out
    out.principal_point = pp
    if how_pp:
        out.constraints.append(how_pp)
    if known_focal is not None:
        f, how_f = known_focal
    else:
        f, how_f = focal_length(groups, pp)
        if f is None:
            return out
    out.focal = f
    if how_f:
        out.constraints.append(how_f)
    if known_focal is not None:
        out.warnings += orthogonality_warnings(groups, f, pp)
    cands, how_r = rotations(groups, f, pp, priors.roll, signed)
    if not cands:
        return out
    placed = placements(cands, f, pp, priors, world, photo)
    r, c, how_c, _ = min(placed, key=lambda p: p[3])
    out.cam_to_world, out.station = r, c
    out.alternatives = [p[:2] for p in placed]
    out.constraints += [how_r, how_c]
    return out
