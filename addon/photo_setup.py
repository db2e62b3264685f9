# SPDX-License-Identifier: GPL-3.0-or-later
"""Creating photo matches and control points (shared by the operators and the scripting API)."""

import math
import os

import bpy
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Vector

from ..core import ResectionError
from ..core.formats import survey_files
from . import camera_model, exif, georef, photo_size, state
from .reporting import shown_names

DEFAULT_SENSOR_WIDTH = 36.0
# The name a control point was given (imported, or passed to add_control_point), exactly: Blender's
# object name may differ (a ".001" suffix when the name is taken, shortened past its length limit).
SOURCE_NAME = "photo_resection_name"


def object_name_limit():
    """Bytes an object name holds: 63 up to Blender 4.x, 255 from 5.0 (longer names are shortened)."""
    return 255 if bpy.app.version >= (5, 0, 0) else 63


def check_name(name):
    """Raise ResectionError for a control-point name Blender cannot hold (not text, empty, a NUL)."""
    if not isinstance(name, str) or not name.strip():
        raise ResectionError(rpt_("a control point needs a name (text), got {name!r}").format(name=name))
    if "\x00" in name:
        raise ResectionError(
            rpt_(
                "the name {name!r} holds a NUL character, which Blender cannot store (it would cut the "
                "name there): remove it"
            ).format(name=name)
        )


def finite_vector(value, n, what):
    """`value` as a tuple of n finite floats; raises ResectionError saying what was given instead."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != n:
        raise ResectionError(
            rpt_("{what} must be {n} numbers, got {value!r}").format(what=what, n=n, value=value)
        )
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) and not hasattr(v, "__float__"):
            raise ResectionError(
                rpt_("{what} must be {n} numbers, got {value!r}").format(what=what, n=n, value=value)
            )
        try:
            f = float(v)
        except (TypeError, ValueError, OverflowError):
            raise ResectionError(
                rpt_("{what} must be {n} numbers, got {value!r}").format(what=what, n=n, value=value)
            ) from None
        if not math.isfinite(f):
            raise ResectionError(
                rpt_("{what} must be finite numbers, got {value!r}").format(what=what, value=value)
            )
        out.append(f)
    return tuple(out)


def file_path(path, what):
    """`path` as text if it can name a file (non-empty, no NUL); ResectionError saying what was given."""
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path).strip():
        raise ResectionError(
            rpt_("the {what} path must be a non-empty file path, got {path!r}").format(what=what, path=path)
        )
    text = os.fspath(path)
    if isinstance(text, bytes) or "\x00" in text:
        raise ResectionError(
            rpt_("the {what} path must be text without NUL characters, got {path!r}").format(
                what=what, path=path
            )
        )
    return text


def control_name(obj):
    """A control point's name: the one it was given (kept exactly), else its object name."""
    name = obj.get(SOURCE_NAME)
    return name if isinstance(name, str) and name else obj.name


def control_points_by_name(scene):
    """{name: Empty} of the scene's control points, by control_name. Where several claim one name
    (an Empty duplicated with Shift+D keeps the property), the one whose object name is that name
    wins, else the first by object name."""
    out = {}
    for obj in state.control_points(scene):  # sorted by object name
        name = control_name(obj)
        if name not in out or (obj.name == name and out[name].name != name):
            out[name] = obj
    return out


def renamed_note(objects):
    """A message naming the control points whose object name differs from their given name, or None."""
    differ = [(control_name(o), o.name) for o in objects if control_name(o) != o.name]
    if not differ:
        return None
    shown = ", ".join(rpt_("'{a}' as '{b}'").format(a=a, b=b) for a, b in differ[:3]) + (
        " ..." if len(differ) > 3 else ""
    )
    return rpt_(
        "{n} control point name(s) are shown differently in the Outliner ({shown}): the name "
        "was taken by another object or is longer than Blender's {limit} bytes; the full "
        "name is kept on the Empty, and re-imports and exports use it"
    ).format(n=len(differ), limit=object_name_limit(), shown=shown)


