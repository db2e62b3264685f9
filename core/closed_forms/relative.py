# SPDX-License-Identifier: GPL-3.0-or-later
"""Relative orientation of two photos from their common points: the essential matrix and its poses.

Camera frames as in interior.py (the camera looks along -z); a ray of photo a is d_a = (x, y, -1)
with undistorted reduced coordinates x, y. With photo a at the origin (R_a = I) and q_b = R q_a + t,
the epipolar constraint is d_b^T E d_a = 0 with E = [t]x R (Longuet-Higgins 1981).

- Eight or more points: the linear eight-point algorithm on normalised rays, E projected onto the
  essential matrices (two equal singular values, one zero) (Hartley & Zisserman 2003, alg. 11.1 and
  sec. 9.6, result 9.17).
- Five to seven points: the five-point algorithm (fivepoint.py; Nister 2004).
Each E gives four (R, t) (Hartley & Zisserman result 9.19); every candidate of every E is scored by
the number of points in front of both photos, then by the reprojection error of the triangulated
points, and the best is kept. The baseline |t| is 1: the block's scale comes from its control.
"""

import numpy as np

from . import fivepoint


def _normalise(d):
    """Rays scaled to z = -1 and their Hartley normalisation (T, points)."""
    p = d[:, :2] / -d[:, 2:3]
    m = p.mean(axis=0)
    s = np.sqrt(2.0) / max(np.sqrt(np.mean(np.sum((p - m) ** 2, axis=1))), 1e-300)
    t = np.array([[s, 0.0, -s * m[0]], [0.0, s, -s * m[1]], [0.0, 0.0, 1.0]])
    h = np.concatenate([p, np.ones((len(p), 1))], axis=1)
    return t, h @ t.T


def eight_point(da, db):
    """E from n >= 8 ray pairs (rays of a and b, any scale)."""
    # Rays in homogeneous form (x, y, 1) = -d / d_z; E' for these differs from E only by the sign
    # pattern of the z entries, which the conversion below undoes.
    ta, ha = _normalise(da)
    tb, hb = _normalise(db)
    a = np.einsum("oi,oj->oij", hb, ha).reshape(len(ha), 9)
    _, _, vt = np.linalg.svd(a)
    f = vt[-1].reshape(3, 3)
    f = tb.T @ f @ ta
    flip = np.diag([1.0, 1.0, -1.0])  # (x, y, 1) = flip (x, y, -1)
    e = flip @ f @ flip
    u, _, vt = np.linalg.svd(e)
    return u @ np.diag([1.0, 1.0, 0.0]) @ vt


def decompose(e):
    """The four (R, t) of an essential matrix, |t| = 1 (Hartley & Zisserman result 9.19)."""
    u, _, vt = np.linalg.svd(e)
    if np.linalg.det(u) < 0:
        u = -u
    if np.linalg.det(vt) < 0:
        vt = -vt
    w = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    t = u[:, 2]
    return [(u @ w @ vt, t), (u @ w @ vt, -t), (u @ w.T @ vt, t), (u @ w.T @ vt, -t)]


def _depths(r, t, da, db):
    """Depths (along d_a and d_b) of the points that best fit q_b = R q_a + t, by least squares."""
    # lambda_b d_b = lambda_a R d_a + t  ->  [R d_a, -d_b] [lambda_a, lambda_b]^T = -t
    rda = da @ r.T
    a = np.stack([rda, -db], axis=2)  # (n, 3, 2)
    ata = np.einsum("nij,nik->njk", a, a)
    atb = np.einsum("nij,i->nj", a, -t)
    ok = np.linalg.det(ata) > 1e-15
    lam = np.full((len(da), 2), -1.0)
    lam[ok] = np.linalg.solve(ata[ok], atb[ok][:, :, None])[:, :, 0]
    return lam


def _score(r, t, da, db):
    """(points in front of both, reprojection error) of a candidate on reduced coordinates."""
    lam = _depths(r, t, da, db)
    front = (lam[:, 0] > 0.0) & (lam[:, 1] > 0.0)
    qa = da * lam[:, :1]
    qb = qa @ r.T + t
    err = 0.0
    if front.any():
        pa = -qa[front, :2] / qa[front, 2:3] - (-da[front, :2] / da[front, 2:3])
        pb = -qb[front, :2] / qb[front, 2:3] - (-db[front, :2] / db[front, 2:3])
        err = float(np.sum(pa * pa) + np.sum(pb * pb))
    return int(front.sum()), err


def relative_pose(da, db):
    """(R, t) of photo b relative to a (q_b = R q_a + t, |t| = 1) from their rays, or None."""
    if len(da) < 5:
        return None
    es = [eight_point(da, db)] if len(da) >= 8 else []
    es += fivepoint.essential_matrices(da[:5], db[:5]) if len(da) < 8 else []
    best, best_key = None, None
    for e in es:
        for r, t in decompose(e):
            front, err = _score(r, t, da, db)
            key = (-front, err)
            if best_key is None or key < best_key:
                best, best_key = (r, t), key
    if best is None or -best_key[0] < max(5, int(0.5 * len(da))):
        return None
    return best
