# SPDX-License-Identifier: GPL-3.0-or-later
"""What a photo's lines and priors leave open or contradict, in plain words (line_solver.py).

Errors for what cannot be determined (the parameters in the near null space of the normal equations,
line_checks.undetermined, named by what is missing) and for focal lengths no lens has; warnings for
reference points off their axis, priors that contradict the rest, a camera rolled as if its axes were
swapped, and the axis a flagged segment fits instead of its own. ``setup`` is the solve's scaled
frame (line_solver._Setup: centroid, scale, c0, pp0).
"""

import math

import numpy as np

from ..adjustment import lines, parameters, priors
from ..closed_forms import vanishing
from ..errors import ResectionError

# A solved roll beyond this (degrees, without a roll prior) gets a warning: the axes may be swapped.
ROLL_WARNING_DEG = 45.0


def better_axis(setup, state, segment):
    """The axis ("x", "y", "z") that fits a flagged segment far better than its own, or None."""
    if segment.through is not None:
        return None

    def rms(direction):
        single = lines.Lines(
            [segment.name],
            ((segment.ends - setup.pp0) / setup.c0)[None],
            np.array([segment.sigma]),
            np.asarray(direction, dtype=float)[None],
            np.full((1, 2, 3), np.nan),
            np.zeros(1, dtype=bool),
        )
        return float(np.abs(lines.line_residuals(single, state)).max() * setup.c0)

    own = rms(segment.direction)
    best = min((rms(vanishing.axis_vector(a)), a) for a in "xyz")
    if (
        best[0] < 0.2 * own
        and best[0] < 5.0 * segment.sigma
        and np.abs(segment.direction @ vanishing.axis_vector(best[1])) < 0.99
    ):
        return best[1]
    return None


def undetermined_message(names, spec, groups_found, have_points):
    """Plain words for what the lines and priors leave open (line_checks.undetermined's names)."""
    infinite = [g for g in groups_found if g.vp is not None and g.vp.at_infinity]
    if "x0" in names or "y0" in names:
        return (
            "the principal point is undetermined: with vanishing points of only two directions (two-point "
            "perspective) it can be anywhere on a circle; give it as a prior (the image centre), or draw "
            "lines "
            "along a third, perpendicular axis"
        )
    if "focal_length" in names:
        if infinite:
            return (
                f"{infinite[0].vp.label} are parallel in the photo (their vanishing point is at infinity), "
                "so the "
                "focal length is undetermined: give a focal length prior (for example from EXIF)"
            )
        single = [g.label for g in groups_found if len(g.members) == 1]
        hint = (
            f" (the lines along {', '.join(single)}: one segment each, a vanishing point needs two)"
            if single
            else ""
        )
        return (
            "the focal length is undetermined: draw lines along two perpendicular axes, or give a focal "
            f"length prior{hint}"
        )
    if any(n in names for n in parameters.STATION):
        if spec.origin is not None and not have_points and spec.reference is None and spec.height is None:
            return "the scale is undetermined: add a reference distance, the camera height or a control point"
        return (
            "the camera's position is undetermined: mark the world origin and give a reference distance, "
            "or add "
            "control points"
        )
    return "the rotation is undetermined: draw lines along two perpendicular axes, or add control points"


# A focal length outside this range of the photo's half-diagonal is no lens (fields of view of 179.9
# and 0.1 deg).
FOCAL_RANGE = (1e-3, 1e3)
# Reference image points farther than this many origin sigmas from the axis line through the origin
# get a warning; priors more than this many sigmas off the solution too.
OFF_LINE_SIGMAS = 5.0
PRIOR_SIGMAS = 4.0


def check_focal(problem, focal, segments, photo):
    """One error for a focal length that no lens has, for the size of this photo."""
    if problem.image_size is not None:
        half = 0.5 * float(np.hypot(*problem.image_size))
    else:
        ends = [s.ends for s in segments] + [photo]
        pts = np.concatenate([np.reshape(e, (-1, 2)) for e in ends])
        half = float(np.max(np.linalg.norm(pts, axis=1))) if len(pts) else 0.0
    if half > 0.0 and not FOCAL_RANGE[0] * half <= focal <= FOCAL_RANGE[1] * half:
        fov = math.degrees(2.0 * math.atan(half / focal))
        raise ResectionError(
            f"the focal length {focal:.4g} is no lens for this photo (a diagonal field of view of {fov:.3g} "
            "deg): "
            "check its value and units (mm or px)"
        )


def reference_warning(spec, setup, state):
    """A warning when the reference's image points are off the image of its axis line (through the
    origin, or through the anchor)."""
    if spec.reference is None or spec.origin is None:
        return []
    axis = vanishing.axis_vector(spec.reference["axis"]) @ state.cam_to_world
    vp = lines.homogeneous(axis[None], state)[0]
    if spec.reference.get("anchor") is None:
        origin = (-setup.centroid / setup.scale - state.station) @ state.cam_to_world
        through = lines.homogeneous(origin[None], state)[0]
    else:
        through = np.append((spec.reference["anchor"] - setup.pp0) / setup.c0, 1.0)
    line = np.cross(through, vp)
    ends = ((spec.reference["image"] - setup.pp0) / setup.c0)[None]
    off = float(np.max(np.abs(lines.signed_distances(ends, line[None])))) * setup.c0
    if off > OFF_LINE_SIGMAS * spec.origin[1]:
        return [
            f"the reference distance's image points are {off:.3g} image units off the "
            f"{spec.reference['axis']} axis "
            "through the origin (or the anchor): place them on that line"
        ]
    return []


# sigma0 (the residuals over the sigmas they were given) above which the lines and points fit worse
# than any drawing or picking explains: as the points' LARGE_RESIDUAL_PX, 5 px at the default 1 px.
LARGE_SIGMA0 = 5.0


def large_sigma0(sigma0, flagged):
    """[a warning] when the adjustment leaves residuals far above their sigmas and nothing is flagged
    (the points-only solve's large_residuals, in sigma0's terms: lines have no single residual)."""
    if flagged or sigma0 is None or not sigma0 > LARGE_SIGMA0:
        return []
    return [
        f"the lines and points fit {sigma0:.3g} times worse than their sigmas allow (sigma0 {sigma0:.3g}) "
        "and no single one explains it, so this camera may be wrong: check the principal point, the "
        "priors and the axes of the lines"
    ]


def prior_warnings(prior_out):
    out = []
    for entry in prior_out:
        norm = entry["normalised"]
        if norm is None or entry["name"] == "origin":
            continue
        size = float(np.linalg.norm(np.atleast_1d(norm)))
        if size > PRIOR_SIGMAS:
            out.append(
                f"the {entry['name'].replace('_', ' ')} prior is {size:.1f} standard deviations off the "
                "solution: "
                "it contradicts the lines and points; check its value and sigma"
            )
    return out


def roll_warning(spec, state, segments):
    """A rolled camera, when segments along the world axes (or axis priors) set its roll: the usual
    cause is swapped axes. Points alone may lie in any frame, and the photo may be taken on its side."""
    on_axes = any(s.enabled and s.through is None for s in segments) or bool(spec.axes)
    roll = priors.roll_deg(state.cam_to_world)
    if on_axes and spec.roll is None and abs(roll) > ROLL_WARNING_DEG:
        return [
            f"the camera is rolled by {roll:.0f} deg (world Z does not run up the photo): if the photo is "
            "upright, the lines' axes are probably swapped; check which axis is vertical"
        ]
    return []
