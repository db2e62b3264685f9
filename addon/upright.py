# SPDX-License-Identifier: GPL-3.0-or-later
"""A photo turned upright as its EXIF Orientation says, for a photo match of a phone photo stored on
its side: Blender shows the stored pixels (exif.py), so the copy holds them turned and is packed
into the .blend (nothing is written next to the user's photo).

EXIF 2.32, section 4.6.4 (Orientation, tag 274) tells where the stored 0th row and 0th column lie
when displayed; here each value is the operations that take the stored pixels (top row first) to
the displayed ones, applied in order: flip the rows (v), flip the columns (u), transpose (swap u
and v). The same operations move a pixel position (the principal point), so the two never differ.
"""

import os

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from . import exif, photo_editor, photo_setup, photo_size, state

OPERATIONS = {
    2: ("flip_u",),  # 0th row at the top, 0th column on the right: mirrored
    3: ("flip_v", "flip_u"),  # bottom, right: turned 180 degrees
    4: ("flip_v",),  # bottom, left: mirrored upside down
    5: ("transpose",),  # left, top
    6: ("flip_v", "transpose"),  # right, top: stored a quarter turn anticlockwise (a phone upright)
    7: ("flip_v", "flip_u", "transpose"),  # right, bottom
    8: ("flip_u", "transpose"),  # left, bottom
}


def turned_pixels(stored, orientation):
    """The displayed pixels (rows, columns, channels; top row first) of the stored ones."""
    out = stored
    for op in OPERATIONS[orientation]:
        if op == "flip_v":
            out = out[::-1]
        elif op == "flip_u":
            out = out[:, ::-1]
        else:
            out = out.transpose(1, 0, 2)
    return out


def turned_point(point, size, orientation):
    """A position (u right, v down, from the top-left corner, in pixels) of the stored photo of
    `size` (width, height), on the displayed photo; with the displayed size."""
    (u, v), (width, height) = point, size
    for op in OPERATIONS[orientation]:
        if op == "flip_v":
            v = height - v
        elif op == "flip_u":
            u = width - u
        else:
            u, v, width, height = v, u, height, width
    return (u, v), (width, height)


def _orientation(image):
    """The EXIF Orientation of the photo's file (2 to 8); ResectionError when it is not turned."""
    if image.get(photo_editor.TURNED_FROM):
        raise ResectionError(
            rpt_("the photo '{photo}' is already turned upright (from '{source}')").format(
                photo=image.name, source=image[photo_editor.TURNED_FROM]
            )
        )
    # A packed photo's pixels come from the packed file (the one on disk may be gone or replaced).
    packed = image.packed_file
    path = bpy.path.abspath(image.filepath, library=image.library)
    if packed is None and not os.path.isfile(path):
        raise ResectionError(
            rpt_(
                "the file '{path}' of the photo '{photo}' is missing: its EXIF Orientation cannot be read"
            ).format(path=image.filepath, photo=image.name)
        )
    info = exif.camera_focal(packed.data if packed is not None else path)
    value = (info or {}).get("orientation")
    if value not in OPERATIONS:
        raise ResectionError(
            rpt_(
                "the photo '{photo}' has no EXIF Orientation that turns it: it is shown as it displays"
            ).format(photo=image.name)
        )
    return value, info


def upright_copy(image, orientation, progress=lambda step: None):
    """A new Image of the photo's pixels turned as displayed, packed (PNG, or EXR for a float photo).
    `progress(step)` is called before each of the 3 slow steps (a 12 MP photo takes seconds)."""
    width, height = photo_size.pixel_size(image)
    try:
        pixels = np.empty(width * height * 4, dtype=np.float32)
    except MemoryError:
        raise ResectionError(
            rpt_("the photo '{photo}' ({width} x {height} px) is too large to turn in memory").format(
                photo=image.name, width=width, height=height
            )
        ) from None
    progress(0)
    image.pixels.foreach_get(pixels)
    # Blender's rows run from the bottom: top row first for the operations, and back.
    shown = turned_pixels(pixels.reshape(height, width, 4)[::-1], orientation)[::-1]
    rows, columns = shown.shape[:2]
    stem = image.name.rsplit(".", 1)[0] if "." in image.name else image.name
    copy = bpy.data.images.new(f"{stem} (upright)", columns, rows, alpha=True, float_buffer=image.is_float)
    copy[photo_editor.TURNED_FROM] = image.name
    try:
        if not image.is_float or image.colorspace_settings.is_data:
            # A float photo's pixels are scene linear once loaded, as the float copy's are by default.
            copy.colorspace_settings.name = image.colorspace_settings.name
        copy.alpha_mode = image.alpha_mode
        progress(1)
        copy.pixels.foreach_set(np.ascontiguousarray(shown).ravel())
        progress(2)
        copy.pack()
    except (RuntimeError, MemoryError) as exc:
        bpy.data.images.remove(copy)  # never half a change
        raise ResectionError(
            rpt_("the photo '{photo}' could not be turned: {error}").format(photo=image.name, error=exc)
        ) from None
    return copy


def _earlier_copy(image, size):
    """The upright copy of `size` (width, height) another photo match of the same photo already made
    (one copy a photo), or None."""
    for other in bpy.data.images:
        if (
            other.get(photo_editor.TURNED_FROM) == image.name
            and other.library is None
            and other.packed_file is not None
            and state.image_size(other) == size
        ):
            return other
    return None


def turn_upright(context, cam):
    """Replace the photo of a photo match without pairs by its upright copy; returns the report."""
    linked = state.linked_note(cam)
    if linked:
        raise ResectionError(linked)
    pm = cam.photo_match
    if len(pm.points) or len(pm.lines):
        raise ResectionError(
            rpt_(
                "photo match '{camera}' has pairs or lines picked on the photo as stored: turn it upright "
                "before picking (remove them first)"
            ).format(camera=cam.name)
        )
    old = pm.image
    if old is None:
        raise ResectionError(rpt_("photo match '{camera}' has no photo").format(camera=cam.name))
    value, info = _orientation(old)
    old_size = photo_size.pixel_size(old)
    (u0, v0), size = turned_point(tuple(pm.principal_point), old_size, value)
    copy = _earlier_copy(old, size)
    if copy is None:
        wm = context.window_manager
        wm.progress_begin(0, 3)
        try:
            copy = upright_copy(old, value, wm.progress_update)
        finally:
            wm.progress_end()
    for bg in cam.data.background_images:
        if bg.source == "IMAGE" and bg.image == old:
            bg.image, bg.show_background_image = copy, True
        elif bg.source == "MOVIE_CLIP":
            bg.show_background_image = False  # an undistorted view of the photo as stored
    pm.clip = None
    pm.image = copy
    pm.principal_point = (u0, v0)
    photo_size.record(cam, size)
    if pm.lens_group == photo_setup.exif_lens_group(info, old_size):
        # The default group names the photo's size: the upright photo's lens is a lens of that size.
        pm.lens_group = photo_setup.exif_lens_group(info, size)
    pm.orientation_note = ""
    return rpt_(
        "Photo turned upright (EXIF Orientation {value}): '{copy}', {width} x {height} px, is packed in the "
        ".blend and used instead of '{photo}'"
    ).format(value=value, copy=copy.name, width=size[0], height=size[1], photo=old.name)
