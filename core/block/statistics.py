# SPDX-License-Identifier: GPL-3.0-or-later
"""A-posteriori statistics of the block: sigma0, standard errors, and data snooping.

- sigma0 = sqrt(v^T W v / r) with the redundancy r = 2 n_obs + 3 n_weighted - (6 n_photos + n_lens +
  3 n_free_points): every image observation counts twice, every weighted control point adds its three
  prior coordinates, each camera-only row (lines, camera priors) and each row of a prior between
  points (point_priors.py) once, and every unknown counts once (Mikhail 1976, ch. 4; Kraus,
  Photogrammetry vol. 2).
- Covariances sigma0^2 Q from the reduced system (schur.covariance): poses (carried from the local
  rotation to omega-phi-kappa as in core/adjustment/statistics.py), lens parameters, tie points.
- Data snooping (Baarda 1968; Foerstner 1985 for the vector form): for every observation the
  cofactor of its residual is Q_vv = W^-1 - A Q A^T with A = [C_o, B_o] its rows of the design
  matrix, and T = v^T Q_vv^+ v / sigma0^2 is tested against the critical value of F(2, r) at
  alpha = 0.001 for the whole block, divided among its observations (robust.critical). The largest
  T above it is an outlier; it is left out and the block adjusted again, one at a time, until no
  observation fails (iterative data snooping).
- The segments are snooped with the image points (line_snooping): a segment's whitened rows
  (camera_rows.py: one for a direction, two for a 3D line) involve its photo's camera columns only,
  so Q_vv = I - a Q_cc a^T, and T = v^T Q_vv^+ v / sigma0^2 is tested against F(d, r) at the same
  Bonferroni level, d its number of rows (line_checks.f_critical, as for one photo's segments).
"""

from dataclasses import dataclass

import numpy as np

from ..geometry import rotation
from ..robustness.line_checks import ALPHA, f_critical
from ..robustness.robust import critical
from . import camera_rows, lm, schur
from .observations import WEIGHTED

# A residual cofactor below this fraction of W^-1 belongs to an observation that nothing checks.
UNCONTROLLED = 1e-6
# A sigma0 below this fraction of the image extent is rounding error (a noise-free block): no test.
ROUNDING = 1e-9


@dataclass
class Stats:
    sigma0: float | None
    redundancy: int
    cost: float
    residuals: np.ndarray  # (n_obs, 2) in the layout's order
    covariance: schur.Covariance | None
    evaluation: lm.Evaluation


def compute(block, lay, state, prior_scaled):
    """Statistics at the solution `state`; covariance None when the reduced system is singular."""
    ev = lm.evaluate(block, lay, state, prior_scaled)
    w = block.obs_weight[lay.obs]
    normal = schur.assemble(
        lay, ev.residuals, ev.cam_jac, ev.point_jac, w, ev.prior_res, ev.extra, ev.point_rows
    )
    cov = schur.covariance(lay, normal)
    n_weighted = int(np.count_nonzero(block.point_kind[lay.free_points] == WEIGHTED))
    # Camera-only rows (segments, camera priors: camera_rows.py) count once each.
    extra = camera_rows.count(ev.extra)
    # Priors between points (distances: one row, axes: two) count once each row.
    extra += sum(p.rows for p in lay.point_priors)
    redundancy = 2 * len(lay.obs) + 3 * n_weighted + extra - lay.n_c - 3 * lay.n_free
    sigma0 = float(np.sqrt(ev.cost / redundancy)) if redundancy > 0 else None
    return Stats(sigma0, redundancy, ev.cost, ev.residuals, cov, ev)


def pose_covariance(stats, lay, i, state, frame):
    """6x6 covariance of photo i of the layout (X0, Y0, Z0 world units; omega, phi, kappa radians),
    NaN for the angles at phi = +-90 deg; None without sigma0 or covariance."""
    if stats.sigma0 is None or stats.covariance is None:
        return None
    q = stats.covariance.q_cc[6 * i : 6 * i + 6, 6 * i : 6 * i + 6]
    opk = rotation.opk_from_world_to_image(state.rotations[lay.photos[i]].T)
    g = np.eye(6)
    g[:3, :3] *= frame.scale
    gimbal = abs(np.cos(opk[1])) < 1e-9
    if not gimbal:
        g[3:, 3:] = np.linalg.inv(rotation.local_from_opk_jacobian(*opk))
    cov = stats.sigma0**2 * (g @ q @ g.T)
    if gimbal:
        cov[3:, :] = np.nan
        cov[:, 3:] = np.nan
    return cov


def lens_std(stats, lay, lens):
    """Standard errors of the free parameters of a lens, by slot, or None."""
    slots = lay.lens_slots[lens]
    if not slots or stats.sigma0 is None or stats.covariance is None:
        return None
    a = lay.lens_offset[lens]
    d = np.diag(stats.covariance.q_cc)[a : a + len(slots)]
    return dict(zip(slots, (stats.sigma0 * np.sqrt(d)).tolist()))


def point_covariance(stats, frame):
    """(n_free, 3, 3) covariance matrices of the free points in world units, or None.

    sigma0^2 times the points' cofactor blocks recovered from the reduced system (core/block/schur.py),
    scaled back from the adjustment's frame (a translation and a scale, so no rotation is needed)."""
    if stats.sigma0 is None or stats.covariance is None:
        return None
    q = stats.covariance.q_pp
    return (stats.sigma0 * frame.scale) ** 2 * 0.5 * (q + q.transpose(0, 2, 1))


def point_std(stats, frame):
    """(n_free, 3) standard errors of the free points in world units, or None."""
    cov = point_covariance(stats, frame)
    if cov is None:
        return None
    return np.sqrt(np.maximum(np.diagonal(cov, axis1=1, axis2=2), 0.0))


