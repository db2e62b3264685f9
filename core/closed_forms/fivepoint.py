# SPDX-License-Identifier: GPL-3.0-or-later
"""The five-point relative orientation: every essential matrix that fits five ray pairs.

D. Nister, "An efficient solution to the five-point relative pose problem", IEEE PAMI 26(6), 2004,
in the Groebner-basis form of H. Stewenius, C. Engels and D. Nister, "Recent developments on direct
relative orientation", ISPRS J. 60, 2006:

1. The five epipolar constraints d_b^T E d_a = 0 are linear in the nine entries of E; their null space
   gives E = x X + y Y + z Z + W (Nister sec. 3.2.1).
2. E is essential iff det E = 0 and 2 E E^T E - tr(E E^T) E = 0 (Nister eqs. 2-3): ten cubic
   equations in x, y, z, i.e. a 10 x 20 matrix over the monomials in graded reverse lexicographic order.
3. Gauss-Jordan elimination of the ten cubic monomials leaves them as combinations of the ten others
   (x^2, xy, xz, y^2, yz, z^2, x, y, z, 1), a basis of the quotient ring; the matrix of multiplication
   by x on that basis (the action matrix) has the solutions' basis vectors as eigenvectors
   (Stewenius et al. sec. 3). Up to ten real solutions; all are returned, and the caller scores them.
"""

import itertools

import numpy as np

# Monomials x^a y^b z^c, graded reverse lexicographic: the ten cubic ones first.
MONOMIALS = [
    (3, 0, 0), (2, 1, 0), (2, 0, 1), (1, 2, 0), (1, 1, 1), (1, 0, 2), (0, 3, 0), (0, 2, 1), (0, 1, 2),
    (0, 0, 3), (2, 0, 0), (1, 1, 0), (1, 0, 1), (0, 2, 0), (0, 1, 1), (0, 0, 2), (1, 0, 0), (0, 1, 0),
    (0, 0, 1), (0, 0, 0),
]  # fmt: skip
_INDEX = {m: i for i, m in enumerate(MONOMIALS)}
_PRODUCT = {
    (i, j): _INDEX[tuple(a + b for a, b in zip(mi, mj))]
    for (i, mi), (j, mj) in itertools.product(enumerate(MONOMIALS), repeat=2)
    if sum(mi) + sum(mj) <= 3
}
# x times each basis monomial (the last ten), as a monomial index.
_TIMES_X = [_INDEX[(m[0] + 1, m[1], m[2])] for m in MONOMIALS[10:]]


def _mul(p, q):
    r = np.zeros(20)
    for i in np.flatnonzero(p):
        for j in np.flatnonzero(q):
            r[_PRODUCT[(i, j)]] += p[i] * q[j]
    return r


def _constraints(basis):
    """The 10 x 20 coefficient matrix of det E = 0 and 2 E E^T E - tr(E E^T) E = 0."""
    e = [[np.zeros(20) for _ in range(3)] for _ in range(3)]
    for r in range(3):
        for c in range(3):
            for var, mono in zip(range(4), [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0)]):
                e[r][c][_INDEX[mono]] = basis[var][3 * r + c]
    eet = [[sum(_mul(e[r][k], e[c][k]) for k in range(3)) for c in range(3)] for r in range(3)]
    trace = eet[0][0] + eet[1][1] + eet[2][2]
    rows = []
    for r in range(3):
        for c in range(3):
            rows.append(sum(2.0 * _mul(eet[r][k], e[k][c]) for k in range(3)) - _mul(trace, e[r][c]))
    det = (
        _mul(_mul(e[0][0], e[1][1]) - _mul(e[0][1], e[1][0]), e[2][2])
        - _mul(_mul(e[0][0], e[1][2]) - _mul(e[0][2], e[1][0]), e[2][1])
        + _mul(_mul(e[0][1], e[1][2]) - _mul(e[0][2], e[1][1]), e[2][0])
    )
    return np.array([det, *rows])


def essential_matrices(da, db):
    """Every real essential matrix of five ray pairs (rays of photos a and b), unit Frobenius norm."""
    q = np.einsum("oi,oj->oij", db, da).reshape(len(da), 9)
    _, _, vt = np.linalg.svd(q)
    basis = vt[5:9]  # X, Y, Z, W
    a = _constraints(basis)
    try:
        b = np.linalg.solve(a[:, :10], a[:, 10:])
    except np.linalg.LinAlgError:
        return []
    action = np.zeros((10, 10))
    for row, mono in enumerate(_TIMES_X):
        if mono < 10:
            action[row] = -b[mono]
        else:
            action[row, mono - 10] = 1.0
    values, vectors = np.linalg.eig(action)
    out = []
    for k in range(10):
        if abs(values[k].imag) > 1e-8 * max(1.0, abs(values[k].real)):
            continue
        v = vectors[:, k].real
        if abs(v[9]) < 1e-12 * np.abs(v).max():
            continue
        x, y, z = v[6:9] / v[9]
        e = (x * basis[0] + y * basis[1] + z * basis[2] + basis[3]).reshape(3, 3)
        out.append(e / np.linalg.norm(e))
    return out
