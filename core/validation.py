# SPDX-License-Identifier: GPL-3.0-or-later
"""Checks of a resection problem that name the problem and the points involved.

Values (finite numbers, positive principal distance and weights, unique names) and geometry (enough
points, coincident or collinear control, coincident image points) are checked before solving, so a
user never sees a traceback or a NaN.
"""

import math
from dataclasses import dataclass

import numpy as np

from .errors import ResectionError

# Relative tolerances: a spread below these fractions of the overall size counts as zero.
COINCIDENT = 1e-9
COLLINEAR = 1e-6
MAX_COORDINATE = 1e12
# A focal length, or one point's distance from the others, this many times their spread is in other
# units (or mistyped): said so, where the coincidence test it inflates would name two other points.
OUTLYING = 1e6
# The smallest weight: below it (subnormal numbers) the normal equations underflow to singular ones.
# Weights far below the others' are held (weight_range.py), so only the weights' scale is bounded.
MIN_WEIGHT = 1e-300
# Below this spread the squares of the coordinates underflow: no unit makes such numbers meaningful.
MIN_SPREAD = 1e-100
MAX_FIELD = 1e6  # image radius / focal length: a field of view of 179.9998 deg
# Brown's k1-k3 act on coordinates divided by the focal length (|r| < 1 up to 45 deg off the axis);
# real lenses have |k| well below 10, so beyond this the coefficients are for other units.
MAX_DISTORTION = 100.0


def name_list(names, limit=6):
    """'A, B and C' (at most `limit` names, then 'and N more')."""
    names = [str(n) for n in names]
    if len(names) > limit:
        return ", ".join(names[:limit]) + f" and {len(names) - limit} more"
    if len(names) == 1:
        return names[0]
    return ", ".join(names[:-1]) + " and " + names[-1]


# What to do about a coordinate beyond MAX_COORDINATE: no photo is that large, a survey may be far off.
_HUGE_ADVICE = {
    "world": "check their units, or use a local origin",
    "image": "no photo is that large: check the pick and the image units",
}


def check_values(problem):
    """Finite values, positive principal distance and weights, unique names."""
    names = problem.names
    n = len(problem.points_world)
    if len(problem.points_photo) != n or len(names) != n:
        raise ResectionError(
            f"got {n} world points, {len(problem.points_photo)} image points and {len(names)} names: "
            "each point needs one of each"
        )
    if len(problem.weights) != n or len(problem.enabled) != n:
        raise ResectionError("weights and enabled flags must be given for every point")
    c = problem.principal_distance
    if c is None:
        if not problem.solve_focal:
            raise ResectionError("the focal length is missing: give it, or ask for it to be solved")
    elif not np.isfinite(c) or c <= 0.0:
        raise ResectionError(f"the focal length (principal distance) must be positive, got {c}")
    elif c > MAX_COORDINATE:
        raise ResectionError(f"the focal length {c:g} is too large: check its units")
    ks = np.asarray(problem.distortion).tolist()
    if not all(math.isfinite(k) for k in ks):
        raise ResectionError("the distortion coefficients must be finite numbers")
    big = [f"k{i + 1} = {k:g}" for i, k in enumerate(ks) if abs(k) > MAX_DISTORTION]
    if big:
        raise ResectionError(
            f"the distortion {', '.join(big)} is far beyond any lens (|k| <= {MAX_DISTORTION:g}): Brown's "
            "coefficients here act on image coordinates divided by the focal length; were they given "
            "for coordinates in pixels or mm?"
        )
    if not all(math.isfinite(x) for x in np.asarray(problem.principal_point).tolist()):
        raise ResectionError("the principal point must be two finite numbers")
    for what, arr in (("world", problem.points_world), ("image", problem.points_photo)):
        if arr.size and np.maximum.reduce(np.abs(arr), axis=None) <= MAX_COORDINATE:
            continue  # every coordinate finite and in range (a NaN fails the comparison): no message
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise ResectionError(
                f"point {name_list(np.asarray(names, dtype=object)[bad])}: the {what} coordinates "
                "must be finite numbers"
            )
        # Beyond this, squares overflow or double precision cannot hold the geometry (UTM is ~1e7).
        huge = (np.abs(arr) > MAX_COORDINATE).any(axis=1)
        if huge.any():
            raise ResectionError(
                f"point {name_list(np.asarray(names, dtype=object)[huge])}: the {what} coordinates are "
                f"too large (beyond {MAX_COORDINATE:g}); {_HUGE_ADVICE[what]}"
            )
    if problem.initial_station is not None:
        start = np.asarray(problem.initial_station, dtype=float)
        opk = np.asarray(problem.initial_opk_deg, dtype=float)
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(opk))):
            raise ResectionError("the initial approximation must be finite numbers")
        if np.any(np.abs(start) > MAX_COORDINATE) or np.any(np.abs(opk) > 1e6):
            raise ResectionError(
                f"the initial position {', '.join(f'{v:g}' for v in start)} is too large (beyond "
                f"{MAX_COORDINATE:g}, or angles beyond 1e6 deg): give it in the units of the control "
                "points, or leave it out"
            )
    w = problem.weights
    # Both bounds hold (and no NaN, which fails them) for the usual weights: then no message.
    plain = w.size and np.minimum.reduce(w) >= MIN_WEIGHT and np.maximum.reduce(w) <= MAX_COORDINATE
    bad = None if plain else ~(np.isfinite(w) & (w >= MIN_WEIGHT) & (w <= MAX_COORDINATE))
    if bad is not None and bad.any():
        raise ResectionError(
            f"point {name_list(np.asarray(names, dtype=object)[bad])}: the weight must be a positive "
            f"number from {MIN_WEIGHT:g} up to {MAX_COORDINATE:g} (to leave a point out, disable it)"
        )
    if len(set(names)) == len(names):
        return
    seen = {}
    for name in names:
        if name in seen:
            raise ResectionError(f"the point name {name!r} is used twice: names must be unique")
        seen[name] = True


