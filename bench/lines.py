# SPDX-License-Identifier: GPL-3.0-or-later
"""A camera from lines: fSpy's closed form against our least squares (``python -m bench.lines``).

The scenes of the line tests (synth/line_scenes.py: a room seen from inside, a house from outside),
each camera moved at random (station, aim, roll within 5 deg, focal length 900-1800 px, principal
point at the centre), the edges' endpoints given Gaussian noise of 0.5, 1 and 2 px per coordinate.

- fSpy's case: two segments per vanishing point (x and y, the first and the last edge of each as
  listed: the widest-apart ones, as a user picks them), the closed form (vanishing.calibrate_two with
  the principal point at the centre: fSpy's construction, equal to fSpy's own in tests/core).
- ours, 4 per VP: four segments of x and four of y in the least squares (solve_json, the origin and
  a reference distance for the scale).
- ours, all: every visible edge of x, y and z (4-8 per direction) in the least squares.

Errors against the truth: the focal length (relative) and the rotation (the angle of R_true^T R);
medians and 90th percentiles over the trials; a failure is a refused input or a focal length more
than 20 % off.
"""

import math
import statistics
import sys
import time

import numpy as np

from core import ResectionError
from core.closed_forms import vanishing
from core.contract import solve_json
from synth import line_scenes

NOISES = (0.5, 1.0, 2.0)
FAIL_FOCAL = 0.2


