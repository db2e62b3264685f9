# SPDX-License-Identifier: GPL-3.0-or-later
"""Images of a solved photo match: the photo, a render through the solved camera, and the overlay.

Used by `make demo` (build/demo/overlay.png). Pixels are numpy arrays (height, width, 4), float in
0..1, rows bottom-up as Blender keeps them. The overlay is drawn with the same code as the Image
Editor overlay, into a GPU offscreen buffer; headless, the GPU is usable once a render has run.
"""

import contextlib
import os

import bpy
import gpu
import numpy as np
from bpy.app.translations import pgettext_iface as iface_
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Matrix

from ..core import ResectionError
from . import overlay, photo_problem, photo_setup, png_writer, result_text, state


def image_pixels(image):
    """An image's pixels as (height, width, 4) floats, rows bottom-up."""
    width, height = state.image_size(image)
    buf = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(buf)
    return buf.reshape(height, width, 4).astype(np.float64)


def save_png(pixels, path):
    """Write (height, width, 4) floats (rows bottom-up) as an 8-bit PNG."""
    height, width = pixels.shape[:2]
    img = bpy.data.images.new(os.path.basename(path), width, height, alpha=True)
    try:
        img.pixels.foreach_set(np.clip(pixels, 0.0, 1.0).astype(np.float32).ravel())
        img.filepath_raw = path
        img.file_format = "PNG"
        img.save()
    finally:
        bpy.data.images.remove(img)


def render_through(scene, cam, path, engine="BLENDER_WORKBENCH"):
    """Render the scene through `cam` at the photo's size into a PNG; restores the settings after."""
    render = scene.render
    size = state.image_size(cam.photo_match.image)
    settings = [
        (scene, "camera", cam),
        (render, "engine", engine),
        (render, "resolution_x", size[0]),
        (render, "resolution_y", size[1]),
        (render, "resolution_percentage", 100),
        (render, "filepath", path),
        (render.image_settings, "file_format", "PNG"),
        (render, "film_transparent", False),
        (scene.view_settings, "view_transform", "Standard"),
    ]
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in settings]
    try:
        for owner, name, value in settings:
            setattr(owner, name, value)
        bpy.ops.render.render(write_still=True)
    finally:
        for owner, name, value in saved:
            setattr(owner, name, value)
    image = bpy.data.images.load(path)
    try:
        return image_pixels(image)
    finally:
        bpy.data.images.remove(image)


@contextlib.contextmanager
def _overlay_framebuffer(cam, scene, residual_scale=None, caption=()):
    """A bound GPU framebuffer (the photo's size) holding the overlay on transparent black, and an
    optional caption (lines of text on a dark band along the bottom); freed on exit."""
    width, height = state.image_size(cam.photo_match.image)
    pm = cam.photo_match
    old_scale = pm.residual_scale
    if residual_scale is not None:
        pm.residual_scale = residual_scale
    try:
        geo = overlay.geometry(cam, scene, lambda u, v: (u, height - v))
    finally:
        pm.residual_scale = old_scale
    offscreen = gpu.types.GPUOffScreen(width, height)
    try:
        with offscreen.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0))
            with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
                gpu.matrix.load_matrix(Matrix.Identity(4))
                gpu.matrix.load_projection_matrix(
                    Matrix(((2 / width, 0, 0, -1), (0, 2 / height, 0, -1), (0, 0, -1, 0), (0, 0, 0, 1)))
                )
                overlay.draw_geometry(geo)
                if caption:
                    depth = gpu.state.depth_test_get()
                    gpu.state.depth_test_set("NONE")  # a render may have left it on (bpy 4.2)
                    _draw_caption(caption, width)
                    gpu.state.depth_test_set(depth)
            yield fb
    finally:
        offscreen.free()


def overlay_pixels(cam, scene, residual_scale=None, caption=()):
    """The overlay as (height, width, 4) float64 in 0..1, rows bottom-up (see _overlay_framebuffer)."""
    width, height = state.image_size(cam.photo_match.image)
    with _overlay_framebuffer(cam, scene, residual_scale, caption) as fb:
        data = fb.read_color(0, 0, width, height, 4, 0, "FLOAT")
        data.dimensions = width * height * 4
        return np.array(data, dtype=np.float64).reshape(height, width, 4)


def _read_band(fb, bottom, rows, width):
    """Rows bottom .. bottom + rows of the framebuffer as (rows, width, 4) uint8."""
    data = gpu.types.Buffer("UBYTE", width * rows * 4)
    fb.read_color(0, bottom, width, rows, 4, 0, "UBYTE", data=data)
    flat = np.frombuffer(data, dtype=np.uint8) if _buffer_protocol(data) else np.array(data, dtype=np.uint8)
    return flat.reshape(rows, width, 4)


def _buffer_protocol(data):
    try:
        memoryview(data)
    except TypeError:
        return False
    return True


CAPTION_SIZE = 15  # points; each line is 1.5 times that high


