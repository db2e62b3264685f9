# SPDX-License-Identifier: GPL-3.0-or-later
"""Import COLMAP Model: a COLMAP model (text or binary) as photo matches with their tie points.

In two steps, so that a bad model changes nothing: `read_model` reads and checks everything (the
core's reader, core/formats/colmap_text.py, gives the lenses, the picks and COLMAP's poses in our
frames: it owns the quaternion and the OpenCV-to-Blender axis flip), finds every photo file and
checks that Blender can show each lens; `build` then only creates. Each COLMAP camera becomes a lens
group (its intrinsics on every photo match that uses it), each image a photo match placed at COLMAP's
pose, each 3D point seen in an image a tie point (an Empty in "Tie Points") picked in every image
that sees it. A photo file that is missing or unreadable gets a blank image of the size in
cameras.txt, so its picks keep their meaning, and a warning.
"""

import os
from dataclasses import dataclass, field
from pathlib import Path

import bpy
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.formats import colmap_binary, colmap_text
from . import camera_model, georef, lens, photo_problem, photo_setup, photo_size, placement, state
from .reporting import shown_names

# The image NAME in images.txt, kept on the camera: Export Block to COLMAP writes it back.
COLMAP_NAME = "photo_resection_colmap_name"
# Where the photos of a model are looked for, relative to its folder (COLMAP's own layout is
# project/images and project/sparse/0/*.txt), after the folder the user gives.
IMAGE_FOLDERS = ("images", "../images", "../../images", ".")
SENSOR_HEIGHT = 24.0  # mm, with photo_setup's 36 mm width: the full-frame sensor of every import


@dataclass
class Model:
    """A COLMAP model read and checked, ready to build: nothing in Blender refers to it."""

    folder: Path
    lenses: dict  # core lens name -> lens dict (focal_length, principal_point, distortion)
    photos: list  # core photo dicts (name, lens, image_size, points) with "pose" and "path" added
    points: dict  # tie point name (P<id>) -> world position, only the points some image sees
    notes: list = field(default_factory=list)  # warnings for the report


# Newer COLMAP releases write the rigs and frames of a model beside it (the poses stay in images):
# chosen in the file browser they stand for their folder.
RIG_FILES = {"rigs.txt": "txt", "frames.txt": "txt", "rigs.bin": "bin", "frames.bin": "bin"}
# Every file that may be chosen for a model (the import's file browser shows these).
FILE_NAMES = (*colmap_text.FILES, *colmap_binary.READERS, *RIG_FILES)


def _holds_model(folder):
    names = (*colmap_text.FILES, *colmap_binary.READERS)  # a model's own files, not its rigs
    return any((folder / name).is_file() for name in names)


def _model_in(folder):
    """The folder, or the one subfolder that holds a model when it holds none itself: COLMAP writes
    its models to sparse/0, sparse/1, ... and "sparse" is the folder a user would choose."""
    if _holds_model(folder):
        return folder
    try:
        subs = sorted(d for d in folder.iterdir() if d.is_dir() and _holds_model(d))
    except OSError:
        return folder
    if len(subs) > 1:
        raise ResectionError(
            rpt_("'{folder}' holds no COLMAP model, but its folders {names} do: choose one of them").format(
                folder=folder, names=", ".join(d.name for d in subs)
            )
        )
    return subs[0] if subs else folder


def model_folder(path):
    """(folder, form) of a COLMAP model from what the file browser gave: the folder itself (form None:
    the binary model if it is complete, else the text one) or its one model subfolder, or one of its
    files (that form)."""
    text = photo_setup.file_path(path, rpt_("COLMAP model"))
    p = Path(bpy.path.abspath(text))
    if p.is_dir():
        return _model_in(p), None
    if not p.exists():
        raise ResectionError(rpt_("'{path}' does not exist").format(path=p))
    if p.name in colmap_text.FILES:
        return p.parent, "txt"
    if p.name in colmap_binary.READERS:
        return p.parent, "bin"
    if p.name in RIG_FILES:
        return p.parent, RIG_FILES[p.name]
    raise ResectionError(
        rpt_("'{path}' is not a COLMAP model: choose its folder, its cameras.txt or its cameras.bin").format(
            path=p
        )
    )


def find_photo(name, folders):
    """The file of the image NAME of images.txt in the first folder that holds it, or None."""
    for folder in folders:
        candidate = Path(folder) / name
        if candidate.is_file():
            return candidate
    return None


