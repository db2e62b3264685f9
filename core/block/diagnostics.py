# SPDX-License-Identifier: GPL-3.0-or-later
"""Plain words for what a block cannot determine, in the same voice as core/robustness/diagnostics.py.

Each function returns a list of warnings (strings); an error that leaves nothing to solve is raised
where it is found (bootstrap.py, adjust.py).
"""

import math

import numpy as np

from ..adjustment.weight_range import MIN_RATIO
from ..geometry.spread import rms_spread
from ..robustness.diagnostics import LARGE_RESIDUAL_PX
from ..validation import name_list
from .observations import TIE, WEIGHTED

WEAK_ANGLE_DEG = 2.0  # rays of a tie point closer to parallel than this fix it poorly in depth
FEW_POINTS = 6  # a photo oriented from fewer points than this has little redundancy
MOSTLY_FLAGGED = 4  # flagged points, half or more of a photo's, that say the whole photo does not fit


def not_connected(block, oriented, usable):
    """The photos left unoriented: those with too few points taking part because the others are
    disabled or check points named as such, by how many take part (picking more tie points would not
    help them); the others together."""
    taking_part = np.bincount(block.obs_photo[usable], minlength=block.n_photos)
    picked = np.bincount(block.obs_photo, minlength=block.n_photos)
    by_count, rest = {}, []
    for i in np.flatnonzero(~oriented):
        n = int(taking_part[i])
        if n >= 4 or n == picked[i]:
            rest.append(block.photo_names[i])
        else:
            by_count.setdefault(n, []).append(block.photo_names[i])

    def head(names):
        many = len(names) > 1
        verb = "are" if many else "is"
        return f"photo{'s' if many else ''} {name_list(names)} {verb} not connected to the block"

    out = []
    for n, names in sorted(by_count.items()):
        many = len(names) > 1
        whose = "their" if many else "its"
        if n == 0:
            some = f"none of {whose} points takes part (all are disabled or check points)"
        else:
            some = f"only {n} of {whose} points take part (the others are disabled or check points)"
        out.append(
            f"{head(names)}: {some} and {'each' if many else 'it'} needs 4 or more: enable them, or pick more"
        )
    if rest:
        out.append(
            f"{head(rest)}: each needs 4 or more points that are control points or tie points intersected "
            "from the oriented photos (seen in 2 or more of them, taken from different spots); pick more "
            "tie points shared with the other photos"
        )
    return out


def with_left_out(message, usable):
    """`message` (why the block cannot be oriented, which counts only the points taking part) with how
    many image points were left out as disabled or check points, when some were (bootstrap's
    LeftOutError, which says so itself, is not passed here)."""
    left = int(np.count_nonzero(~usable))
    if not left:
        return message
    points = "image point is" if left == 1 else "image points are"
    return f"{message} ({left} of the {len(usable)} {points} disabled or check points and do not count)"


def seen_once(block, usable):
    """Tie points with one usable observation in the whole block."""
    ties = block.point_kind[block.obs_point] == TIE
    counts = np.bincount(block.obs_point[usable & ties], minlength=block.n_points)
    once = np.flatnonzero((counts == 1) & (block.point_kind == TIE))
    out = []
    if len(once):
        where = []
        for j in once[:6]:
            o = np.flatnonzero(usable & (block.obs_point == j))[0]
            where.append(f"{block.point_names[j]} (in {block.photo_names[block.obs_photo[o]]})")
        more = f" and {len(once) - 6} more" if len(once) > 6 else ""
        out.append(
            f"tie point{'s' if len(once) > 1 else ''} {', '.join(where)}{more} "
            f"{'are' if len(once) > 1 else 'is'} seen in only one photo, so "
            f"{'they do' if len(once) > 1 else 'it does'} not take part: pick "
            f"{'them' if len(once) > 1 else 'it'} in a second photo"
        )
    return out


