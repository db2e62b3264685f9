# SPDX-License-Identifier: GPL-3.0-or-later
"""Exact slant distances of three points: the three distance equations solved without approximation.

Rampal's eqs. 7-9 tie the slant distances S1, S2, S3 of three control points to the ground sides
D1, D2, D3 and the apex angles theta', theta'', theta''' measured on the photo; the law of cosines
states the same ties without his base-angle corrections alpha, beta, gamma:

    D_ij^2 = S_i^2 + S_j^2 - 2 S_i S_j cos(theta_ij)        (one equation per side of the triangle)

Rampal linearises them in small alpha, beta, gamma, which only holds near the vertical. Here they are
solved exactly: with S2 = u S1 and S3 = v S1, eliminating S1 and then u leaves one quartic in v
(derived below), whose real roots give every candidate triangle (up to four). Each candidate is then
polished by Newton's method on the three equations themselves.
"""

import math

import numpy as np

# Roots whose imaginary part is within this fraction of their size are kept: noise can turn a double
# root into a complex pair near the true solution, and every candidate is scored afterwards anyway.
_IMAG_TOLERANCE = 0.05


def _mul(p, q):
    out = [0.0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] += a * b
    return out


def _add(p, q):
    if len(p) < len(q):
        p, q = q, p
    return [a + (q[i] if i < len(q) else 0.0) for i, a in enumerate(p)]


def _solve3(j, f):
    """Solution of the 3x3 system j x = f by Cramer's rule (None if singular); plain floats, fast."""
    (a, b, c), (d, e, g), (h, i, k) = j
    det = a * (e * k - g * i) - b * (d * k - g * h) + c * (d * i - e * h)
    if det == 0.0 or not math.isfinite(det):
        return None
    f0, f1, f2 = f
    return (
        (f0 * (e * k - g * i) - b * (f1 * k - g * f2) + c * (f1 * i - e * f2)) / det,
        (a * (f1 * k - g * f2) - f0 * (d * k - g * h) + c * (d * f2 - f1 * h)) / det,
        (a * (e * f2 - f1 * i) - b * (d * f2 - f1 * h) + f0 * (d * i - e * h)) / det,
    )


def _polish(s, cos12, cos13, cos23, d12sq, d13sq, d23sq, steps=4):
    """Newton steps on the three distance equations; keeps the best iterate."""
    best, best_norm = s, math.inf
    s1, s2, s3 = s
    tiny = 4e-16 * max(d12sq, d13sq, d23sq)
    for _ in range(steps + 1):
        f = (
            s1 * s1 + s2 * s2 - 2.0 * s1 * s2 * cos12 - d12sq,
            s1 * s1 + s3 * s3 - 2.0 * s1 * s3 * cos13 - d13sq,
            s2 * s2 + s3 * s3 - 2.0 * s2 * s3 * cos23 - d23sq,
        )
        norm = max(abs(f[0]), abs(f[1]), abs(f[2]))
        if norm >= best_norm:
            break  # no more progress: rounding level, or no exact solution nearby (noisy data)
        best, best_norm = (s1, s2, s3), norm
        if norm <= tiny:
            break
        jac = (
            (2.0 * (s1 - s2 * cos12), 2.0 * (s2 - s1 * cos12), 0.0),
            (2.0 * (s1 - s3 * cos13), 0.0, 2.0 * (s3 - s1 * cos13)),
            (0.0, 2.0 * (s2 - s3 * cos23), 2.0 * (s3 - s2 * cos23)),
        )
        step = _solve3(jac, f)
        if step is None:
            break
        s1, s2, s3 = s1 - step[0], s2 - step[1], s3 - step[2]
    return np.array(best)


