# SPDX-License-Identifier: GPL-3.0-or-later
"""Which of the cameras that a photo's lines allow is the photo's, and when the data cannot tell.

A segment has no arrow, so two directions' vanishing points fix the rotation only up to a half turn
about a world axis (line_start.rotations: four candidates). The half turns about a horizontal axis
give the camera turned upside down on the other side of the origin's plane, the half turn about Z the
camera facing the other way: lines, an origin and a reference distance fit each of them equally well
(the reference measures a length, not a sign). Control points, segments on 3D lines, a roll or a
camera height tell them apart: each candidate is adjusted with all the data and the least cost wins
when its lead is significant (a likelihood ratio test: the cost, a sum of squared whitened residuals,
is -2 log L + const, so a lead above the chi-square quantile of one degree of freedom at ALPHA rejects
the other camera).

When the data cannot tell (the candidates' costs tie), the rules of line_start decide: the first
direction's sign as given (fSpy's convention, README) settles the half turn about Z (a warning
when its segments are parallel in the photo, which then cannot say which way it runs); up or down is
settled by two cues, world +Z rising in the photo and the camera above the plane of the origin. When
they agree, that camera; when they disagree, one warning names the ambiguity and says how to settle
it, and the camera taken is the one with Z rising if Z clearly rises (a level photo), else the one
above the plane (a camera looking steeply down, whose photo may be turned any way).
"""

import math

import numpy as np

# The chi-square quantile of one degree of freedom at 0.1 % (as line_checks.ALPHA): a cost lead below
# it does not reject the other camera.
TIE = 10.83
# The words of the warnings on up or down (the roll warning is then not repeated).
UPSIDE_DOWN = "turned upside down"
# Final rotations closer than this (degrees) are one camera reached from two starts.
SAME_DEG = 1.0
# World +Z clearly rises in the photo when the camera's y axis has at least this Z component (60 deg).
UP_CLEAR = 0.5
# The camera is above (below) the origin's plane when its elevation seen from the origin is at least
# this sine (3 deg); nearer, the plane says nothing.
LEVEL = 0.05


def _angle_deg(a, b):
    c = (np.trace(np.asarray(a).T @ np.asarray(b)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def tied(rotations, costs):
    """The indices (in the candidates' order) of the distinct cameras whose cost ties the least."""
    finite = [i for i, c in enumerate(costs) if math.isfinite(c)]
    if not finite:
        return []
    best = min(costs[i] for i in finite)
    out = []
    for i in finite:
        if costs[i] <= best + TIE and all(_angle_deg(rotations[i], rotations[j]) > SAME_DEG for j in out):
            out.append(i)
    return out


def choose(rotations, stations, costs, signed, plane=0.0, first=None):
    """(index, warnings): the camera to take among the adjusted candidates (cam_to_world, station in
    world, cost, in line_start's order of preference), with one warning when the data cannot tell
    it from its upside-down twin. ``signed``: the directions' signs are meant, so they decide.
    ``first``: the label of the first direction when its segments are parallel in the photo (their
    vanishing point at infinity within the noise), so that its sign cannot say which way it runs."""
    index, warnings = _up_or_down(rotations, stations, costs, signed, plane)
    if signed or first is None:
        return index, warnings
    up = np.asarray(rotations[index])[2, 1] >= 0.0
    if any(i != index and (np.asarray(rotations[i])[2, 1] >= 0.0) == up for i in tied(rotations, costs)):
        warnings.append(
            f"the lines along {first} are parallel in the photo, so they cannot tell which way {first} runs "
            "into the scene: this camera and the one turned half a turn about Z, facing the other way, "
            "fit alike; add a control point, or give every axis's sign (signed directions)"
        )
    return index, warnings


def _up_or_down(rotations, stations, costs, signed, plane):
    """choose without the half turn about Z: the tied camera to take, and the warning on up or down."""
    ties = tied(rotations, costs)
    if not ties:
        return 0, []
    rising = [i for i in ties if np.asarray(rotations[i])[2, 1] >= 0.0]
    falling = [i for i in ties if np.asarray(rotations[i])[2, 1] < 0.0]
    if signed or not rising or not falling:
        # The signs as given, or only the half turn about Z, which the first direction's sign settles.
        return ties[0], []
    a, b = rising[0], falling[0]
    up = float(np.asarray(rotations[a])[2, 1])
    station = np.asarray(stations[a], dtype=float)
    distance = float(np.linalg.norm(station))
    elevation = (station[2] - plane) / distance if distance > 0.0 else 0.0
    if elevation >= LEVEL or (elevation > -LEVEL and up >= UP_CLEAR):
        return a, []  # Z rises in the photo and the camera is not below the origin
    how = "give the roll, the camera height or a control point to decide"
    across = "world Z runs across the photo, not up it"
    if elevation > -LEVEL:
        return a, [
            f"the lines cannot tell this camera from the same camera turned upside down ({across}, and "
            f"the camera is at the height of the origin): the one with world Z rising was taken; {how}, "
            "and if the photo is upright, check which axis is vertical"
        ]
    if up >= UP_CLEAR:
        return a, [
            "the lines cannot tell this camera (below the origin, world Z up the photo) from the same "
            "camera turned upside down above the origin: the upright one was taken; if the camera was "
            f"above the origin, {how}"
        ]
    return b, [
        "the lines cannot tell this camera from the same camera turned upside down below the origin "
        f"({across}): the one above the origin was taken; {how}, and if the photo is upright, check "
        "which axis is vertical"
    ]
