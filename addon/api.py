# SPDX-License-Identifier: GPL-3.0-or-later
"""Scripting API for ``blender --background`` scripts (``bl_ext.<repo>.photo_resection.addon.api``).

Example (see README.md for a runnable version)::

    import importlib
    api = importlib.import_module("bl_ext.user_default.photo_resection.addon.api")
    cam = api.new_photo_match("/path/to/photo.jpg")
    for name, xyz, uv in my_points:
        api.add_image_point(cam, api.add_control_point(name, xyz), uv)
    result = api.solve(cam)      # the core's solve_json dict; raises ResectionError on bad input
    print(result["rms"], result["position"])

Several photos in one adjustment: tie points (position unknown) are paired like control points,
then ``api.solve_block()`` places every camera and moves every tie point's Empty::

    tie = api.add_tie_point("corner")
    api.add_image_point(cam_a, tie, uv_a)
    api.add_image_point(cam_b, tie, uv_b)
    block = api.solve_block()    # the core's adjust_json dict

Pixel coordinates are the core's "px" convention: origin at the photo's top-left corner, v down.
"""

import bpy
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from . import (
    bake_texture,
    block,
    block_export,
    colmap_import,
    fspy_import,
    line_tool,
    measure,
    photo_setup,
    properties,
    report_image,
    solving,
    state,
    upright,
)
from . import project_photo as project_photo_module

__all__ = [
    "ResectionError",
    "add_control_point",
    "add_image_point",
    "add_line",
    "add_tie_point",
    "bake_photo_texture",
    "export_block_colmap",
    "export_camera",
    "export_gcp_list",
    "import_colmap",
    "image_points",
    "import_control_points",
    "import_fspy",
    "measure_tie_points",
    "new_photo_match",
    "turn_upright",
    "project_photo",
    "solve",
    "solve_block",
    "write_report_image",
]


def add_control_point(name, location):
    """An Empty marked as control point at that world location (in the "Control Points" collection).

    name is kept exactly (see README, Names); location three finite numbers, else ResectionError."""
    return photo_setup.add_control_point(bpy.context, name, location)


def add_tie_point(name, location=None):
    """An Empty marked as tie point (in the "Tie Points" collection): a point seen in several photos
    whose position solve_block finds. Pair it in each photo with add_image_point(camera, tie, uv).

    location (world, optional, the 3D cursor by default) only places the Empty until it is solved;
    name is kept exactly. A bad name or location raises ResectionError and adds nothing."""
    return photo_setup.add_tie_point(bpy.context, name, location)


def solve_block():
    """Solve every photo match of the scene in one adjustment and place every camera and tie point;
    returns the core's adjust_json dict (photos, lenses, points, sigma0, outliers, warnings).

    Photo matches with the same ``camera.photo_match.lens_group`` share one lens (an empty group: a
    lens of its own). Needs two or more photo matches; on bad input raises ResectionError and leaves
    the scene unchanged."""
    result, _ = block.solve_block(bpy.context)
    return result


def import_colmap(path, image_folder="", refine_lenses=False):
    """A COLMAP model, text or binary (its folder, cameras.txt or cameras.bin) as photo matches with
    their tie points, all or nothing; returns {"cameras", "tie_points", "warnings"}. The photos are
    looked for in image_folder, else beside the model; refine_lenses=True lets solve_block refine
    COLMAP's lenses. A bad model raises ResectionError and adds nothing."""
    model = colmap_import.read_model(path, image_folder)
    cams, ties, warnings = colmap_import.build(bpy.context, model, bool(refine_lenses))
    photo_setup.use_photo_resolution(bpy.context.scene, cams[0])
    if bpy.context.scene.camera is None:
        bpy.context.scene.camera = cams[0]
    return {"cameras": cams, "tie_points": ties, "warnings": warnings}


def export_block_colmap(folder, overwrite=False):
    """Write the block (the solved or imported photo matches, their lenses, control and placed tie
    points with their tracks) as a COLMAP text model in `folder`; returns the paths written. A folder
    that holds a model already is replaced only with overwrite=True."""
    return block_export.export_colmap(bpy.context, photo_setup.file_path(folder, "export"), overwrite)