def slant_distances(rays3, world3):
    """Every positive solution (S1, S2, S3) of the three distance equations.

    rays3: (3, 3) unit camera-frame rays; world3: (3, 3) control points (any units).
    Returns an array (K, 3), K <= 4, of slant distances in the units of world3.
    """
    cos12 = float(rays3[0] @ rays3[1])
    cos13 = float(rays3[0] @ rays3[2])
    cos23 = float(rays3[1] @ rays3[2])
    d12sq = float(np.sum((world3[0] - world3[1]) ** 2))
    d13sq = float(np.sum((world3[0] - world3[2]) ** 2))
    d23sq = float(np.sum((world3[1] - world3[2]) ** 2))
    if min(d12sq, d13sq, d23sq) <= 0.0:
        return np.empty((0, 3))
    # Work with D13 = 1 so the coefficients are dimensionless.
    a2, c2 = d23sq / d13sq, d12sq / d13sq
    # With S2 = u S1, S3 = v S1 and g(v) = 1 + v^2 - 2 v cos13, the side 1-3 gives S1^2 = D13^2 / g(v);
    # the sides 1-2 and 2-3 then give two quadratics in u:
    #   p(u) = u^2 - 2 cos12 u + 1 - c2 g(v) = 0,   q(u) = u^2 - 2 cos23 v u + v^2 - a2 g(v) = 0.
    # p - q is linear in u: u = N(v) / Dn(v), and p(N/Dn) Dn^2 = 0 is the quartic in v:
    #   N^2 - 2 cos12 N Dn + (1 - c2 g) Dn^2 = 0.
    # Polynomials are coefficient lists, lowest degree first.
    k = a2 - c2
    numer = (1.0 + k, -2.0 * k * cos13, k - 1.0)
    denom = (2.0 * cos12, -2.0 * cos23)
    one_minus_c2g = (1.0 - c2, 2.0 * c2 * cos13, -c2)
    quartic = _add(
        _add(_mul(numer, numer), _mul((-2.0 * cos12,), _mul(numer, denom))),
        _mul(one_minus_c2g, _mul(denom, denom)),
    )
    while len(quartic) > 1 and quartic[-1] == 0.0:
        quartic = quartic[:-1]
    if len(quartic) < 2:
        return np.empty((0, 3))
    roots = np.roots(quartic[::-1])
    out = []
    for root in roots:
        v = root.real
        if abs(root.imag) > _IMAG_TOLERANCE * (1.0 + abs(v)) or v <= 0.0:
            continue
        gv = 1.0 + v * v - 2.0 * v * cos13
        den = 2.0 * cos12 - 2.0 * cos23 * v
        if gv <= 0.0:
            continue
        if abs(den) > 1e-12:
            us = [(numer[0] + v * (numer[1] + v * numer[2])) / den]
        else:
            # p and q share the u^2 and constant structure here: take both roots of p.
            disc = cos12 * cos12 - 1.0 + c2 * gv
            if disc < 0.0:
                continue
            us = [cos12 + np.sqrt(disc), cos12 - np.sqrt(disc)]
        for u in us:
            if u <= 0.0:
                continue
            s1 = math.sqrt(d13sq / gv)
            s = _polish((s1, u * s1, v * s1), cos12, cos13, cos23, d12sq, d13sq, d23sq)
            if np.all(s > 0.0) and np.all(np.isfinite(s)):
                out.append(s)
    return np.array(out).reshape(-1, 3)


def _mul_batch(p, q):
    """_mul on coefficient lists of arrays (one polynomial per triple), in the same order of operations."""
    out = [0.0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] = out[i + j] + a * b
    return out


def _add_batch(p, q):
    if len(p) < len(q):
        p, q = q, p
    return [a + (q[i] if i < len(q) else 0.0) for i, a in enumerate(p)]


def _polish_batch(s1, s2, s3, cos12, cos13, cos23, d12sq, d13sq, d23sq, steps=4):
    """_polish for many candidates at once: the same Newton steps, each stopping where its own would."""
    best = np.stack([s1, s2, s3], axis=1)
    best_norm = np.full(len(s1), np.inf)
    active = np.ones(len(s1), dtype=bool)
    tiny = 4e-16 * np.maximum(np.maximum(d12sq, d13sq), d23sq)
    with np.errstate(all="ignore"):
        for _ in range(steps + 1):
            f0 = s1 * s1 + s2 * s2 - 2.0 * s1 * s2 * cos12 - d12sq
            f1 = s1 * s1 + s3 * s3 - 2.0 * s1 * s3 * cos13 - d13sq
            f2 = s2 * s2 + s3 * s3 - 2.0 * s2 * s3 * cos23 - d23sq
            norm = np.maximum(np.maximum(np.abs(f0), np.abs(f1)), np.abs(f2))
            active &= ~(norm >= best_norm)
            best[active] = np.stack([s1, s2, s3], axis=1)[active]
            best_norm = np.where(active, norm, best_norm)
            active &= ~(norm <= tiny)
            if not active.any():
                break
            a, b = 2.0 * (s1 - s2 * cos12), 2.0 * (s2 - s1 * cos12)
            d, g = 2.0 * (s1 - s3 * cos13), 2.0 * (s3 - s1 * cos13)
            i, k = 2.0 * (s2 - s3 * cos23), 2.0 * (s3 - s2 * cos23)
            # _solve3 on ((a, b, 0), (d, 0, g), (0, i, k)), written with its zeros.
            c = e = h = 0.0
            det = a * (e * k - g * i) - b * (d * k - g * h) + c * (d * i - e * h)
            active &= (det != 0.0) & np.isfinite(det)
            x0 = (f0 * (e * k - g * i) - b * (f1 * k - g * f2) + c * (f1 * i - e * f2)) / det
            x1 = (a * (f1 * k - g * f2) - f0 * (d * k - g * h) + c * (d * f2 - f1 * h)) / det
            x2 = (a * (e * f2 - f1 * i) - b * (d * f2 - f1 * h) + f0 * (d * i - e * h)) / det
            s1, s2, s3 = (
                np.where(active, s1 - x0, s1),
                np.where(active, s2 - x1, s2),
                np.where(active, s3 - x2, s3),
            )
    return best