def _rotation_deg(a, b):
    c = (np.trace(np.asarray(a).T @ np.asarray(b)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _fspy(cam, by_axis):
    """fSpy's closed form from two segments of each of x and y: (focal, cam_to_world) or None."""
    vps, axes = [], []
    for lines in by_axis[:2]:
        pair = [lines[0]["endpoints"], lines[-1]["endpoints"]]
        vps.append(vanishing.fit_vanishing_point(pair, sigma_px=0.0, label=lines[0]["direction"]))
        axes.append(lines[0]["direction"])
    try:
        cal = vanishing.calibrate_two(vps[0], axes[0], vps[1], axes[1], cam.pp)
    except ResectionError:
        return None
    return cal.focal_px, cal.cam_to_world


def _ours(cam, lines, noise, rng):
    origin = cam.project(np.zeros(3))[0] + rng.normal(0, noise, 2)
    ref = cam.project(np.array([[1.0, 0, 0], [3.0, 0, 0]])) + rng.normal(0, noise, (2, 2))
    data = {
        "image_units": "px",
        "image_size": list(cam.size),
        "principal_point": cam.pp.tolist(),
        "lines": [dict(line, sigma=noise) for line in lines],
        "priors": {
            "origin": {"image": origin.tolist()},
            "reference": {"axis": "x", "image": ref.tolist(), "length": 2.0},
        },
        "detect_outliers": False,
    }
    try:
        out = solve_json(data)
    except ResectionError:
        return None
    return out["focal_length"], np.array(out["rotation"])


def _trial(rng, kind, noise):
    """(fSpy, ours 4 per VP, ours all) errors, or None when the camera sees too few edges."""
    cam = line_scenes.random_camera(rng, kind)
    edges = line_scenes.room_edges() if kind == "room" else line_scenes.house_edges()
    try:
        lines = line_scenes.segments(cam, edges, noise=noise, rng=rng)
    except AssertionError:
        return None
    groups = line_scenes.by_axis(lines)
    if any(len(groups.get(a, [])) < 4 for a in "xy") or len(groups.get("z", [])) < 2:
        return None
    x, y = groups["x"], groups["y"]
    four = [x[0], x[1], x[-2], x[-1], y[0], y[1], y[-2], y[-1]]
    out = []
    for result in (_fspy(cam, [x, y]), _ours(cam, four, noise, rng), _ours(cam, lines, noise, rng)):
        if result is None:
            out.append(None)
            continue
        f, r = result
        out.append((abs(f - cam.focal) / cam.focal, _rotation_deg(r, cam.cam_to_world)))
    return out


def run(rng, count=100):
    """Print the table: per scene and noise, median / 90th percentile errors of each method."""
    print(f"### A camera from lines: fSpy's closed form vs our least squares ({count} cameras per row)\n")
    print("Focal length: relative error; rotation: angle of R_true^T R. median / 90th percentile; fail:")
    print(f"refused or focal length more than {FAIL_FOCAL:.0%} off.\n")
    methods = ("fSpy, 2 per VP", "ours, 4 per VP", "ours, all")
    print("| scene | noise px | " + " | ".join(f"{m}: focal | rotation deg | fail" for m in methods) + " |")
    print("|---|---:|" + "---:|---:|---:|" * len(methods))
    for kind in ("room", "house"):
        for noise in NOISES:
            rows = []
            while len(rows) < count:
                t = _trial(rng, kind, noise)
                if t is not None:
                    rows.append(t)
            cells = []
            for m in range(len(methods)):
                ok = [r[m] for r in rows if r[m] is not None and r[m][0] <= FAIL_FOCAL]
                fail = count - len(ok)
                if ok:
                    f = np.array([e[0] for e in ok]) * 100
                    a = np.array([e[1] for e in ok])
                    cells.append(
                        f"{np.median(f):.2f} / {np.percentile(f, 90):.2f} % | "
                        f"{np.median(a):.3f} / {np.percentile(a, 90):.3f} | {fail}"
                    )
                else:
                    cells.append(f"- | - | {fail}")
            print(f"| {kind} | {noise:g} | " + " | ".join(cells) + " |")
    print()


def speed(rng, repeat=20):
    """Print the median time of one solve_json of every visible edge (the default camera of each scene),
    with and without data snooping (off while an endpoint is dragged)."""
    print("### Speed of a solve from lines (median of", repeat, "calls, 1 px noise)\n")
    print("| scene | segments | with snooping ms | without ms |")
    print("|---|---:|---:|---:|")
    for kind in ("room", "house"):
        cam = line_scenes.room_camera() if kind == "room" else line_scenes.house_camera()
        edges = line_scenes.room_edges() if kind == "room" else line_scenes.house_edges()
        lines = line_scenes.segments(cam, edges, noise=1.0, rng=rng)
        cells = []
        for detect in (True, False):
            origin = cam.project(np.zeros(3))[0]
            ref = cam.project(np.array([[1.0, 0, 0], [3.0, 0, 0]]))
            data = {
                "image_units": "px",
                "image_size": list(cam.size),
                "principal_point": cam.pp.tolist(),
                "lines": lines,
                "priors": {
                    "origin": {"image": origin.tolist()},
                    "reference": {"axis": "x", "image": ref.tolist(), "length": 2.0},
                },
                "detect_outliers": detect,
            }
            solve_json(data)
            times = []
            for _ in range(repeat):
                t = time.perf_counter()
                solve_json(data)
                times.append(time.perf_counter() - t)
            cells.append(f"{1000 * statistics.median(times):.1f}")
        print(f"| {kind} | {len(lines)} | {cells[0]} | {cells[1]} |")
    print()


# Corners of the house scene's front and side walls (synth/line_scenes.house_edges), as control points.
CORNERS = {"A": (0.0, 0.0, 0.0), "B": (10.0, 0.0, 0.0), "C": (0.0, 8.0, 6.0), "D": (10.0, 0.0, 6.0)}


def _mixed(cam, lines, names, noise, rng):
    """A solve from every line and the control points `names` (focal length unknown), or None."""
    world = np.array([CORNERS[n] for n in names])
    image = cam.project(world) + rng.normal(0, noise, (len(names), 2))
    data = {
        "image_units": "px",
        "image_size": list(cam.size),
        "principal_point": cam.pp.tolist(),
        "solve": {"focal_length": True},
        "points": [
            {"name": n, "world": list(w), "image": i.tolist(), "weight": 1.0 / noise**2}
            for n, w, i in zip(names, world.tolist(), image)
        ],
        "lines": [dict(line, sigma=noise) for line in lines],
        "detect_outliers": False,
    }
    try:
        out = solve_json(data)
    except ResectionError:
        return None
    return out["focal_length"], np.array(out["rotation"]), np.array(out["position"])


def mixed(rng, count=100):
    """Print the errors of a camera from points and lines together with fewer than four control
    points (the focal length unknown): 2 and 3 wall corners plus every visible edge of the house."""
    print(f"### Points and lines together, fewer than four control points ({count} cameras per row)\n")
    print("House scene, focal length unknown, every visible edge as a line; median / 90th percentile.\n")
    print("| noise px | control points | focal | rotation deg | position m | fail |")
    print("|---:|---|---:|---:|---:|---:|")
    for noise in NOISES:
        for names in (("A", "B"), ("A", "B", "C")):
            errors, fail = [], 0
            while len(errors) + fail < count:
                cam = line_scenes.random_camera(rng, "house")
                try:
                    lines = line_scenes.segments(cam, line_scenes.house_edges(), noise=noise, rng=rng)
                except AssertionError:
                    continue
                got = _mixed(cam, lines, names, noise, rng)
                if got is None or abs(got[0] - cam.focal) / cam.focal > FAIL_FOCAL:
                    fail += 1
                    continue
                f, r, p = got
                errors.append(
                    (
                        100 * abs(f - cam.focal) / cam.focal,
                        _rotation_deg(r, cam.cam_to_world),
                        float(np.linalg.norm(p - cam.station)),
                    )
                )
            e = np.array(errors)
            cells = [f"{np.median(e[:, k]):.3f} / {np.percentile(e[:, k], 90):.3f}" for k in range(3)]
            print(f"| {noise:g} | {len(names)} | {cells[0]} % | {cells[1]} | {cells[2]} | {fail} |")
    print()


if __name__ == "__main__":
    rng = np.random.default_rng(2026)
    run(rng, count=int(sys.argv[1]) if len(sys.argv) > 1 else 100)
    mixed(rng, count=int(sys.argv[1]) if len(sys.argv) > 1 else 100)
    speed(rng)
