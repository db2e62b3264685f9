# SPDX-License-Identifier: GPL-3.0-or-later
"""Importing an fSpy project (.fspy): its photo, lines and settings become a photo match, solved.

The file is read and fSpy's own camera computed (core/formats/fspy_file.py, core/closed_forms/
fspy_camera.py) before anything is created, so a refused file leaves the scene untouched. Then:

- the photo is written next to the .blend (or to the temporary folder when the .blend is not saved)
  and packed into the .blend;
- each vanishing point's segments become lines along their axis (the third vanishing point's too
  when fSpy found the principal point from it); the principal point mode becomes the principal point
  held at the centre, held at fSpy's manual point, or solved;
- the origin becomes the origin pixel; the scale becomes a reference distance from the origin along
  the reference axis (fSpy's handles lie on a line through an anchor that need not be the origin;
  the segment from the origin along the same axis, of the same length, seen by fSpy's camera, fixes
  the same scale). Without a reference distance fSpy puts the origin 10 units in front of the camera:
  that scale is kept the same way, along the first vanishing point's axis;
- the camera is placed where fSpy puts it, then solved by our least squares (the same camera for
  fSpy's two segments per vanishing point, now with standard errors).
fSpy's world axes are Blender's; fSpy's reference unit is converted to the scene's length unit.
"""

import os
import tempfile

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.adjustment.priors import roll_deg
from ..core.closed_forms import vanishing
from ..core.closed_forms.fspy_camera import camera_from_fspy
from ..core.formats.fspy_file import load_fspy
from ..core.geometry import image_projection
from . import camera_model, photo_problem, photo_setup, placement, solving, state
from .line_tool import add_line

EXTENSIONS = {"png": ".png", "jpeg": ".jpg"}


def read(path):
    """(project, fSpy's camera) of an .fspy file; raises ResectionError naming what is wrong."""
    path = photo_setup.file_path(path, rpt_("fSpy project"))
    project = load_fspy(bpy.path.abspath(path))
    if project.image is None:
        raise ResectionError(
            rpt_("{name} holds no photo: open it in fSpy, load the photo and save again").format(
                name=os.path.basename(path)
            )
        )
    if project.image_format not in EXTENSIONS or project.image_size is None:
        raise ResectionError(
            rpt_("{name}: the photo inside is not a PNG or JPEG whose size can be read").format(
                name=os.path.basename(path)
            )
        )
    return project, camera_from_fspy(project)


def metres_to_scene(scene):
    """Blender units per metre in this scene (its unit scale); 1 without a unit system."""
    units = scene.unit_settings
    return 1.0 if units.system == "NONE" or units.scale_length <= 0 else 1.0 / units.scale_length


def scale_to_scene(project, scene):
    """Blender units per fSpy unit: its reference unit in the scene's, 1 for 'No unit' or no reference."""
    per_unit = project.reference.metres_per_unit
    return 1.0 if project.reference.axis is None or per_unit is None else per_unit * metres_to_scene(scene)


def reference_segment(project, fspy):
    """(axis, [pixel of the origin, pixel along the axis], length in fSpy units): the scale as a
    segment from the origin along an axis, as fSpy's camera sees it."""
    ref = project.reference
    axis = (ref.axis or project.vanishing_points[0].axis).lstrip("-")
    length = ref.distance if ref.axis is not None else 1.0
    world = np.array([[0.0, 0.0, 0.0], length * vanishing.axis_vector(axis)])
    pixels = image_projection.world_to_pixel(
        world,
        fspy.station,
        fspy.cam_to_world,
        fspy.focal_px,
        fspy.principal_point_px,
        fspy.image_size,
        (0, 0, 0),
    )
    if not np.all(np.isfinite(pixels)):
        raise ResectionError(
            rpt_("the reference distance along {axis} is behind fSpy's camera: move it in fSpy").format(
                axis=axis.upper()
            )
        )
    return axis, pixels.tolist(), length


def _write_photo(project, stem):
    """The photo's bytes as a file next to the .blend (or in the temporary folder); its path."""
    folder = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else tempfile.gettempdir()
    ext = EXTENSIONS[project.image_format]
    path, k = os.path.join(folder, stem + ext), 1
    while os.path.exists(path):
        with open(path, "rb") as f:
            if f.read() == project.image:
                return path  # the same photo, written by an earlier import
        k += 1
        path = os.path.join(folder, f"{stem}.{k:03d}{ext}")
    with open(path, "wb") as f:
        f.write(project.image)
    return path


