# SPDX-License-Identifier: GPL-3.0-or-later
"""An fSpy project as a solve_json input: its lines, origin, reference distance and interior as priors.

So that a project migrated from fSpy is solved by the least squares with standard errors, from the
same clicks fSpy used (fspy_file.FspyProject):

- each vanishing point's segments become lines along its axis (the third vanishing point's too, when
  the principal point comes from it, which is then solved);
- the principal point: fixed at the image centre or at the manual point (fSpy's modes);
- one-vanishing-point mode: the focal length fixed from the lens and sensor (fspy_camera's reading of
  fSpy's settings), and the roll fixed from the horizon line (only with world Z up: the horizon's
  plane is then horizontal);
- the origin's pixel, and the reference distance: its anchor and its two handles, placed as fSpy
  places them (towards the axis's vanishing point, from fSpy's closed-form camera: fspy_camera.py).

fSpy without a reference distance puts the origin 10 units in front of the camera: that is no
observation, so the input then has no scale and a warning says so (solve_json will ask for one).
"""

import math

import numpy as np

from ..closed_forms import fspy_camera
from ..errors import ResectionError


def _point(p):
    return [float(p[0]), float(p[1])]


def _lines(project, vanishing_lines, prefix):
    out = []
    for i, segment in enumerate(project.to_pixels(vanishing_lines.segments)):
        out.append(
            {
                "name": f"{prefix}_{i + 1}",
                "endpoints": [_point(e) for e in segment],
                "direction": vanishing_lines.axis,
            }
        )
    return out


def input_from_fspy(project):
    """(the solve_json input, warnings) of an FspyProject."""
    size = project.image_size
    if size is None:
        project.to_pixels(np.zeros(2))  # raises the message about the unknown image size
    w, h = size
    warnings = list(project.warnings)
    lines = []
    for k, vl in enumerate(project.vanishing_points):
        lines += _lines(project, vl, f"vp{k + 1}")
    priors = {"origin": {"image": _point(project.to_pixels(project.origin))}}
    data = {"image_units": "px", "image_size": [float(w), float(h)], "lines": lines, "priors": priors}
    if project.principal_point_mode == "third-vanishing-point":
        lines += _lines(project, project.third_vanishing_point, "vp3")
        data["solve"] = {"principal_point": True}
    elif project.principal_point_mode == "manual":
        priors["principal_point"] = {
            "value": _point(project.to_pixels(project.principal_point)),
            "sigma": 0.0,
        }
    else:
        priors["principal_point"] = {"sigma": 0.0}  # the image centre
    if project.calibration_mode == 1:
        up = _up_axis(project.vanishing_points[0].axis, project.horizon_axis)
        if up != "z":
            raise ResectionError(
                f"this fSpy project's one-vanishing-point mode has {up.upper()} as the up axis: only Z up "
                "(vanishing point and horizon along X and Y) is supported"
            )
        priors["focal_length"] = {"value": fspy_camera.fspy_focal_px(project, size), "sigma": 0.0}
        hd = project.to_pixels(project.horizon[1]) - project.to_pixels(project.horizon[0])
        if hd[0] < 0 or (hd[0] == 0 and hd[1] > 0):
            hd = -hd
        # The roll's horizon direction is (cos r, sin r) in pixels, v down (line_input.roll_horizon).
        priors["roll"] = {"value": math.degrees(math.atan2(hd[1], hd[0])), "sigma": 0.0}
    ref = project.reference
    if ref.axis is None:
        warnings.append(
            "the fSpy project has no reference distance (fSpy put the origin 10 units in front of the "
            "camera): "
            "add one, or a control point, to give the scale"
        )
        return data, warnings
    camera = fspy_camera.camera_from_fspy(project)
    axes = [vl.axis for vl in project.vanishing_points]
    if project.calibration_mode == 1:
        axes.append(project.horizon_axis)
    handles = fspy_camera.fspy_handles(project, camera, camera.vanishing_points, axes, size)
    priors["reference"] = {
        "axis": ref.axis.lstrip("-"),
        "image": [_point(p) for p in handles],
        "anchor": _point(project.to_pixels(ref.anchor)),
        "length": float(ref.distance),
        "sigma": 0.0,
    }
    return data, warnings


def _up_axis(first, second):
    """The axis (unsigned) perpendicular to two axis names."""
    return ({"x", "y", "z"} - {first.lstrip("-"), second.lstrip("-")}).pop()
