# SPDX-License-Identifier: GPL-3.0-or-later
"""New 3D points from oriented photos: tie points intersected and adjusted with the cameras held.

Every tie point of the block input seen in two or more of the held photos is intersected from its
rays (the linear intersection refined on the reprojection error, triangulate.py, through
bootstrap.intersect), then adjusted alone with every pose and lens held (schur.py's held columns,
lm.adjust) so that its covariance is the 3x3 point block of the normal equations, Q_pp = V^-1
(Triggs et al. 2000, eq. 23, with the camera columns held). Its standard errors are
sigma0 * sqrt(diag Q_pp), sigma0 from the tie observations' own residuals with redundancy
2 n_obs - 3 n_points; none without redundancy.
"""

import dataclasses
import math

import numpy as np

from ..errors import ResectionError
from . import bootstrap, lm, schur, statistics
from .contract import block_from_json
from .model import State
from .observations import TIE

# Checking values of the point-only adjustment (scaled frame, radians): far below any use.
EPS = 1e-12


def intersect_held(data, poses):
    """{tie point name: (world, std_errors or None, intersection angle in degrees, 3x3 covariance
    or None)} of the block input `data` with the photos in `poses` ({name: (station, cam_to_world)},
    world) held."""
    blk, _ = block_from_json(data)
    oriented = np.array([name in poses for name in blk.photo_names], dtype=bool)
    stations = np.array([poses[n][0] if n in poses else (0.0, 0.0, 0.0) for n in blk.photo_names])
    rotations = np.array([poses[n][1] if n in poses else np.eye(3) for n in blk.photo_names])
    # Centred and scaled coordinates: the frame of the held stations.
    centroid = stations[oriented].mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((stations[oriented] - centroid) ** 2, axis=1))))
    if not scale > 0.0:
        raise ResectionError("the solved photos are all at one place: no rays to intersect")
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
    std = cov = None
    if stats.covariance is not None and redundancy > 0 and math.isfinite(stats.cost):
        # sigma0 of the point-only adjustment (its own redundancy), not the block's.
        own = dataclasses.replace(stats, sigma0=math.sqrt(stats.cost / redundancy))
        cov = statistics.point_covariance(own, frame)
        std = statistics.point_std(own, frame)
    for i, j in enumerate(lay.free_points.tolist()):
        world = frame.to_world(res.state.points[j])
        if not np.all(np.isfinite(world)):
            continue
        out[blk.point_names[j]] = (
            [float(v) for v in world],
            None if std is None else [float(v) for v in std[i]],
            math.degrees(float(angles[j])),
            None if cov is None else cov[i].tolist(),
        )
    return out
