# SPDX-License-Identifier: GPL-3.0-or-later
"""Which cameras from lines come out wrong without a clear message (``python -m bench.line_ambiguity``).

A house (10 x 8 x 6, its edges along the world axes) seen by cameras swept over heading, tilt (0 to
89 deg down), roll (-180 to 180), focal length and principal point; each camera's visible edges are
projected exactly (or with noise) and solved by solve_json with several kinds of input: three or
two vanishing points, with the origin and a reference distance, with a roll or height prior, with
two control points instead, with segments on 3D lines. Every number compared is the truth the scene
was built with. A result is

- ``ok``: the camera found is the true one (rotation within 0.05 deg, station within 0.5 % of its
  distance; with noise 2 deg and 10 %: not another camera), with or without a warning;
- ``refused``: one ResectionError;
- ``wrong+told``: not the truth, but a warning names the ambiguity (the word "upside down" or "cannot
  tell");
- ``wrong+roll``: not the truth, with only the roll warning (which blames swapped axes);
- ``silent``: not the truth and no warning about it: the class to remove.

``--old`` runs the session's pristine core (/work/brief/old11) for the counts before a fix.
"""

import argparse
import itertools
import math
import sys

import numpy as np

SIZE = (1920.0, 1080.0)
TOLD = ("upside down", "cannot tell")


def house_edges():
    e = []
    for z in (0.0, 1.0, 2.5, 4.0, 6.0):
        e.append(("x", (0.0, 0.0, z), (10.0, 0.0, z)))
        e.append(("x", (0.0, 8.0, z), (10.0, 8.0, z)))
        e.append(("y", (0.0, 0.0, z), (0.0, 8.0, z)))
        e.append(("y", (10.0, 0.0, z), (10.0, 8.0, z)))
    for x, y in itertools.product((0.0, 3.0, 7.0, 10.0), (0.0, 8.0)):
        e.append(("z", (x, y, 0.0), (x, y, 6.0)))
    for x, y in ((0.0, 4.0), (10.0, 4.0)):
        e.append(("z", (x, y, 0.0), (x, y, 6.0)))
    for y in (2.0, 4.0, 6.0):  # on the ground and the roof
        e.append(("x", (0.0, y, 0.0), (10.0, y, 0.0)))
        e.append(("x", (0.0, y, 6.0), (10.0, y, 6.0)))
    for x in (2.5, 5.0, 7.5):
        e.append(("y", (x, 0.0, 0.0), (x, 8.0, 0.0)))
        e.append(("y", (x, 0.0, 6.0), (x, 8.0, 6.0)))
    return e


def camera(heading, tilt, roll, distance, focal, pp_off, target=(5.0, 4.0, 3.0)):
    """(cam_to_world, station, focal, pp px): looking at target from `distance`, `tilt` deg down."""
    h, t, r = np.radians([heading, tilt, roll])
    view = np.array([math.cos(t) * math.cos(h), math.cos(t) * math.sin(h), -math.sin(t)])
    station = np.asarray(target) - distance * view
    back = -view
    # The level camera's x axis: horizontal, to the right of the view.
    x = np.array([math.sin(h), -math.cos(h), 0.0])
    y = np.cross(back, x)
    c = np.stack([x, y, back], axis=1)
    turn = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1.0]])
    pp = np.array([SIZE[0] / 2 + pp_off[0], SIZE[1] / 2 + pp_off[1]])
    return c @ turn, station, focal, pp


def project(cam, world):
    c, s, f, pp = cam
    q = (np.atleast_2d(world) - s) @ c
    return np.stack([pp[0] - f * q[:, 0] / q[:, 2], pp[1] + f * q[:, 1] / q[:, 2]], axis=1), q[:, 2]


def visible_run(cam, a, b, samples=200):
    """The endpoints (2, 2) px of the longest visible run of the edge a-b, or None below 40 px."""
    t = np.linspace(0.0, 1.0, samples)
    pts = np.asarray(a) + t[:, None] * (np.asarray(b) - np.asarray(a))
    px, z = project(cam, pts)
    ok = (z < 0) & np.all((px >= 0) & (px <= np.array(SIZE)), axis=1)
    best, cur = None, None
    for i, v in enumerate(ok):
        if v:
            cur = (cur[0], i) if cur else (i, i)
            if best is None or cur[1] - cur[0] > best[1] - best[0]:
                best = cur
        else:
            cur = None
    if best is None:
        return None
    ends = px[[best[0], best[1]]]
    if np.linalg.norm(ends[1] - ends[0]) < 40.0:
        return None
    return ends


