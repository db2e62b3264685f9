# SPDX-License-Identifier: GPL-3.0-or-later
"""Measure Tie Points: new 3D points from solved photos, with the cameras and lenses held.

Every tie point picked in two or more solved photos is intersected and adjusted with every pose
and lens held, with its standard errors (core/block/measure.py); its Empty is then moved there.
"""

import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.block.measure import intersect_held
from . import block, georef, photo_problem, placement, state


def held_photos(scene):
    """The solved photo matches in the block (their cameras are held as they are)."""
    return [cam for cam in block.members(scene) if cam.photo_match.has_result]


def measurable(scene):
    """Tie-point Empties picked in two or more solved photos."""
    count = {}
    for cam in held_photos(scene):
        for pair in cam.photo_match.points:
            cp = pair.control_point
            if state.is_tie_point(cp) and pair.enabled and not pair.held_out:
                count[cp.name] = count.get(cp.name, 0) + 1
    return [name for name, n in sorted(count.items()) if n >= 2]


def linked_ties_note(scene, names):
    """Why the tie points `names` cannot be moved (some are linked from a library), or ""."""
    # A name whose Empty left the scene (unlinked, still paired) is refused by the read, not here.
    linked = [n for n in names if getattr(scene.objects.get(n), "library", None) is not None]
    if not linked:
        return ""
    return rpt_("the tie points {names} are linked from a library and cannot be moved").format(
        names=", ".join(linked)
    )


def measure(context):
    """Intersect every tie point seen in two or more solved photos with the cameras held and move
    its Empty there with its standard errors; returns ({name: (world, std, angle, cov)}, names not
    measured, notes on the photos left out). Raises ResectionError, changing nothing, when none can be
    measured."""
    scene = context.scene
    wanted = measurable(scene)
    if not wanted:
        raise ResectionError(rpt_("no tie point is picked in two or more solved photos"))
    data, meta = block.block_input(context, own_lenses=True)
    o = georef.origin(scene)
    poses = {}
    for cam, _, _ in meta:
        if cam.photo_match.has_result:
            station, cam_to_world = photo_problem.camera_pose(cam)
            poses[cam.name] = ([station[k] + o[k] for k in range(3)], np.array(cam_to_world))
    measured = {n: v for n, v in intersect_held(data, poses).items() if n in wanted}
    if not measured:
        raise ResectionError(
            rpt_(
                "none of the tie points {names} could be intersected: their rays are nearly parallel or "
                "meet behind a camera (check the picks)"
            ).format(names=", ".join(wanted))
        )
    empties = {n: scene.objects[n] for n in measured}
    linked = linked_ties_note(scene, measured)
    if linked:
        raise ResectionError(linked)
    for empty in empties.values():
        placement.check_point(empty)
    for name, (world, std, _, cov) in measured.items():
        block.place_point(empties[name], scene, world, std, cov)
    context.view_layer.update()
    return measured, [n for n in wanted if n not in measured], block.left_out_notes(scene, meta)
