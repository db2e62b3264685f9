# SPDX-License-Identifier: GPL-3.0-or-later
"""Finding wrong and swapped pairs: a robust start, then data snooping on the least-squares residuals.

1. Least median of squares (LMedS) over three-point solutions (three_point.py) of many triples gives
   a pose that a few wrong pairs cannot pull, and a robust scale of the noise.
2. Data snooping (Baarda), started from the robust inliers so that several gross errors cannot
   mask each other: with the least squares of the inliers, each point's residual v_i is tested
   against its covariance sigma^2 Q_vv,ii (Q_vv = W^-1 - A N^-1 A^T for a point in the fit, W^-1 +
   A N^-1 A^T for one left out): T_i = v_i^T Q_vv,ii^-1 v_i / sigma^2 follows a chi-square law with
   2 degrees of freedom for a good point. Points above the critical value (alpha = 0.001 for the
   whole photo, divided among its points) are flagged, and the fit and test repeated until the set
   of flagged points no longer changes.
3. A flagged point whose image position fits another point's control point, and the other way round,
   is reported as a swapped pair.
The interior orientation is held at the values given (or solved on all points) during the search.
The search runs only when the least-squares fit of all points shows a problem (_clean_sigma): on most
clean photos it is not needed, and it costs several times the rest of the solve.

A wrong pair may put its control point behind the true camera (an Empty on the other side of a room).
No hypothesis is discarded for that: a point behind a pose scores as an infinite residual, so the
median (1.) counts the points in front, and a point behind the inliers' pose is flagged (T = inf).
"""

import functools
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..adjustment import refine, selfcal
from ..closed_forms import pose_search, seed, three_point
from ..geometry import collinearity, distortion, interior, spread

MIN_POINTS = 6
# The swap search tests the flagged points pairwise; beyond this many it keeps the worst ones (largest
# T), which bounds its cost (about 0.2 s at the limit) whatever the input.
MAX_SWAP_CANDIDATES = 1000
# With this many points or more, one wrong pair cannot hide in the least-squares fit of all points: a
# fit whose largest test statistic stays below the critical value is clean without the robust search.
QUICK_FROM = 30
# Below QUICK_FROM points the quick check is stricter (_stands_out, _rest_fits): no T_i of the fit
# of all points, nor of the fit without its worst n // LEFT_OUT_SHARE points, may reach SMALL_MARGIN
# of the critical value. Clean photos pass 70-95 % of the time at 6-15 points, 45-60 % at 25 (bench
# --figures). Looser settings (a margin of 0.75 or 1, 2 of 15 points left out) let through photos
# with 2-4 small wrong pairs that the search flags: 1 in 6,000 to 3 in 1,000 photos of that kind.
SMALL_QUICK_FROM = MIN_POINTS  # QUICK_FROM: the robust search on every photo below it, as before
SMALL_MARGIN = 0.5
LEFT_OUT_SHARE = 3
_CHI2_2_MEDIAN = 1.3863  # median of chi-square with 2 degrees of freedom
_MAX_TRIPLES = 60  # P(no clean triple) < 1e-6 with 40 % of the pairs wrong
_ALPHA = 0.001  # family-wise: the chance that a run with good points only flags one
# From this many points, the least-median candidates are screened on part of the points first.
SCREEN_FROM = 200
SCREENED = 4  # candidates scored in full to set the screening bound


def critical(n, dof=None):
    """Critical T for n points at alpha / n each (Bonferroni).

    With a known noise level T follows chi-square(2): P(T > x) = exp(-x / 2). With the noise estimated
    from `dof` degrees of freedom, T / 2 follows F(2, dof), whose tail is (1 + 2 x / dof)^(-dof / 2).
    """
    if dof is None:
        return 2.0 * math.log(n / _ALPHA)
    return dof * ((n / _ALPHA) ** (2.0 / dof) - 1.0)


@dataclass
class Blunders:
    outliers: list = field(default_factory=list)  # indices into the active points
    swaps: list = field(default_factory=list)  # pairs of indices into the active points
    statistics: dict = field(default_factory=dict)  # index -> (T, residual length in image units)
    sigma: float | None = None  # robust noise level, image units
    station: np.ndarray | None = None  # the inliers' least squares (scaled world frame), if searched
    cam_to_world: np.ndarray | None = None
    behind: list = field(default_factory=list)  # flagged points behind that camera


