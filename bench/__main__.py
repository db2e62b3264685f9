# SPDX-License-Identifier: GPL-3.0-or-later
"""``make bench``: speed and accuracy against OpenCV, PoseLib and COLMAP, and Boge's iteration counts.

Speed: a full solve (validation, seed, refinement, statistics) against OpenCV's SQPnP followed by
solvePnPRefineLM with its default criteria, one thread, median over scenes; OpenCV is the fastest
wheel that installs (4.11.0.86: the 4.12 and 4.13 wheels are 10-25x slower per call on the machines
measured), and the newest wheel runs in its own environment (.venv-cvnew) for a second column. The
default solve, with its search for wrong pairs, is also set against PoseLib's and COLMAP's robust
estimate + refinement. Accuracy: at 1 px noise,
the median rotation error against the truth and our residual against OpenCV's best refined one
(SQPnP + solvePnPRefineLM run to 200 iterations at 1e-15).
"""

import contextlib
import json
import math
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from core import Problem, ResectionError, solve
from core.robustness import diagnostics
from synth import scenes

from . import THREADS, lines

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _time(fn, repeat):
    """Median seconds of fn() over `repeat` calls (after one warm-up call)."""
    fn()
    samples = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t)
    return statistics.median(samples)


def _opencv_default(world, photo, c):
    import cv2

    obj = np.ascontiguousarray(world - world.mean(axis=0))
    img = np.ascontiguousarray(np.stack([photo[:, 0], -photo[:, 1]], axis=1))
    k = np.array([[c, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, 1.0]])

    def run():
        _, rvec, tvec = cv2.solvePnP(obj, img, k, None, flags=cv2.SOLVEPNP_SQPNP)
        cv2.solvePnPRefineLM(obj, img, k, None, rvec, tvec)

    return run


def _pixels(scene, photo):
    """Centred world points, image points in pixels (y down, principal point at 0) and c in pixels."""
    img = np.stack([photo[:, 0], -photo[:, 1]], axis=1) / scene.pixel_size
    return scene.world - scene.world.mean(axis=0), img, scene.principal_distance / scene.pixel_size


def _poselib(world, img, c):
    """PoseLib's LO-RANSAC with its default options (12 px threshold) and its refinement."""
    import poselib

    camera = {"model": "SIMPLE_PINHOLE", "width": 640, "height": 480, "params": [c, 0.0, 0.0]}
    return lambda: poselib.estimate_absolute_pose(img, world, camera, {}, {})


def _pycolmap(world, img, c):
    """COLMAP's LO-RANSAC + refinement (estimate_and_refine_absolute_pose), default options, 1 thread."""
    import pycolmap

    camera = pycolmap.Camera(model="SIMPLE_PINHOLE", width=640, height=480, params=[c, 0.0, 0.0])
    options = pycolmap.AbsolutePoseEstimationOptions()
    options.ransac.num_threads = 1
    return lambda: pycolmap.estimate_and_refine_absolute_pose(img, world, camera, options)


def _newest_opencv(groups, repeat):
    """Medians per scene group from the newest OpenCV wheel, run in its own environment, or a reason."""
    python = os.environ.get("BENCH_OPENCV_NEWEST_PYTHON", str(ROOT / ".venv-cvnew" / "bin" / "python"))
    if not pathlib.Path(python).exists():
        return None, f"no environment with the newest OpenCV ({python} is missing; `make bench` makes it)"
    arrays = {"repeat": np.array(repeat)}
    for key, items in groups.items():
        arrays[f"{key}/count"] = np.array(len(items))
        for i, (world, photo, c) in enumerate(items):
            arrays[f"{key}/{i}/world"], arrays[f"{key}/{i}/photo"] = world, photo
            arrays[f"{key}/{i}/c"] = np.array(c)
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "scenes.npz"
        np.savez(path, **arrays)
        worker = ROOT / "bench" / "opencv_worker.py"
        run = subprocess.run([python, str(worker), str(path)], capture_output=True, text=True, env=_env())
    if run.returncode != 0:
        return None, f"the newest-OpenCV run failed: {run.stderr.strip().splitlines()[-1:]}"
    return json.loads(run.stdout), None


def _env():
    return dict(os.environ, **THREADS)


