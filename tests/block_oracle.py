# SPDX-License-Identifier: GPL-3.0-or-later
"""An independent bundle adjustment for the tests and the benchmark: scipy's sparse least squares.

The model is written out here from the conventions in README.md (camera looking along -z, pixels
with v down, Brown's k1-k3 in coordinates divided by the focal length), not taken from core, and
solved by ``scipy.optimize.least_squares(method="trf", jac_sparsity=...)``, started from the true
block. Only the test environment has scipy; core never imports it.
"""

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix
from scipy.spatial.transform import Rotation

LENS_KEYS = ("focal_length", "ppx", "ppy", "k1", "k2", "k3")


def solve(data, stations, rotations, points_start, free_lens=(), max_nfev=200, tol=1e-15):
    """(cost, result) of the block `data` (adjust_json input) from the true poses and points.

    points_start: {name: xyz} for every tie point and weighted control point. free_lens: names of
    LENS_KEYS solved (one lens). cost = sum of squared pixel residuals (+ weighted control priors).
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
            if pt.get("enabled", True) and not pt.get("check", False):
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
        lens_v = lens0.copy()
        lens_v[lens_idx] = x[6 * n_ph : 6 * n_ph + len(lens_idx)]
        pts = x[6 * n_ph + len(lens_idx) :].reshape(n_pt, 3)
        return pose, lens_v, pts

    def residuals(x):
        pose, lv, pts = unpack(x)
        rot = Rotation.from_rotvec(pose[:, 3:]).as_matrix()
        r = np.einsum("pij,pjk->pik", rotations, rot)[cam]
        world = np.where(pid[:, None] >= 0, pts[np.maximum(pid, 0)], fixed)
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
        method="trf",
        jac_sparsity=sparsity,
        x_scale="jac",
        ftol=tol,
        xtol=tol,
        gtol=tol,
        max_nfev=max_nfev,
    )
    return float(np.sum(res.fun**2)), res, unpack(res.x), free_names