def _place_fspy(scene, cam, fspy, scale):
    """Put `cam` where fSpy puts its camera (pose, lens, shift); nothing else."""
    size = fspy.image_size
    pose = {"rotation": fspy.cam_to_world.tolist(), "position": (scale * fspy.station).tolist()}
    placement.write_pose(cam, photo_problem.camera_matrix(pose, scene))
    lens, sensor_width, sensor_height, _ = photo_problem.lens_settings(
        cam, {"focal_length": fspy.focal_px, "image_size": size}
    )
    cam.data.sensor_width, cam.data.sensor_height, cam.data.lens = sensor_width, sensor_height, lens
    u0, v0 = fspy.principal_point_px
    cam.data.shift_x, cam.data.shift_y = camera_model.shift_from_principal_point(u0, v0, "AUTO", *size)


def import_fspy(context, path):
    """A photo match from an fSpy project, placed as fSpy places it, then solved by least squares.

    Returns (camera, fSpy's camera, our result or None, messages); raises ResectionError (the scene
    untouched) for a file that cannot be read or solved by fSpy's construction."""
    scene = context.scene
    project, fspy = read(path)
    axis, ref_px, ref_length = reference_segment(project, fspy)
    stem = os.path.splitext(os.path.basename(path))[0] or "fSpy"
    placement_scale = scale_to_scene(project, scene)
    messages = list(project.warnings) + list(fspy.warnings)
    sensor = (
        max(project.sensor.width_mm, project.sensor.height_mm),
        min(project.sensor.width_mm, project.sensor.height_mm),
    )
    try:  # the last check before the first change: can a Blender camera show fSpy's focal length?
        minimum = bpy.types.Camera.bl_rna.properties["lens"].hard_min
        camera_model.fit_lens(fspy.focal_px, "AUTO", *sensor, *fspy.image_size, minimum=minimum)
    except ValueError as exc:
        raise ResectionError(str(exc)) from None

    image = photo_setup.load_image(_write_photo(project, stem))
    image.pack()
    cam = photo_setup.new_photo_match(context, image, name=stem)
    data = cam.data
    # fSpy's sensor: its longer side on the photo's longer side (Blender's 'AUTO' fit does so).
    data.sensor_fit = "AUTO"
    data.sensor_width, data.sensor_height = sensor
    pm = cam.photo_match
    pm.focal_unknown = False
    pm.focal_source = rpt_("from the fSpy project {name}").format(name=os.path.basename(path))
    pm.exif_note = ""
    pm.solve_focal = project.calibration_mode == 2
    w, h = fspy.image_size
    mode = project.principal_point_mode
    pm.use_image_centre = mode == "centre"
    pm.principal_point = tuple(fspy.principal_point_px) if mode != "centre" else (w / 2.0, h / 2.0)
    pm.solve_principal_point = mode == "third-vanishing-point"
    sets = list(project.vanishing_points)
    if mode == "third-vanishing-point":
        sets.append(project.third_vanishing_point)
    for lines in sets:
        for a, b in project.to_pixels(lines.segments).tolist():
            add_line(cam, tuple(a), tuple(b), direction=lines.axis)
    if project.calibration_mode == 1:
        # fSpy's one-point mode: its known focal length, held, and its horizon as the roll of fSpy's
        # camera (the core's definition), held: with the one vanishing point they fix the rotation.
        pm.priors.use_roll = True
        pm.priors.roll_deg = roll_deg(fspy.cam_to_world)
        pm.priors.roll_sigma_deg = 0.0
    ref = pm.reference
    ref.use_origin, ref.origin = True, tuple(project.to_pixels(project.origin))
    ref.use_distance, ref.axis = True, axis
    ref.point_a, ref.point_b = ref_px[0], ref_px[1]
    ref.length, ref.sigma = ref_length * placement_scale, 0.0
    if project.reference.axis is None:
        messages.append(
            rpt_(
                "The fSpy project has no reference distance: its scale is fSpy's default (the origin 10 "
                "units in front of the camera), kept as a reference distance of 1 along {axis}"
            ).format(axis=axis.upper())
        )
    _place_fspy(scene, cam, fspy, placement_scale)
    photo_setup.use_photo_resolution(scene, cam)
    result = None
    try:
        result, notes = solving.solve_camera(context, cam)
        messages += notes
    except ResectionError as exc:
        messages.append(
            rpt_("The least-squares solve failed ({error}); the camera is fSpy's").format(error=str(exc))
        )
    state.tag_redraw(context)
    return cam, fspy, result, messages
