# SPDX-License-Identifier: GPL-3.0-or-later
"""The 3D similarity that places a relatively oriented block on its control (Umeyama 1991).

For corresponding points x_i (block frame) and y_i (world), the scale s, rotation R and translation
t minimising sum |y_i - (s R x_i + t)|^2 follow in closed form from the SVD of the cross-covariance
Sigma = (1/n) sum (y_i - mu_y)(x_i - mu_x)^T = U D V^T (S. Umeyama, "Least-squares estimation of
transformation parameters between two point patterns", IEEE PAMI 13(4), 1991, eqs. 38-42):

    R = U S V^T with S = diag(1, 1, det(U V^T)),   s = tr(D S) / sigma_x^2,   t = mu_y - s R mu_x.

(Horn 1987 gives the same with unit quaternions.)
"""

import numpy as np


def umeyama(x, y):
    """(s, R, t) with y ~ s R x + t for (n, 3) arrays, n >= 3 non-collinear."""
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    sigma = yc.T @ xc / len(x)
    u, d, vt = np.linalg.svd(sigma)
    sign = np.ones(3)
    sign[2] = 1.0 if np.linalg.det(u @ vt) >= 0.0 else -1.0
    r = (u * sign) @ vt
    var_x = np.mean(np.sum(xc * xc, axis=1))
    s = float(np.sum(d * sign) / var_x)
    return s, r, my - s * r @ mx