def snooping(stats, lay, block):
    """(T, critical value) for every observation of the layout; None without redundancy."""
    cov = stats.covariance
    if stats.sigma0 is None or cov is None:
        return None
    extent = float(np.max(np.abs(block.obs_xy[lay.obs]))) if len(lay.obs) else 0.0
    if stats.sigma0 <= ROUNDING * extent:
        return None  # residuals at the level of rounding: nothing to test but arithmetic noise
    ev = stats.evaluation
    c, b = ev.cam_jac, ev.point_jac
    aqa = np.empty((len(lay.obs), 2, 2))
    for i in range(len(lay.photos)):
        s, e = lay.starts[i], lay.starts[i + 1]
        idx = lay.cam_cols[i]
        aqa[s:e] = np.einsum("oak,kl,obl->oab", c[s:e], cov.q_cc[np.ix_(idx, idx)], c[s:e])
    cross = np.einsum("oak,okc,obc->oab", c, cov.q_cp_obs, b)
    q_pp = np.concatenate([cov.q_pp, np.zeros((1, 3, 3))])
    aqa += cross + cross.transpose(0, 2, 1) + np.einsum("oai,oij,obj->oab", b, q_pp[lay.obs_fp], b)
    w = block.obs_weight[lay.obs]
    qvv = np.eye(2)[None] / w[:, None, None] - aqa
    qvv = 0.5 * (qvv + qvv.transpose(0, 2, 1))
    vals, vecs = np.linalg.eigh(qvv)
    floor = UNCONTROLLED / w
    inv_vals = np.where(vals > floor[:, None], 1.0 / np.maximum(vals, floor[:, None]), 0.0)
    proj = np.einsum("oab,oa->ob", vecs, ev.residuals)
    t = np.sum(proj * proj * inv_vals, axis=1) / stats.sigma0**2
    return t, critical(len(lay.obs), stats.redundancy)


def camera_correlation(stats, lay, state, pixel_lenses):
    """The correlation matrix of every pose (X0, Y0, Z0, omega, phi, kappa per photo of the layout) and
    every free lens parameter, in the layout's column order, from the full inverse of the reduced
    camera system (schur.covariance's Q_cc: the camera block of N^-1, Triggs et al. 2000, eq. 23);
    NaN for the angles at phi = +-90 deg and for held columns. y0 of a lens in `pixel_lenses` is
    reported in pixels (v down), so its correlations change sign. None without covariance."""
    if stats.covariance is None:
        return None
    n = lay.n_c
    q = stats.covariance.q_cc[:n, :n]
    g = np.eye(n)
    undefined = []
    for i, p in enumerate(lay.photos):
        opk = rotation.opk_from_world_to_image(state.rotations[p].T)
        if abs(np.cos(opk[1])) < 1e-9:
            undefined += range(6 * i + 3, 6 * i + 6)
        else:
            g[6 * i + 3 : 6 * i + 6, 6 * i + 3 : 6 * i + 6] = np.linalg.inv(
                rotation.local_from_opk_jacobian(*opk)
            )
    for lens in pixel_lenses:
        slots = list(lay.lens_slots[lens])
        if 2 in slots:
            g[lay.lens_offset[lens] + slots.index(2)] *= -1.0
    cof = g @ q @ g.T
    cof[undefined, :] = np.nan
    cof[:, undefined] = np.nan
    d = np.diag(cof)
    with np.errstate(invalid="ignore", divide="ignore"):
        return cof / np.sqrt(np.outer(d, d))


def line_snooping(stats, lay, block, n_points):
    """[(block photo, segment name, T, critical value)] for every enabled segment of the layout's
    photos, at the Bonferroni level of n_points image points and the segments; [] when nothing can
    be tested."""
    cov = stats.covariance
    if stats.sigma0 is None or cov is None or not stats.evaluation.extra:
        return []
    extent = float(np.max(np.abs(block.obs_xy[lay.obs]))) if len(lay.obs) else 0.0
    if stats.sigma0 <= ROUNDING * extent:
        return []
    n_tests = n_points + sum(
        len(block.camera_rows[int(lay.photos[i])].segments) for i, _, _ in stats.evaluation.extra
    )
    out = []
    for i, v, jac in stats.evaluation.extra:
        p = int(lay.photos[i])
        line_set = camera_rows.lines_in_frame(
            block.camera_rows[p], lay.centroid, lay.scale, lay.centroid is not None
        )
        if line_set is None:
            continue
        idx = lay.cam_cols[i]
        aqa = jac @ cov.q_cc[np.ix_(idx, idx)] @ jac.T
        # camera_rows._rows: the direction segments' rows first (one each), then the 3D lines' (two).
        d = ~line_set.is_through
        starts = np.concatenate([np.arange(int(d.sum())), int(d.sum()) + 2 * np.arange(int((~d).sum()))])
        order = np.concatenate([np.flatnonzero(d), np.flatnonzero(~d)])
        for k, start in zip(order, starts):
            g = np.arange(start, start + (1 if d[k] else 2))
            q = np.eye(len(g)) - aqa[np.ix_(g, g)]
            w, vec = np.linalg.eigh(0.5 * (q + q.T))
            if w.max() <= UNCONTROLLED:
                continue  # nothing checks this segment
            proj = vec.T @ v[g]
            t = float(np.sum(np.where(w > UNCONTROLLED, proj * proj / np.maximum(w, UNCONTROLLED), 0.0)))
            t /= stats.sigma0**2
            dof = len(g)
            out.append((p, line_set.names[k], t, dof * f_critical(ALPHA / n_tests, dof, stats.redundancy)))
    return out
