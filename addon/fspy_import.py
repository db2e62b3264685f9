# SPDX-License-Identifier: GPL-3.0-or-later
"""Importing an fSpy project (.fspy): its photo, lines and settings become a photo match, solved.

The Blender side only. The file is read and converted (core/formats/fspy_file.py, then
core/formats/fspy_input.py: the lines, principal point, focal length, roll, origin and reference
distance as our solve input, and fSpy's own camera) before anything is created, so a refused file
leaves the scene untouched. Then:

- the photo is written next to the .blend (or to the temporary folder when the .blend is not saved)
  and packed into the .blend;
- that input is written into the photo match's PropertyGroups, as the Draw Lines tool and the panel
  would have set it (fSpy's reference keeps its anchor: its handles are where the user put them);
  without a reference distance, fSpy's default scale is kept (the core's reference of one unit);
- the camera is placed where fSpy puts it, then solved by our least squares (the same camera for
  fSpy's two segments per vanishing point, now with standard errors).
fSpy's world axes are Blender's; fSpy's reference unit is converted to the scene's length unit.
"""

import contextlib
import os
import tempfile

import bpy
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.formats import fspy_input
from ..core.formats.fspy_file import load_fspy
from . import camera_model, photo_problem, photo_setup, placement, solving, state
from .line_tool import add_line

EXTENSIONS = {"png": ".png", "jpeg": ".jpg"}


def read(path):
    """The FspyProject of an .fspy file with its photo; raises ResectionError naming what is wrong."""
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
    return project


def metres_to_scene(scene):
    """Blender units per metre in this scene (its unit scale); 1 without a unit system."""
    units = scene.unit_settings
    return 1.0 if units.system == "NONE" or units.scale_length <= 0 else 1.0 / units.scale_length


def scale_to_scene(project, scene):
    """Blender units per fSpy unit: its reference unit in the scene's, 1 for 'No unit' or no reference."""
    per_unit = project.reference.metres_per_unit
    return 1.0 if project.reference.axis is None or per_unit is None else per_unit * metres_to_scene(scene)


def _write_photo(project, stem):
    """The photo's bytes as a file next to the .blend (or in the temporary folder): (its path, True
    when written now, False when an earlier import's file of the same bytes is reused)."""
    folder = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else tempfile.gettempdir()
    ext = EXTENSIONS[project.image_format]
    path, k = os.path.join(folder, stem + ext), 1
    while os.path.exists(path):
        with open(path, "rb") as f:
            if f.read() == project.image:
                return path, False  # the same photo, written by an earlier import
        k += 1
        path = os.path.join(folder, f"{stem}.{k:03d}{ext}")
    try:
        with open(path, "wb") as f:
            f.write(project.image)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.remove(path)  # a part written before the disk filled: not left behind
        raise ResectionError(
            rpt_(
                "the photo inside cannot be written to {folder} ({reason}), where it is kept beside the "
                ".blend: save the .blend in a folder you can write to, then import again"
            ).format(folder=folder, reason=exc.strerror or exc)
        ) from None
    return path, True


def _load_photo(project, stem):
    """The photo inside as a Blender Image; a photo Blender cannot read (damaged after its header) is
    refused without leaving the file written for it."""
    path, written = _write_photo(project, stem)
    try:
        return photo_setup.load_image(path)
    except ResectionError:
        if written:
            with contextlib.suppress(OSError):
                os.remove(path)
        raise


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


def _write_input(cam, data, fspy, scale):
    """The core's solve input of the project (fspy_input.convert) as the photo match's settings;
    positions in pixels, lengths times ``scale`` (Blender units per fSpy unit)."""
    pm = cam.photo_match
    priors = data["priors"]
    pm.signed_directions = bool(data.get("signed_directions", False))  # fSpy's axis signs are meant
    for line in data["lines"]:
        a, b = line["endpoints"]
        add_line(cam, tuple(a), tuple(b), direction=line["direction"])
    pm.solve_focal = "focal_length" not in priors  # else held at fSpy's, the lens _place_fspy sets
    pp = priors.get("principal_point")
    pm.solve_principal_point = bool(data.get("solve", {}).get("principal_point", False))
    pm.use_image_centre = pp is not None and "value" not in pp
    # A solved principal point starts from fSpy's (the orthocentre of its three vanishing points).
    pm.principal_point = tuple(pp["value"]) if pp and "value" in pp else tuple(fspy.principal_point_px)
    if "roll" in priors:
        pm.priors.use_roll = True
        pm.priors.roll_deg, pm.priors.roll_sigma_deg = priors["roll"]["value"], priors["roll"]["sigma"]
    ref = pm.reference
    ref.use_origin, ref.origin = True, tuple(priors["origin"]["image"])
    distance = priors["reference"]
    ref.use_distance, ref.axis = True, distance["axis"]
    ref.point_a, ref.point_b = (tuple(p) for p in distance["image"])
    ref.use_anchor = "anchor" in distance
    if ref.use_anchor:
        ref.anchor = tuple(distance["anchor"])
    ref.length, ref.sigma = distance["length"] * scale, distance["sigma"] * scale


def import_fspy(context, path):
    """A photo match from an fSpy project, placed as fSpy places it, then solved by least squares.

    Returns (camera, fSpy's camera, our result or None, messages); raises ResectionError (the scene
    untouched) for a file that cannot be read or solved by fSpy's construction."""
    scene = context.scene
    project = read(path)
    converted = fspy_input.convert(project, keep_default_scale=True)
    fspy = converted.camera
    stem = os.path.splitext(os.path.basename(path))[0] or "fSpy"
    placement_scale = scale_to_scene(project, scene)
    messages = [rpt_(w) for w in converted.warnings]  # the default scale kept is one of them
    sensor = (
        max(project.sensor.width_mm, project.sensor.height_mm),
        min(project.sensor.width_mm, project.sensor.height_mm),
    )
    try:  # the last check before the first change: can a Blender camera show fSpy's focal length?
        minimum = bpy.types.Camera.bl_rna.properties["lens"].hard_min
        camera_model.fit_lens(fspy.focal_px, "AUTO", *sensor, *fspy.image_size, minimum=minimum)
    except ValueError as exc:
        raise ResectionError(str(exc)) from None

    image = _load_photo(project, stem)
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
    _write_input(cam, converted.data, fspy, placement_scale)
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
