# SPDX-License-Identifier: GPL-3.0-or-later
"""An independent bundle adjustment for the tests and the benchmark: scipy's sparse least squares.

The model is written out here from the conventions in README.md (camera looking along -z, pixels
with v down, Brown's k1-k3 in coordinates divided by the focal length), not taken from core, and
solved by ``scipy.optimize.least_squares(method="trf", jac_sparsity=...)``, started from the true
block, with complex-step derivatives (``jac="cs"``: exact to rounding, so trf converges to the
optimum as tightly as double precision allows). Only the test environment has scipy; core never
imports it.
"""

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

LENS_KEYS = ("focal_length", "ppx", "ppy", "k1", "k2", "k3")


def rodrigues(w):
    """exp([w]x) for rotation vectors (n, 3), real or complex (for complex-step derivatives)."""
    t2 = np.sum(w * w, axis=1)
    small = np.abs(t2) < 1e-4
    t = np.sqrt(np.where(small, 1.0, t2))
    a = np.where(small, 1 - t2 / 6 + t2**2 / 120 - t2**3 / 5040, np.sin(t) / t)
    b = np.where(
        small, 0.5 - t2 / 24 + t2**2 / 720 - t2**3 / 40320, (1 - np.cos(t)) / np.where(small, 1.0, t2)
    )
    k = np.zeros((len(w), 3, 3), dtype=w.dtype)
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return np.eye(3) + a[:, None, None] * k + b[:, None, None] * (k @ k)


def solve(
    data, stations, rotations, points_start, free_lens=(), max_nfev=1000, tol=1e-15, lsmr_tol=1e-14, jac="cs"
):
    """(cost, result) of the block `data` (adjust_json input) from the true poses and points.

    points_start: {name: xyz} for every tie point and weighted control point to adjust (observations
    of other tie points are left out). free_lens: names of LENS_KEYS solved (one lens).
    cost = sum of squared weighted pixel residuals (+ the weighted control priors). lsmr_tol: the
    tolerance of the sparse trust-region steps (None: scipy's default, which converges far more
    slowly); jac: "cs" (complex step) or scipy's finite differences ("2-point").
    """
    lens = data["lenses"][0]
    size = data["photos"][0]["image_size"]
    w, h = size
    pp0 = lens.get("principal_point", [w / 2, h / 2])
    lens0 = np.array([lens["focal_length"], pp0[0], pp0[1], 0.0, 0.0, 0.0])
    control = {c["name"]: c for c in data["control_points"]}
    free_names = sorted(points_start)
    index = {n: i for i, n in enumerate(free_names)}
    obs = []
    for p, photo in enumerate(data["photos"]):
        for pt in photo["points"]:
            known = pt["name"] in index or (pt["name"] in control and "sigma" not in control[pt["name"]])
            if pt.get("enabled", True) and not pt.get("check", False) and known:
                obs.append((p, pt["name"], pt["image"], pt.get("weight", 1.0)))
    n_ph, n_pt = len(data["photos"]), len(free_names)
    lens_idx = [LENS_KEYS.index(k) for k in free_lens]
    n_x = 6 * n_ph + len(lens_idx) + 3 * n_pt
    cam = np.array([o[0] for o in obs])
    pid = np.array([index.get(o[1], -1) for o in obs])
    fixed = np.array(
        [control[o[1]]["world"] if o[1] in control and o[1] not in index else [0, 0, 0] for o in obs]
    )
    uv = np.array([o[2] for o in obs], dtype=float)
    sw = np.sqrt(np.array([o[3] for o in obs], dtype=float))
    weighted = [n for n in free_names if n in control]
    prior = np.array([control[n]["world"] for n in weighted]).reshape(-1, 3)
    sig = np.array([np.broadcast_to(control[n]["sigma"], 3) for n in weighted], dtype=float).reshape(-1, 3)
    widx = np.array([index[n] for n in weighted], dtype=int)

    def unpack(x):
        pose = x[: 6 * n_ph].reshape(n_ph, 6)
        lens_v = lens0.astype(x.dtype)
        lens_v[lens_idx] = x[6 * n_ph : 6 * n_ph + len(lens_idx)]
        pts = x[6 * n_ph + len(lens_idx) :].reshape(n_pt, 3)
        return pose, lens_v, pts

    def residuals(x):
        pose, lv, pts = unpack(x)
        rot = rodrigues(pose[:, 3:])
        r = np.einsum("pij,pjk->pik", rotations, rot)[cam]
        world = np.where(pid[:, None] >= 0, pts[np.maximum(pid, 0)], fixed) if n_pt else fixed + 0 * x[0]
        q = np.einsum("oji,oj->oi", r, world - pose[cam, :3])
        xu = -q[:, :2] / q[:, 2:3]
        r2 = np.sum(xu * xu, axis=1)
        s = 1.0 + r2 * (lv[3] + r2 * (lv[4] + r2 * lv[5]))
        px = lv[0] * s[:, None] * xu
        pred = np.stack([lv[1] + px[:, 0], lv[2] - px[:, 1]], axis=1)
        out = ((uv - pred) * sw[:, None]).ravel()
        if len(widx):
            out = np.concatenate([out, ((prior - pts[widx]) / sig).ravel()])
        return out

    x0 = np.concatenate(
        [np.concatenate([stations, np.zeros((n_ph, 3))], axis=1).ravel(), lens0[lens_idx]]
        + [np.asarray(points_start[n], dtype=float) for n in free_names]
    )
    n_res = 2 * len(obs) + 3 * len(widx)
    sparsity = lil_matrix((n_res, n_x), dtype=int)
    rows = np.arange(len(obs))
    for k in range(2):
        for j in range(6):
            sparsity[2 * rows + k, 6 * cam + j] = 1
        for j in range(len(lens_idx)):
            sparsity[2 * rows + k, 6 * n_ph + j] = 1
        sel = pid >= 0
        for j in range(3):
            sparsity[2 * rows[sel] + k, 6 * n_ph + len(lens_idx) + 3 * pid[sel] + j] = 1
    for i, j in enumerate(widx):
        for a in range(3):
            sparsity[2 * len(obs) + 3 * i + a, 6 * n_ph + len(lens_idx) + 3 * j + a] = 1
    res = least_squares(
        residuals,
        x0,
        jac=jac,
        method="trf",
        jac_sparsity=sparsity,
        x_scale="jac",
        ftol=tol,
        xtol=tol,
        gtol=tol,
        max_nfev=max_nfev,
        tr_solver="lsmr",
        tr_options={} if lsmr_tol is None else {"atol": lsmr_tol, "btol": lsmr_tol, "maxiter": 100000},
    )
    return float(np.sum(res.fun**2)), res, unpack(res.x), free_names