def load_image(path):
    """Load (or reuse) an image file; raises ResectionError if it cannot be read."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ResectionError(rpt_("the photo's path must be a file path, got {path!r}").format(path=path))
    path = os.path.abspath(bpy.path.abspath(os.fspath(path)))
    if "\x00" in path:
        raise ResectionError(rpt_("the photo's path {path!r} holds a NUL character").format(path=path))
    if os.path.isdir(path):
        raise ResectionError(rpt_("'{path}' is a folder: choose a photo in it").format(path=path))
    if not os.path.isfile(path):
        raise ResectionError(rpt_("the photo '{path}' does not exist").format(path=path))
    before = {i.as_pointer() for i in bpy.data.images}
    try:
        image = bpy.data.images.load(path, check_existing=True)
        if image.as_pointer() in before and image.packed_file is None and not image.is_dirty:
            # An Image of this file already: its pixels as they are on disk now, as its EXIF is read
            # (the file may have been replaced since; a reopened .blend reads it anew too).
            image.reload()
    except RuntimeError as exc:
        raise ResectionError(
            rpt_("the photo '{path}' cannot be read: {exc}").format(path=path, exc=exc)
        ) from None
    size = state.image_size(image)
    # The render resolution holds this range a side (beyond it is clamped, silently): the camera's
    # frame would not have the photo's shape, and the photo would not line up.
    resolution = bpy.types.RenderSettings.bl_rna.properties["resolution_x"]
    smallest, largest = resolution.hard_min, resolution.hard_max
    if size is None or max(size) > largest or min(size) < smallest:
        if image.as_pointer() not in before:  # a refused photo leaves no Image behind
            bpy.data.images.remove(image)
        if size is None:
            raise ResectionError(
                rpt_("the photo '{path}' has no pixels (not an image Blender can read?)").format(path=path)
            )
        raise ResectionError(
            rpt_(
                "the photo '{path}' is {width} x {height} px, but Blender renders {smallest} to {largest} "
                "px a side, so no camera frame has its shape: scale it (both sides by one factor) and "
                "use that copy"
            ).format(path=path, width=size[0], height=size[1], smallest=smallest, largest=largest)
        )
    return image


def new_photo_match(context, image, name=None):
    """A camera for the photo: background image, principal point at the centre, 36 mm sensor.

    Returns the camera object. The render resolution is not touched here: see use_photo_resolution.
    """
    scene = context.scene
    name = name or os.path.splitext(image.name)[0]
    width, height = state.image_size(image)
    # The photo's EXIF focal length (35 mm equivalent, or real focal and focal-plane resolution),
    # read before anything is created: odd EXIF is ignored with a note, never half a camera.
    info = exif.camera_focal(bpy.path.abspath(image.filepath, library=image.library))
    focal = exif.lens_and_sensor(info, (width, height))
    source = exif.describe(info, (width, height))
    note = "" if source else exif.note(info, (width, height))
    data = bpy.data.cameras.new(f"{name} Camera")
    data.sensor_fit = "AUTO"
    data.sensor_width = DEFAULT_SENSOR_WIDTH
    data.show_background_images = True
    bg = data.background_images.new()
    bg.image = image
    bg.alpha = 1.0
    bg.frame_method = "FIT"
    cam = bpy.data.objects.new(f"{name} Camera", data)
    scene.collection.objects.link(cam)
    pm = cam.photo_match
    pm.is_photo_match = True
    pm.image = image
    pm.principal_point = (width / 2.0, height / 2.0)
    photo_size.record(cam, (width, height))
    if focal is not None:
        data.lens, data.sensor_width = focal
    pm.priors.focal_mm = data.lens  # the focal length prior, when switched on, starts at the EXIF lens
    pm.lens_group = exif_lens_group(info, (width, height))
    pm.focal_source = source  # "" when the EXIF gave no focal length
    pm.exif_note = note  # why the EXIF was not used, for the panel
    pm.orientation_note = orientation_note(info)
    # A neutral start: at the origin's side, looking at it; the solve replaces it.
    cam.location = (0.0, -10.0, 2.0)
    cam.rotation_euler = (1.4, 0.0, 0.0)
    return cam


def orientation_note(info):
    """For the panel and the report: the photo's EXIF Orientation turns it for display in other
    programs but not in Blender (exif.py), or ""."""
    value = (info or {}).get("orientation")
    if value not in exif.TURNED:
        return ""
    if value in exif.QUARTER_TURNED:
        shown = rpt_("on its side")
    elif value == 3:
        shown = rpt_("upside down")
    else:
        shown = rpt_("mirrored")
    return rpt_(
        "The photo's EXIF Orientation ({value}) turns it for display in other programs; Blender shows "
        "it as stored ({shown}), and the camera is solved for that. For an upright camera, press Turn "
        "Upright before picking: a turned copy is packed in the .blend and used instead"
    ).format(value=value, shown=shown)


def exif_lens_group(info, size):
    """The default lens group of a photo: its EXIF camera, focal length and pixel size, so that photos
    of one camera and zoom setting share a lens in Solve Block; "" (a lens of its own) without them."""
    if not info:
        return ""
    make, model = (str(info.get(k) or "").strip() for k in ("make", "model"))
    camera = model if model.lower().startswith(make.lower()) else f"{make} {model}".strip()
    if info.get("focal_length_mm"):
        focal = f"{float(info['focal_length_mm']):g} mm"
    elif info.get("focal_length_35mm"):
        focal = f"{float(info['focal_length_35mm']):g} mm (35 mm equivalent)"
    else:
        return ""
    if info.get("digital_zoom"):  # another field of view than the lens's alone
        focal += f" digital zoom {info['digital_zoom']:g}x"
    return f"{camera} {focal} {size[0]}x{size[1]}" if camera else ""


def use_photo_resolution(scene, cam):
    """Set the render resolution to the photo's pixel size; returns a message if it changed.

    A photo without pixels (its file missing) leaves the resolution alone: Solve says what is wrong."""
    size = state.image_size(cam.photo_match.image)
    if size is None:
        return None
    render = scene.render
    current = (render.resolution_x, render.resolution_y, render.resolution_percentage)
    wanted = (size[0], size[1], 100)
    aspect = (render.pixel_aspect_x, render.pixel_aspect_y)
    if current == wanted and aspect == (1.0, 1.0):
        return None
    render.resolution_x, render.resolution_y = size
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    return rpt_(
        "Render resolution set to {width} x {height} px (100 %, square pixels) to match the photo "
        "'{photo}'; it was {old_width} x {old_height} at {old_percentage} %"
    ).format(
        width=size[0],
        height=size[1],
        photo=cam.photo_match.image.name,
        old_width=current[0],
        old_height=current[1],
        old_percentage=current[2],
    )


def solved_resolution(scene, cam):
    """After a solve of `cam`: the render resolution follows its photo (use_photo_resolution) when it
    is the scene camera (or there is none). There is one resolution per scene and it is the scene
    camera's: another photo match's photo lines up only at its own, a render camera renders at it.
    It is kept, with a note when `cam` would need another one. Returns a message or None."""
    other = scene.camera
    if other is None or other == cam:
        return use_photo_resolution(scene, cam)
    size = state.image_size(cam.photo_match.image)
    render = scene.render
    if size is None or size == (render.resolution_x, render.resolution_y):
        return None
    return rpt_(
        "The render resolution stays {width} x {height} px for the scene camera '{scene_camera}': "
        "activate '{camera}' (its {photo_width} x {photo_height} px photo) to look through it"
    ).format(
        width=render.resolution_x,
        height=render.resolution_y,
        scene_camera=other.name,
        camera=cam.name,
        photo_width=size[0],
        photo_height=size[1],
    )


def fit_background(cam):
    """Put the photo's background images (the photo, and its undistorted clip) back to fitting the
    camera frame: an offset, scale, rotation or flip moves the photo off the solved camera's view.
    Returns a message naming what was reset, or None."""
    pm = cam.photo_match
    changed = []
    for bg in cam.data.background_images:
        if not (
            bg.source == "IMAGE" and bg.image == pm.image or bg.source == "MOVIE_CLIP" and bg.clip == pm.clip
        ):
            continue  # another background of the user's own
        for name, neutral in (
            ("offset", (0.0, 0.0)),
            ("scale", 1.0),
            ("rotation", 0.0),
            ("use_flip_x", False),
            ("use_flip_y", False),
        ):
            value = getattr(bg, name)
            if (tuple(value) if name == "offset" else value) != neutral:
                setattr(bg, name, neutral)
                if name not in changed:
                    changed.append(name)
    if not changed:
        return None
    return rpt_(
        "The photo's background image on '{camera}' had its {settings} changed, which moves the photo "
        "off the solved view: reset to fit the camera frame"
    ).format(camera=cam.name, settings=", ".join(n.replace("use_", "").replace("_", " ") for n in changed))


def _frame_size(render):
    """The render frame's width and height in square units: resolution times pixel aspect."""
    return render.resolution_x * render.pixel_aspect_x, render.resolution_y * render.pixel_aspect_y