def export_gcp_list(path, crs, overwrite=False):
    """Write the block's control points with their image points as OpenDroneMap's gcp_list.txt in the
    projected coordinate system `crs` (EPSG:<code>, a PROJ string or WGS84 UTM <zone><N|S>); returns the
    path. An existing file is replaced only with overwrite=True."""
    return block_export.export_gcp_list(bpy.context, photo_setup.file_path(path, "export"), crs, overwrite)


def measure_tie_points():
    """Intersect every tie point picked in two or more solved photos with the cameras and lenses held,
    and move its Empty there; returns {name: (world xyz, standard errors xyz or None, intersection
    angle in degrees, 3x3 covariance or None)}. Raises ResectionError, changing nothing, when none
    can be measured."""
    measured, _, _ = measure.measure(bpy.context)
    return measured


def new_photo_match(image_path):
    """The camera for that photo: background image, photo shown, render resolution set to its size."""
    image = photo_setup.load_image(image_path)
    cam = photo_setup.new_photo_match(bpy.context, image)
    photo_setup.use_photo_resolution(bpy.context.scene, cam)
    if bpy.context.scene.camera is None:
        bpy.context.scene.camera = cam
    return cam


def turn_upright(camera):
    """Replace the photo of a photo match without pairs by a copy turned as its EXIF Orientation
    displays it, packed in the .blend; the render resolution follows. Returns the report's text;
    raises ResectionError, changing nothing, when the photo is not turned or has pairs or lines."""
    cam = _camera(camera)
    text = upright.turn_upright(bpy.context, cam)
    photo_setup.use_photo_resolution(bpy.context.scene, cam)
    return text


def _object(obj, what):
    """`obj` if it is a live Blender object, else ResectionError (a removed one raises ReferenceError)."""
    try:
        if isinstance(obj, bpy.types.Object):
            obj.name  # noqa: B018  (touching a removed object raises ReferenceError)
            return obj
    except ReferenceError:
        raise ResectionError(rpt_("the {what} was deleted from the .blend").format(what=what)) from None
    raise ResectionError(rpt_("the {what} must be a Blender object, got {obj!r}").format(what=what, obj=obj))


def _objects(objects, what, listed):
    """The live Blender objects (each a `what`) of a list, tuple or other iterable `objects` (the
    `listed`), else ResectionError."""
    if isinstance(objects, (str, bytes, bpy.types.ID)) or not hasattr(objects, "__iter__"):
        raise ResectionError(
            rpt_("{listed} must be a list of Blender objects, got {objects!r}").format(
                listed=listed, objects=objects
            )
        )
    return [_object(o, what) for o in objects]


def _camera(camera):
    _object(camera, "camera")
    if not state.is_photo_match(camera):
        raise ResectionError(
            rpt_("'{}' is not a photo-match camera (use new_photo_match)").format(camera.name)
        )
    return camera


def add_image_point(camera, control_point, uv):
    """Pair control_point with the photo position uv = (u, v) pixels; returns the pair's name.

    control_point is an Empty (marked as control point if it is not yet) or None (unpaired); uv two
    finite numbers. Anything else raises ResectionError and adds nothing."""
    _camera(camera)
    pixel = photo_setup.finite_vector(uv, 2, "the image point (u, v)")
    if control_point is not None:
        _object(control_point, "control point")
        if control_point.type != "EMPTY":
            raise ResectionError(
                rpt_("'{}' is not an Empty: only Empties can be control points").format(control_point.name)
            )
    photo_setup.check_pair(camera, control_point)
    cp = control_point
    if cp is not None and not cp.photo_control.is_control and not cp.photo_control.is_tie:
        # A linked Empty already marked in its library pairs as it is; one to be marked cannot be.
        if cp.library is not None:
            raise ResectionError(rpt_("'{}' is linked from a library and cannot be marked").format(cp.name))
        photo_setup.mark_control_point(bpy.context, control_point)
    return photo_setup.add_pair(camera, control_point, pixel).name


def image_points(camera):
    """The pairs of a photo match: dicts with name, image (u, v), control_point, enabled, weight."""
    _camera(camera)
    return [
        {
            "name": p.name,
            "image": (p.image[0], p.image[1]),
            "control_point": p.control_point,
            "enabled": p.enabled,
            "weight": p.weight,
            "residual": (p.residual[0], p.residual[1]) if p.has_residual else None,
        }
        for p in camera.photo_match.points
    ]


