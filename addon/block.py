# SPDX-License-Identifier: GPL-3.0-or-later
"""Solve Block: every photo match of the scene in one adjustment (core.adjust_json), and back.

`block_input` gathers each photo through photo_problem.problem_input (its pairs, photo size and
interior), gives the photos of one lens group one lens, and names every point by its Empty's object
name (unique in the .blend): a control point has its known world position (georef.world), a tie point
none. `solve_block` checks everything the result needs before the first write, then places every
oriented camera through the path a single Solve takes (solving.place) and moves every tie point's
Empty to its adjusted position with its standard errors.
"""

import math
import time

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Vector

from ..core import ResectionError, adjust_json
from . import focal_policy, georef, photo_problem, photo_size, placement, solving, state


def lens_name(cam):
    """The block lens of a photo match: its lens group, or a lens of its own."""
    group = cam.photo_match.lens_group.strip()
    return group if group else rpt_("{camera} (own lens)").format(camera=cam.name)


def members(scene):
    """The photo matches with In Block ticked: the ones Solve Block, Measure Tie Points and the block
    exports take (hidden ones too: hiding is a matter of the viewport, In Block of the block)."""
    return [cam for cam in state.photo_matches(scene) if cam.photo_match.in_block]


def ready(scene):
    """Why Solve Block cannot run now (for poll), or "" when it can."""
    every = state.photo_matches(scene)
    if len(every) < 2:
        return rpt_("Solve Block needs two or more photo matches (Solve places a single photo)")
    cams = members(scene)
    if len(cams) < 2:
        why = rpt_("Solve Block needs two or more photo matches with In Block ticked ({n} of {total})")
        return why.format(n=len(cams), total=len(every))
    if not any(len(cam.photo_match.points) for cam in cams):
        return rpt_("Nothing to solve: pick control or tie points in the photos first")
    return ""


def left_out_notes(scene, meta):
    """What the user should know of the photo matches around a block gathered as `meta`
    (block_input's): the ones left out, by In Block or for having no pairs, and the hidden ones taken."""
    taken = {cam.name for cam, _, _ in meta}
    notes = []
    unticked = [cam.name for cam in state.photo_matches(scene) if not cam.photo_match.in_block]
    if unticked:
        notes.append(rpt_("Left out (In Block off): {names}").format(names=", ".join(unticked)))
    empty = sorted({cam.name for cam in members(scene)} - taken)
    if empty:
        notes.append(rpt_("Left out (no pairs): {names}").format(names=", ".join(empty)))
    hidden = [cam.name for cam, _, _ in meta if not cam.visible_get()]
    if hidden:
        note = rpt_("In the block though hidden in the viewport: {names} (untick In Block to leave one out)")
        notes.append(note.format(names=", ".join(hidden)))
    return notes


def linked_note(scene, ties=True):
    """Why the block cannot be solved (or measured, ties=False) because part of it is linked from a
    library, or "": a photo match with pairs (placement.check refuses it) or, with `ties`, a tie point
    picked in two or more photos (Solve Block would move it)."""
    cams = [cam for cam in members(scene) if len(cam.photo_match.points)]
    for cam in cams:
        if state.linked_note(cam):
            return state.linked_note(cam)
    count = {}
    for cam in cams if ties else ():
        for cp in {p.control_point for p in cam.photo_match.points if p.enabled}:
            if state.is_tie_point(cp) and cp.library is not None:
                count[cp] = count.get(cp, 0) + 1
    linked = sorted(cp.name for cp, n in count.items() if n >= 2)
    return tie_linked_note(linked[0]) if linked else ""


def tie_linked_note(name):
    return rpt_("the tie point '{name}' is linked from a library and cannot be moved").format(name=name)