def read_model(path, image_folder=""):
    """Read and check the COLMAP model at `path` (a folder or one of its files); returns a Model.

    Raises ResectionError naming the file and line of a fault, a lens no Blender camera can show,
    or a model without any observed point. Changes nothing in Blender."""
    folder, form = model_folder(path)
    block, colmap = colmap_text.read(folder, form)  # every parse and consistency check of the files
    if not block["photos"]:
        raise ResectionError(
            rpt_("the COLMAP model in '{folder}' has no image that sees a 3D point").format(folder=folder)
        )
    minimum = bpy.types.Camera.bl_rna.properties["lens"].hard_min
    # The photo match renders at the photo's size (and a missing photo is a blank image of it).
    largest = bpy.types.RenderSettings.bl_rna.properties["resolution_x"].hard_max
    sizes = {p["lens"]: p["image_size"] for p in block["photos"]}
    for ln in block["lenses"]:
        width, height = sizes[ln["name"]]
        if not all(v == round(v) and v <= largest for v in (width, height)):
            raise ResectionError(
                rpt_(
                    "{lens}: the image size {width:g} x {height:g} of the model's cameras is not one "
                    "Blender can show: whole pixels, at most {largest} a side"
                ).format(lens=ln["name"], width=width, height=height, largest=largest)
            )
        try:  # the lens Blender would need (with the default 36 mm sensor, fit AUTO)
            camera_model.fit_lens(
                ln["focal_length"],
                "AUTO",
                photo_setup.DEFAULT_SENSOR_WIDTH,
                SENSOR_HEIGHT,
                *sizes[ln["name"]],
                minimum=minimum,
            )
        except ValueError as exc:
            raise ResectionError(rpt_("{lens}: {error}").format(lens=ln["name"], error=exc)) from None
    image_folder = os.fspath(image_folder or "")
    given = bpy.path.abspath(image_folder) if image_folder.strip() else None
    if given is not None and not os.path.isdir(given):
        raise ResectionError(rpt_("the photo folder '{folder}' does not exist").format(folder=given))
    folders = ([given] if given else []) + [os.path.normpath(folder / f) for f in IMAGE_FOLDERS]
    photos, missing = [], []
    for photo in block["photos"]:
        found = find_photo(photo["name"], folders)
        if found is None:
            missing.append(photo["name"])
        photos.append(dict(photo, pose=colmap["photos"][photo["name"]], path=found))
    seen = {p["name"] for photo in photos for p in photo["points"]}
    points = {name: xyz for name, xyz in colmap["points"].items() if name in seen}
    georef.check_coordinates([(p["name"], p["pose"]["position"]) for p in photos] + list(points.items()))
    model = Model(folder, {ln["name"]: ln for ln in block["lenses"]}, photos, points)
    model.notes += colmap["notes"]
    if missing:
        model.notes.append(
            rpt_(
                "{n} photo file(s) not found ({names}): their photo matches show a blank image of the "
                "size of the model's camera; load the photo in the Image Editor (Image > Replace) to see it"
            ).format(n=len(missing), names=shown_names(missing))
        )
    unused = sorted(set(colmap["photos"]) - {p["name"] for p in photos})
    if unused:
        model.notes.append(
            rpt_("{n} image(s) see no 3D point and were left out: {names}").format(
                n=len(unused), names=shown_names(unused)
            )
        )
    return model


def _photo_image(photo, notes, resized):
    """The photo's Image: its file, or a blank one of the size in cameras.txt when the file cannot be
    read (the reason goes to `notes`). A photo of another size than cameras.txt's is named in
    `resized`: its picks are scaled to it at the first solve (photo_size.py), or refused there if its
    shape differs."""
    width, height = (int(round(v)) for v in photo["image_size"])
    if photo["path"] is not None:
        try:
            image = photo_setup.load_image(str(photo["path"]))
        except ResectionError as exc:
            notes.append(str(exc))
        else:
            if state.image_size(image) != (width, height):
                resized.append(photo["name"])
            return image
    image = bpy.data.images.new(os.path.basename(photo["name"]), width, height)
    image.generated_color = (0.5, 0.5, 0.5, 1.0)
    image.filepath_raw = str(photo["path"] or photo["name"])
    return image


def _group_names(scene, lens_names):
    """A lens group name for each COLMAP camera that no photo match of the scene uses yet."""
    taken = {cam.photo_match.lens_group for cam in state.photo_matches(scene)}
    out = {}
    for name in lens_names:
        group, k = f"COLMAP {name}", 1
        while group in taken:
            k += 1
            group = f"COLMAP {name} ({k})"
        taken.add(group)
        out[name] = group
    return out


