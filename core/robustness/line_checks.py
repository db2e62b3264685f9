# SPDX-License-Identifier: GPL-3.0-or-later
"""Blunders among a photo's points and segments, and what lines and priors leave undetermined.

Data snooping (Baarda 1968, "A testing procedure for use in geodetic networks"; here with the noise
estimated without the tested observation, Pope 1976 / the externally studentised test, Förstner &
Wrobel 2016 sec. 4.6.4): for each group of whitened rows g (a point: 2 rows; a segment along a
direction: 1; a segment on a 3D line: 2) with residuals v_g and the cofactor block Q_g of
Q_vv = I - A N^-1 A^T, T_g = v_g^T Q_g^-1 v_g. Without the group the weighted sum of squares drops by
exactly T_g (a linear model's deletion identity), so s_g^2 = (Omega - T_g) / (r - d_g) is the noise
of the others and T_g / (d_g s_g^2) follows F(d_g, r - d_g) when the group is right. The critical
value is taken at alpha / n (Bonferroni), as for the points (robust.py).
"""

import math

import numpy as np

ALPHA = 0.001
# Whitened residuals (in units of their sigmas) below this RMS are rounding error: nothing to test.
ROUNDING = 1e-8
# As statistics.SINGULAR_CONDITION: an eigenvalue of the scaled N this far below the largest is zero.
SINGULAR_CONDITION = 1e13


def _betacf(a, b, x):
    """The continued fraction of the incomplete beta function (DLMF 8.17.22), by Lentz's method."""
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        for num in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def beta_regularized(a, b, x):
    """I_x(a, b), the regularised incomplete beta function (DLMF 8.17.2)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = a * math.log(x) + b * math.log1p(-x) + math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _betacf(a, b, x) / a
    return 1.0 - math.exp(log_front) * _betacf(b, a, 1.0 - x) / b


def f_tail(x, d1, d2):
    """P(F > x) for Fisher's F(d1, d2): I_{d2 / (d2 + d1 x)}(d2 / 2, d1 / 2) (DLMF 8.17 / 26.5)."""
    if x <= 0.0:
        return 1.0
    return beta_regularized(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * x))


def f_critical(p, d1, d2):
    """The x with P(F(d1, d2) > x) = p, by bisection (f_tail decreases in x)."""
    lo, hi = 0.0, 1.0
    while f_tail(hi, d1, d2) > p:
        hi *= 2.0
        if hi > 1e300:
            return math.inf
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f_tail(mid, d1, d2) > p:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return hi


def snoop(jac, v, groups):
    """(T, F, critical) per group of rows: the test statistic, its F value and the critical F, or NaN
    for a group that cannot be tested (no redundancy without it, or a residual cofactor of zero).

    jac (n, u) and v (n,) are whitened; groups: a list of row index arrays.
    """
    n, u = jac.shape
    r = n - u
    normal = jac.T @ jac
    try:
        qxx = np.linalg.pinv(normal, rcond=1e-14)
    except np.linalg.LinAlgError:
        return [(math.nan, math.nan, math.nan)] * len(groups)
    omega = float(v @ v)
    if r <= 0 or omega <= ROUNDING**2 * n:
        return [(math.nan, math.nan, math.nan)] * len(groups)
    out = []
    for rows in groups:
        a = jac[rows]
        q = np.eye(len(rows)) - a @ qxx @ a.T
        d = len(rows)
        w, vec = np.linalg.eigh(q)
        if r - d <= 0 or w.min() <= 1e-9:
            out.append((math.nan, math.nan, math.nan))
            continue
        proj = vec.T @ v[rows]
        t = float(np.sum(proj * proj / w))
        s2 = max(omega - t, 0.0) / (r - d)
        # Without the group the others fit exactly: it holds the whole misfit (a blunder).
        f = t / (d * s2) if s2 > 0.0 else (math.inf if t > 0.0 else 0.0)
        out.append((t, f, f_critical(ALPHA / len(groups), d, r - d)))
    return out


def undetermined(normal, names):
    """The parameter names in the near null space of N (Jacobi-scaled), or [] when N is regular."""
    d = np.diag(normal)
    if not np.all(d > 0.0):
        return [names[i] for i in np.flatnonzero(~(d > 0.0))]
    s = 1.0 / np.sqrt(d)
    scaled = normal * s[:, None] * s[None, :]
    w, vec = np.linalg.eigh(scaled)
    null = vec[:, w <= w.max() / SINGULAR_CONDITION]
    if null.shape[1] == 0:
        return []
    weight = np.sqrt(np.sum(null * null, axis=1))
    return [names[i] for i in np.flatnonzero(weight > 0.2)]