def _same_shape(width, height, size):
    return abs(width * size[1] - height * size[0]) <= 1e-6 * width * size[1]


def photo_part(render, cam, size):
    """(across, down): the width and height of the photo of `size` as `cam`'s background image draws
    it in the render frame, as fractions of the frame's, centred (over 1: cut off). By the
    background's frame method: Fit draws it inside the frame, Crop fills the frame, Stretch gives it
    the frame's shape."""
    width, height = _frame_size(render)
    pm = cam.photo_match
    method = next(
        (
            bg.frame_method
            for bg in cam.data.background_images
            if bg.source == "IMAGE"
            and bg.image == pm.image
            or bg.source == "MOVIE_CLIP"
            and bg.clip == pm.clip
        ),
        "FIT",
    )
    if method == "STRETCH" or _same_shape(width, height, size):
        return 1.0, 1.0
    frame, photo = width / height, size[0] / size[1]
    wider = frame > photo
    if wider == (method == "FIT"):  # it spans the frame's height
        return photo / frame, 1.0
    return 1.0, frame / photo


def frame_lines_up(render, cam, size):
    """Whether the photo of `size`, drawn as `cam`'s background in the render frame (photo_part),
    lines up through it. A frame of the photo's shape always does. Another one does only if the
    photo spans it along the dimension the sensor is fitted to (camera_model.py), the one the solve
    fitted on the photo's own frame: e.g. a narrower frame for a landscape photo with sensor fit
    Auto and the background set to Fit only adds a margin above and below."""
    width, height = _frame_size(render)
    if _same_shape(width, height, size):
        return True
    fit = camera_model.fit_dimension(cam.data.sensor_fit, width, height)
    if fit != camera_model.fit_dimension(cam.data.sensor_fit, *size):
        return False
    across, down = photo_part(render, cam, size)
    if (across, down) == (1.0, 1.0):  # stretched to the frame's other shape
        return False
    return (across if fit == "HORIZONTAL" else down) == 1.0