def slant_distances_batch(rays3, world3):
    """:func:`slant_distances` for T triples at once: (owner (K,), distances (K, 3)), in the same order.

    rays3, world3: (T, 3, 3). owner[k] is the triple of candidate k. The quartics of all triples are
    solved by one stacked eigenvalue call (the companion matrices np.roots builds); a triple whose
    quartic is degenerate (a zero coefficient, or a double root in u) goes through the scalar code.
    """
    # A stacked matmul forms each dot product as the 1-D `@` of the scalar code does (same rounding).
    cos12 = np.matmul(rays3[:, 0, None, :], rays3[:, 1, :, None])[:, 0, 0]
    cos13 = np.matmul(rays3[:, 0, None, :], rays3[:, 2, :, None])[:, 0, 0]
    cos23 = np.matmul(rays3[:, 1, None, :], rays3[:, 2, :, None])[:, 0, 0]
    d12sq = np.sum((world3[:, 0] - world3[:, 1]) ** 2, axis=1)
    d13sq = np.sum((world3[:, 0] - world3[:, 2]) ** 2, axis=1)
    d23sq = np.sum((world3[:, 1] - world3[:, 2]) ** 2, axis=1)
    with np.errstate(all="ignore"):
        a2, c2 = d23sq / d13sq, d12sq / d13sq
        k = a2 - c2
        numer = (1.0 + k, -2.0 * k * cos13, k - 1.0)
        denom = (2.0 * cos12, -2.0 * cos23)
        one_minus_c2g = (1.0 - c2, 2.0 * c2 * cos13, -c2)
        quartic = _add_batch(
            _add_batch(_mul_batch(numer, numer), _mul_batch((-2.0 * cos12,), _mul_batch(numer, denom))),
            _mul_batch(one_minus_c2g, _mul_batch(denom, denom)),
        )
    coeffs = np.stack(quartic[::-1], axis=1)  # highest degree first, as np.roots takes them
    regular = np.all(np.isfinite(coeffs) & (coeffs != 0.0), axis=1)
    regular &= np.minimum(np.minimum(d12sq, d13sq), d23sq) > 0.0
    t = len(rays3)
    roots = np.zeros((t, 4), dtype=complex)
    if regular.any():
        companion = np.zeros((int(regular.sum()), 4, 4))
        companion[:, 0, :] = -coeffs[regular, 1:] / coeffs[regular, :1]
        companion[:, 1, 0] = companion[:, 2, 1] = companion[:, 3, 2] = 1.0
        roots[regular] = np.linalg.eigvals(companion)
    v = roots.real
    with np.errstate(all="ignore"):
        keep = (np.abs(roots.imag) <= _IMAG_TOLERANCE * (1.0 + np.abs(v))) & (v > 0.0)
        gv = 1.0 + v * v - 2.0 * v * cos13[:, None]
        den = 2.0 * cos12[:, None] - 2.0 * cos23[:, None] * v
        keep &= gv > 0.0
        double = keep & ~(np.abs(den) > 1e-12)
        scalar = ~regular | double.any(axis=1)
        keep &= ~scalar[:, None]
        u = (numer[0][:, None] + v * (numer[1][:, None] + v * numer[2][:, None])) / den
        keep &= u > 0.0
    owner, root = np.nonzero(keep)
    vv, uu, g = v[owner, root], u[owner, root], gv[owner, root]
    s1 = np.sqrt(d13sq[owner] / g)
    s = _polish_batch(
        s1,
        uu * s1,
        vv * s1,
        cos12[owner],
        cos13[owner],
        cos23[owner],
        d12sq[owner],
        d13sq[owner],
        d23sq[owner],
    )
    good = np.all(s > 0.0, axis=1) & np.all(np.isfinite(s), axis=1)
    owner, s = owner[good], s[good]
    for i in np.flatnonzero(scalar):
        extra = slant_distances(rays3[i], world3[i])
        owner = np.concatenate([owner, np.full(len(extra), i)])
        s = np.concatenate([s, extra])
    order = np.argsort(owner, kind="stable")
    return owner[order], s[order]