def intersection(block, usable, oriented, known, angles):
    """Tie points left out (rays parallel, behind a photo) and tie points with a small angle."""
    ties = block.point_kind == TIE
    sel = usable & oriented[block.obs_photo]
    counts = np.bincount(block.obs_point[sel], minlength=block.n_points)
    out = []
    lost = np.flatnonzero(ties & (counts >= 2) & ~known)
    if len(lost):
        out.append(
            f"tie point{'s' if len(lost) > 1 else ''} {name_list([block.point_names[j] for j in lost])} "
            "could not be intersected (rays nearly parallel, or the point falls behind a photo): "
            f"{'they were' if len(lost) > 1 else 'it was'} left out; check the picks"
        )
    weak = np.flatnonzero(ties & known & (np.nan_to_num(angles, nan=math.pi) < math.radians(WEAK_ANGLE_DEG)))
    if len(weak):
        low = float(np.degrees(np.nanmin(angles[weak])))
        out.append(
            f"the rays of tie point{'s' if len(weak) > 1 else ''} "
            f"{name_list([block.point_names[j] for j in weak])} meet at a small angle (down to "
            f"{low:.2g} deg): {'their' if len(weak) > 1 else 'its'} depth is weak; pick "
            f"{'them' if len(weak) > 1 else 'it'} in a photo taken from further to the side"
        )
    return out


def mostly_flagged(block, outliers, usable):
    """Photos where data snooping flagged half or more of the usable points (MOSTLY_FLAGGED or more):
    no wrong pick explains that; the photo as a whole does not fit (mirrored, turned a quarter, or
    picked on another photo), and its camera, placed by the few points left, is not to be trusted."""
    flagged = np.bincount(block.obs_photo[np.asarray(outliers, dtype=int)], minlength=block.n_photos)
    picks = np.bincount(block.obs_photo[usable], minlength=block.n_photos)
    out = []
    for p in np.flatnonzero((flagged >= MOSTLY_FLAGGED) & (2 * flagged >= picks)):
        out.append(
            f"photo {block.photo_names[p]}: {flagged[p]} of its {picks[p]} points look wrong, so the photo "
            "itself does not fit the block and its camera is not to be trusted: check that it is not "
            "mirrored or turned (as a scan or an EXIF Orientation can leave it) and that its points were "
            "picked on this photo"
        )
    return out


def few_points(block, lay):
    counts = np.diff(lay.starts)
    few = [block.photo_names[p] for p, n in zip(lay.photos, counts) if n < FEW_POINTS]
    if not few:
        return []
    return [
        f"photo{'s' if len(few) > 1 else ''} {name_list(few)} {'are' if len(few) > 1 else 'is'} oriented "
        f"from fewer than {FEW_POINTS} points: weak geometry, little to check a wrong pick; add points"
    ]


def singular(block, lay):
    """The message when the block's normal equations are singular."""
    free = [block.lenses[i].name for i, s in enumerate(lay.lens_slots) if s]
    lens = (
        f"; or the free interior parameters of lens {name_list(free)} cannot be determined by these "
        "photos (lock them)"
        if free
        else ""
    )
    return (
        "the block does not determine all its unknowns (the reduced normal equations are singular): "
        "a photo may see too few points, or its points lie on one line" + lens + _loose_control(block)
    )


def _loose_control(block):
    """The words on weighted control points whose sigmas are above 1 / MIN_RATIO times the spread of the
    control (weight_range.py): they leave the block's position to rounding error, so no fixed or
    weighted control can place it."""
    weighted = block.point_kind == WEIGHTED
    if not weighted.any():
        return ""
    known = block.point_kind != TIE
    world = block.point_world[known]
    spread = rms_spread(world)
    largest = float(block.point_sigma[weighted].max())
    if not largest > spread / MIN_RATIO:
        return ""
    return (
        f"; or the weighted control points' sigmas (up to {largest:.3g}) are above {1.0 / MIN_RATIO:g} times "
        f"the spread of the control ({spread:.3g}), so they leave the block's position free: give them "
        "smaller sigmas, or fix some (no sigma)"
    )


def large_residuals(block, lay, residuals, flagged):
    """[a warning] when every photo is in pixels and the image residuals of the adjustment `lay` (the
    one without the flagged observations) are far above picking noise: an RMS above
    LARGE_RESIDUAL_PX, as for a single photo. No wrong pick explains them, so the cameras are not
    presented as sound (a mirrored or swapped axis of the control, a focal length far off)."""
    if not len(lay.obs) or not all(block.lenses[block.photo_lens[p]].size for p in lay.photos):
        return []
    squares = np.sum(residuals * residuals, axis=1)
    rms = math.sqrt(float(np.sum(squares)) / len(lay.obs))
    if not rms > LARGE_RESIDUAL_PX:
        return []
    worst = block.label(int(lay.obs[int(np.argmax(squares))]))
    return [
        f"the residuals are large (RMS {rms:.3g} px{' without the flagged picks' if flagged else ''}, far "
        "above picking noise), "
        "so the cameras may be wrong: check that the control points' axes are not mirrored or swapped, "
        f"each lens's focal length, and the picks with the largest residuals first ({worst})"
    ]
