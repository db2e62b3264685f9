# SPDX-License-Identifier: GPL-3.0-or-later
"""The block adjustment against scipy's sparse least squares and COLMAP's: ``python -m bench.block``.

Synthetic aerial blocks (rows x columns of vertical photos, 60 % forward and 30 % side overlap,
0.5 px noise, 1000 px lens held fixed, 20 control points held fixed) of 10, 50 and 100 photos
(``make bench``), and 200 photos x 20,000 points with ``--sizes all``. Control points seen in one
photo only are left out of every solver's input (COLMAP refuses a 3D point with a track of one).
For each block:

- ours: ``core.adjust_json`` from nothing (parsing, orientation without initial values, the
  adjustment, statistics, data snooping and the output dict), and the adjustment alone from the
  true block (``lm.adjust``, the same start the others get);
- scipy: ``least_squares(method="trf", jac_sparsity=...)`` from the true block (synth/block_oracle.py),
  with its default tolerances and finite differences, and converged tightly (complex-step
  derivatives, lsmr tolerance 1e-14, ftol = xtol = gtol = 1e-15);
- COLMAP: pycolmap's Ceres bundle adjuster (``create_default_bundle_adjuster(...).solve()``) with its
  default options, from the true block written as a COLMAP text model (core/formats/colmap_text.py),
  the lens constant and the control points constant 3D points; the time of ``solve`` alone, beside
  the reading of the model and the set-up, and the linear solver Ceres chose.

Every solver's cost is our cost function (lm.evaluate) at its final poses and points, given relative
to the optimum ``adjust_json`` reaches. ``--dense`` adds 100 photos x 5000 points with 90 % / 80 %
overlap (about 100,000 observations), and ``--ring`` 100 photos in a ring around a building with 5000
tie points on its walls and roof, each seen in about half the photos (about 275,000 observations),
without scipy (it takes minutes there). One thread for every library (bench/__init__.py; Ceres'
num_threads = 1). Memory: the peak of Python's and numpy's allocations (tracemalloc) during a
second, untimed ``adjust_json``.
"""

import argparse
import copy
import math
import tempfile
import time
import tracemalloc
from collections import Counter

import numpy as np

from core import adjust_json
from core.adjustment.fit import checking_values
from core.block import contract, lm, model, schur
from core.block.observations import participating
from core.formats import colmap_text
from core.formats.exports import FLIP
from synth import block_oracle, block_scenes

from . import THREADS  # noqa: F401  (one thread, set before numpy is used)

SIZES = [(2, 5, 1000), (5, 10, 3000), (10, 10, 5000), (10, 20, 20000)]


def _problem(blk, data):
    """The parsed block, its frame, layout and control priors, and the true state (every solver's start)."""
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
    lay = schur.layout(block, np.flatnonzero(active), np.ones(block.n_photos, bool), frame.scale)
    return block, frame, lay, state, frame.to_scaled(block.point_world)


def _our_cost(problem, stations, rotations, points):
    """Our cost function (lm.evaluate: weighted squared image residuals) at world stations (n, 3),
    cam_to_world rotations (n, 3, 3) and {name: world} of the adjusted points (others as at the start)."""
    block, frame, lay, start, prior = problem
    state = start.copy()
    state.stations = frame.to_scaled(stations)
    state.rotations = np.asarray(rotations, dtype=float)
    for name, xyz in points.items():
        state.points[block.point_index[name]] = frame.to_scaled(xyz)
    ev = lm.evaluate(block, lay, state, prior, with_jacobians=False)
    return math.inf if ev is None else ev.cost


def _ours_from_truth(problem):
    """Seconds, cost, iterations and observations of lm.adjust from the true block (scipy's start)."""
    block, frame, lay, start, prior = problem
    t = time.perf_counter()
    lay = schur.layout(block, lay.obs, np.ones(block.n_photos, bool), frame.scale)
    r = lm.adjust(
        block,
        lay,
        start.copy(),
        prior,
        *checking_values(None, None, frame.scale),
    )
    return time.perf_counter() - t, r.cost, r.iterations, len(lay.obs)


def _scipy(blk, data, out, tight, problem):
    """Seconds, cost on our model and evaluations of scipy's trf from the true block."""
    control = {c["name"] for c in data["control_points"]}
    used = {p["name"] for p in out["points"] if p["world"] is not None and p["name"] not in control}
    start = {n: w for n, w in zip(blk.names, blk.world) if n in used}
    t = time.perf_counter()
    if tight:
        _, res, solution, names = block_oracle.solve(data, blk.stations, blk.rotations, start)
    else:
        _, res, solution, names = block_oracle.solve(
            data, blk.stations, blk.rotations, start, tol=1e-8, lsmr_tol=None, jac="2-point", max_nfev=None
        )
    seconds = time.perf_counter() - t
    pose, _, pts = solution
    rotations = np.einsum("pij,pjk->pik", blk.rotations, block_oracle.rodrigues(pose[:, 3:]))
    cost = _our_cost(problem, pose[:, :3], rotations, dict(zip(names, pts)))
    return seconds, cost, res.nfev


def without_single_control(data):
    """The input without the control points seen in one photo only: COLMAP's bundle adjuster refuses a
    3D point with a track of one (bundle_adjustment_ceres.cc), so every solver is given this input."""
    control = {c["name"] for c in data["control_points"]}
    seen = Counter(p["name"] for photo in data["photos"] for p in photo["points"])
    out = copy.deepcopy(data)
    for photo in out["photos"]:
        photo["points"] = [p for p in photo["points"] if not (p["name"] in control and seen[p["name"]] < 2)]
    return out


