# SPDX-License-Identifier: GPL-3.0-or-later
"""Finding the exterior orientation for a known interior one: which closed-form seeds to refine.

The distinct closed-form solutions (seed.py) are refined best first; rivals of similar seed cost are
all refined and the lowest optimum kept. When the best optimum still leaves residuals that no
plausible noise explains (more than SUSPICIOUS of the spread of the photo points), the seed triple
was a poor one (for instance nearly critical for an oblique view): seeds from more triples are tried
(a start already refined is not refined again), unless the caller only needs to know whether the
cost can fall below a bound far under the one found (`give_up`: the mirror check,
robustness/diagnostics.py).
"""

import math

import numpy as np

from ..adjustment import refine
from ..geometry import spread
from . import seed

# At most this many rival seeds (distinct closed-form solutions of similar cost) are refined.
MAX_REFINED = 4
# RMS reduced residual / RMS spread of the reduced photo points above which more triples are tried.
SUSPICIOUS = 0.02


def rival_count(cands):
    if not cands:
        return 0
    limit = seed.RIVAL_FACTOR * cands[0].cost + 1e-24
    return min(sum(1 for c in cands if c.cost <= limit), MAX_REFINED)


def _run(world, reduced, weights, starts, at_least, eps, max_iter, refined):
    """The lowest refinement of `starts` (the first of equal ones) and its start, after at_least.

    refined: the keys of the starts refined before (updated here). A start bit for bit equal to one of
    them is not refined again: the refinement is deterministic, so it would end where that one did,
    at a cost no lower than the best found so far, which only a strictly lower cost replaces.
    The first at_least starts are refined together (refine.refine_many, in lock-step: the same
    results as one after another), any later ones one at a time until one leads to a camera.
    """
    best, best_start, done = None, None, 0
    while done < len(starts):
        batch = starts[done : max(at_least, done + 1)]
        keys = [start.station.tobytes() + start.cam_to_world.tobytes() for start in batch]
        new = [j for j, key in enumerate(keys) if key not in refined and key not in keys[:j]]
        poses = [refine.Pose(batch[j].station, batch[j].cam_to_world) for j in new]
        results = dict(zip(new, refine.refine_many(world, reduced, weights, poses, *eps, max_iter=max_iter)))
        # The starts taken in order, as one after another: a start after the end is not counted refined.
        for j, start in enumerate(batch):
            if j in results:
                refined.add(keys[j])
                result = results[j]
                if math.isfinite(result.cost) and (best is None or result.cost < best.cost):
                    best, best_start = result, start
            if best is not None and (best_start.method == "initial" or done + j + 1 >= at_least):
                return best, best_start
        done += len(batch)
    return best, best_start


def best_pose(world, reduced, rays, weights, eps_pos, eps_rot, initial=None, max_iter=100, give_up=None):
    """(refinement, its start, every start tried); the refinement is None if every start failed.

    `initial` is an optional seed.Candidate from the user, tried first (and alone, if it works).
    `give_up`: a cost at or above which the refined rivals are final (no seeds from more triples).
    """
    starts = [initial] if initial is not None else []
    best, refined, eps = None, set(), (eps_pos, eps_rot)
    if initial is not None:
        # The user's start is refined first and kept whenever it leads to a camera: the closed-form
        # seeds are then not needed (the seeds of more triples still are for a suspicious optimum).
        best, best_start = _run(world, reduced, weights, starts, 1, eps, max_iter, refined)
        if len(world) < 4:
            return best, best_start, starts
    if best is None:
        cands = seed.closed_form_candidates(world, reduced, rays, weights)
        starts += cands
        best, best_start = _run(world, reduced, weights, cands, rival_count(cands), eps, max_iter, refined)
    if give_up is not None and best is not None and best.cost >= give_up:
        return best, best_start, starts
    if len(world) > 4 and (best is None or _suspicious(best.cost, reduced, weights)):
        more = seed.closed_form_candidates(world, reduced, rays, weights, triple_count=4)
        starts += more
        # The seeds of the first triple are among them: the ones refined above are not refined again.
        extra, extra_start = _run(world, reduced, weights, more, len(more), eps, max_iter, refined)
        if extra is not None and (best is None or extra.cost < best.cost):
            best, best_start = extra, extra_start
    return best, best_start, starts


def _suspicious(cost, reduced, weights):
    rms = math.sqrt(cost / float(np.add.reduce(weights)))
    return rms > SUSPICIOUS * spread.rms_spread(reduced)