def frame_note(scene, cam):
    """For the panel: the photo does not line up through the camera in the scene's render frame (its
    resolution or pixel aspect was changed since, to another shape: frame_lines_up); or ""."""
    size = state.image_size(cam.photo_match.image)
    render = scene.render
    if size is None or frame_lines_up(render, cam, size):
        return ""
    return rpt_(
        "The render frame ({width} x {height} px, pixel aspect {aspect_x:g}:{aspect_y:g}) has not the "
        "shape of the {photo_width} x {photo_height} px photo: the photo does not line up through the "
        "camera. Use Photo Resolution sets it back"
    ).format(
        width=render.resolution_x,
        height=render.resolution_y,
        aspect_x=render.pixel_aspect_x,
        aspect_y=render.pixel_aspect_y,
        photo_width=size[0],
        photo_height=size[1],
    )


def other_scenes_note(scene, cam):
    """A note naming the other scenes whose camera is `cam` and whose render frame has another shape
    than its photo (resolution times pixel aspect) in which the photo does not line up
    (frame_lines_up). Those scenes' settings are the user's and are left alone. Returns the note or
    None."""
    size = state.image_size(cam.photo_match.image)
    if size is None:
        return None
    off = [
        s.name
        for s in bpy.data.scenes
        if s != scene and s.camera == cam and not frame_lines_up(s.render, cam, size)
    ]
    if not off:
        return None
    return rpt_(
        "'{camera}' is also the camera of the scene {scenes}, whose render frame has another shape than "
        "its {width} x {height} px photo: the photo does not line up there until that scene's "
        "resolution is set to the photo's"
    ).format(camera=cam.name, scenes=shown_names(off), width=size[0], height=size[1])


