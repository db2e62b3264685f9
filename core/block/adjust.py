# SPDX-License-Identifier: GPL-3.0-or-later
"""A block adjustment end to end: orient, adjust, snoop for wrong observations, report statistics.

1. bootstrap.orient: every photo that can be reached, from the control or relatively.
2. The observations that can take part (observations.participating): a tie point needs 2 photos,
   a photo 3 points.
3. lm.adjust over all of them, then statistics.compute.
4. Data snooping (statistics.snooping): the worst observation above the critical value is left out and
   the block adjusted again, until none is; the outliers are named with their photo. They are left
   out of the reported solution only with ``remove_outliers`` (as for a single photo). The segments
   are tested with them (statistics.line_snooping): the worst of all, by T over its critical value.
"""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..adjustment.fit import checking_values
from ..errors import ResectionError
from . import bootstrap, camera_rows, diagnostics, lm, schur, statistics
from .observations import participating

MAX_SNOOPING_ROUNDS = 50


@dataclass
class Adjustment:
    orientation: bootstrap.Orientation
    layout: schur.Layout
    state: object
    stats: statistics.Stats
    iterations: int
    converged: bool
    active: np.ndarray  # (n_obs,) bool: the observations of the reported solution
    outliers: list = field(default_factory=list)  # observation indices
    warnings: list = field(default_factory=list)
    line_outliers: list = field(default_factory=list)  # (block photo, segment name)


def _solve(block, active, state, frame, prior, eps):
    lay = schur.layout(
        block,
        np.flatnonzero(active),
        np.ones(block.n_photos, dtype=bool),
        frame.scale,
        centroid=frame.centroid,
    )
    res = lm.adjust(block, lay, state.copy(), prior, *eps)
    if not math.isfinite(res.cost) or res.singular:
        return lay, res, None
    stats = statistics.compute(block, lay, res.state, prior)
    return lay, res, stats


def run(block, eps_position=None, eps_rotation_arcsec=None, detect_outliers=True, remove_outliers=False):
    """Adjust the block; ResectionError when it cannot be oriented or determined."""
    usable = block.usable()
    try:
        orient = bootstrap.orient(block, usable)
    except bootstrap.LeftOutError:
        raise
    except ResectionError as exc:
        raise ResectionError(diagnostics.with_left_out(str(exc), usable)) from None
    frame = orient.frame
    warnings = list(block.warnings) + diagnostics.not_connected(block, orient.oriented, usable)
    warnings += diagnostics.seen_once(block, usable)
    warnings += diagnostics.intersection(block, usable, orient.oriented, orient.known, orient.angles)
    eps = checking_values(eps_position, eps_rotation_arcsec, frame.scale)
    active = participating(block, usable & orient.oriented[block.obs_photo] & orient.known[block.obs_point])
    prior = frame.to_scaled(block.point_world)
    lay, res, stats = _solve(block, active, orient.state, frame, prior, eps)
    if stats is None or stats.covariance is None:
        behind = camera_rows.origin_behind(block, lay, res.state)
        if behind:
            raise ResectionError(
                f"photo {block.photo_names[behind[0]]}: the world origin (0, 0, 0) is behind the camera, so "
                "it cannot be at the pixel of priors.origin: check that pixel, or the control points' frame"
            )
        raise ResectionError(diagnostics.singular(block, lay))
    first = (lay, res, stats, active)
    outliers, line_outliers = [], []
    if detect_outliers:
        working, state, current = active.copy(), res.state, block
        for _ in range(MAX_SNOOPING_ROUNDS):
            worst = _worst(stats, lay, current)
            if worst is None:
                break
            if isinstance(worst, tuple):
                line_outliers.append(worst)
                p, name = worst
                rows = list(current.camera_rows)
                rows[p] = rows[p].without(name)
                current = dataclasses.replace(current, camera_rows=rows)
            else:
                outliers.append(worst)
                working[worst] = False
                working = participating(block, working)
            trial = _solve(current, working, state, frame, prior, eps)
            if trial[2] is None or trial[2].covariance is None:
                break
            lay, res, stats = trial
            state = res.state
        without = res  # the adjustment without the flagged observations
        if remove_outliers and (outliers or line_outliers):
            first = (lay, res, stats, working)
    # Judged without the flagged observations (the search's last adjustment): what they explain is gone.
    warnings += diagnostics.large_residuals(block, lay, stats.residuals, bool(outliers or line_outliers))
    lay, res, stats, active = first
    warnings += diagnostics.mostly_flagged(block, outliers, usable)
    warnings += diagnostics.few_points(block, lay)
    if not res.converged and (outliers or line_outliers) and not remove_outliers and without.converged:
        # The flagged observations, hundreds of sigmas off, pull against the rest: such a block may
        # converge only linearly (a wrong 3D line with the focal length held: a rate near 0.88; at the
        # limit 4e-6 to 3.6 standard errors from its optimum), where without them it converges at once.
        warnings.append(
            f"the adjustment with the flagged observations stopped after {res.iterations} iterations before "
            "the changes fell below the checking values (they pull against the rest), so the result may "
            f"not be its least-squares optimum; without them it converged in {without.iterations}: leaving "
            "them out (remove_outliers) gives that solution"
        )
    elif not res.converged:
        warnings.append(
            f"the adjustment stopped after {res.iterations} iterations before the changes fell below the "
            "checking values; the result may not be the least-squares optimum"
        )
    return Adjustment(
        orient,
        lay,
        res.state,
        stats,
        res.iterations,
        res.converged,
        active,
        outliers,
        warnings,
        line_outliers,
    )


def _worst(stats, lay, block):
    """The observation index or (photo, segment name) with the largest T above its critical value
    (as a multiple of it), or None when nothing fails."""
    sn = statistics.snooping(stats, lay, block)
    if sn is None:
        return None
    t, crit = sn
    lines = statistics.line_snooping(stats, lay, block, len(lay.obs))
    best, ratio = None, 1.0
    if len(t):
        k = int(np.argmax(t))
        if t[k] > crit:
            best, ratio = int(lay.obs[k]), t[k] / crit
    for p, name, tl, cl in lines:
        if tl > cl and tl / cl > ratio:
            best, ratio = (p, name), tl / cl
    return best