def block_input(context, own_lenses=False):
    """(the core's adjust_json input, [(camera, {block point name: pair name}, rescale)]).

    own_lenses=True gives every photo its camera's lens as it is now, whatever its lens group (for
    measuring with the cameras held, measure.py). Raises ResectionError naming the photo when one
    cannot take part (no photo, a deleted Empty, a camera that cannot be placed); nothing is changed."""
    scene = context.scene
    why = ready(scene)
    if why:
        raise ResectionError(why)
    context.view_layer.update()  # matrix_world of Empties moved by a script
    groups, photos, controls, meta = {}, [], {}, []
    remove_outliers = False
    cams = [cam for cam in members(scene) if len(cam.photo_match.points)]
    if len(cams) < 2:
        raise ResectionError(
            rpt_("Solve Block needs pairs in two or more photo matches; only {names} has any").format(
                names=", ".join(cam.name for cam in cams)
            )
        )
    shown_by = {}
    for cam in cams:  # a photo match without pairs is left out (solve_block says so)
        image = cam.photo_match.image
        if image is not None and image.name_full in shown_by:
            # A duplicated photo match (Shift+D, Alt+D): the same rays twice, the errors too small.
            raise ResectionError(
                rpt_(
                    "the photo matches '{a}' and '{b}' show the same photo '{photo}': in one block its "
                    "rays would count twice; delete one, or untick its In Block"
                ).format(a=shown_by[image.name_full], b=cam.name, photo=image.name)
            )
        if image is not None:
            shown_by[image.name_full] = cam.name
        data = photo_problem.problem_input(cam, scene, update=False, ties=True)
        placement.check(cam)
        rescale = photo_size.stale_picks(cam, data)  # raises for a photo of another shape
        name = cam.name if own_lenses else lens_name(cam)
        groups.setdefault(name, []).append((cam, data))
        remove_outliers |= data["remove_outliers"]
        names, points = {}, []
        for pair, point in zip(cam.photo_match.points, data["points"]):
            empty = pair.control_point
            if not state.is_tie_point(empty):
                controls[empty.name] = {"name": empty.name, "world": point["world"]}
            names[empty.name] = pair.name
            points.append(
                {k: point[k] for k in ("image", "weight", "enabled", "check")} | {"name": empty.name}
            )
        photo = {
            "name": cam.name,
            "lens": name,
            "image_units": "px",
            "image_size": data["image_size"],
            "points": points,
        }
        # Lines and priors as the single photo has them; a block knows points by their Empties'
        # names, where a photo's input names them by its pairs. The core says which priors a block
        # cannot take (an origin or a reference distance: the control points place a block).
        by_pair = {pair: empty for empty, pair in names.items()}
        if "lines" in data:
            photo["lines"] = [
                {
                    k: [by_pair.get(n, n) for n in v]
                    if k in ("direction", "through") and isinstance(v, list)
                    else v
                    for k, v in line.items()
                }
                for line in data["lines"]
            ]
        if "priors" in data:
            photo["priors"] = data["priors"]
        photos.append(photo)
        meta.append((cam, names, rescale))
    data = {
        "lenses": [group_lens(name, members) for name, members in groups.items()],
        "control_points": list(controls.values()),
        "photos": photos,
        "remove_outliers": remove_outliers,
    }
    return data, meta


def group_lens(name, members):
    """The block lens of a lens group from its photos [(camera, problem input)]. What one photo solves,
    the group solves: the lens must not depend on which photo's name sorts first (a Solve ticked on
    the second photo was ignored). A value that two photos hold differently is refused: one lens
    group is one camera (the first photo's value was taken for all, moving the others' cameras
    unsaid). A focal length marked unknown and held (too few pairs to solve it) is Blender's guess,
    not a value: a photo that knows it gives it."""
    first, data = members[0]
    size = data["image_size"]
    other = next(((c, d["image_size"]) for c, d in members if list(d["image_size"]) != list(size)), None)
    if other is not None:
        raise ResectionError(
            rpt_(
                "lens group '{group}': {a} is {wa:g}x{ha:g} px and {b} {wb:g}x{hb:g} px, but the photos of "
                "one lens group share one camera and its size: give {b} another lens group (empty: a lens "
                "of its own)"
            ).format(
                group=name,
                a=first.name,
                wa=size[0],
                ha=size[1],
                b=other[0].name,
                wb=other[1][0],
                hb=other[1][1],
            )
        )
    solve = {
        "focal_length": any(d["solve"]["focal_length"] for _, d in members),
        "principal_point": any(d["solve"]["principal_point"] for _, d in members),
        "distortion": [
            k for k in ("k1", "k2", "k3") if any(k in d["solve"]["distortion"] for _, d in members)
        ],
    }
    known = [(c, d) for c, d in members if focal_policy.is_known(c.photo_match)] or members[:1]
    held = []
    if not solve["focal_length"]:
        source, focal = known[0][0], known[0][1]["focal_length"]
        other = next((c for c, d in known if not math.isclose(d["focal_length"], focal, rel_tol=1e-6)), None)
        if other is not None:
            held.append(
                rpt_("{first} holds the focal length at {a:.4g} mm, {cam} at {b:.4g} mm").format(
                    first=source.name, a=source.data.lens, cam=other.name, b=other.data.lens
                )
            )
    else:
        focal = data["focal_length"]  # a start
    if not solve["principal_point"] and any(
        not math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)
        for _, d in members
        for a, b in zip(d["principal_point"], data["principal_point"])
    ):
        held.append(rpt_("they hold different principal points (lens shift)"))
    if any(
        d["distortion"][k] != data["distortion"][k]
        for _, d in members
        for k in ("k1", "k2", "k3")
        if k not in solve["distortion"]
    ):
        held.append(rpt_("they hold different distortion (k1 to k3)"))
    if held:
        raise ResectionError(
            rpt_(
                "lens group '{group}': {what}; the photos of one lens group share one lens: make them alike, "
                "solve it (Solve in the Lens box of one photo), or give one photo another lens group"
            ).format(group=name, what="; ".join(held))
        )
    return {
        "name": name,
        "focal_length": focal,
        "principal_point": data["principal_point"],
        "distortion": data["distortion"],
        "solve": solve,
    }