@functools.lru_cache(maxsize=64)
def _triples(n):
    """The triples searched for n points, (T, 3), read-only: a function of n alone, so kept.

    Drawn from a generator seeded with n: the same input always gives the same answer.
    """
    if math.comb(n, 3) <= _MAX_TRIPLES:
        out = np.array(list(itertools.combinations(range(n), 3)))
    else:
        rng = np.random.default_rng(n)
        drawn = set()
        while len(drawn) < _MAX_TRIPLES:
            drawn.add(tuple(sorted(rng.choice(n, 3, replace=False).tolist())))
        out = np.array(sorted(drawn))
    out.flags.writeable = False
    return out


def _lmeds(world, reduced, rays):
    """The pose with the least median squared reduced residual over three-point solutions.

    Every triple is solved at once (three_point.slant_distances_batch) and every candidate pose scored
    on all points in blocks; the first of the lowest medians wins, as a loop over them would choose.
    From SCREEN_FROM points on, candidates that provably cannot win are not scored in full (_screen).
    """
    tri = _triples(len(world))
    owner, dist = three_point.slant_distances_batch(rays[tri], world[tri])
    if not len(owner):
        return None
    world3 = world[tri[owner]]
    stations, rots = seed.triangle_orientation_batch(rays[tri[owner]] * dist[:, :, None], world3)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if len(world) < SCREEN_FROM:
            medians = _medians(world, reduced, stations, rots)
        else:
            medians = _screen(world, reduced, stations, rots)
    best = int(np.argmin(medians))
    if not np.isfinite(medians[best]):
        return None
    return float(medians[best]), stations[best], rots[best]


def _squared(world, reduced, stations, rots):
    """Squared reduced residuals (K, n) of K candidate poses (inf for a point behind), and the points
    in front."""
    q = np.matmul(world[None, :, :] - stations[:, None, :], rots)
    front = q[:, :, 2] < 0.0
    v = reduced[None] + q[:, :, :2] / q[:, :, 2:3]
    return np.where(front, np.sum(v * v, axis=2), np.inf), front