def add_control_point(context, name, location):
    """An Empty marked as control point at a world location (in the original coordinates when the
    scene has a local origin, see georef.py), in the "Control Points" collection."""
    check_name(name)
    location = finite_vector(location, 3, rpt_("the location of control point '{name}'").format(name=name))
    georef.check_coordinates([(name, location)])
    empty = bpy.data.objects.new(name, None)
    empty[SOURCE_NAME] = name
    empty.empty_display_type = "SPHERE"
    empty.empty_display_size = 0.1
    georef.set_exact(empty, context.scene, tuple(float(v) for v in location))
    state.control_collection(context.scene).objects.link(empty)
    empty.photo_control.is_control = True
    return empty


def add_tie_point(context, name, location=None):
    """An Empty marked as tie point (its position is found by Solve Block) in the "Tie Points"
    collection, at `location` (world, original coordinates) or the 3D cursor."""
    scene = context.scene
    if location is None:
        location = tuple(scene.cursor.location + Vector(georef.origin(scene)))
    return add_tie_points(context, [(name, location)])[0]


def add_tie_points(context, rows, placed=False):
    """Tie points for (name, world location) rows, all checked before the first is made; returns the
    Empties in the order of `rows`. placed=True: the locations are known (imported), not guesses.

    Made in the order of their names and linked last: Blender keeps its objects sorted by name and
    searches that list from its end for each new one, so thousands of names made in that order take
    linear time, not quadratic."""
    checked = []
    for name, location in rows:
        check_name(name)
        what = rpt_("the location of tie point '{name}'").format(name=name)
        checked.append((name, finite_vector(location, 3, what)))
    o = georef.origin(context.scene)
    made = {}
    for k in sorted(range(len(checked)), key=lambda k: checked[k][0]):
        name, location = checked[k]
        empty = bpy.data.objects.new(name, None)
        empty[SOURCE_NAME] = name
        # Drawn as a small cube in the 3D View, where control points are spheres.
        empty.empty_display_type = "CUBE"
        empty.empty_display_size = 0.05
        empty.location = Vector((location[0] - o[0], location[1] - o[1], location[2] - o[2]))
        empty.photo_control.is_tie = True
        empty.photo_control.placed = placed
        made[k] = empty
    collection = state.control_collection(context.scene, name=state.TIE_COLLECTION)
    out = [made[k] for k in range(len(checked))]
    for empty in out:
        collection.objects.link(empty)
    return out


def read_survey_file(path):
    """The bytes of a survey file at a Blender path (// relative), at most the core's size limit."""
    return survey_files.read_file(bpy.path.abspath(path))