def _generic_direction(dim):
    direction = np.linspace(1.0, 1.7, dim)
    return direction / np.linalg.norm(direction)


# The sort directions of _close_pairs for world (3-D) and image (2-D) points, computed once.
_DIRECTIONS = {dim: _generic_direction(dim) for dim in (2, 3)}


def _close_pairs(points, tolerance):
    """Pairs of points closer than tolerance (neighbours in a sort along a generic direction)."""
    order = (points @ _DIRECTIONS[points.shape[1]]).argsort()
    ordered = points[order]
    # The neighbours one apart, then two apart, tested in one go.
    diff = np.concatenate([ordered[:-1] - ordered[1:], ordered[:-2] - ordered[2:]])
    close = (np.einsum("ij,ij->i", diff, diff) <= tolerance * tolerance).nonzero()[0].tolist()
    if not close:
        return []
    order, first = order.tolist(), len(points) - 1  # close[k] >= first: two apart
    return [
        (order[k], order[k + 1]) if k < first else (order[k - first], order[k + 2 - first]) for k in close
    ]


def _mean(a):
    """a.mean(axis=0), the same sum and division, without the wrapper's cost."""
    return np.add.reduce(a, axis=0) / len(a)


def _spreads(world_centred, image_centred):
    """The singular values of the centred world (N, 3) and image (N, 2) points, in one LAPACK call.

    The image points get a third, zero column (whose singular value is 0): the values only enter
    the tolerance tests, where a difference of rounding from separate calls does not matter.
    """
    both = np.zeros((2,) + world_centred.shape)
    both[0] = world_centred
    both[1, :, :2] = image_centred
    sv = np.linalg.svd(both, compute_uv=False)
    return sv[0], sv[1, :2]


@dataclass(frozen=True)
class Checked:
    """What check_geometry formed for the active points, for the solve to reuse (the same numbers)."""

    idx: np.ndarray  # the active points
    photo: np.ndarray  # their image coordinates
    centroid: np.ndarray  # of their world coordinates
    centred: np.ndarray  # world coordinates - centroid
    size: float  # RMS distance from the centroid
    world_sv: np.ndarray  # singular values of `centred`
    image_sv: np.ndarray  # singular values of the centred image points