def _set_lens(cam, ln, size, refine):
    """The COLMAP camera's intrinsics on a photo match, as apply_result writes a solved lens."""
    data = cam.data
    # The sensor read_model checked the lens with (not one from the photo's EXIF): the field of view
    # is COLMAP's whatever the sensor, and lens_settings cannot refuse it now.
    data.sensor_fit = "AUTO"
    data.sensor_width, data.sensor_height = photo_setup.DEFAULT_SENSOR_WIDTH, SENSOR_HEIGHT
    result = dict(ln, image_size=list(size))
    data.lens, data.sensor_width, data.sensor_height, note = photo_problem.lens_settings(cam, result)
    u0, v0 = ln["principal_point"]
    data.shift_x, data.shift_y = camera_model.shift_from_principal_point(u0, v0, data.sensor_fit, *size)
    pm = cam.photo_match
    pm.use_image_centre = False
    pm.principal_point = (u0, v0)
    k = [float(ln["distortion"][name]) for name in ("k1", "k2", "k3")]
    pm.k1, pm.k2, pm.k3 = k
    # COLMAP adjusted these already: kept as they are unless the user asks to refine them.
    pm.focal_unknown = False
    pm.focal_source = rpt_("from the COLMAP model")
    pm.solve_focal = pm.solve_principal_point = refine
    pm.solve_k1 = refine and k[0] != 0.0
    pm.solve_k2 = refine and k[1] != 0.0
    pm.solve_k3 = refine and k[2] != 0.0
    return note


def build(context, model, refine=False):
    """Create the photo matches and tie points of a checked Model; returns (cameras, tie points,
    messages). Only creation happens here: every check was made by read_model."""
    scene = context.scene
    messages = list(model.notes)
    stations = [p["pose"]["position"] for p in model.photos]
    georef.choose_origin(scene, stations + list(model.points.values()))
    wm = context.window_manager
    total = len(model.points) + sum(1 + len(p["points"]) for p in model.photos)
    wm.progress_begin(0, max(total, 1))
    done = 0
    try:
        # Their positions are COLMAP's: known (placed), not the 3D cursor's guess.
        ties = dict(zip(model.points, photo_setup.add_tie_points(context, model.points.items(), placed=True)))
        done += len(ties)
        wm.progress_update(done)
        groups = _group_names(scene, model.lenses)
        cams, lens_notes, resized = [], set(), []
        for photo in model.photos:
            size = tuple(int(round(v)) for v in photo["image_size"])
            image = _photo_image(photo, messages, resized)
            stem = os.path.splitext(os.path.basename(photo["name"]))[0]
            cam = photo_setup.new_photo_match(context, image, name=stem)
            cam[COLMAP_NAME] = photo["name"]
            pm = cam.photo_match
            pm.lens_group = groups[photo["lens"]]
            photo_size.record(cam, size)  # the picks are in the pixels of cameras.txt
            note = _set_lens(cam, model.lenses[photo["lens"]], size, refine)
            if note:
                lens_notes.add(note)
            placement.write_pose(cam, photo_problem.camera_matrix(photo["pose"], scene))
            _add_picks(cam, photo["points"], ties)
            if any((pm.k1, pm.k2, pm.k3)) and image.source == "FILE":  # a blank one has no clip
                note = lens.show_undistorted(cam, model.lenses[photo["lens"]] | {"image_size": list(size)})
                if note:
                    lens_notes.add(note)
            cams.append(cam)
            done += 1 + len(photo["points"])
            wm.progress_update(done)
    finally:
        wm.progress_end()
    if resized:
        messages.append(
            rpt_(
                "{n} photo(s) have another size than cameras.txt says ({names}): their points are "
                "scaled to the photo at the first solve (refused if its shape differs)"
            ).format(n=len(resized), names=shown_names(resized))
        )
    return cams, list(ties.values()), messages + sorted(lens_notes)


def _add_picks(cam, points, ties):
    """The photo's observations as pairs with their tie points, in bulk (the names are unique: the
    reader keeps one observation of a point per image)."""
    pairs = cam.photo_match.points
    for _ in points:
        pairs.add()
    pairs.foreach_set("image", [c for p in points for c in p["image"]])
    for pair, p in zip(pairs, points):
        empty = ties[p["name"]]
        pair.name = photo_setup.control_name(empty)
        pair.control_point = empty