def solve(camera):
    """Solve and place the camera; returns the core's result dict. On bad input raises
    ResectionError and leaves the camera unchanged."""
    result, _ = solving.solve_camera(bpy.context, _camera(camera))
    return result


def export_camera(camera, path, format, overwrite=False):  # noqa: A002  (the documented keyword)
    """Write the last solve of a photo match: format "json", "opencv-yaml", "opencv-json" or "colmap"
    (a folder). Returns the paths written. Raises ResectionError if the camera was never solved, the
    path is empty or a folder, a file would be replaced without overwrite=True, or writing fails."""
    return solving.export(
        _camera(camera), photo_setup.file_path(path, "export"), format, overwrite=bool(overwrite)
    )


def import_control_points(path, north_first=False):
    """Control points from a CSV or whitespace file (name, X, Y, Z, optional sigma or description),
    a Leica GSI file or a LandXML file (its CgPoints, converted to metres), all or nothing;
    north_first: name, N, E, Z. Returns the Empties added or moved. Large coordinates put the scene
    at a local origin."""
    added, moved = photo_setup.import_control_points(
        bpy.context,
        photo_setup.read_survey_file(photo_setup.file_path(path, "control-point file")),
        bool(north_first),
    )
    return added + moved


def write_report_image(camera, path):
    """A PNG of the photo with the picked points, reprojections, exaggerated residual vectors, the
    point names and a caption (RMS, sigma0, standard errors); raises if the camera was never solved."""
    return report_image.write_for(_camera(camera), bpy.context.scene, path)


def project_photo(camera, objects):
    """Give `objects` (meshes) a material showing the photo of the solved `camera` through its lens
    (focal length, shift, distortion), masked where the camera does not see the surface; returns
    (material, the objects that got it: meshes without faces are left out). Raises ResectionError,
    changing nothing, if the camera was never solved or no object has a surface."""
    cam = _camera(camera)
    objs = _objects(objects, "object", rpt_("the objects to project the photo onto"))
    mat, targets, _faceless = project_photo_module.project(bpy.context, cam, objs)
    return mat, targets


def bake_photo_texture(cameras, object, size):  # noqa: A002  (the documented keyword)
    """Bake the photos of the solved `cameras` into the UV map of the mesh `object` (a new one by
    Smart UV Project if it has none it can use) as a size x size image packed in the .blend, and
    give the object a material showing it; returns the image. Raises ResectionError on bad input."""
    cams = [_camera(c) for c in _objects(cameras, "camera", rpt_("the cameras to bake from"))]
    obj = _object(object, "object")
    image, _mat, _notes = bake_texture.bake(bpy.context, cams, obj, size)
    return image


AXIS_DIRECTIONS = tuple(d for d, *_ in properties.DIRECTIONS if d != "POINTS")


def add_line(camera, start, end, direction="x"):
    """A line on the photo from pixel `start` to pixel `end` (u, v) along a world axis ("x", "-x",
    ... "-z"; the sign as the Draw Lines tool reads it, see README); returns its name.

    Anything else (not numbers, equal endpoints, another direction) raises ResectionError and adds
    nothing. Lines solve with api.solve like pairs, with the origin, reference and priors of
    ``camera.photo_match.reference`` and ``.priors``."""
    _camera(camera)
    a = photo_setup.finite_vector(start, 2, "the line's start (u, v)")
    b = photo_setup.finite_vector(end, 2, "the line's end (u, v)")
    if a == b:
        raise ResectionError(rpt_("a line needs two distinct endpoints, got {a} twice").format(a=a))
    if direction not in AXIS_DIRECTIONS:
        raise ResectionError(
            rpt_("direction must be one of {names}, got {d!r}").format(
                names=", ".join(AXIS_DIRECTIONS), d=direction
            )
        )
    return line_tool.add_line(camera, a, b, direction=direction).name


def import_fspy(path):
    """A photo match from an fSpy project (.fspy), placed as fSpy places it and solved by least
    squares; returns the camera. A file that cannot be read raises ResectionError, nothing changed."""
    cam, _, _, _ = fspy_import.import_fspy(bpy.context, photo_setup.file_path(path, "fSpy project"))
    return cam