def check_geometry(problem, have_initial, active=None):
    """Enough enabled points; no coincident or collinear control, no coincident image points.

    `active` (default: the enabled points) are the points that enter the solve: not check points.
    Returns a :class:`Checked` (fit.context and diagnostics.plan reuse its numbers).
    """
    idx = np.asarray(problem.enabled if active is None else active).reshape(-1).nonzero()[0]  # np.flatnonzero

    def names():  # only for a message: the list costs more than the checks for many points
        return [problem.names[i] for i in idx.tolist()]

    n = len(idx)
    need = 3 if have_initial else 4
    if n < need:
        listed = f" ({name_list(names())})" if n else ""
        # Points given but left out (disabled, or check points) are the quicker fix: say so.
        more, others = need - n, len(problem.names) - n
        pair = f"pair {more} more point{'s' if more > 1 else ''}"
        left_out = "the disabled or check point" if others == 1 else f"the {others} disabled or check points"
        if not others:
            hint = pair
        elif others > more:
            hint = f"enable {more} of {left_out}, or {pair}"
        elif others == more:
            hint = f"enable {left_out}, or {pair}"
        else:
            hint = f"enable {left_out} and pair {more - others} more"
        if n == 3:
            hint += ", or give an initial approximation to solve from three"
        raise ResectionError(f"{need} enabled points are needed to find the camera, got {n}{listed}: {hint}")
    world = problem.points_world[idx]
    centroid = _mean(world)
    centred = world - centroid
    spread = float(np.maximum.reduce(np.abs(centred), axis=None))  # np.max, without its wrapper
    if 0.0 < spread < MIN_SPREAD:
        raise ResectionError(
            f"the world coordinates of {name_list(names())} differ by at most {spread:.3g}: too small, at "
            "the edge of double precision; give them in other units (e.g. metres)"
        )
    size = float(np.sqrt(_mean(np.add.reduce(centred * centred, axis=1))))
    for i, j in _close_pairs(world, COINCIDENT * max(size, 1e-300)):
        off = np.sqrt(np.add.reduce((world - np.median(world, axis=0)) ** 2, axis=1))
        typical = float(np.median(off))
        if math.dist(world[i], world[j]) > COINCIDENT * typical and off.max() > OUTLYING * typical:
            # Apart against the others' spread, "coincident" only beside one point a million times
            # farther off than they lie from each other: its coordinates are in other units (or mistyped).
            far = int(off.argmax())
            raise ResectionError(
                f"the world coordinates of point {names()[far]} are {off[far]:.3g} from the others', which "
                f"lie within {typical:.3g} of each other: check its units and digits"
            )
        raise ResectionError(
            f"points {names()[i]} and {names()[j]} have the same world coordinates: "
            "pair each control point once, or move one of them"
        )
    photo = problem.points_photo[idx]
    img_centred = photo - _mean(photo)
    sv, isv = _spreads(centred, img_centred)
    if sv[1] <= COLLINEAR * sv[0]:
        raise ResectionError(
            f"the control points {name_list(names())} lie on one line, which leaves the rotation about "
            "it undetermined: add a point off that line"
        )
    photo_spread = float(np.maximum.reduce(np.abs(img_centred), axis=None))
    if 0.0 < photo_spread < MIN_SPREAD:
        raise ResectionError(
            f"the image coordinates of {name_list(names())} differ by at most {photo_spread:.3g}: too small, "
            "at the edge of double precision; give them in pixels or mm"
        )
    if problem.principal_distance is not None:
        # Rays of more than 179.9998 deg from the axis are no camera's: the focal length is in the
        # wrong units (and numbers would overflow).
        rel = photo - problem.principal_point
        reach = math.sqrt(np.maximum.reduce(np.add.reduce(rel * rel, axis=1)))
        if reach > MAX_FIELD * problem.principal_distance:
            raise ResectionError(
                f"the focal length {problem.principal_distance:g} is far too small for image points "
                f"{reach:g} image units from the principal point: check its units"
            )
    img_size = float(np.sqrt(_mean(np.add.reduce(img_centred * img_centred, axis=1))))
    c = problem.principal_distance
    if c is not None and 0.0 < photo_spread <= COINCIDENT * c:
        raise ResectionError(
            f"the image points of {name_list(names())} lie within {photo_spread:.3g} of each other, "
            f"nothing against the focal length {c:g}: the image coordinates and the focal length are "
            "in different units; check both"
        )
    for i, j in _close_pairs(photo, COINCIDENT * max(img_size, problem.principal_distance or 0.0)):
        if math.dist(photo[i], photo[j]) > COINCIDENT * img_size and c > OUTLYING * img_size:
            # Apart against their spread, "coincident" only against a focal length a million times it.
            raise ResectionError(
                f"the focal length {c:g} is far too large for image points spread over {img_size:.3g} image "
                "units: the image coordinates and the focal length are in different units; check both"
            )
        raise ResectionError(
            f"points {names()[i]} and {names()[j]} have the same image coordinates: "
            "each image point must be picked once"
        )
    if isv[1] <= COINCIDENT * isv[0]:
        raise ResectionError(
            f"the image points {name_list(names())} lie on one line: the control is seen edge-on; "
            "add points off that line"
        )
    return Checked(idx, photo, centroid, centred, size, sv, isv)
