# SPDX-License-Identifier: GPL-3.0-or-later
"""An fSpy project as a solve_json input: its lines, origin, reference distance and interior as priors.

The one conversion of an fSpy project (fspy_file.FspyProject) into our lines and priors, used by
solve_json callers and by the add-on's Import fSpy (which writes the same input into its
PropertyGroups). So that a project migrated from fSpy is solved by the least squares with standard
errors, from the same clicks fSpy used:

- each vanishing point's segments become lines along its axis (the third vanishing point's too, when
  the principal point comes from it, which is then solved);
- the principal point: fixed at the image centre or at the manual point (fSpy's modes);
- one-vanishing-point mode: the focal length fixed from the lens and sensor (fspy_camera's reading of
  fSpy's settings), and the roll fixed at that of fSpy's camera (priors.roll_deg, about world +Z). fSpy
  turns its camera so that the horizon runs as drawn, through the vanishing point, for any choice of
  axes; with Z up the roll is the horizon's slope, with Z horizontal it is still one angle of fSpy's
  rotation. Only a vanishing point along Z leaves it nothing to fix (a turn about Z keeps the roll);
- ``signed_directions``: fSpy's axis signs are meant (each axis, as chosen, towards its vanishing
  point), which chooses among the rotations that fit the lines equally (a segment has no arrow);
- the origin's pixel, and the reference distance: fSpy's anchor and its two handles, placed as fSpy
  places them (towards the axis's vanishing point, from fSpy's closed-form camera: fspy_camera.py).
  fSpy's handles are what the user saw and dragged, in view whatever the axis's sign.

fSpy without a reference distance puts the origin 10 units in front of the camera: that is no
observation, so by default the input then has no scale and a warning says so (solve_json will ask
for one). ``keep_default_scale=True`` keeps fSpy's scale instead, as a reference distance of one unit
from the origin towards the first vanishing point, seen by fSpy's camera.
"""

from dataclasses import dataclass

import numpy as np

from ..adjustment.priors import roll_deg
from ..closed_forms import fspy_camera, vanishing
from ..errors import ResectionError
from ..geometry import image_projection

# The length of the reference that keeps fSpy's default scale (keep_default_scale), in fSpy's units.
DEFAULT_SCALE_LENGTH = 1.0


@dataclass(frozen=True)
class FspyInput:
    """An fSpy project converted: the solve_json ``data``, ``warnings`` (fSpy's camera's and the
    conversion's), fSpy's own ``camera`` (fspy_camera.FspyCamera), and ``default_scale_axis``: the axis
    of the reference distance that keeps fSpy's default scale (None when the project has its own, or
    when no scale was kept)."""

    data: dict
    warnings: tuple[str, ...]
    camera: fspy_camera.FspyCamera
    default_scale_axis: str | None = None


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


def convert(project, keep_default_scale=False):
    """The :class:`FspyInput` of an FspyProject; raises ResectionError when fSpy's own construction
    fails on it (parallel lines, a handle at its vanishing point, ...)."""
    camera = fspy_camera.camera_from_fspy(project)  # also refuses a project without an image size
    finite = [camera.station, camera.cam_to_world, camera.focal_px, camera.principal_point_px]
    if not all(np.all(np.isfinite(v)) for v in finite):
        raise ResectionError(
            "fSpy's construction gives no finite camera for this project: its points lie too far off the "
            "image; move them onto the photo in fSpy"
        )
    w, h = camera.image_size
    warnings = list(camera.warnings)
    lines = []
    for k, vl in enumerate(project.vanishing_points):
        lines += _lines(project, vl, f"vp{k + 1}")
    priors = {"origin": {"image": _point(project.to_pixels(project.origin))}}
    data = {"image_units": "px", "image_size": [float(w), float(h)], "lines": lines, "priors": priors}
    # A segment has no arrow, so the lines fit fSpy's camera and its half-turned images equally;
    # fSpy's rule (each axis, as chosen, towards its vanishing point) chooses fSpy's.
    data["signed_directions"] = True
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
        priors["focal_length"] = {"value": float(camera.focal_px), "sigma": 0.0}
        axis = project.vanishing_points[0].axis
        if axis.lstrip("-") == "z":
            warnings.append(
                f"this fSpy project's one vanishing point is along {axis.upper()}: the roll (about Z) cannot "
                "fix the turn about it, so the least squares needs lines along a second axis"
            )
        else:
            priors["roll"] = {"value": roll_deg(camera.cam_to_world), "sigma": 0.0}
    ref = project.reference
    if ref.axis is None:
        default = f"fSpy put the origin {fspy_camera.FSPY_DEFAULT_DEPTH:g} units in front of the camera"
        if not keep_default_scale:
            warnings.append(
                f"the fSpy project has no reference distance ({default}): add one, or a control point, "
                "to give the scale"
            )
            return FspyInput(data, tuple(warnings), camera)
        axis = project.vanishing_points[0].axis
        priors["reference"] = _default_scale_reference(camera, axis, priors["origin"]["image"])
        warnings.append(
            f"the fSpy project has no reference distance: its scale is fSpy's default ({default}), kept as "
            f"a reference distance of {DEFAULT_SCALE_LENGTH:g} along {axis.lstrip('-').upper()}"
        )
        return FspyInput(data, tuple(warnings), camera, axis.lstrip("-"))
    axes = [vl.axis for vl in project.vanishing_points]
    if project.calibration_mode == 1:
        axes.append(project.horizon_axis)
    handles = fspy_camera.fspy_handles(project, camera, camera.vanishing_points, axes, (w, h))
    priors["reference"] = {
        "axis": ref.axis.lstrip("-"),
        "image": [_point(p) for p in handles],
        "anchor": _point(project.to_pixels(ref.anchor)),
        "length": float(ref.distance),
        "sigma": 0.0,
    }
    return FspyInput(data, tuple(warnings), camera)


def _default_scale_reference(camera, axis, origin_px):
    """fSpy's default scale as a reference distance: from the origin one unit along ``axis`` (signed
    towards its vanishing point, so the far end stays in front of the camera), seen by fSpy's camera."""
    ends = image_projection.world_to_pixel(
        np.array([np.zeros(3), DEFAULT_SCALE_LENGTH * vanishing.axis_vector(axis)]),
        camera.station,
        camera.cam_to_world,
        camera.focal_px,
        camera.principal_point_px,
        camera.image_size,
        (0.0, 0.0, 0.0),
    )
    if not (np.all(np.isfinite(ends)) and np.linalg.norm(ends[1] - ends[0]) > 0.0):
        raise ResectionError(
            f"fSpy's default scale cannot be kept along {axis.upper()}: give the project a reference distance"
        )
    return {
        "axis": axis.lstrip("-"),
        "image": [origin_px, _point(ends[1])],
        "length": DEFAULT_SCALE_LENGTH,
        "sigma": 0.0,
    }


def input_from_fspy(project, keep_default_scale=False):
    """(the solve_json input, warnings) of an FspyProject (see :func:`convert`)."""
    converted = convert(project, keep_default_scale)
    return converted.data, list(converted.warnings)