def import_control_points(context, text, north_first=False, notes=None):
    """Control points from survey text (CSV or whitespace, GSI, LandXML; core/formats/survey_files.py),
    all or nothing.

    The whole file is read before anything is created; Empties of the same name in the Control
    Points collection are moved, others added. A local origin is chosen for large coordinates.
    north_first: the file lists northings before eastings (PNEZ). Returns (added, moved) lists of
    objects; warnings that did not stop the import go to the list `notes`.
    """
    rows = survey_files.read_control_points(text, north_first, notes)  # raises, naming every bad line
    weighted = [r.name for r in rows if r.sigma or any(r.sigma_xyz or ())]
    if weighted and notes is not None:
        # A control point here is an Empty at a known place, held fixed in the solve: say so rather
        # than drop the file's standard deviations (or accuracies) unseen.
        notes.append(
            rpt_(
                "the sigmas of {n} point(s) ({names}) are not used: control points are held fixed in the "
                "solve"
            ).format(n=len(weighted), names=shown_names(weighted))
        )
    before = set(control_points_by_name(context.scene))
    placed = _place(context, [(r.name, r.xyz) for r in rows])
    added = [o for name, o in placed.items() if name not in before]
    moved = [o for name, o in placed.items() if name in before]
    return added, moved


def mark_control_point(context, obj):
    """Mark an existing Empty as a control point and gather it in the collection (kept elsewhere too)."""
    if obj.type != "EMPTY":
        raise ResectionError(
            rpt_("'{}' is not an Empty: only Empties can be control points").format(obj.name)
        )
    obj.photo_control.is_control = True
    obj.photo_control.is_tie = False  # a tie point marked as control: its position is now known
    coll = state.control_collection(context.scene)
    if obj.name not in coll.objects:
        coll.objects.link(obj)
    return obj


def linked_empties_note(objects):
    """Why the Empties `objects` cannot be marked (some are linked from a library), or ""."""
    linked = [o.name for o in objects if o.library is not None]
    if not linked:
        return ""
    return rpt_(
        "{} linked from a library: make them local (Object > Relations > "
        "Make Local) to use them as control points"
    ).format(", ".join(linked[:4]))


def mark_control_points(context, objects):
    """Mark several Empties, all or none: a linked one (read-only) is refused before any is marked."""
    linked = linked_empties_note(objects)
    if linked:
        raise ResectionError(linked)
    return [mark_control_point(context, o) for o in objects]


def next_unpaired_control_point(scene, cam):
    """The first control point (by name) without a pair in this photo match, or None."""
    used = {p.control_point.name for p in cam.photo_match.points if p.control_point is not None}
    for cp in state.control_points(scene):
        if cp.name not in used:
            return cp
    return None


def check_pair(cam, control_point):
    """Raise ResectionError if control_point is already paired in this photo match."""
    if control_point is not None and any(p.control_point == control_point for p in cam.photo_match.points):
        raise ResectionError(
            rpt_("'{}' is already paired in this photo: drag its point instead").format(control_point.name)
        )


def add_pair(cam, control_point, pixel):
    """A new image point paired with control_point at pixel (u, v); returns the pair."""
    pm = cam.photo_match
    names = {p.name for p in pm.points}
    check_pair(cam, control_point)
    photo_size.sync(cam)  # a photo replaced since the last picks: those picks are scaled first
    base = control_name(control_point) if control_point is not None else "Point"
    name, k = base, 1
    while name in names:
        k += 1
        name = f"{base}.{k:03d}"
    pair = pm.points.add()
    pair.name = name
    pair.control_point = control_point
    pair.image = pixel
    pm.active_point = len(pm.points) - 1
    return pair


def auto_pair(scene, cam):
    """Pair unpaired image points with control points of the same name; returns how many."""
    by_name = {cp.name: cp for cp in state.control_points(scene)}
    by_name.update(control_points_by_name(scene))
    count = 0
    for pair in cam.photo_match.points:
        if pair.control_point is None and pair.name in by_name:
            pair.control_point = by_name[pair.name]
            count += 1
    return count