def _blocks(count, n):
    step = max(1, 200_000 // n)  # candidates per block: a bounded (block, n, 3) array
    return [slice(start, start + step) for start in range(0, count, step)]


def _medians(world, reduced, stations, rots):
    """Each candidate's median squared residual; inf without a majority of the points in front."""
    n = len(world)
    medians = np.empty(len(stations))
    mid = [n // 2] if n % 2 else [n // 2 - 1, n // 2]
    for sl in _blocks(len(stations), n):
        sq, front = _squared(world, reduced, stations[sl], rots[sl])
        # np.median's value (the middle one, or the mean of the middle two): a partition puts the
        # same values there as a sort (NaN last in both).
        sq = np.partition(sq, mid, axis=1)
        med = sq[:, n // 2] if n % 2 else (sq[:, n // 2 - 1] + sq[:, n // 2]) / 2.0
        # The median must be a point in front: a majority of the points in front of the pose.
        medians[sl] = np.where((2 * front.sum(axis=1) > n) & ~np.isnan(med), med, np.inf)
    return medians


def _screen(world, reduced, stations, rots):
    """_medians, with inf for candidates whose median is proved above another candidate's.

    The median is at least the value of index r = (n - 1) // 2 in sorted order. Scored on m = n - r +
    extra of the points, a candidate with at most `extra` values <= theta there has at most
    extra + (n - m) = r values <= theta in all: its value r, and so its median, exceeds theta. theta
    is the lowest full median of the SCREENED candidates best on those m points. A candidate above
    theta is not the first of the lowest medians, so the winner and its median are unchanged.
    """
    n = len(world)
    r = (n - 1) // 2
    extra = max(10, n // 10)
    part = np.round(np.linspace(0.0, n - 1.0, n - r + extra)).astype(int)  # distinct: m <= n
    m = len(part)
    proxy, low = np.empty(len(stations)), np.empty(len(stations), dtype=np.int64)
    sq_part = []
    for sl in _blocks(len(stations), m):
        sq, _ = _squared(world[part], reduced[part], stations[sl], rots[sl])
        proxy[sl] = np.partition(sq, m // 2, axis=1)[:, m // 2]
        sq_part.append(sq)
    top = np.argsort(proxy, kind="stable")[:SCREENED]
    theta = float(np.min(_medians(world, reduced, stations[top], rots[top])))
    if not math.isfinite(theta):
        return _medians(world, reduced, stations, rots)
    # 1e-12: room for rounding, so that a candidate is only left out when it is clearly above theta.
    start = 0
    for sq in sq_part:
        low[start : start + len(sq)] = np.sum(sq <= theta * (1.0 + 1e-12), axis=1)
        start += len(sq)
    keep = np.flatnonzero(low > extra)
    medians = np.full(len(stations), np.inf)
    medians[keep] = _medians(world, reduced, stations[keep], rots[keep])
    return medians


def _residual_model(world, obs, weights, state, inliers):
    """Predictions, residual cofactor blocks (qa, qb, qd) and the points in front, for every point."""
    q = collinearity.camera_coordinates(world, state.station, state.cam_to_world)
    front = q[:, 2] < 0.0
    q = np.where(front[:, None], q, (0.0, 0.0, -1.0))  # a finite stand-in for points behind
    pred = state.p + state.f * distortion.distort(collinearity.project(q), state.k)
    jac = selfcal.jacobian_from(q, state, list(selfcal.POSE))
    return pred, _cofactor_blocks(jac, weights, inliers), front


def _cofactor_blocks(jac, weights, inliers, normal=None):
    """The 2x2 residual cofactor block of every point, as its three distinct elements (qa, qb, qd).

    An inlier's residual has the covariance sigma^2 (W^-1 - A N^-1 A^T) (it took part in the fit); a
    point left out is predicted with the covariance sigma^2 (W^-1 + A N^-1 A^T). The inliers are in
    front of the pose (their fit needs it); for a point behind, the blocks are meaningless. normal:
    N of the inliers, when the caller has built it already.
    """
    n = len(weights)
    a = jac.reshape(n, 2, 6)
    if normal is None:
        normal = refine.normal_equations(jac, refine.pair_weights(np.where(inliers, weights, 0.0)))
    qxx = np.linalg.inv(normal)
    sign = np.where(inliers, -1.0, 1.0)
    aq = a @ qxx
    # The three distinct elements of each 2x2 block A_i Qxx A_i^T, without forming the blocks.
    qa = 1.0 / weights + sign * np.einsum("ij,ij->i", aq[:, 0], a[:, 0])
    qb = sign * np.einsum("ij,ij->i", aq[:, 0], a[:, 1])
    qd = 1.0 / weights + sign * np.einsum("ij,ij->i", aq[:, 1], a[:, 1])
    return qa, qb, qd


def _quadratic_form(v, blocks, sigma_s):
    """v^T Q^-1 v / sigma^2 for 2x2 symmetric blocks Q written out, row by row.

    A near-degenerate geometry can make Q overflow; such a point cannot be tested and gets T = 0 (it
    is not flagged).
    """
    qa, qb, qd = blocks
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        det = qa * qd - qb * qb
        quad = v[..., 0] ** 2 * qd - 2.0 * v[..., 0] * v[..., 1] * qb + v[..., 1] ** 2 * qa
        t = np.where(det > 0.0, quad / det, 0.0) / sigma_s**2
    return np.where(np.isfinite(t), t, 0.0)


def _test_statistics(world, obs, weights, state, inliers, sigma_s):
    """T_i for every point against the least squares of the inliers (scaled units), and |v_i|.

    A point behind the camera gets T = inf and no residual length (NaN).
    """
    pred, blocks, front = _residual_model(world, obs, weights, state, inliers)
    v = obs - pred
    t = np.where(front, _quadratic_form(v, blocks, sigma_s), np.inf)
    return t, np.where(front, np.sqrt(np.sum(v * v, axis=1)), np.nan)


def _fit_inliers(ctx, obs, state, inliers):
    """Least squares of the inliers from `state`; (state, sigma0 in scaled units) or None."""
    sel = np.flatnonzero(inliers)
    r = selfcal.refine_state(
        ctx.world[sel], obs[sel], ctx.weights[sel], state, list(selfcal.POSE), ctx.eps_pos, ctx.eps_rot
    )
    if not math.isfinite(r.cost) or 2 * len(sel) <= 6:
        return None
    return r.state, math.sqrt(r.cost / (2 * len(sel) - 6))


def _robust_sigma(med_sq, n):
    """Noise per coordinate from the median squared 2D residual, with Rousseeuw's small-sample factor."""
    return max(math.sqrt(med_sq / _CHI2_2_MEDIAN) * (1.0 + 5.0 / (n - 6 + 1)), 1e-12)


def _plain_fit(fit, obs, pred, q):
    """False for a fit of all points that one wrong pair may have pulled everywhere at once.

    The quick test judges each residual against the spread of all of them, so it cannot see a fit
    that a pair behind the camera dragged away: such a fit stops early, or holds that point right at
    the camera, or leaves residuals no plausible noise explains (pose_search.SUSPICIOUS).
    """
    depth = -q[:, 2]
    if not fit.converged or depth.min() < 1e-3 * float(np.median(depth)):
        return False
    v = obs - pred
    return math.sqrt(float(np.sum(v * v)) / len(obs)) <= pose_search.SUSPICIOUS * spread.rms_spread(obs)


def _clean_sigma(ctx, obs, pred, q, state):
    """The noise level (scaled units) when the fit of all points shows no wrong pair, else None.

    From QUICK_FROM points: the largest T_i at the robust noise level of the residuals is below the
    critical value. With fewer points a wrong pair hides better (it pulls the fit further, and a
    median of few residuals is a loose scale), so the check asks more (_stands_out, _rest_fits). A
    photo that fails it takes the robust search.
    """
    n = len(obs)
    every = np.ones(n, dtype=bool)
    v = obs - pred
    if n >= QUICK_FROM:
        sigma = _robust_sigma(float(np.median(np.sum(v * v, axis=1))), n)
        t, _ = _test_statistics(ctx.world, obs, ctx.weights, state, every, sigma)
        return sigma if t.max() <= critical(n) else None
    if n < SMALL_QUICK_FROM:
        return None
    jac = selfcal.jacobian_from(q, state, list(selfcal.POSE))  # q: every point in front (predict)
    unit = _quadratic_form(v, _cofactor_blocks(jac, ctx.weights, every), 1.0)
    variance = float(np.dot(ctx.weights, np.sum(v * v, axis=1))) / (2 * n - 6)
    if _stands_out(unit, variance) or not _rest_fits(jac, v, ctx.weights, unit):
        return None
    return math.sqrt(variance)


def _stands_out(unit, variance):
    """True when a T_i of the fit of all points reaches SMALL_MARGIN of the critical value.

    unit: the T_i at sigma = 1. The noise level is the smaller of the least-squares one (variance) and
    the one of the median T_i (chi-square(2) times sigma^2 for a good point, whatever its redundancy),
    so that a wrong pair that inflates the first is still measured against the second.
    """
    n = len(unit)
    lower_median = float(np.partition(unit, (n - 1) // 2)[(n - 1) // 2])
    noise = max(min(variance, lower_median / _CHI2_2_MEDIAN), 1e-24)
    return bool(unit.max() > SMALL_MARGIN * critical(n) * noise)


def _rest_fits(jac, v, weights, unit):
    """True when, without the worst points of the fit of all, every point passes the search's test.

    A few small wrong pairs can share out their errors so that no residual stands out. Like the
    search, the check then fits the other points (all but the max(2, n // LEFT_OUT_SHARE) largest
    T_i) and tests every point against that fit, at SMALL_MARGIN of the critical value: a left-out
    point that is really wrong fails there.
    That fit is one Gauss-Newton step from the fit of all points (jac, v: its Jacobian and
    residuals), exact to the second order in the step, which is all the test needs.
    """
    n = len(v)
    rest = np.ones(n, dtype=bool)
    rest[np.argsort(-unit, kind="stable")[: max(2, n // LEFT_OUT_SHARE)]] = False
    rest_weights = np.where(rest, weights, 0.0)
    normal, rhs = refine.normal_equations(jac, refine.pair_weights(rest_weights), v.reshape(-1))
    try:  # the rest may not determine a camera (a few points on a line): then the search decides
        step = np.linalg.solve(normal, rhs)
        blocks = _cofactor_blocks(jac, weights, rest, normal)
    except np.linalg.LinAlgError:
        return False
    v_rest = v - (jac @ step).reshape(n, 2)
    count = int(rest.sum())
    variance = float(np.dot(rest_weights, np.sum(v_rest * v_rest, axis=1))) / (2 * count - 6)
    t = _quadratic_form(v_rest, blocks, math.sqrt(max(variance, 1e-24)))
    return bool(np.isfinite(variance) and t.max() <= SMALL_MARGIN * critical(n, 2 * count - 6))


def detect(ctx, fit):
    """Wrong and swapped pairs among the active points of `ctx` (fit.Context), given the fit on all.

    When the least-squares fit on all points leaves no residual beyond the critical value at the
    robust noise level, nothing is flagged and no robust search is needed (the common, fast case).
    """
    n = len(ctx.world)
    out = Blunders()
    if n < MIN_POINTS:
        return out
    c, k = fit.principal_distance, fit.k
    obs = interior.reduced_coordinates(ctx.photo, c, fit.principal_point)
    pred = None
    if fit.station is not None:  # None: no least squares of all points exists (e.g. one is behind)
        state = selfcal.State(fit.station, fit.cam_to_world, 1.0, np.zeros(2), k)
        pred, q = selfcal.predict(ctx.world, state)
    if pred is not None and _plain_fit(fit, obs, pred, q):
        sigma = _clean_sigma(ctx, obs, pred, q, state)
        if sigma is not None:
            out.sigma = sigma * c
            return out
    reduced = distortion.undistort(obs, k)
    rays = interior.rays(reduced)
    start = _lmeds(ctx.world, reduced, rays)
    if start is None:
        return out
    # The robust start's inliers, then alternate: least squares of the inliers, test every point
    # against it (the ones left out by their prediction error), until the set stops changing.
    med, station, rot = start
    sigma_s = _robust_sigma(med, n)
    state = selfcal.State(station, rot, 1.0, np.zeros(2), k)
    q = collinearity.camera_coordinates(ctx.world, station, rot)
    front = q[:, 2] < 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        pred = distortion.distort(collinearity.project(q), k)
    sq = np.where(front, np.sum((obs - pred) ** 2, axis=1), np.inf)
    inliers = sq <= critical(n) * sigma_s**2
    if inliers.sum() < MIN_POINTS:
        # With few points the median can fall on the three exact ones and underrate the noise: start
        # from the points that fit best instead, and let the tests below decide.
        inliers[np.argsort(sq, kind="stable")[:MIN_POINTS]] = True
        inliers &= front
    t = vlen = None
    for _ in range(10):
        count = int(inliers.sum())
        # One point fewer is enough when all the others are behind the camera: that needs no test.
        if count < MIN_POINTS and not (count == MIN_POINTS - 1 and not np.any(front & ~inliers)):
            return out  # no majority agrees: nothing can be said about single pairs
        if t is None and inliers.all() and fit.station is not None and fit.converged:
            # Every point is an inlier: their least squares is the fit of all points, already known.
            cost = selfcal.cost(
                ctx.world, obs, ctx.weights, selfcal.State(fit.station, fit.cam_to_world, k=k)
            )
            fitted = (selfcal.State(fit.station, fit.cam_to_world, k=k), math.sqrt(cost / (2 * n - 6)))
        else:
            fitted = _fit_inliers(ctx, obs, state, inliers)
        if fitted is None:
            return out
        state, sigma_s = fitted
        sigma_s = max(sigma_s, 1e-12)
        t, vlen = _test_statistics(ctx.world, obs, ctx.weights, state, inliers, sigma_s)
        front = np.isfinite(t)
        new = t <= critical(n, 2 * int(inliers.sum()) - 6)
        if np.array_equal(new, inliers):
            break
        inliers = new
    out.sigma = sigma_s * c
    out.station, out.cam_to_world = state.station, state.cam_to_world
    out.outliers = [int(i) for i in np.flatnonzero(~inliers)]
    out.statistics = {i: (float(t[i]), float(vlen[i] * c)) for i in out.outliers}
    out.behind = [i for i in out.outliers if math.isinf(t[i])]
    out.swaps = _swaps(ctx, obs, state, inliers, sigma_s, t)
    return out


def _swaps(ctx, obs, state, inliers, sigma_s, t):
    """Pairs (a, b) of flagged points whose image points each pass the test at the other's place.

    With the inliers' fit fixed, the test of point a does not depend on the other points, so T of
    every flagged point at every other flagged point's image position is one array (a, b). Pairs are
    taken in index order, each point in at most one pair. Points behind the camera cannot be part
    of a swap (their control point is behind whatever the image point).
    """
    flagged = np.flatnonzero(~inliers & np.isfinite(t))
    if len(flagged) < 2:
        return []
    if len(flagged) > MAX_SWAP_CANDIDATES:
        worst = np.argsort(-t[flagged], kind="stable")[:MAX_SWAP_CANDIDATES]
        flagged = np.sort(flagged[worst])
    limit = critical(len(obs), 2 * int(inliers.sum()) - 6)
    pred, (qa, qb, qd), _ = _residual_model(ctx.world, obs, ctx.weights, state, inliers)
    pred, qa, qb, qd = pred[flagged], qa[flagged, None], qb[flagged, None], qd[flagged, None]
    # passes[a, b]: point a's control point fits b's image point.
    v = obs[flagged][None, :, :] - pred[:, None, :]
    passes = _quadratic_form(v, (qa, qb, qd), sigma_s) <= limit
    both = np.triu(passes & passes.T, 1)
    found, used = [], set()
    for ia, ib in zip(*np.nonzero(both)):
        a, b = int(flagged[ia]), int(flagged[ib])
        if a not in used and b not in used:
            found.append((a, b))
            used.update((a, b))
    return found