def speed(rng, sizes=(4, 10, 100, 1000), count=40, repeat=3):
    import cv2

    print("## Speed: median per call (each scene timed 3 times, the median over scenes), 1 px noise\n")
    print(
        "'pose-only': validation, seed, refinement, statistics and diagnostics with `detect_outliers:"
        " false`; 'default': the same plus the search for wrong and swapped pairs (on by default, off"
        f" while dragging). OpenCV {cv2.__version__}: SQPnP + solvePnPRefineLM (default criteria), the"
        " pose-only baseline. PoseLib and COLMAP: robust estimate + refinement with default options, the"
        " baseline of the default solve. Ratios are ours / theirs. 'default, px': the default solve on"
        " the same points given in pixels with the photo's size, as Blender and `image_units: px` give"
        " them; the check for mirrored input then runs only when the RMS exceeds"
        f" {diagnostics.MIRROR_GATE_PX} px, while for unit-free input (the 'default' column) it runs"
        f" once the RMS exceeds {diagnostics.MIRROR_GATE:g} of the principal distance (0.16 px at"
        " c = 800 px, so on every noisy general scene).\n"
    )
    table, groups = [], {}
    for kind in ("general", "aerial-utm"):
        for n in sizes:
            cols = {k: [] for k in ("pose", "full", "px", "cv", "poselib", "colmap")}
            groups[f"{kind}-{n}"] = []
            for _ in range(count):
                s = scenes.KINDS[kind](rng, n)
                photo = s.noisy(rng, 1.0)
                groups[f"{kind}-{n}"].append((s.world, photo, s.principal_distance))
                prob = Problem(s.world, photo, s.principal_distance, detect_outliers=False)
                both = Problem(s.world, photo, s.principal_distance)
                cols["pose"].append(_time(lambda prob=prob: solve(prob), repeat))
                cols["full"].append(_time(lambda both=both: solve(both), repeat))
                c_px, size = s.principal_distance / s.pixel_size, PHOTO_PX[kind]
                px = Problem(s.world, photo / s.pixel_size, c_px, image_size=size)
                cols["px"].append(_time(lambda px=px: solve(px), repeat))
                cols["cv"].append(_time(_opencv_default(s.world, photo, s.principal_distance), repeat))
                if n >= 4:
                    world_c, img, c_px = _pixels(s, photo)
                    cols["poselib"].append(_time(_poselib(world_c, img, c_px), repeat))
                    cols["colmap"].append(_time(_pycolmap(world_c, img, c_px), repeat))
            table.append((kind, n, {k: statistics.median(v) for k, v in cols.items()}))
    newest, reason = _newest_opencv(groups, repeat)
    label = f"OpenCV {newest['version']}" if newest else "newest OpenCV"
    print(
        f"| scene | n | pose-only | OpenCV {cv2.__version__} | ratio | {label} | default | ratio to OpenCV"
        f" {cv2.__version__} | default, px | ratio to OpenCV {cv2.__version__} | PoseLib | COLMAP | ratio to"
        " COLMAP (default) | ratio to COLMAP (default, px) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    us = _us
    for kind, n, m in table:
        new = newest["medians"].get(f"{kind}-{n}") if newest else None
        print(
            f"| {kind} | {n} | {us(m['pose'])} | {us(m['cv'])} | {m['pose'] / m['cv']:.1f}x "
            f"| {us(new) if new else '-'} | {us(m['full'])} | {m['full'] / m['cv']:.1f}x "
            f"| {us(m['px'])} | {m['px'] / m['cv']:.1f}x "
            f"| {us(m['poselib'])} | {us(m['colmap'])} | {m['full'] / m['colmap']:.2f}x "
            f"| {m['px'] / m['colmap']:.2f}x |"
        )
    if reason:
        print(f"\nNo column for the newest OpenCV: {reason}.")
    print()
    rows = {(kind, n): m["pose"] for kind, n, m in table}
    for n in sizes:
        ratio = rows[("aerial-utm", n)] / rows[("general", n)]
        print(f"- n = {n}: UTM aerial / general time (pose-only) = {ratio:.2f}")
    grow = rows[("general", sizes[-1])] / rows[("general", sizes[-2])]
    print(
        f"- general, time({sizes[-1]}) / time({sizes[-2]}) = {grow:.1f} (n grows {sizes[-1] // sizes[-2]}x)\n"
    )


def _us(seconds):
    return f"{seconds * 1e6:.0f} us" if seconds < 0.01 else f"{seconds * 1e3:.1f} ms"


def robust_speed(rng, count=40, repeat=3):
    """The default solve on photos with wrong pairs, against COLMAP's robust solver on the same ones."""
    print("## Speed with wrong pairs: one wrong point (20-60 px) and one swapped pair, 1 px noise\n")
    print("| scene | n | default solve | COLMAP | ratio | found (ours) |")
    print("|---|---:|---:|---:|---:|---:|")
    for kind in ("general", "aerial-utm"):
        for n in (12, 100, 1000):
            ours, colmap, found = [], [], 0
            for _ in range(count):
                s = scenes.KINDS[kind](rng, n)
                photo = s.noisy(rng, 1.0) / s.pixel_size
                photo[0] += rng.choice([-1.0, 1.0], 2) * rng.uniform(20.0, 60.0, 2)
                photo[[3, 7]] = photo[[7, 3]]
                photo *= s.pixel_size
                prob = Problem(s.world, photo, s.principal_distance)
                ours.append(_time(lambda prob=prob: solve(prob), repeat))
                found += solve(prob).outliers == ["P1", "P4", "P8"]
                world_c, img, c_px = _pixels(s, photo)
                colmap.append(_time(_pycolmap(world_c, img, c_px), repeat))
            a, b = statistics.median(ours), statistics.median(colmap)
            print(f"| {kind} | {n} | {_us(a)} | {_us(b)} | {a / b:.2f}x | {found}/{count} |")
    rng_big = np.random.default_rng(8)
    s = scenes.epnp_scene(rng_big, 5000)
    photo = s.noisy(rng_big, 1.0)
    bad = rng_big.choice(5000, 250, replace=False)
    photo[bad] += rng_big.choice([-1.0, 1.0], (250, 2)) * rng_big.uniform(20.0, 60.0, (250, 2))
    t = time.perf_counter()
    sol = solve(Problem(s.world, photo, 800.0))
    print(
        f"\n- 5000 points with 250 wrong pairs: {time.perf_counter() - t:.2f} s, {len(sol.outliers)} flagged"
        " (before the swap search was bounded: 150-450 s)\n"
    )


def selfcal_speed(rng, count=10, repeat=3):
    """Focal length free, 10 points: the full solve against OpenCV's single-view calibrateCamera."""
    import cv2

    print("## Speed of self-calibration: focal length free, 10 points, 1 px noise (median per call)\n")
    print(
        "'default': with the search for wrong pairs (on by default); 'no search': `detect_outliers: false`, "
        "like calibrateCamera, which has none. Ratios are ours / calibrateCamera.\n"
    )
    print(
        "| scene | ours (default) | ours (no search) | OpenCV calibrateCamera (focal only) | ratio "
        "| ratio (no search) |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for kind in ("general", "planar"):
        ours, plain, cv = [], [], []
        for _ in range(count):
            s = scenes.KINDS[kind](rng, 10)
            photo = s.noisy(rng, 1.0)
            prob = Problem(s.world, photo, None, solve_focal=True, image_size=SIZES[kind])
            ours.append(_time(lambda prob=prob: solve(prob), repeat))
            prob = Problem(
                s.world, photo, None, solve_focal=True, image_size=SIZES[kind], detect_outliers=False
            )
            plain.append(_time(lambda prob=prob: solve(prob), repeat))
            f0 = 0.5 * math.hypot(*SIZES[kind]) / math.tan(math.radians(26.5))
            obj = [np.ascontiguousarray(s.world - s.world.mean(axis=0), dtype=np.float32)]
            img = [np.ascontiguousarray(np.stack([photo[:, 0], -photo[:, 1]], axis=1), dtype=np.float32)]
            k0 = np.array([[f0, 0.0, 0.0], [0.0, f0, 0.0], [0.0, 0.0, 1.0]])

            def calib(obj=obj, img=img, k0=k0, size=SIZES[kind]):
                with contextlib.suppress(cv2.error):
                    cv2.calibrateCamera(obj, img, size, k0.copy(), None, flags=FOCAL_ONLY)

            cv.append(_time(calib, repeat))
        a, p, b = statistics.median(ours), statistics.median(plain), statistics.median(cv)
        print(f"| {kind} | {_us(a)} | {_us(p)} | {_us(b)} | {a / b:.1f}x | {p / b:.1f}x |")
    print()


def accuracy(rng, sizes=(4, 6, 10, 100), count=200):
    print("## Accuracy at 1 px noise (median rotation error vs truth; residual vs OpenCV refined)\n")
    print(
        "| scene | n | ours: median rot. err. | OpenCV: median rot. err. "
        "| ours worse | ours better | failures |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for kind in sorted(scenes.KINDS):
        for n in sizes:
            err_ours, err_cv = [], []
            worse = better = fail = cv_fail = 0
            for _ in range(count):
                s = scenes.KINDS[kind](rng, n)
                photo = s.noisy(rng, 1.0)
                try:
                    sol = solve(Problem(s.world, photo, s.principal_distance))
                except ResectionError:
                    fail += 1
                    continue
                ours = float(np.sum(sol.residuals**2))
                err_ours.append(scenes.rotation_error_deg(sol.cam_to_world, s.cam_to_world))
                cv = scenes.opencv_refined(s.world, photo, s.principal_distance)
                if cv is None:
                    cv_fail += 1
                    continue
                err_cv.append(scenes.rotation_error_deg(cv[1], s.cam_to_world))
                if ours > cv[2] * (1 + 1e-9):
                    worse += 1
                elif ours < cv[2] * (1 - 1e-6):
                    better += 1
            mo = statistics.median(err_ours) if err_ours else math.nan
            mc = statistics.median(err_cv) if err_cv else math.nan
            print(
                f"| {kind} | {n} | {mo:.4f} deg | {mc:.4f} deg | {worse}/{count} | {better}/{count} "
                f"| {fail} (OpenCV {cv_fail}) |"
            )
    print(
        "\n'ours worse': our sum of squared residuals above OpenCV's by more than 1e-9 (relative);"
        " 'ours better': below it by more than 1e-6 (OpenCV stopped in another, worse minimum).\n"
    )


def blunders(rng, count=200):
    print("## Blunder detection: one swapped pair and one wrong point (20-60 px) among 12, 1 px noise\n")
    print("| scene | both found, nothing else flagged | clean photos with a false flag |")
    print("|---|---:|---:|")
    for kind in sorted(scenes.KINDS):
        found = false = 0
        for _ in range(count):
            s = scenes.KINDS[kind](rng, 12)
            names = [f"P{i}" for i in range(12)]
            photo = s.noisy(rng, 1.0) / s.pixel_size
            clean = solve(Problem(s.world, photo * s.pixel_size, s.principal_distance, names=names))
            false += bool(clean.outliers)
            photo[0] += rng.choice([-1.0, 1.0], 2) * rng.uniform(20.0, 60.0, 2)
            photo[[3, 7]] = photo[[7, 3]]
            sol = solve(Problem(s.world, photo * s.pixel_size, s.principal_distance, names=names))
            found += sol.outliers == ["P0", "P3", "P7"] and [sorted(p) for p in sol.swaps] == [["P3", "P7"]]
        print(f"| {kind} | {found}/{count} ({found / count:.1%}) | {false}/{count} |")
    print()


def quick_check(rng, count=500):
    """How often the quick check spares the search, and whether it ever changes what the search says."""
    from core.robustness import robust

    print("## The check that spares the search for wrong pairs: 6-29 points (scenes.hostile_photo)\n")
    print(
        "Each photo is solved twice: as shipped, and with the robust search run whatever the least squares"
        " of all points shows. 'agree': the same flagged pairs, swaps and camera, bit for bit.\n"
    )
    print(
        "| scene | clean photos spared the search | photos with wrong pairs | agree | the search's false"
        " flags spared | wrong pairs missed that the search finds |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    shipped, small_from, passed = robust._clean_sigma, robust.SMALL_QUICK_FROM, []

    def recorded(*args):
        sigma = shipped(*args)
        passed.append(sigma is not None)
        return sigma

    def answer(prob, check_from):
        robust._clean_sigma, robust.SMALL_QUICK_FROM = recorded, check_from
        try:
            sol = solve(prob)
        except ResectionError as error:
            return str(error), [], None, None
        finally:
            robust._clean_sigma, robust.SMALL_QUICK_FROM = shipped, small_from
        return sol.outliers, sol.swaps, sol.station.tolist(), sol.cam_to_world.tolist()

    for kind in sorted(scenes.KINDS):
        spared = clean_count = agree = false_spared = missed = 0
        for _ in range(count):
            n = int(rng.integers(6, 30))
            s, photo, wrong = scenes.hostile_photo(rng, kind, n)
            names = [f"P{i}" for i in range(n)]
            prob = Problem(s.world, photo, s.principal_distance, names=names)
            passed.clear()
            ours = answer(prob, small_from)
            spared += not wrong and passed[:1] == [True]
            searched = answer(prob, robust.QUICK_FROM)  # the search on every photo below 30 points
            clean_count += not wrong
            agree += ours == searched
            if ours != searched:
                found = set(searched[0]) & {names[i] for i in wrong}
                missed += bool(found)
                false_spared += not found
        print(
            f"| {kind} | {spared}/{clean_count} | {count - clean_count} | {agree}/{count} | {false_spared} "
            f"| {missed} |"
        )
    print()


SIZES = {"general": (640, 480), "planar": (640, 480), "aerial-utm": (230, 230)}
# The photo in pixels for the 'default, px' column: the general scene's points reach +-400 px from the
# centre (x, y within +-2 at 4 m with c = 800 px); the aerial frame is 230 mm of 15 um pixels.
PHOTO_PX = {"general": (800, 800), "aerial-utm": (15333, 15333)}
# calibrateCamera with the focal length free only (principal point, aspect, distortion fixed).
FOCAL_ONLY = 1 | 4 | 2 | 8 | 128 | 256 | 512  # USE_INTRINSIC_GUESS, FIX_PRINCIPAL_POINT, FIX_ASPECT_RATIO,
# ZERO_TANGENT_DIST, FIX_K1, FIX_K2, FIX_K3 (cv2.CALIB_* values)


def _p4pf_best(world, photo, rng, tries=50):
    """PoseLib's minimal p4pf on random 4-point sets, the focal of the best reprojection over all."""
    import poselib

    img = np.stack([photo[:, 0], -photo[:, 1]], axis=1)  # y down like OpenCV
    best = None
    for _ in range(tries):
        idx = rng.choice(len(world), 4, replace=False)
        poses, focals = poselib.p4pf(img[idx], world[idx], True)
        for pose, f in zip(poses, focals):
            if not f > 0:
                continue
            q = world @ pose.R.T + pose.t
            if np.any(q[:, 2] <= 0):
                continue
            err = float(np.sum((f * q[:, :2] / q[:, 2:3] - img) ** 2))
            if best is None or err < best[0]:
                best = (err, f)
    return None if best is None else best[1]


def _opencv_focal(world, photo, size, f0):
    """OpenCV's single-view calibrateCamera: focal only (principal point, aspect, distortion fixed)."""
    import cv2

    obj = [np.ascontiguousarray(world - world.mean(axis=0), dtype=np.float32)]
    img = [np.ascontiguousarray(np.stack([photo[:, 0], -photo[:, 1]], axis=1), dtype=np.float32)]
    k = np.array([[f0, 0.0, 0.0], [0.0, f0, 0.0], [0.0, 0.0, 1.0]])
    try:
        _, k, _, _, _ = cv2.calibrateCamera(obj, img, (int(size[0]), int(size[1])), k, None, flags=FOCAL_ONLY)
    except cv2.error:
        return None
    return float(k[0, 0])


def focal(rng, count=100, n=10):
    print(f"## Unknown focal length: {n} points, 1 px noise (relative focal error; failure: > 10 % off)\n")
    print(
        "PoseLib p4pf: best of 50 random minimal sets by reprojection over all points. OpenCV: single-view"
        " calibrateCamera, focal only, started from a 53 deg field of view (it needs a start for"
        " non-planar control).\n"
    )
    print("| scene | ours: median, failures | PoseLib p4pf: median, failures | OpenCV: median, failures |")
    print("|---|---:|---:|---:|")
    for kind in ("general", "planar", "aerial-utm"):
        errs = {"ours": [], "p4pf": [], "opencv": []}
        for _ in range(count):
            s = scenes.KINDS[kind](rng, n)
            photo = s.noisy(rng, 1.0)
            f_true = s.principal_distance
            size = SIZES[kind]
            try:
                ours = solve(
                    Problem(s.world, photo, None, solve_focal=True, image_size=size)
                ).principal_distance
            except ResectionError:
                ours = None
            half_diag = 0.5 * math.hypot(*size)
            found = {"ours": ours, "p4pf": _p4pf_best(s.world, photo, rng)}
            found["opencv"] = _opencv_focal(s.world, photo, size, half_diag / math.tan(math.radians(26.5)))
            for key, f in found.items():
                errs[key].append(math.inf if f is None else abs(f / f_true - 1.0))
        cells = []
        for key in ("ours", "p4pf", "opencv"):
            e = np.array(errs[key])
            cells.append(f"{np.median(e):.2%}, {np.mean(e > 0.1):.0%}")
        print(f"| {kind} | " + " | ".join(cells) + " |")
    print()


def boge():
    print("## Boge's fictitious photography: iterations (checking values 0.01 ft, 1 arc-second)\n")
    print("| test | tilt, swing, azimuth | Boge (IBM 650) | ours from the seed | ours from his start |")
    print("|---:|---|---:|---:|---:|")
    for test, ((t, s, a), theirs, _) in sorted(scenes.BOGE_TESTS.items()):
        scene = scenes.boge_scene(t, s, a)
        kw = dict(eps_position=0.01, eps_rotation_arcsec=1.0)
        from_seed = solve(Problem(scene.world, scene.photo, scene.principal_distance, **kw))
        pos, opk = scenes.boge_initial(test)
        from_start = solve(
            Problem(
                scene.world,
                scene.photo,
                scene.principal_distance,
                initial_station=pos,
                initial_opk_deg=np.array(opk),
                **kw,
            )
        )
        print(f"| {test} | {t}, {s}, {a} | {theirs} | {from_seed.iterations} | {from_start.iterations} |")
    print()


def _machine():
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError), open("/proc/cpuinfo") as info:
        names = [ln.split(":", 1)[1].strip() for ln in info if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    return f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}"


def main(argv):
    import cv2

    cv2.setNumThreads(1)
    versions = [f"OpenCV {cv2.__version__}", f"numpy {np.__version__}", f"Python {sys.version.split()[0]}"]
    for name in ("poselib", "pycolmap"):
        try:
            versions.append(f"{name} {__import__(name).__version__}")
        except ImportError:
            versions.append(f"{name} not installed")
    print(f"Machine: {_machine()}\n")
    print(f"Versions: {', '.join(versions)}\n")
    threads = ", ".join(f"{k}={os.environ.get(k)}" for k in THREADS)
    print(f"Threads: cv2.setNumThreads(1) (now {cv2.getNumThreads()}), {threads}, COLMAP RANSAC 1\n")
    print(f"Load average at the start (1, 5, 15 min): {os.getloadavg()}\n")
    rng = np.random.default_rng(2026)
    if "--quick" in argv:
        speed(rng, sizes=(4, 10, 100), count=5)
        robust_speed(rng, count=5)
        selfcal_speed(rng, count=5)
        accuracy(rng, sizes=(6,), count=20)
        focal(rng, count=10)
        blunders(rng, count=20)
        quick_check(rng, count=20)
        lines.run(rng, count=10)
    elif "--speed" in argv:
        speed(rng)
        robust_speed(rng)
        selfcal_speed(rng)
    elif "--selfcal" in argv:  # the self-calibration timing only (a minute)
        selfcal_speed(rng)
    elif "--figures" in argv:  # the accuracy and blunder figures only
        accuracy(rng)
        blunders(rng)
        quick_check(rng)
    elif "--lines" in argv:  # fSpy's closed form against our least squares of lines (bench/lines.py)
        lines.run(rng)
        lines.speed(rng)
    else:
        speed(rng)
        robust_speed(rng)
        selfcal_speed(rng)
        accuracy(rng)
        focal(rng)
        blunders(rng)
        quick_check(rng)
        lines.run(rng)
        lines.speed(rng)
    boge()
    print(f"Load average at the end (1, 5, 15 min): {os.getloadavg()}")


if __name__ == "__main__":
    main(sys.argv[1:])