def photo_result(entry, result, names, image_size):
    """One photo's part of the block result in the form a single Solve stores (apply_result and the
    panel read it): residuals under the pair names, the block's figures alongside."""
    out = dict(entry)
    lens = next(ln for ln in result["lenses"] if ln["name"] == entry["lens"])
    out["solved"] = lens["solved"]
    lens_std = lens.get("std_errors") or {}
    if lens_std:
        out["std_errors"] = dict(out.get("std_errors") or {}) | lens_std
    out["residuals"] = [dict(r, name=names.get(r["name"], r["name"])) for r in entry["residuals"]]
    out["image_size"] = image_size
    out["sigma0"] = result["sigma0"]
    out["iterations"] = result["iterations"]
    out["converged"] = result["converged"]
    out["seed"] = {"method": entry.get("method") or "block"}
    out["outliers"] = [
        names.get(o["name"], o["name"]) for o in result["outliers"] if o["photo"] == entry["name"]
    ]
    out["warnings"] = list(result["warnings"])
    out["block"] = True
    return out


def _adjust(data, context):
    return solving.run_core(context, adjust_json, data, True, rpt_("the block adjustment"), rpt_("the scene"))


def solve_block(context):
    """Adjust every photo match of the scene together and write the result; returns
    (result, messages). Raises ResectionError and changes nothing when the block cannot be solved."""
    scene = context.scene
    data, meta = block_input(context)
    start = time.perf_counter()
    result = _adjust(data, context)
    seconds = time.perf_counter() - start
    by_name = {p["name"]: p for p in result["photos"]}
    placed = []
    for (cam, names, rescale), photo in zip(meta, data["photos"]):
        entry = by_name[cam.name]
        if not entry["oriented"]:
            continue
        r = photo_result(entry, result, names, photo["image_size"])
        r["solve_seconds"] = seconds
        solving.check_placement(scene, cam, r)
        placed.append((cam, r, rescale))
    if not placed:
        raise ResectionError(rpt_("the block adjustment oriented none of the photos"))
    ties = []
    for point in result["points"]:
        empty = bpy.data.objects.get(point["name"])
        if point["kind"] != "tie" or point["world"] is None or not state.is_tie_point(empty):
            continue
        if empty.library is not None:
            raise ResectionError(tie_linked_note(empty.name))
        placement.check_point(empty)
        ties.append((empty, point))
    # Every check is done: from here on only writes.
    messages = []
    for cam, r, rescale in placed:
        messages += solving.place(context, cam, r, rescale, resolution=cam == scene.camera)
    for empty, point in ties:
        place_point(empty, scene, point["world"], point["std_errors"], point.get("covariance"))
    context.view_layer.update()  # matrix_world of the moved Empties, for georef.world and the panel
    messages += left_out_notes(scene, meta)
    not_oriented = [p["name"] for p in result["photos"] if not p["oriented"]]
    if not_oriented:
        messages.append(
            rpt_("Not oriented, left where they were: {names}").format(names=", ".join(not_oriented))
        )
    return result, messages


def place_point(empty, scene, world, std, covariance=None):
    """Move a tie point's Empty to `world` (original coordinates) through matrix_world, with its
    standard errors and 3x3 covariance (None when the block gave none). An animated location is
    keyframed there at the current frame (placement.keyframe_point), so a frame change keeps it."""
    local = Vector(georef.to_local(scene, world))
    if empty.parent is None:
        georef.set_exact(empty, scene, world)
    else:
        mw = empty.matrix_world.copy()
        mw.translation = local
        empty.matrix_world = mw
    placement.keyframe_point(empty, scene.frame_current)
    pc = empty.photo_control
    pc.placed = True
    pc.has_std_error = std is not None
    if std is not None:
        pc.std_error = std
    pc.has_covariance = covariance is not None
    if covariance is not None:
        pc.covariance = [v for row in covariance for v in row]


def distance(a, b, scene):
    """(distance, standard error or None) between two Empties in world units.

    The variance propagates each point's covariance along the direction g of the distance, g^T C g
    (the law of propagation of variances, Mikhail & Ackermann 1976, ch. 3); with only standard
    errors known the covariance is taken diagonal. A control point has none. The correlation between
    the two points is neglected: the block does not keep the off-diagonal point blocks."""
    pa, pb = np.array(georef.world(a, scene)), np.array(georef.world(b, scene))
    d = pb - pa
    length = float(np.linalg.norm(d))
    covs = [point_covariance(o) for o in (a, b)]
    if all(c is None for c in covs) or length == 0.0:
        return length, None
    g = d / length
    var = sum(float(g @ c @ g) for c in covs if c is not None)
    return length, math.sqrt(max(var, 0.0))


def point_covariance(empty):
    """The 3x3 covariance of a solved tie point's Empty (diagonal from its standard errors when
    only those are known), or None."""
    pc = empty.photo_control
    if pc.has_covariance:
        return np.array(pc.covariance).reshape(3, 3)
    if pc.has_std_error:
        return np.diag(np.array(pc.std_error) ** 2)
    return None
