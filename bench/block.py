# SPDX-License-Identifier: GPL-3.0-or-later
"""The block adjustment against scipy's sparse least squares, by hand: ``python -m bench.block``.

Synthetic aerial blocks (rows x columns of vertical photos, 60 % forward and 30 % side overlap,
0.5 px noise, 1000 px lens, 20 control points) from 10 to 200 photos. For each:

- ours: ``core.adjust_json`` from nothing (parsing, orientation without initial values, the
  adjustment, statistics, data snooping and the output dict), and the adjustment alone from the
  true block (``lm.adjust``, the same start scipy gets);
- scipy: ``least_squares(method="trf", jac_sparsity=...)`` from the true block (tests/block_oracle.py),
  with its default tolerances and finite differences, and converged tightly (complex-step
  derivatives, lsmr tolerance 1e-14, ftol = xtol = gtol = 1e-15): its time and its cost against ours.

``--dense`` adds 100 photos x 5000 points with 90 % / 80 % overlap (about 100,000 observations), and
``--ring`` 100 photos in a ring around a building with 5000 tie points on its walls and roof, each
seen in about half the photos (about 275,000 observations), ours only (scipy takes minutes there).
One thread (bench/__init__.py).
Memory: the peak of Python's and numpy's allocations (tracemalloc) during a second, untimed
``adjust_json``.
"""

import argparse
import time
import tracemalloc

import numpy as np

from core import adjust_json
from core.block import contract, lm, model, schur
from core.block.observations import participating
from core.problem import DEFAULT_POSITION_TOLERANCE_RELATIVE, DEFAULT_ROTATION_TOLERANCE_ARCSEC
from synth import block_oracle, block_scenes

from . import THREADS  # noqa: F401  (one thread, set before numpy is used)

SIZES = [(2, 5, 1000), (5, 10, 3000), (10, 10, 5000), (10, 20, 20000)]
ARCSEC = np.pi / (180 * 3600)


def _ours_from_truth(blk, data):
    """Seconds and cost of lm.adjust from the true block (the start scipy gets)."""
    block, _ = contract.block_from_json(data)
    control = block.point_kind != 0
    world = block.point_world[control]
    frame = lm.Frame(
        world.mean(axis=0), float(np.sqrt(np.mean(np.sum((world - world.mean(axis=0)) ** 2, 1))))
    )
    index = {n: i for i, n in enumerate(blk.names)}
    state = model.State(
        frame.to_scaled(blk.stations),
        blk.rotations.copy(),
        np.array([blk.focal]),
        np.array([blk.pp], dtype=float),
        np.array([blk.k], dtype=float),
        frame.to_scaled(blk.world[[index[n] for n in block.point_names]]),
    )
    active = participating(block, block.usable())
    t = time.perf_counter()
    lay = schur.layout(block, np.flatnonzero(active), np.ones(block.n_photos, bool), frame.scale)
    r = lm.adjust(
        block,
        lay,
        state,
        frame.to_scaled(block.point_world),
        DEFAULT_POSITION_TOLERANCE_RELATIVE,
        DEFAULT_ROTATION_TOLERANCE_ARCSEC * ARCSEC,
    )
    return time.perf_counter() - t, r.cost, r.iterations, int(active.sum())


def _scipy(blk, data, out, tight):
    control = {c["name"] for c in data["control_points"]}
    used = {p["name"] for p in out["points"] if p["world"] is not None and p["name"] not in control}
    start = {n: w for n, w in zip(blk.names, blk.world) if n in used}
    t = time.perf_counter()
    if tight:
        cost, res, _, _ = block_oracle.solve(data, blk.stations, blk.rotations, start)
    else:
        cost, res, _, _ = block_oracle.solve(
            data, blk.stations, blk.rotations, start, tol=1e-8, lsmr_tol=None, jac="2-point", max_nfev=None
        )
    return time.perf_counter() - t, cost, res.nfev


def run(sizes, dense, ring, scipy_up_to):
    print(
        "| photos | points | observations | ours from nothing | peak memory | ours from truth (iterations) "
        "| scipy default | its cost - ours | scipy tight | its cost - ours |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    cases = [(r, c, n, 0.6, 0.3) for r, c, n in sizes]
    if dense:
        cases.append((10, 10, 5000, 0.9, 0.8))
    if ring:
        cases.append((1, 100, 5000, None, None))
    for rows, cols, n, overlap, side in cases:
        rng = np.random.default_rng(rows * 100 + cols)
        if overlap is None:
            blk = block_scenes.building(rng, n_photos=cols, n_ties=n, n_control=20)
            overlap = 1.0  # ours only
        else:
            blk = block_scenes.grid(rng, rows, cols, n, overlap=overlap, side=side)
        data = blk.to_json(rng, noise_px=0.5)
        t = time.perf_counter()
        out = adjust_json(data)
        total = time.perf_counter() - t
        tracemalloc.start()  # a second run: tracing slows numpy's allocations several times
        adjust_json(data)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        ours = out["sigma0"] ** 2 * out["redundancy"]
        t_truth, cost_truth, its, n_obs = _ours_from_truth(blk, data)
        row = [
            f"{rows * cols}",
            f"{n}",
            f"{n_obs}",
            f"{total:.2f} s",
            f"{peak:.0f} MB",
            f"{t_truth:.2f} s ({its})",
        ]
        if rows * cols <= scipy_up_to and overlap < 0.9:
            for tight in (False, True):
                ts, cost, nfev = _scipy(blk, data, out, tight)
                row += [f"{ts:.2f} s ({nfev} evaluations)", f"{(cost - ours) / ours:+.1e}"]
        else:
            row += ["-", "-", "-", "-"]
        print("| " + " | ".join(row) + " |", flush=True)
        if abs(cost_truth - ours) > 1e-9 * ours:
            print(f"  (from the truth our optimum is {cost_truth:.12g}, from nothing {ours:.12g})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dense", action="store_true", help="add the 300,000-observation block")
    parser.add_argument("--ring", action="store_true", help="add the 275,000-observation building ring")
    parser.add_argument("--sizes", default="all", help="'all', or 'none' for the extra blocks alone")
    parser.add_argument("--scipy-up-to", type=int, default=200, help="largest block given to scipy")
    args = parser.parse_args(argv)
    run(SIZES if args.sizes == "all" else [], args.dense, args.ring, args.scipy_up_to)


if __name__ == "__main__":
    main()