def _place(context, rows):
    """Control points for (name, xyz) rows, all at once: existing ones of the same name are moved."""
    scene = context.scene
    existing = control_points_by_name(scene)
    for name, _ in rows:  # every check before the first change
        check_name(name)
        obj = existing.get(name)
        if obj is not None and obj.library is not None:
            raise ResectionError(
                rpt_(
                    "the control point '{name}' is linked from the library '{}' and cannot "
                    "be moved: make it local (Object > Relations > Make Local) or leave it out of the file"
                ).format(obj.library.name, name=name)
            )
    georef.check_coordinates(rows)
    georef.choose_origin(scene, [xyz for _, xyz in rows])
    out = {}
    for name, xyz in rows:
        if name in existing:
            georef.set_exact(existing[name], scene, xyz)
            out[name] = existing[name]
        else:
            out[name] = add_control_point(context, name, xyz)
    return out


def _set_pairs(cam, empties, rows):
    """Pair every (name, uv) row with its Empty in this photo match (replacing a pair of that Empty)."""
    pm = cam.photo_match
    for name, uv in rows:
        empty = empties[name]
        pair = next((p for p in pm.points if p.control_point == empty), None)
        if pair is None:
            pair = add_pair(cam, empty, uv)
        pair.image = uv
    return len(rows)


def import_pairs(context, cam, text):
    """Image points of one photo match from text (name,X,Y,Z,u,v or name,u,v), all or nothing."""
    rows = survey_files.read_image_points(text)
    known = control_points_by_name(context.scene)
    missing = [r.name for r in rows if r.xyz is None and r.name not in known]
    if missing:
        raise ResectionError(
            rpt_(
                "no control point is named {}: give X, Y, Z in the file or import the control points first"
            ).format(", ".join(missing[:6]))
        )
    empties = dict(known)
    empties.update(_place(context, [(r.name, r.xyz) for r in rows if r.xyz is not None]))
    return _set_pairs(cam, empties, [(r.name, r.uv) for r in rows])


def export_pairs(context, cam):
    """The pairs of a photo match as text (name,X,Y,Z,u,v), world coordinates in float64."""
    rows = []
    for pair in cam.photo_match.points:
        if pair.control_point is None or state.is_tie_point(pair.control_point):
            continue  # a tie point's position is unknown: not a row of known X, Y, Z
        xyz = georef.world(pair.control_point, context.scene)
        # A pair keeps its control point's full name unless the user renamed it.
        name = control_name(pair.control_point) if pair.name == pair.control_point.name else pair.name
        rows.append(survey_files.ImagePointRow(name, xyz, (pair.image[0], pair.image[1]), 0))
    return survey_files.write_image_points(rows)


def import_odm(context, text, notes=None):
    """An OpenDroneMap gcp_list.txt: the control points, and the image points of every photo match
    whose photo is named in the file. All or nothing; returns (control points, {camera: pairs}).
    The list `notes` (if given) gets the note on a unit other than metres, kept."""
    gcps = survey_files.read_odm_gcp(text)
    control = survey_files.odm_control_points(gcps)
    per_camera = {}
    for cam in state.photo_matches(context.scene):
        name = bpy.path.basename(cam.photo_match.image.filepath) if cam.photo_match.image else ""
        if not name or not survey_files.image_sightings(gcps, name):
            continue
        if state.linked_note(cam):  # its pairs cannot be changed: all or nothing
            raise ResectionError(state.linked_note(cam))
        per_camera[cam.name] = survey_files.odm_image_points(gcps, name)
    empties = _place(context, list(control.items()))
    if notes is not None and gcps.unit_note():
        notes.append(gcps.unit_note())
    counts = {}
    for cam_name, rows in per_camera.items():
        cam = context.scene.objects[cam_name]
        counts[cam_name] = _set_pairs(cam, empties, [(r.name, r.uv) for r in rows])
    return list(empties.values()), counts
