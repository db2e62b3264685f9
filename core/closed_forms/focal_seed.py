# SPDX-License-Identifier: GPL-3.0-or-later
"""Closed-form starts for an unknown focal length (principal distance), so no initial value is needed.

- Six or more non-coplanar points: the linear camera resection (DLT) gives the 3x4 projection matrix
  P = K [R | -R X0]; its left 3x3 block factors as K R (RQ decomposition), and K holds the focal length
  (and the principal point).
- Planar control, four or more points: the plane-to-image homography H = K [r1 r2 t] up to scale;
  with the principal point known, r1 . r2 = 0 and |r1| = |r2| give 1 / f^2 by least squares.
- Both also give the pose (the rotation and the station in P, r1, r2 and t in H): a start for the
  self-calibration that needs no pose search.
- Otherwise, or when that start ends in no sound fit: a scan of focal lengths over fields of view
  from 3 to 160 degrees, each solved for the pose with the known-focal seed and refinement.
Photo coordinates here are relative to the (current) principal point, x right, y up.
"""

import math

import numpy as np

from ..geometry import rotation


def _normalise_image(photo):
    s = float(np.sqrt(np.mean(np.sum(photo * photo, axis=1)))) or 1.0
    return photo / s, s


def _projective_fit(points, img):
    """The 3 x (d + 1) matrix M with img ~ M [points; 1] (d = 2 or 3), by the linear DLT, or None.

    Each point gives two rows of A m = 0 (m the rows of M stacked); m is A's right singular vector of
    the smallest singular value, unique unless the second smallest vanishes too.
    """
    n, d = points.shape
    xw = np.hstack([points, np.ones((n, 1))])
    k = d + 1
    a = np.zeros((2 * n, 3 * k))
    a[0::2, 0:k] = xw
    a[0::2, 2 * k :] = -img[:, 0:1] * xw
    a[1::2, k : 2 * k] = xw
    a[1::2, 2 * k :] = -img[:, 1:2] * xw
    _, sv, vt = np.linalg.svd(a, full_matrices=False)
    if sv[-2] <= 1e-12 * sv[0]:
        return None
    return vt[-1].reshape(3, k)


def rq(m):
    """m = K Q with K upper triangular (positive diagonal) and Q orthogonal."""
    flip = np.eye(3)[::-1]
    q, r = np.linalg.qr((flip @ m).T)
    k = flip @ r.T @ flip
    q = flip @ q.T
    signs = np.sign(np.diag(k))
    signs[signs == 0] = 1.0
    return k * signs[None, :], signs[:, None] * q


def dlt_camera(world, photo):
    """(focal, principal point offset, world_to_image, station) from the DLT, or None; the pose is
    (None, None) when it is not finite.

    world: centred and scaled (N >= 6). In this camera frame (z backwards, collinearity.py) the
    projection matrix is P = lambda diag(f, f, -1) M [I | -X0] for the rotation M = world_to_image, so
    the orthogonal factor Q of its left block is sign(lambda) diag(1, 1, -1) M, with det Q = -sign
    (lambda); the station is X0 = -P_3x3^-1 p_4 whatever the scale.
    """
    if len(world) < 6:
        return None
    img, s = _normalise_image(photo)
    p = _projective_fit(world, img)
    if p is None:
        return None  # not unique: coplanar or degenerate control
    p[:2] *= s  # undo the image normalisation
    k, q = rq(p[:, :3])
    if not np.all(np.isfinite(k)) or abs(k[2, 2]) < 1e-300:
        return None
    k = k / k[2, 2]
    f = 0.5 * (abs(k[0, 0]) + abs(k[1, 1]))
    if not f > 0.0 or abs(k[0, 1]) > 0.2 * f:
        return None
    m = -np.linalg.det(q) * (np.array([[1.0], [1.0], [-1.0]]) * q)
    try:
        with np.errstate(all="ignore"):
            station = -np.linalg.solve(p[:, :3], p[:, 3])
    except np.linalg.LinAlgError:
        station = None
    if station is None or not np.all(np.isfinite(station)):
        return f, k[:2, 2].copy(), None, None
    return f, k[:2, 2].copy(), m, station


def homography(plane, photo):
    """H (3x3) with photo ~ H [plane; 1], by the normalised DLT, or None."""
    img, s = _normalise_image(photo)
    pc = plane.mean(axis=0)
    ps = float(np.sqrt(np.mean(np.sum((plane - pc) ** 2, axis=1)))) or 1.0
    h = _projective_fit((plane - pc) / ps, img)
    if h is None:
        return None
    t_img = np.diag([s, s, 1.0])
    t_plane = np.array([[1 / ps, 0, -pc[0] / ps], [0, 1 / ps, -pc[1] / ps], [0, 0, 1]])
    return t_img @ h @ t_plane


def _focal_from_homography(h):
    """Focal length from one view of a plane with a known principal point, or None.

    With H = [h1 h2 h3] and K = diag(f, f, 1): h1^T W h2 = 0 and h1^T W h1 = h2^T W h2 for
    W = diag(1/f^2, 1/f^2, 1), two equations linear in 1/f^2, solved by least squares. They fail (no
    positive solution) for a plane seen face-on, where focal length and distance cannot be told apart.
    """
    h1, h2 = h[:, 0], h[:, 1]
    a = np.array([h1[0] * h2[0] + h1[1] * h2[1], h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2])
    b = np.array([h1[2] * h2[2], h1[2] ** 2 - h2[2] ** 2])
    denom = float(a @ a)
    if denom <= 0.0:
        return None
    inv_f2 = -float(a @ b) / denom
    if not inv_f2 > 0.0:
        return None
    return 1.0 / math.sqrt(inv_f2)


def planar_camera(plane, photo):
    """(focal, plane_to_image, t) of one view of a plane (_focal_from_homography), or None; the pose is
    (None, None) when it is not finite.

    A plane point (u, v) is at q = R (u, v, 0) + t in the camera frame (z backwards); then
    H = lambda diag(f, f, -1) [r1 r2 t] (Zhang, IEEE PAMI 22, 2000, eq. 2, in this frame), so
    diag(1/f, 1/f, -1) H holds r1, r2 and t up to the one scale, whose sign puts the points in front.
    """
    h = homography(plane, photo)
    if h is None:
        return None
    f = _focal_from_homography(h)
    if f is None:
        return None
    with np.errstate(all="ignore"):  # coordinates at the edge of double precision: None below
        a = np.array([[1.0 / f], [1.0 / f], [-1.0]]) * h
        scale = 0.5 * (np.linalg.norm(a[:, 0]) + np.linalg.norm(a[:, 1]))
        depth = a[2, 0] * plane[:, 0] + a[2, 1] * plane[:, 1] + a[2, 2]  # lambda q_z of each point
        r1, r2, t = a[:, 0] / scale, a[:, 1] / scale, a[:, 2] / scale
    if not (scale > 0.0 and np.all(np.isfinite(a)) and np.all(np.isfinite([r1, r2, t]))):
        return f, None, None
    if np.sum(depth) > 0.0:
        r1, r2, t = -r1, -r2, -t  # the scale's sign with q_z < 0 in front
    return f, rotation.nearest_rotation(np.column_stack([r1, r2, np.cross(r1, r2)])), t


def scan_values(half_extent, count=36):
    """Focal lengths for fields of view from 3 to 160 degrees across `half_extent` (image units)."""
    fov = np.radians(np.geomspace(3.0, 160.0, count))
    return half_extent / np.tan(fov / 2.0)