def _draw_caption(lines, width):
    """A dark band with the caption's lines along the bottom (drawn into the bound framebuffer)."""
    import blf
    from gpu_extras.batch import batch_for_shader

    line_height = int(CAPTION_SIZE * 1.5)
    band = line_height * len(lines) + 12
    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    gpu.state.blend_set("ALPHA")
    quad = [(0, 0, 0), (width, 0, 0), (width, band, 0), (0, 0, 0), (width, band, 0), (0, band, 0)]
    batch = batch_for_shader(shader, "TRIS", {"pos": quad})
    shader.uniform_float("color", (0.0, 0.0, 0.0, 0.75))
    batch.draw(shader)
    blf.size(0, CAPTION_SIZE)
    blf.color(0, 1.0, 1.0, 1.0, 1.0)
    for i, line in enumerate(reversed(lines)):
        blf.position(0, 10, 8 + i * line_height, 0)
        blf.draw(0, line)
    gpu.state.blend_set("NONE")


def caption_lines(cam, result):
    """The caption of a report image: what was solved, how well, and how sure (result_text.py)."""
    return result_text.caption(result, cam.name, cam.photo_match.residual_scale, iface_)


def ensure_gpu(scene, camera=None):
    """Make the GPU usable headless: Blender's GPU module works there after one render (through the
    scene camera, else `camera`). That render leaves its "Render Result" image in bpy.data: removed
    again, so a report image (written or failed) leaves bpy.data as it was."""
    try:
        gpu.types.GPUOffScreen(4, 4).free()
        return
    except Exception:  # noqa: BLE001  (the GPU module raises for "not available in background mode")
        pass
    render = scene.render
    saved = (
        scene.camera,
        render.engine,
        render.resolution_x,
        render.resolution_y,
        render.resolution_percentage,
    )
    results = {image.name for image in bpy.data.images if image.type == "RENDER_RESULT"}
    try:
        scene.camera = scene.camera or camera
        if scene.camera is None:
            raise RuntimeError("the scene needs a camera to render")
        render.engine = "BLENDER_WORKBENCH"
        render.resolution_x = render.resolution_y = 4
        render.resolution_percentage = 100
        bpy.ops.render.render()
    finally:
        for image in [i for i in bpy.data.images if i.type == "RENDER_RESULT" and i.name not in results]:
            bpy.data.images.remove(image)
        (
            scene.camera,
            render.engine,
            render.resolution_x,
            render.resolution_y,
            render.resolution_percentage,
        ) = saved


def write_for(cam, scene, path):
    """The report image of a solved photo match at `path` (Blender's // for the .blend's folder);
    returns the path. ResectionError if it was never solved, the path cannot name a file, or writing
    fails."""
    path = photo_setup.file_path(path, "report image")
    result = photo_problem.last_result(cam)
    if result is None:
        raise ResectionError(
            rpt_("'{}' has not been solved yet: solve it before writing a report image").format(cam.name)
        )
    photo_problem.photo_size_px(cam)  # the photo it is drawn on: deleted or its file missing?
    try:
        return write_report(cam, scene, bpy.path.abspath(path), result)
    except OSError as exc:
        raise ResectionError(
            rpt_("cannot write the report image {path}: {}").format(exc.strerror or exc, path=path)
        ) from None


def write_report(cam, scene, path, result):
    """The report image: the photo with picks, reprojections, residual vectors, names and a caption.

    Memory stays near 30 bytes a pixel above what Blender holds already (it was 165): the photo as
    float32 (the only form Blender hands its pixels over in) and the GPU's offscreen buffer; the
    overlay is read back, composited in place and written as PNG rows a band at a time."""
    ensure_gpu(scene, cam)
    image = cam.photo_match.image
    width, height = state.image_size(image)
    photo = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(photo)
    photo = photo.reshape(height, width, 4)
    caption = caption_lines(cam, result)
    with (
        _overlay_framebuffer(cam, scene, caption=caption) as fb,
        png_writer.Writer(path, width, height) as png,
    ):
        # Blender's rows are bottom-up, a PNG's top-down: bands from the top, rows reversed.
        for top in range(height, 0, -BAND_ROWS):
            bottom = max(0, top - BAND_ROWS)
            over = _read_band(fb, bottom, top - bottom, width).astype(np.float32) / 255.0
            band = photo[bottom:top, :, :3]
            alpha = over[..., 3:4]
            band *= 1.0 - alpha
            band += over[..., :3] * alpha
            np.clip(band, 0.0, 1.0, out=band)
            png.rows((band[::-1] * 255.0 + 0.5).astype(np.uint8))
    return path


BAND_ROWS = 128


def composite(background, layer):
    """layer over background (straight alpha), both (height, width, 4)."""
    alpha = layer[..., 3:4]
    out = background.copy()
    out[..., :3] = layer[..., :3] * alpha + background[..., :3] * (1.0 - alpha)
    out[..., 3] = 1.0
    return out


def match_overlay(cam, scene, render_path, mix=0.5, residual_scale=None):
    """The photo with a render through the solved camera blended over it, and the overlay on top."""
    photo = image_pixels(cam.photo_match.image)
    render = render_through(scene, cam, render_path)
    blended = photo.copy()
    blended[..., :3] = (1.0 - mix) * photo[..., :3] + mix * render[..., :3]
    blended[..., 3] = 1.0
    return composite(blended, overlay_pixels(cam, scene, residual_scale))