def _colmap(blk, data, out, problem):
    """COLMAP's Ceres bundle adjuster (pycolmap) from the true block, with its default options; the lens
    is held (as in ours and scipy's) and the control points are constant 3D points (the datum).

    Returns (seconds to read the text model, to set up the adjuster, in ``solve``), Ceres' iterations,
    its cost on our model, Ceres' own cost (half the sum of squares) times two, and the linear solver
    Ceres chose with its own total time.
    """
    import pycolmap  # the test environment only

    index = {n: i for i, n in enumerate(blk.names)}
    start = copy.deepcopy(out)
    for i, photo in enumerate(start["photos"]):
        photo["position"], photo["rotation"] = blk.stations[i].tolist(), blk.rotations[i].tolist()
    for p in start["points"]:
        if p["world"] is not None:
            p["world"] = blk.world[index[p["name"]]].tolist()
    # colmap_text.write numbers the photos and the positioned points from 1 in the result's order.
    point_ids = {p["name"]: i + 1 for i, p in enumerate(start["points"]) if p["world"] is not None}
    control = {c["name"] for c in data["control_points"]}
    with tempfile.TemporaryDirectory() as folder:
        colmap_text.write(data, start, folder)
        t0 = time.perf_counter()
        rec = pycolmap.Reconstruction(folder)
        t1 = time.perf_counter()
    options = pycolmap.BundleAdjustmentOptions()
    options.print_summary = False
    options.refine_focal_length = False
    options.refine_extra_params = False
    options.ceres.solver_options.num_threads = 1
    config = pycolmap.BundleAdjustmentConfig()
    for image_id in rec.images:
        config.add_image(image_id)
    point_ids = {n: pid for n, pid in point_ids.items() if rec.exists_point3D(pid)}
    for name, pid in point_ids.items():
        if name in control:
            config.add_constant_point(pid)
    for camera_id in rec.cameras:
        config.set_constant_cam_intrinsics(camera_id)
    t2 = time.perf_counter()
    adjuster = pycolmap.create_default_bundle_adjuster(options, config, rec)
    t3 = time.perf_counter()
    summary = adjuster.solve()
    t4 = time.perf_counter()
    ceres = summary.ceres_summary
    iterations = ceres.num_successful_steps + ceres.num_unsuccessful_steps
    solver = f"{ceres.linear_solver_type_used.name}, Ceres {ceres.total_time_in_seconds:.2f} s"
    stations, rotations = [], []
    for i in range(len(blk.stations)):
        pose = rec.images[i + 1].cam_from_world()
        r_cv = pose.rotation.matrix()
        stations.append(-r_cv.T @ pose.translation)
        rotations.append(r_cv.T @ FLIP)
    points = {n: rec.points3D[pid].xyz for n, pid in point_ids.items() if n not in control}
    cost = _our_cost(problem, np.array(stations), np.array(rotations), points)
    return (t1 - t0, t3 - t2, t4 - t3), iterations, cost, 2.0 * ceres.final_cost, solver


def run(sizes, dense, ring, scipy_up_to, colmap=True):
    print(
        "| photos | points | observations | ours from nothing | peak memory | ours from truth (iterations) "
        "| scipy default | its cost - ours | scipy tight | its cost - ours "
        "| COLMAP solve (iterations) | its cost - ours | COLMAP read, set-up; solver, Ceres time |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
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
        data = without_single_control(blk.to_json(rng, noise_px=0.5))
        t = time.perf_counter()
        out = adjust_json(data)
        total = time.perf_counter() - t
        tracemalloc.start()  # a second run: tracing slows numpy's allocations several times
        adjust_json(data)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        ours = out["sigma0"] ** 2 * out["redundancy"]
        problem = _problem(blk, data)
        t_truth, cost_truth, its, n_obs = _ours_from_truth(problem)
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
                ts, cost, nfev = _scipy(blk, data, out, tight, problem)
                row += [f"{ts:.2f} s ({nfev} evaluations)", f"{(cost - ours) / ours:+.1e}"]
        else:
            row += ["-", "-", "-", "-"]
        if colmap:
            (t_read, t_setup, t_solve), c_its, cost, ceres_cost, solver = _colmap(blk, data, out, problem)
            row += [
                f"{t_solve:.2f} s ({c_its})",
                f"{(cost - ours) / ours:+.1e}",
                f"{t_read:.2f} s, {t_setup:.3f} s; {solver}",
            ]
        else:
            row += ["-", "-", "-"]
        print("| " + " | ".join(row) + " |", flush=True)
        if abs(cost_truth - ours) > 1e-9 * ours:
            print(f"  (from the truth our optimum is {cost_truth:.12g}, from nothing {ours:.12g})")
        if colmap and abs(ceres_cost - cost) > 1e-9 * ours:
            print(f"  (COLMAP's own cost {ceres_cost:.12g}, ours at its solution {cost:.12g})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dense", action="store_true", help="add the 100,000-observation block")
    parser.add_argument("--ring", action="store_true", help="add the 275,000-observation building ring")
    parser.add_argument(
        "--sizes",
        default="moderate",
        choices=("moderate", "all", "none"),
        help="'moderate' (up to 100 photos, make bench), 'all' (adds 200 photos x 20,000 points), "
        "'none' (the extra blocks alone)",
    )
    parser.add_argument("--scipy-up-to", type=int, default=200, help="largest block given to scipy")
    parser.add_argument("--no-colmap", action="store_true", help="leave out COLMAP (pycolmap)")
    args = parser.parse_args(argv)
    sizes = {"moderate": SIZES[:-1], "all": SIZES, "none": []}[args.sizes]
    run(sizes, args.dense, args.ring, args.scipy_up_to, not args.no_colmap)


if __name__ == "__main__":
    main()
