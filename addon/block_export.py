# SPDX-License-Identifier: GPL-3.0-or-later
"""The block of photo matches to COLMAP (a text model with its tracks) and to OpenDroneMap
(gcp_list.txt), for a user who hands the block to them; the core writes both files
(core/formats/colmap_text.py, core/formats/odm_export.py).

The block is gathered as Solve Block gathers it (block.block_input), and the photos are named by their
image files, as COLMAP and ODM name them: the image NAME a COLMAP import kept, else the file name of
the photo. What is written is the scene as it is: every photo match that was solved or imported at
its camera's pose and lens, every control point and every tie point whose position is known.
"""

import os

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.formats import colmap_text, odm_export
from . import block, colmap_import, georef, photo_problem, state


def photo_file_name(cam):
    """The name COLMAP and ODM know the photo of `cam` by."""
    name = cam.get(colmap_import.COLMAP_NAME)
    if isinstance(name, str) and name:
        return name
    image = cam.photo_match.image
    return bpy.path.basename(image.filepath) or image.name


def _by_file_name(data, meta):
    """Rename the photos of block_input's data to their file names (the same photo twice is refused)."""
    names = {}
    for (cam, _, _), photo in zip(meta, data["photos"]):
        name = photo_file_name(cam)
        if name in names:
            raise ResectionError(
                rpt_("the photo matches '{a}' and '{b}' have the same photo '{photo}'").format(
                    a=names[name], b=cam.name, photo=name
                )
            )
        names[name] = cam.name
        photo["name"] = name
    return data


def is_oriented(cam):
    """The camera stands where its photo was taken: solved, or placed by a COLMAP import."""
    return cam.photo_match.has_result or bool(cam.get(colmap_import.COLMAP_NAME))


def _result(context, data, meta):
    """The scene as the output of adjust_json that colmap_text.write takes: poses, lenses, points."""
    scene = context.scene
    o = np.array(georef.origin(scene))
    photos = []
    for (cam, names, _), photo in zip(meta, data["photos"]):
        station, rotation = photo_problem.camera_pose(cam)
        by_pair = {pair.name: pair for pair in cam.photo_match.points}
        residuals = [
            {"name": point, "image": list(by_pair[pair].residual)}
            for point, pair in names.items()
            if by_pair[pair].has_residual
        ]
        photos.append(
            {
                "name": photo["name"],
                "lens": photo["lens"],
                "image_units": "px",
                "oriented": is_oriented(cam),
                "position": (np.array(station) + o).tolist(),
                "rotation": [list(row) for row in rotation],
                "residuals": residuals,
            }
        )
    points = [{"name": c["name"], "world": c["world"]} for c in data["control_points"]]
    for tie in state.tie_points(scene):
        known = tie.photo_control.placed
        points.append({"name": tie.name, "world": list(georef.world(tie, scene)) if known else None})
    return {"lenses": data["lenses"], "photos": photos, "points": points}


def _gathered(context, notes):
    """The block as Solve Block gathers it (block.block_input), its photos named by their files; the
    notes on the photo matches left out are added to the list `notes` (if given)."""
    data, meta = block.block_input(context)
    if notes is not None:
        notes += block.left_out_notes(context.scene, meta)
    return _by_file_name(data, meta), meta


def export_colmap(context, folder, overwrite=False, notes=None):
    """Write the block as a COLMAP text model in `folder`; returns the paths written, and adds to the
    list `notes` which photo matches were left out. Raises ResectionError (nothing written) when no
    photo match is oriented, or when the folder holds a model already and overwrite is False."""
    data, meta = _gathered(context, notes)
    result = _result(context, data, meta)
    if not any(p["oriented"] for p in result["photos"]):
        raise ResectionError(rpt_("no photo match is solved yet: Solve Block first"))
    path = bpy.path.abspath(folder)
    path = path.rstrip(os.sep) or path
    return [str(p) for p in colmap_text.write(data, result, path, overwrite=overwrite)]


def export_gcp_list(context, path, crs, overwrite=False, notes=None):
    """Write the block's control points with their image points as ODM's gcp_list.txt; returns the
    path written (an existing file is replaced only with overwrite=True), and adds to the list `notes`
    which photo matches were left out."""
    data, _ = _gathered(context, notes)
    return str(odm_export.write_odm_gcp(data, crs, bpy.path.abspath(path), overwrite=overwrite))
