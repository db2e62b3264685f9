# SPDX-License-Identifier: GPL-3.0-or-later
"""Measure Tie Points: new 3D points from solved photos, with the cameras and lenses held.

Every tie point picked in two or more solved photos is intersected from its rays (the core's
linear intersection refined on the reprojection error, core/block/triangulate.py, through
bootstrap.intersect), then adjusted alone with every pose and lens held (core/block/schur.py's held
columns, lm.adjust) so that its covariance is the 3x3 point block of the normal equations,
Q_pp = V^-1 (Triggs et al. 2000, eq. 23, with the camera columns held). Its standard errors are
sigma0 * sqrt(diag Q_pp), sigma0 from the tie observations' own residuals with redundancy
2 n_obs - 3 n_points; none without redundancy. The core has no JSON entry point for this yet, so
this module composes the core's block parts; the block's own JSON stays core.adjust_json.
"""

import math

import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.block import bootstrap, lm, schur, statistics
from ..core.block.contract import block_from_json
from ..core.block.model import State
from ..core.block.observations import TIE
from . import block, georef, photo_problem, state

# Checking values of the point-only adjustment (scaled frame, radians): far below any use.
EPS = 1e-12


def held_photos(scene):
    """The solved photo matches (their cameras are held as they are)."""
    return [cam for cam in state.photo_matches(scene) if cam.photo_match.has_result]


def measurable(scene):
    """Tie-point Empties picked in two or more solved photos."""
    count = {}
    for cam in held_photos(scene):
        for pair in cam.photo_match.points:
            cp = pair.control_point
            if state.is_tie_point(cp) and pair.enabled and not pair.held_out:
                count[cp.name] = count.get(cp.name, 0) + 1
    return [name for name, n in sorted(count.items()) if n >= 2]


def intersect_held(data, poses):
    """{tie point name: (world, std_errors or None, intersection angle in degrees)} of the block
    input `data` with the photos in `poses` ({name: (station, cam_to_world)}, world) held."""
    blk, _ = block_from_json(data)
    oriented = np.array([name in poses for name in blk.photo_names], dtype=bool)
    stations = np.array([poses[n][0] if n in poses else (0.0, 0.0, 0.0) for n in blk.photo_names])
    rotations = np.array([poses[n][1] if n in poses else np.eye(3) for n in blk.photo_names])
    # Centred and scaled coordinates: the frame of the held stations.
    centroid = stations[oriented].mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((stations[oriented] - centroid) ** 2, axis=1))))
    if not scale > 0.0:
        raise ResectionError(rpt_("the solved photos are all at one place: no rays to intersect"))
    frame = lm.Frame(centroid, scale)
    for ln in blk.lenses:
        ln.free = ()  # every lens held
    st = State(
        stations=frame.to_scaled(stations),
        rotations=rotations,
        focal=np.array([ln.focal for ln in blk.lenses], dtype=float),
        pp=np.array([ln.pp for ln in blk.lenses], dtype=float),
        k=np.array([ln.k for ln in blk.lenses], dtype=float),
        points=np.zeros((blk.n_points, 3)),
    )
    usable = blk.usable()
    points, ok, angles = bootstrap.intersect(blk, st, usable, oriented, blk.point_kind == TIE)
    out = {}
    if not ok.any():
        return out
    st.points[ok] = points[ok]
    active = usable & oriented[blk.obs_photo] & ok[blk.obs_point]
    held = [(p, k) for p in np.flatnonzero(oriented).tolist() for k in range(6)]
    lay = schur.layout(blk, np.flatnonzero(active), oriented, scale, held=held)
    prior = np.full((blk.n_points, 3), np.nan)
    res = lm.adjust(blk, lay, st.copy(), prior, EPS, EPS)
    stats = statistics.compute(blk, lay, res.state, prior)
    redundancy = 2 * len(lay.obs) - 3 * lay.n_free
    std = None
    if stats.covariance is not None and redundancy > 0 and math.isfinite(stats.cost):
        sigma0 = math.sqrt(stats.cost / redundancy)
        q = np.diagonal(stats.covariance.q_pp, axis1=1, axis2=2)
        std = sigma0 * scale * np.sqrt(np.maximum(q, 0.0))
    for i, j in enumerate(lay.free_points.tolist()):
        world = frame.to_world(res.state.points[j])
        if not np.all(np.isfinite(world)):
            continue
        out[blk.point_names[j]] = (
            [float(v) for v in world],
            None if std is None else [float(v) for v in std[i]],
            math.degrees(float(angles[j])),
        )
    return out


def measure(context):
    """Intersect every tie point seen in two or more solved photos with the cameras held and move
    its Empty there with its standard errors; returns ({name: (world, std, angle)}, names not
    measured). Raises ResectionError, changing nothing, when none can be measured."""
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
    linked = [n for n, e in empties.items() if e.library is not None]
    if linked:
        raise ResectionError(
            rpt_("the tie points {names} are linked from a library and cannot be moved").format(
                names=", ".join(linked)
            )
        )
    for name, (world, std, _) in measured.items():
        block.place_point(empties[name], scene, world, std)
    context.view_layer.update()
    return measured, [n for n in wanted if n not in measured]
