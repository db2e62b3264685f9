# SPDX-License-Identifier: GPL-3.0-or-later
"""Orientation of a block without initial values: resection, intersection, and so on.

1. Every photo that sees four or more control points is resected by the single-photo solver (core's
   closed-form seed and refinement, ``core.solve``), with the focal length solved too when its lens
   has none yet (six points or more).
2. Every tie point seen in two or more oriented photos is intersected (triangulate.py).
3. Photos that see four or more of the points now known are resected from them: first by Boge's
   refinement (``core.adjustment.refine``) from the pose of the oriented photo sharing most of them, and by
   ``core.solve`` when that does not converge to plausible residuals. 2. and 3. repeat until no
   photo is added; photos left over are reported as not connected to the block.
4. Whenever the number of oriented photos has grown by half, they are adjusted together for a few
   iterations (lm.py), so that the errors of 2. and 3. do not accumulate across a large block.
5. When that leaves photos out (no photo sees 4 control points, or the photos that do share no tie
   points), the block is also grown from the pair of photos with the most common points, oriented
   relatively (relative.py): in that pair's frame (the adjustments of 4. holding 7 parameters of the
   pair as the datum) until 3 control points not on one line are intersected, then placed on them by a
   3D similarity (similarity.py) and grown on. The attempt that orients more photos is kept.

Everything is done in the adjustment's scaled frame (lm.Frame), fixed by the control points.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..adjustment import refine
from ..closed_forms import pose_search, relative, similarity, triangulate
from ..errors import ResectionError
from ..geometry import distortion, spread
from ..problem import Problem
from ..solver import solve
from ..validation import name_list
from . import lm, model, point_priors, schur
from .lm import Frame
from .observations import TIE, participating

MIN_POINTS = 4  # a resection without an initial approximation
MIN_POINTS_FOCAL = 6  # with the focal length solved
RESECTION_POINTS = 60  # at most this many well-spread points seed a resection (the adjustment uses all)
MIN_ANGLE_DEG = 0.05  # rays closer to parallel than this fix no point: it is left out
MIN_RELATIVE = 5
SETTLE_GROWTH = 1.5  # the oriented photos are adjusted together whenever their number grows by half
SETTLE_ITERATIONS = 2
NEIGHBOUR_SUSPICIOUS = 5 * pose_search.SUSPICIOUS
# The control that places a relative block must span a triangle: its second singular value at least
# this fraction of the first (a thinner one leaves the rotation about its long axis weak).
PLACE_SPREAD = 0.05


@dataclass
class Orientation:
    state: model.State
    frame: Frame
    oriented: np.ndarray  # (n_photos,) bool
    known: np.ndarray  # (n_points,) bool: a position (control, or intersected)
    angles: np.ndarray  # (n_points,) intersection angle, radians (NaN if not intersected)
    method: list = field(default_factory=list)  # per photo: how it was oriented, or None
    relative_pair: tuple | None = None


class LeftOutError(ResectionError):
    """No orientation because the points left out (disabled or check points) were needed; the
    message says so already."""


def _frame(block, usable):
    """The scaled frame of the observed control points; ResectionError when there are none."""
    control = block.point_kind != TIE
    seen = np.unique(block.obs_point[usable & control[block.obs_point]])
    if len(seen) == 0:
        if np.any(control[block.obs_point]):  # picked, but none takes part: "pick" would mislead
            raise LeftOutError(
                "every control point picked in the photos is disabled or a check point there, so the "
                "block has no datum: enable at least 3 of them (not on one line)"
            )
        raise ResectionError(
            "no photo sees a control point, so the block has no datum: pick at least 3 control points "
            "(not on one line) in the photos"
        )
    world = block.point_world[seen]
    centroid = world.mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((world - centroid) ** 2, axis=1))))
    return Frame(centroid, scale if scale > 0.0 else 1.0), seen


def _initial_state(block, frame):
    n, m = block.n_photos, len(block.lenses)
    state = model.State(
        stations=np.zeros((n, 3)),
        rotations=np.tile(np.eye(3), (n, 1, 1)),
        focal=np.array([np.nan if ln.focal is None else ln.focal for ln in block.lenses], dtype=float),
        pp=np.array([ln.pp for ln in block.lenses], dtype=float).reshape(m, 2),
        k=np.array([ln.k for ln in block.lenses], dtype=float).reshape(m, 3),
        points=frame.to_scaled(block.point_world),
    )
    return state


def _spread(xy, count):
    """Indices of at most `count` image points spread over the photo (farthest-point order)."""
    if len(xy) <= count:
        return np.arange(len(xy))
    chosen = [int(np.argmax(np.sum((xy - xy.mean(axis=0)) ** 2, axis=1)))]
    dist = np.sum((xy - xy[chosen[0]]) ** 2, axis=1)
    for _ in range(count - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.sum((xy - xy[nxt]) ** 2, axis=1))
    return np.array(chosen)


def _from_neighbour(block, state, photo, obs, start):
    """Boge's refinement (core.adjustment.refine) of the photo's pose from the pose of photo `start`;
    True if it converges to residuals below NEIGHBOUR_SUSPICIOUS of the spread of the photo points (a wrong
    minimum leaves far more; the intersected points of a growing block, not yet adjusted, leave a few
    per cent, which the closed-form search could not improve on)."""
    lens = block.photo_lens[photo]
    reduced = (block.obs_xy[obs] - state.pp[lens]) / state.focal[lens]
    reduced = distortion.undistort(reduced, state.k[lens])
    world = state.points[block.obs_point[obs]]
    weights = block.obs_weight[obs]
    r = refine.refine(
        world, reduced, weights, state.stations[start], state.rotations[start], 1e-10, 1e-12, max_iter=30
    )
    if not (r.converged and math.isfinite(r.cost)):
        return False
    if math.sqrt(r.cost / float(np.sum(weights))) > NEIGHBOUR_SUSPICIOUS * spread.rms_spread(reduced):
        return False
    state.stations[photo] = r.station
    state.rotations[photo] = r.cam_to_world
    return True


def _resect(block, state, photo, obs, robust, start=None):
    """Orient one photo from the known points of its observations `obs`; True on success.

    start: an oriented photo that shares points with it, whose pose is tried first as the initial
    approximation (cheaper than the closed-form search, which follows when it fails).
    """
    lens = block.photo_lens[photo]
    focal = state.focal[lens]
    unknown_focal = not math.isfinite(focal)
    pick = obs[_spread(block.obs_xy[obs], RESECTION_POINTS)]
    if start is not None and not unknown_focal and _from_neighbour(block, state, photo, pick, start):
        return True
    problem = Problem(
        points_world=state.points[block.obs_point[pick]],
        points_photo=block.obs_xy[pick],
        principal_distance=None if unknown_focal else float(focal),
        principal_point=state.pp[lens],
        names=[block.point_names[j] for j in block.obs_point[pick]],
        weights=block.obs_weight[pick],
        solve_focal=unknown_focal,
        distortion=state.k[lens],
        image_size=block.lenses[lens].size,
        detect_outliers=robust and len(pick) >= 6,
        remove_outliers=True,
    )
    try:
        sol = solve(problem)
    except ResectionError:
        return False
    state.stations[photo] = sol.station
    state.rotations[photo] = sol.cam_to_world
    if unknown_focal:
        state.focal[lens] = sol.principal_distance
    return True


def intersect(block, state, usable, oriented, points):
    """Intersect the points `points` (bool mask) from the oriented photos; (positions, ok, angles)."""
    sel = usable & oriented[block.obs_photo] & points[block.obs_point]
    obs = np.flatnonzero(sel)
    n = block.n_points
    out = np.full((n, 3), np.nan)
    angles = np.full(n, np.nan)
    count = np.bincount(block.obs_point[obs], minlength=n)
    obs = obs[count[block.obs_point[obs]] >= 2]
    if len(obs) == 0:
        return out, np.zeros(n, dtype=bool), angles
    ids, index = np.unique(block.obs_point[obs], return_inverse=True)
    dirs = triangulate.ray_directions(block, state, obs)
    centres = state.stations[block.obs_photo[obs]]
    pts = triangulate.linear(centres, dirs, index, len(ids))
    ang = triangulate.angles(dirs, index, len(ids))
    pts = triangulate.refine(block, state, obs, index, pts)
    ok = triangulate.in_front(block, state, obs, index, pts) & (ang >= math.radians(MIN_ANGLE_DEG))
    out[ids] = pts
    angles[ids] = ang
    good = np.zeros(n, dtype=bool)
    good[ids] = ok
    return out, good, angles


def _grow(block, state, usable, oriented, known, movable, method, how, settle, place=None):
    """Steps 2-3 until no photo is added; `movable` marks the points that are intersected.

    settle: a function adjusting the oriented photos, called whenever their number has grown by
    SETTLE_GROWTH since the last call (so a few times in all: the number grows geometrically), once
    the block has its datum. place: for a relatively oriented block, a function that places it on its
    control as soon as it can (True then); until then there is no datum to adjust on.
    """
    settle = [settle, 1]
    rays = np.full(block.n_points, -1)
    attempted = {}
    angles = np.full(block.n_points, np.nan)
    robust = how == "control"
    while True:
        obs_known = usable & known[block.obs_point]
        counts = np.bincount(block.obs_photo[obs_known], minlength=block.n_photos)
        candidates = []
        for p in np.flatnonzero(~oriented):
            need = MIN_POINTS if math.isfinite(state.focal[block.photo_lens[p]]) else MIN_POINTS_FOCAL
            if counts[p] >= need and counts[p] > attempted.get(p, 0):
                candidates.append(p)
        if not candidates:
            break
        added = False
        shared = _shared(block, usable & known[block.obs_point], oriented)
        for p in sorted(candidates, key=lambda p: -counts[p]):
            obs = np.flatnonzero(obs_known & (block.obs_photo == p))
            attempted[p] = counts[p]
            start = int(np.argmax(shared[p])) if shared[p].max() > 0 else None
            if _resect(block, state, p, obs, robust, start):
                oriented[p] = True
                method[p] = how
                added = True
        how, robust = "points", False
        if np.any(movable):
            _intersect_into(block, state, usable, oriented, movable, known, angles, rays)
        if place is not None and place():
            place = None
            _intersect_into(block, state, usable, oriented, movable, known, angles)
            rays[:] = -1
        # Once every photo is oriented the final adjustment follows at once: no settle before it.
        if added and not oriented.all() and oriented.sum() >= settle[1] * SETTLE_GROWTH:
            settle[0](state, oriented, known, placed=place is None)
            settle[1] = oriented.sum()
            rays[:] = np.where(known, rays, -1)  # the settled points stand; the others are tried again
        if not added:
            break
    return angles


def _intersect_into(block, state, usable, oriented, movable, known, angles, rays=None):
    """Intersect the movable points; with `rays` (the ray count of each point at the last call,
    updated here), only those that have gained a ray since (the others are as good as they were, or
    adjusted by the last settle)."""
    todo = movable.copy()
    if rays is not None:
        sel = usable & oriented[block.obs_photo]
        count = np.bincount(block.obs_point[sel], minlength=block.n_points)
        todo &= count != rays
        rays[:] = count
    pts, ok, ang = intersect(block, state, usable, oriented, todo)
    state.points[todo] = pts[todo]
    known[todo] = ok[todo]
    angles[todo] = ang[todo]


def _shared(block, sel, oriented):
    """(n_photos, n_photos) number of points of `sel` each photo shares with each oriented photo."""
    incidence = np.zeros((block.n_photos, block.n_points))
    incidence[block.obs_photo[sel], block.obs_point[sel]] = 1.0
    shared = incidence @ incidence[oriented].T
    out = np.zeros((block.n_photos, block.n_photos))
    out[:, oriented] = shared
    return out


def _settler(block, usable, frame, pair=None):
    """A short adjustment of the photos oriented so far, which keeps the errors of resection and
    intersection from accumulating across a large block.

    The datum is the control; for a relatively oriented block not yet placed (`pair` given, and
    placed() False), the first photo of the pair and the largest coordinate of the second's station
    are held instead (the 7 parameters of a similarity: a minimal datum, so the shape is not forced).
    """
    prior = frame.to_scaled(block.point_world)

    def settle(state, oriented, known, placed=True):
        active = participating(block, usable & oriented[block.obs_photo] & known[block.obs_point])
        if not active.any():
            return
        held, free_control = (), False
        if not placed:
            a, b = pair
            axis = int(np.argmax(np.abs(state.stations[b] - state.stations[a])))
            held, free_control = [(a, k) for k in range(6)] + [(b, axis)], True
        lay = schur.layout(
            block, np.flatnonzero(active), oriented, frame.scale, held, free_control, frame.centroid
        )
        r = lm.adjust(block, lay, state.copy(), prior, 1e-6, 1e-6, max_iter=SETTLE_ITERATIONS)
        if math.isfinite(r.cost) and not r.singular:
            state.stations[:], state.rotations[:] = r.state.stations, r.state.rotations
            state.points[:], state.focal[:] = r.state.points, r.state.focal
            state.pp[:], state.k[:] = r.state.pp, r.state.k

    return settle


def orient(block, usable):
    """Orient the block (Orientation); ResectionError when no photo can be oriented or no datum.

    From the control first; when that leaves photos out (a strip whose photos with 4 control points
    share no tie points with each other), from a relative pair as well, and the attempt that orients
    more photos is kept.
    """
    frame, seen_control = _frame(block, usable)
    first = _from_control(block, usable, frame, seen_control)
    if first.oriented.all():
        return first
    try:
        second = _from_pair(block, usable, frame, seen_control)
    except ResectionError:
        if first.oriented.any():
            return first
        raise
    return second if second.oriented.sum() > first.oriented.sum() else first


def _start(block, frame, seen_control):
    """A fresh state, nothing oriented, the observed control known."""
    state = _initial_state(block, frame)
    known = np.zeros(block.n_points, dtype=bool)
    known[seen_control] = True
    return state, np.zeros(block.n_photos, dtype=bool), known, [None] * block.n_photos


def _from_control(block, usable, frame, seen_control):
    state, oriented, known, method = _start(block, frame, seen_control)
    movable = block.point_kind == TIE
    settle = _settler(block, usable, frame)
    angles = _grow(block, state, usable, oriented, known, movable, method, "control", settle)
    return Orientation(state, frame, oriented, known, angles, method, None)


def _from_pair(block, usable, frame, seen_control):
    state, oriented, known, method = _start(block, frame, seen_control)
    pair, pair_angles = _relative_start(block, state, usable, oriented, known, method)
    movable = np.ones(block.n_points, dtype=bool)  # the control points too, until the block is placed
    placed = []

    def place():
        if not _place(block, state, frame, known, oriented, seen_control, final=False):
            return False
        known[seen_control] = True
        state.points[seen_control] = frame.to_scaled(block.point_world[seen_control])
        movable[:] = block.point_kind == TIE
        placed.append(True)
        return True

    settle = _settler(block, usable, frame, pair)
    if not place():
        angles = _grow(block, state, usable, oriented, known, movable, method, "points", settle, place)
    else:
        angles = _grow(block, state, usable, oriented, known, movable, method, "points", settle)
    if not placed:
        _place(block, state, frame, known, oriented, seen_control, final=True)
    # The pair's points not intersected again since keep their angles from the pair (a similarity
    # keeps angles): without them a block of two photos had none, and no weak-depth warning.
    angles = np.where(np.isnan(angles), pair_angles, angles)
    return Orientation(state, frame, oriented, known, angles, method, pair)


def _relative_start(block, state, usable, oriented, known, method):
    """Orient the best pair relatively (photo a at the origin); (the pair, the intersection angles of
    the points), or ResectionError."""
    focal_known = np.isfinite(state.focal[block.photo_lens])
    sel = usable & focal_known[block.obs_photo]
    incidence = np.zeros((block.n_photos, block.n_points))
    incidence[block.obs_photo[sel], block.obs_point[sel]] = 1.0
    common = incidence @ incidence.T
    np.fill_diagonal(common, 0.0)
    order = np.argsort(-common, axis=None, kind="stable")
    tried = 0
    for flat in order:
        a, b = divmod(int(flat), block.n_photos)
        if a > b:
            continue
        if common[a, b] < MIN_RELATIVE or tried >= 10:
            break
        tried += 1
        pts = np.flatnonzero((incidence[a] > 0) & (incidence[b] > 0))
        oa, ob = (_observation_of(block, sel, photo)[pts] for photo in (a, b))
        da = triangulate.camera_rays(block, state, oa)
        db = triangulate.camera_rays(block, state, ob)
        pose = relative.relative_pose(da, db)
        if pose is None:
            continue
        r, t = pose
        state.stations[a], state.rotations[a] = 0.0, np.eye(3)
        state.rotations[b] = r.T
        state.stations[b] = -r.T @ t
        trial = oriented.copy()
        trial[[a, b]] = True
        every = np.ones(block.n_points, dtype=bool)
        positions, ok, angles = intersect(block, state, usable, trial, every)
        if ok.sum() < MIN_RELATIVE:
            continue
        oriented[:] = trial
        method[a] = method[b] = "relative orientation"
        state.points[:] = positions
        known[:] = ok
        return (a, b), angles
    names = block.photo_names
    if tried:
        # Pairs sharing enough points were tried and gave no pose, or rays meeting nowhere: photos taken
        # from one spot (a turn of the camera alone) have no baseline for a relative orientation.
        a, b = divmod(int(order[0]), block.n_photos)
        raise ResectionError(
            f"no photo sees 4 or more control points, and the photos that share points (such as "
            f"{names[a]} and {names[b]}, {int(common[a, b])} points) could not be oriented relatively: "
            "their rays do not meet, as when the photos were taken from the same spot; pick 4 or more "
            "control points in a photo, or add photos taken from other positions"
        )
    raise ResectionError(
        "no photo sees 4 or more control points, and no two photos share 5 or more points from which "
        f"to orient them relatively ({name_list(names)}): pick more control points or tie points"
    )


def _parallel(block, oriented, known, seen_control):
    """The words on control points seen in 2 or more oriented photos whose rays did not meet (not
    intersected, so they cannot place the block), or "": photos taken from nearly one spot."""
    sel = block.usable() & oriented[block.obs_photo]
    count = np.bincount(block.obs_point[sel], minlength=block.n_points)
    lost = [j for j in seen_control if count[j] >= 2 and not known[j]]
    if not lost:
        return ""
    return (
        f"; {name_list([block.point_names[j] for j in lost])} "
        f"{'are' if len(lost) > 1 else 'is'} seen in the oriented photos, but the rays do not meet, as "
        "when the photos were taken from nearly the same spot (add photos taken from other positions)"
    )


def _observation_of(block, sel, photo):
    """(n_points,) index of the observation of each point in `photo` among `sel`, or -1."""
    out = np.full(block.n_points, -1)
    obs = np.flatnonzero(sel & (block.obs_photo == photo))
    out[block.obs_point[obs]] = obs
    return out


def _place(block, state, frame, known, oriented, seen_control, final):
    """Move the relatively oriented block onto its control by a 3D similarity (Umeyama 1991), or,
    with fewer than 3 control points not on one line, onto its control and its priors between points
    (point_priors.place).

    False when these do not fix the similarity yet; with `final`, that is an error: the block has no
    datum.
    """
    placed = seen_control[known[seen_control]]
    target = frame.to_scaled(block.point_world[placed])
    collinear = True
    if len(placed) >= 3:
        sv = np.linalg.svd(target - target.mean(axis=0), compute_uv=False)
        collinear = sv[1] <= PLACE_SPREAD * sv[0]
    if len(placed) >= 3 and not collinear:
        s, r, t = similarity.umeyama(state.points[placed], target)
    else:
        # Fewer control points than a similarity needs: distances and axes between points may fix the rest.
        ups = state.rotations[oriented][:, :, 1]
        sim = point_priors.place(state.points, known, placed, target, block.point_priors, frame.scale, ups)
        if sim is None and not final:
            return False
        if sim is None:
            names = [block.point_names[j] for j in placed]
            have = (
                f" ({name_list(names)}, on one line)"
                if len(placed) >= 3
                else (f" ({name_list(names)})" if names else "")
            )
            raise ResectionError(
                f"the datum is missing: the block needs 3 control points not on one line, each seen in 2 or "
                f"more oriented photos, and has {len(placed)}{have}"
                f"{_parallel(block, oriented, known, seen_control)}: "
                "pick more control points in the photos, or give priors.distances and priors.axes between "
                "points that fix the scale and the rotation"
            )
        s, r, t = sim
    idx = np.flatnonzero(oriented)
    state.stations[idx] = s * state.stations[idx] @ r.T + t
    state.rotations[idx] = np.einsum("ij,pjk->pik", r, state.rotations[idx])
    state.points[known] = s * state.points[known] @ r.T + t
    return True