def rotation_deg(a, b):
    c = (np.trace(np.asarray(a).T @ np.asarray(b)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def into_scene(cam, axis):
    """The axis name signed as running into the scene (towards its vanishing point)."""
    d = np.zeros(3)
    d["xyz".index(axis)] = 1.0
    return axis if float(d @ cam[0][:, 2]) < 0 else "-" + axis


def build(cam, kind, axes, rng, noise):
    """The solve_json input, or None when the scene does not show what the kind needs."""
    lines = []
    order = list(axes)
    for k, (axis, a, b) in enumerate(house_edges()):
        if axis not in order:
            continue
        ends = visible_run(cam, a, b)
        if ends is None:
            continue
        ends = ends + noise * rng.standard_normal((2, 2))
        line = {"name": f"L{k}", "endpoints": ends.tolist(), "direction": into_scene(cam, axis)}
        if noise:
            line["sigma"] = noise
        if kind == "through" and axis == "z" and a[0] in (0.0, 10.0) and a[1] in (0.0, 8.0):
            line["through"] = [f"B{int(a[0])}_{int(a[1])}", f"T{int(a[0])}_{int(a[1])}"]
            del line["direction"]
        lines.append(line)
    lines.sort(key=lambda line: order.index(line.get("direction", "z").lstrip("-")))
    per = {a: sum(1 for line in lines if line.get("direction", "z").lstrip("-") == a) for a in axes}
    if min(per.values()) < 2:
        return None
    data = {"image_units": "px", "image_size": list(SIZE), "lines": lines, "priors": {}}
    if kind != "pp_free":
        data["principal_point"] = cam[3].tolist()
    else:
        data["solve"] = {"principal_point": True}
    corners = {
        f"{p}{int(x)}_{int(y)}": (x, y, z)
        for (p, z), x, y in itertools.product((("B", 0.0), ("T", 6.0)), (0.0, 10.0), (0.0, 8.0))
    }
    if kind in ("points", "through"):
        data["points"] = [{"name": n, "world": list(w)} for n, w in corners.items()]
        px, z = project(cam, np.array(list(corners.values())))
        keep = []
        for p, uv, zz in zip(data["points"], px, z):
            if zz < 0:
                p["image"] = (uv + noise * rng.standard_normal(2)).tolist()
                keep.append(p)
            elif kind == "through":
                p["image"] = [0.0, 0.0]
                p["enabled"] = False
                keep.append(p)
        data["points"] = keep
        if kind == "points":
            shown = [p for p in keep if "enabled" not in p]
            if len(shown) < 2:
                return None
            data["points"] = [shown[i] for i in rng.choice(len(shown), 2, replace=False)]
            return data
        for p in keep:  # the through segments need the points; their picks are left out
            p["image"] = [0.0, 0.0]
            p["enabled"] = False
    o, zo = project(cam, np.zeros(3))
    ref, zr = project(cam, np.array([[1.0, 0, 0], [3.0, 0, 0]]))
    if zo[0] >= 0 or np.any(zr >= 0):
        return None
    data["priors"]["origin"] = {"image": o[0].tolist()}
    data["priors"]["reference"] = {"axis": "x", "image": ref.tolist(), "length": 2.0}
    if kind == "signed":
        data["signed_directions"] = True
    if kind == "roll":
        roll = math.degrees(math.atan2(cam[0][2, 0], cam[0][2, 1]))
        data["priors"]["roll"] = {"value": roll, "sigma": 1.0}
    if kind == "height":
        data["priors"]["height"] = {"value": float(cam[1][2]), "sigma": 0.1}
    return data


KINDS = ("plain", "signed", "pp_free", "roll", "height", "points", "through")
AXES = ("xyz", "xy", "xz", "yz", "zx", "yx")


def classify(solve_json, error_type, cam, data, noise=0.0):
    try:
        out = solve_json(data)
    except error_type as error:
        return "refused", str(error)
    c, s = cam[0], cam[1]
    rot = rotation_deg(out["rotation"], c)
    pos = np.linalg.norm(np.array(out["position"]) - s) / np.linalg.norm(s - [5, 4, 3])
    # Exact data: the camera to 0.05 deg and 0.5 %; with noise, not another camera (2 deg, 10 %).
    if (rot < 0.05 and pos < 5e-3) or (noise and rot < 2.0 and pos < 0.1):
        return "ok", ""
    text = " ".join(out["warnings"])
    if any(t in text for t in TOLD):
        return "wrong+told", text
    if "rolled" in text:
        return "wrong+roll", text
    return "silent", f"rot {rot:.1f} deg, station {np.round(out['position'], 2)} vs {np.round(s, 2)}"


def sweep(solve_json, error_type, trials, noise, seed=7, verbose=False):
    rng = np.random.default_rng(seed)
    counts = {}
    examples = {}
    for _ in range(trials):
        heading = rng.uniform(-180, 180)
        tilt = rng.choice([rng.uniform(0, 89), rng.uniform(60, 89)])
        roll = rng.uniform(-180, 180)
        focal = rng.uniform(700, 2500)
        pp_off = rng.uniform(-150, 150, 2) if rng.random() < 0.5 else (0.0, 0.0)
        distance = rng.uniform(18, 45)
        cam = camera(heading, tilt, roll, distance, focal, pp_off)
        for kind in KINDS:
            axes = AXES[rng.integers(len(AXES))] if kind != "pp_free" else "xyz"
            if kind == "through" and "z" not in axes:
                axes += "z"
            data = build(cam, kind, axes, rng, noise)
            if data is None:
                continue
            result, why = classify(solve_json, error_type, cam, data, noise)
            key = (kind, result)
            counts[key] = counts.get(key, 0) + 1
            if result != "ok":
                examples.setdefault(key, []).append(
                    (round(heading), round(tilt), round(roll), round(focal), axes, why[:160])
                )
    return counts, examples


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", action="store_true", help="the session's pristine core")
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--noise", type=float, default=0.0)
    parser.add_argument("--examples", type=int, default=3)
    args = parser.parse_args(argv)
    if args.old:
        sys.path.insert(0, "/work/brief/old11")
        from core_old import ResectionError
        from core_old.contract import solve_json
    else:
        from core import ResectionError
        from core.contract import solve_json
    counts, examples = sweep(solve_json, ResectionError, args.trials, args.noise)
    results = ("ok", "refused", "wrong+told", "wrong+roll", "silent")
    print(f"{'input':10}" + "".join(f"{r:>12}" for r in results))
    for kind in KINDS:
        print(f"{kind:10}" + "".join(f"{counts.get((kind, r), 0):>12}" for r in results))
    total = {r: sum(v for (k, rr), v in counts.items() if rr == r) for r in results}
    print(f"{'all':10}" + "".join(f"{total[r]:>12}" for r in results))
    for key, rows in sorted(examples.items()):
        for row in rows[: args.examples]:
            print(key, row)


if __name__ == "__main__":
    main()
