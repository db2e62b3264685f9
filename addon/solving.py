# SPDX-License-Identifier: GPL-3.0-or-later
"""Solving a photo match: gather, call the core, write back; the camera is untouched on failure."""

import time
from pathlib import Path

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError, diagnose_json, solve_json
from ..core.formats import exports
from . import lens, mesh_points, photo_problem, photo_setup, photo_size, placement, result_text, state


def run_core(context, fn, data, progress, what, unchanged):
    """fn(data) (a core solve) with Blender's busy indicator; any error but the core's own message
    becomes one ResectionError naming `what` failed and saying `unchanged` is unchanged: a bug in
    the core must not become a traceback or a half-placed scene (nothing has been written yet)."""
    try:
        with state.busy(context, progress):
            return fn(data)
    except ResectionError:
        raise
    except (ArithmeticError, LookupError, TypeError, ValueError, np.linalg.LinAlgError) as exc:
        raise ResectionError(
            rpt_(
                "{what} failed unexpectedly ({}: {exc}); {unchanged} is unchanged. "
                "Please report this with the .blend file"
            ).format(type(exc).__name__, exc=exc, what=what, unchanged=unchanged)
        ) from exc


def solve_camera(context, cam, detect_outliers=True, progress=False, initial=None):
    """Solve and place the camera. Returns (result, messages); raises ResectionError on bad input.

    Everything that can fail (gathering the pairs, whether the camera can hold the solved pose, the
    core's checks and solve) happens before the first write, so a failure leaves the camera and the
    scene as they were. progress=True shows Blender's progress indicator during the solve. `initial`
    is the core's initial approximation (photo_problem.initial_from_pose): three pairs then solve.
    """
    scene = context.scene
    data = photo_problem.problem_input(cam, scene, detect_outliers=detect_outliers)
    if initial is not None:
        data["initial"] = initial
    placement.check(cam)
    rescale = photo_size.stale_picks(cam, data)  # raises for a photo of another shape
    start = time.perf_counter()
    result = run_core(context, solve_json, data, progress, rpt_("the solver"), rpt_("the camera"))
    result["image_size"] = data["image_size"]
    result["solve_seconds"] = time.perf_counter() - start
    check_placement(scene, cam, result)
    return result, place(context, cam, result, rescale)


def check_placement(scene, cam, result):
    """The checks that need the solution, before any write: raises ResectionError if `cam` cannot
    show it (its parent, or a lens beyond Blender's limits)."""
    placement.local_matrix(cam, photo_problem.camera_matrix(result, scene))
    photo_problem.lens_settings(cam, result)


def place(context, cam, result, rescale=None, resolution=True):
    """Write a checked solution to `cam` (pose, lens, residuals, keyframes); returns the messages.

    resolution=False leaves the render resolution alone (a block sets it for the scene camera only;
    a single solve leaves it to the scene camera's photo, photo_setup.solved_resolution)."""
    scene = context.scene
    messages = []
    for message in (
        placement.single_user_data(cam),
        lens.single_user_clip(cam),
        photo_size.apply_rescale(cam, rescale),
        photo_setup.solved_resolution(scene, cam) if resolution else None,
        photo_setup.other_scenes_note(scene, cam),
        photo_problem.shift_note(cam, result),
        photo_problem.apply_result(cam, result),
        placement.keyframe(cam, scene.frame_current),
        lens.show_undistorted(cam, result),
        photo_setup.fit_background(cam),
        mesh_points.reproject_derived(context, cam),
    ):
        if message:
            messages.append(message)
    return messages


def diagnose(context, cam):
    """What the core says before solving: [error] or its warnings (cheap: no solve)."""
    try:
        data = photo_problem.problem_input(cam, context.scene, detect_outliers=False, update=False)
        placement.check(cam)
        photo_size.stale_picks(cam, data)
        return diagnose_json(data)
    except ResectionError as exc:
        return [str(exc)]


def summary(result):
    """One line for the status bar and the report (result_text.py)."""
    return result_text.status(result, rpt_)


def export(cam, path, fmt, overwrite=False):
    """Write the stored result of `cam` in an export format (core/formats/exports.py); returns the paths.

    Refuses (ResectionError, nothing written) an unknown format, a path that is a folder where a
    file is written, and an existing export unless overwrite=True (the operator passes True once
    Blender's file browser has asked). Any OSError comes back as a ResectionError."""
    result = photo_problem.last_result(cam)
    if result is None:
        raise ResectionError(rpt_("'{}' has not been solved yet: solve it before exporting").format(cam.name))
    if fmt not in exports.FORMATS:
        raise ResectionError(
            rpt_("unknown export format {fmt!r}: use one of {}").format(", ".join(exports.FORMATS), fmt=fmt)
        )
    target = Path(bpy.path.abspath(path))
    image = cam.photo_match.image
    name = (bpy.path.basename(image.filepath) or image.name) if image is not None else "photo.jpg"
    written = exports.write(
        result, str(target), fmt, image_size=result.get("image_size"), image_name=name, overwrite=overwrite
    )
    return [str(p) for p in written]
