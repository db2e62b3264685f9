# SPDX-License-Identifier: GPL-3.0-or-later
"""Vanishing points and the camera they give, in closed form (no initial values).

Glossary and conventions
------------------------
- pixel coordinates (README "Conventions"): u right, v down, origin at the top-left corner of the
  image, the centre of the top-left pixel at (0.5, 0.5). Every image point here is in pixels.
- segment: two endpoints ``[[u0, v0], [u1, v1]]`` of an image edge along one world direction.
- homogeneous point / line: 3-vectors in pixel coordinates; the line through a and b is a x b and the
  point on lines l and m is l x m (Hartley & Zisserman, "Multiple View Geometry", 2nd ed., sec. 2.2.1).
  A vanishing point with third coordinate 0 is at infinity: the segments are parallel in the photo.
- camera frame (as in core/geometry/interior.py): x right, y up, z backwards; the camera looks along -z. The
  pixel (u, v) lies on the ray ``(u - u0, -(v - v0), -f)`` for principal point (u0, v0) and focal
  length f in pixels.
- ``cam_to_world`` (3x3): columns are the camera's x, y, z axes in world coordinates (Blender's
  ``matrix_world`` rotation). ``station``: the camera centre in world coordinates.
- axis names: ``"x"``, ``"-x"``, ``"y"``, ... The axis assigned to a finite vanishing point is the world
  direction that points away from the camera, into the scene, towards that point (fSpy's convention:
  walking along +X you approach the X vanishing point). For a vanishing point at infinity both senses
  project alike; the segments' drawing order (first endpoint to second) then gives the sense.

The vanishing point of a direction d is K R d with K the calibration matrix (H&Z sec. 8.6.1). For two
perpendicular directions with vanishing points v1, v2 and square pixels, (v1 - p).(v2 - p) + f^2 = 0
(H&Z sec. 8.8, the image of the absolute conic; Caprile & Torre 1990, "Using vanishing points for
camera calibration", IJCV 4), so f^2 = -(v1 - p).(v2 - p). Three perpendicular directions put the
principal point at the orthocentre of the triangle of their vanishing points (H&Z sec. 8.8, Example
8.27; Caprile & Torre 1990). The rotation's columns are the back-projected directions K^-1 v,
normalised (H&Z sec. 8.6.1, Result 8.20).
"""

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ResectionError

AXIS_NAMES = ("x", "-x", "y", "-y", "z", "-z")
# A vanishing point whose normalised third coordinate is below this is at infinity numerically.
PARALLEL = 1e-12
# Directions more than this far from perpendicular (given a focal length) get a warning.
ORTHOGONALITY_WARNING_DEG = 2.0


def axis_vector(axis):
    """The world unit vector of an axis name ("x", "-x", ...)."""
    if axis not in AXIS_NAMES:
        raise ResectionError(f"unknown axis {axis!r}: use one of {', '.join(AXIS_NAMES)}")
    v = np.zeros(3)
    v["xyz".index(axis[-1])] = -1.0 if axis.startswith("-") else 1.0
    return v


@dataclass(frozen=True)
class VanishingPoint:
    """The least-squares vanishing point of two or more segments.

    ``homogeneous``: unit 3-vector in pixel coordinates. ``point``: (u, v) pixels, or None when the
    segments are exactly parallel. ``direction``: the unit image direction (du, dv) of the segments
    (their common direction if they are parallel), oriented by the drawing order. ``at_infinity``: the
    segments are parallel within their noise ``sigma_px`` (the vanishing point cannot be placed).
    ``residuals`` (px): for each segment, the distance of its endpoints from the line through its
    midpoint and the vanishing point (the issue's residual model). ``deletion_residuals`` (px, 3 or
    more segments, finite point): each segment's residual against the fit of the others;
    ``rms_without`` (px): the RMS residual of the others in that fit; ``worst``: the segment whose
    removal leaves the best fit (the smallest ``rms_without``), else the largest residual.
    """

    homogeneous: np.ndarray
    point: np.ndarray | None
    direction: np.ndarray
    at_infinity: bool
    residuals: np.ndarray
    worst: int
    sigma_px: float
    label: str = "the segments"
    deletion_residuals: np.ndarray | None = None
    rms_without: np.ndarray | None = None

    def camera_direction(self, focal_px, principal_point_px):
        """The unit camera-frame direction of this vanishing point (in front of the camera if finite)."""
        if self.at_infinity:
            du, dv = self.direction
            return np.array([du, -dv, 0.0]) / math.hypot(du, dv)
        u, v = self.point
        d = np.array([u - principal_point_px[0], -(v - principal_point_px[1]), -focal_px])
        return d / np.linalg.norm(d)


def _as_segments(segments, label):
    s = np.asarray(segments, dtype=float)
    if s.ndim != 3 or s.shape[1:] != (2, 2):
        raise ResectionError(f"{label}: expected segments of two endpoints (u, v) each, got shape {s.shape}")
    if len(s) < 2:
        raise ResectionError(f"{label}: a vanishing point needs at least 2 segments, got {len(s)}")
    if not np.all(np.isfinite(s)):
        bad = sorted({int(i) for i in np.nonzero(~np.isfinite(s))[0]})
        raise ResectionError(
            f"{label}: segment(s) {', '.join(str(i + 1) for i in bad)} have non-finite endpoints"
        )
    return s


def fit_vanishing_point(segments, weights=None, sigma_px=1.0, label="the segments", leave_one_out=True):
    """The vanishing point of segments (n, 2, 2) in pixels, by least squares, with the worst segment.

    The lines through the segments are normalised (Hartley's normalisation of the endpoints, H&Z sec.
    4.4.4, then each line scaled to a unit normal so that l.x is a point's distance from it); the
    vanishing point is the right singular vector of the smallest singular value of the stacked,
    weighted lines (H&Z sec. A5.3), which also represents a point at infinity; reweighting then makes it
    the least-squares fit of the endpoint residuals described in :class:`VanishingPoint` (so a long
    segment counts more than a short one, as its direction is better known). ``at_infinity`` is decided
    by a chi-square test (95 %) of the hypothesis "all segments parallel" with endpoint noise
    ``sigma_px`` (0: only exactly parallel segments count as parallel).
    ``leave_one_out`` False skips the deletion residuals (a refit per segment): ``worst`` is then the
    largest residual.

    >>> vp = fit_vanishing_point([[[0, 0], [1, 1]], [[0, 2], [1, 2.5]], [[0, 4], [2, 4]]], sigma_px=0)
    >>> bool(vp.at_infinity), vp.point.round(9).tolist(), bool(vp.residuals.max() < 1e-9)
    (False, [4.0, 4.0], True)
    """
    s = _as_segments(segments, label)
    n = len(s)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if len(w) != n or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ResectionError(f"{label}: give one positive finite weight per segment ({n})")
    if not math.isfinite(sigma_px) or sigma_px < 0:
        raise ResectionError(f"{label}: the segments' standard deviation must be >= 0 px, got {sigma_px}")
    centre = s.reshape(-1, 2).mean(axis=0)
    scale = np.mean(np.linalg.norm(s.reshape(-1, 2) - centre, axis=1)) / math.sqrt(2.0)
    half = 0.5 * (s[:, 1] - s[:, 0])
    lengths = 2.0 * np.linalg.norm(half, axis=1)
    short = np.nonzero(lengths <= 1e-9 * max(scale, 1e-300))[0]
    if len(short) or scale == 0.0:
        idx = short if len(short) else np.arange(n)
        raise ResectionError(
            f"{label}: segment(s) {', '.join(str(i + 1) for i in idx)} have no length: drag the two "
            "endpoints apart along the edge"
        )
    q = (s - centre) / scale
    a = np.concatenate([q[:, 0], np.ones((n, 1))], axis=1)
    b = np.concatenate([q[:, 1], np.ones((n, 1))], axis=1)
    lines = np.cross(a, b)
    lines /= np.linalg.norm(lines[:, :2], axis=1)[:, None]
    _, sv, vt = np.linalg.svd(np.sqrt(w)[:, None] * lines)
    if n >= 2 and sv[1] <= 1e-10 * sv[0]:
        raise ResectionError(
            f"{label}: the segments all lie on one image line, so their vanishing point can be anywhere "
            "on it: draw edges that are not in line with each other"
        )
    mid_n = 0.5 * (q[:, 0] + q[:, 1])
    half_n = 0.5 * np.linalg.norm(q[:, 1] - q[:, 0], axis=1)
    vn = _refine(vt[-1], lines, mid_n, half_n, w)
    # Back to pixels: x_pixel = T^-1 x_normalised with T the normalising similarity.
    h = np.array([scale * vn[0] + centre[0] * vn[2], scale * vn[1] + centre[1] * vn[2], vn[2]])
    h /= np.linalg.norm(h)

    # The parallel hypothesis: the common direction d maximising sum w (half . d)^2; each segment's
    # residual is then |half x d| (the endpoints' distance from the line through the midpoint along d).
    m = (w[:, None, None] * half[:, :, None] * half[:, None, :]).sum(axis=0)
    direction = np.linalg.eigh(m)[1][:, -1]
    if np.sum(w * (half @ direction)) < 0:
        direction = -direction
    res_inf = np.abs(half[:, 0] * direction[1] - half[:, 1] * direction[0])
    exactly_parallel = abs(vn[2]) <= PARALLEL * np.linalg.norm(vn[:2])
    if exactly_parallel:
        at_infinity = True
    elif sigma_px > 0:
        # Under the parallel hypothesis r_i = (e_a - e_b) / 2 of the endpoints' perpendicular errors:
        # variance sigma^2 / 2 each, n - 1 degrees of freedom (the direction is fitted).
        chi2 = float(np.sum(w * res_inf**2) / (0.5 * sigma_px**2))
        at_infinity = chi2 <= _chi2_quantile_95(n - 1)
    else:
        at_infinity = False
    if at_infinity:
        residuals, point = res_inf, None if exactly_parallel else h[:2] / h[2]
    else:
        point = h[:2] / h[2]
        mid = 0.5 * (s[:, 0] + s[:, 1])
        to_vp = point - mid
        norm = np.linalg.norm(to_vp, axis=1)
        # A vanishing point on a segment's midpoint cannot happen for a least-squares fit of >= 2
        # non-collinear segments except by coincidence; fall back to the segment's own direction.
        norm = np.where(norm > 0, norm, 1.0)
        unit = to_vp / norm[:, None]
        residuals = np.abs(half[:, 0] * unit[:, 1] - half[:, 1] * unit[:, 0])
    # Deletion residuals: each segment against the fit of all the others, so that one bad segment
    # does not hide by pulling the fit towards itself (least squares smears a blunder over all).
    # The worst segment is the one whose removal leaves the best fit of the others (the smallest RMS
    # residual of the rest): unlike the largest residual, this does not favour long segments.
    deletion = rms_without = None
    if n >= 3 and not at_infinity and leave_one_out:
        deletion, rms_without = np.empty(n), np.empty(n)
        for i in range(n):
            keep = np.arange(n) != i
            sub = lines[keep]
            v0 = np.linalg.svd(np.sqrt(w[keep])[:, None] * sub)[2][-1]
            vi = _refine(v0, sub, mid_n[keep], half_n[keep], w[keep])
            deletion[i] = scale * _residuals_n(vi, mid_n[i : i + 1], half_n[i : i + 1], lines[i : i + 1])[0]
            rest = scale * _residuals_n(vi, mid_n[keep], half_n[keep], sub)
            rms_without[i] = math.sqrt(float(np.sum(w[keep] * rest**2) / np.sum(w[keep])))
    return VanishingPoint(
        homogeneous=h,
        point=point,
        direction=direction,
        at_infinity=bool(at_infinity),
        residuals=residuals,
        worst=int(np.argmax(residuals) if rms_without is None else np.argmin(rms_without)),
        deletion_residuals=deletion,
        rms_without=rms_without,
        sigma_px=float(sigma_px),
        label=label,
    )


def _refine(vn, lines, mid_n, half_n, w):
    """Reweighted fits from the algebraic one, converging to the least squares of the residuals.

    The endpoint residual of segment i is exactly r_i = (L_i / 2) (l_i . v) / |m_i v3 - v12| (l_i through
    the midpoint m_i, with a unit normal), so weights (L_i / 2)^2 / |m_i v3 - v12|^2 from the previous
    solution give a fixed-point iteration for min sum w_i r_i^2 (no initial value: it starts from the
    algebraic fit).
    """
    for _ in range(50):
        denom = np.maximum(np.linalg.norm(mid_n * vn[2] - vn[:2], axis=1), 1e-12)
        c = w * (half_n / denom) ** 2
        new = np.linalg.svd(np.sqrt(c)[:, None] * lines)[2][-1]
        new = new if new @ vn >= 0 else -new
        done = np.linalg.norm(new - vn) <= 1e-15
        vn = new
        if done:
            break
    return vn


def _residuals_n(vn, mid_n, half_n, lines):
    """Endpoint residuals (normalised units) of segments against the homogeneous point vn."""
    denom = np.linalg.norm(mid_n * vn[2] - vn[:2], axis=1)
    return np.abs(half_n * (lines @ vn)) / np.where(denom > 0, denom, 1.0)


def _chi2_quantile_95(k):
    """The 95 % quantile of chi-square with k degrees of freedom (Wilson & Hilferty 1931); 3.84 for k=1."""
    if k <= 0:
        return 0.0
    if k == 1:
        return 3.841458820694124
    z = 1.6448536269514722
    c = 2.0 / (9.0 * k)
    return k * (1.0 - c + z * math.sqrt(c)) ** 3


@dataclass(frozen=True)
class Calibration:
    """A camera from vanishing points: focal length and principal point (pixels) and ``cam_to_world``."""

    focal_px: float
    principal_point_px: np.ndarray
    cam_to_world: np.ndarray
    warnings: tuple[str, ...] = field(default=())


def finite_point(vp, what, advice=None):
    """The vanishing point's (u, v), or one clear error when it is at infinity (``what`` is then lost)."""
    if vp.at_infinity:
        advice = advice or (
            "give the focal length (for example from EXIF) as a prior, or draw edges that converge"
        )
        raise ResectionError(
            f"{vp.label} are parallel in the photo (their vanishing point is at infinity), so {what} cannot "
            f"be found from them: {advice}"
        )
    return vp.point


def focal_from_two(vp1, vp2, principal_point_px):
    """f from the vanishing points of two perpendicular directions: f^2 = -(v1 - p).(v2 - p).

    H&Z sec. 8.8 (the image of the absolute conic with zero skew and square pixels); Caprile & Torre
    1990. Raises when a point is at infinity (f undetermined) or f^2 <= 0 (not perpendicular as given).
    """
    p = np.asarray(principal_point_px, dtype=float)
    v1 = finite_point(vp1, "the focal length")
    v2 = finite_point(vp2, "the focal length")
    f2 = -float(np.dot(v1 - p, v2 - p))
    if not f2 > 0.0:
        raise ResectionError(
            f"{vp1.label} and {vp2.label} cannot be along perpendicular directions with the principal "
            f"point at ({p[0]:.1f}, {p[1]:.1f}) px (f^2 = {f2:.4g} px^2 <= 0): check the axis assigned "
            "to each set of lines, and that the principal point is right"
        )
    return math.sqrt(f2)


def nearest_rotation(m):
    """The rotation nearest to m in the Frobenius norm (SVD; H&Z sec. A4.1, Wahba's problem)."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, d]) @ vt


def rotation_from_directions(camera_dirs, axes):
    """cam_to_world from camera-frame unit directions of world axes: R = nearest rotation to sum a d^T.

    Two directions get their cross product as a third (with the world axes' cross product), then the
    nearest rotation (the orthogonal Procrustes solution) absorbs any small departure from 90 deg.
    """
    cam = [np.asarray(d, dtype=float) for d in camera_dirs]
    # An axis is a name ("x", "-y") or a world unit vector (a direction between two points).
    world = [axis_vector(a) if isinstance(a, str) else np.asarray(a, dtype=float) for a in axes]
    if any(np.linalg.norm(np.cross(a, b)) < 1e-9 for a, b in itertools.combinations(world, 2)):
        shown = ", ".join(a if isinstance(a, str) else "a direction" for a in axes)
        raise ResectionError(f"each vanishing point needs its own axis, got {shown}")
    if len(cam) == 2:
        c3 = np.cross(cam[0], cam[1])
        if np.linalg.norm(c3) < 1e-9:
            raise ResectionError("the two vanishing directions are parallel: they cannot be two axes")
        cam.append(c3 / np.linalg.norm(c3))
        world.append(np.cross(world[0], world[1]))
    # cam_to_world maps each camera direction onto its world axis: R c_i = a_i.
    m = sum(np.outer(a, c) for a, c in zip(world, cam))
    return nearest_rotation(m)


def _angle_warning(d1, d2, vp1, vp2):
    angle = math.degrees(math.acos(max(-1.0, min(1.0, float(d1 @ d2)))))
    if abs(angle - 90.0) > ORTHOGONALITY_WARNING_DEG:
        return (
            f"with this focal length, {vp1.label} and {vp2.label} are {angle:.1f} deg apart, not 90: "
            "check the axes assigned to the lines, the focal length or the principal point",
        )
    return ()


def calibrate_two(vp1, axis1, vp2, axis2, principal_point_px, focal_px=None, image_size=None):
    """Focal length (unless given) and rotation from two vanishing points of perpendicular axes.

    With ``focal_px`` None it comes from :func:`focal_from_two`; a given focal length allows one
    vanishing point at infinity (for example vertical edges of a level camera).

    >>> import numpy as np
    >>> f, p = 1000.0, np.array([960.0, 540.0])
    >>> s1 = [[[0, 540], [100, 545]], [[0, 700], [100, 690]]]
    >>> vp1 = fit_vanishing_point(s1, sigma_px=0, label="X lines")
    >>> v2 = p - (f * f / np.dot(vp1.point - p, vp1.point - p)) * (vp1.point - p)
    >>> q = p + 300
    >>> s2 = [[v2 + 0.9 * (p - v2), v2 + 0.8 * (p - v2)], [v2 + 0.9 * (q - v2), v2 + 0.8 * (q - v2)]]
    >>> cal = calibrate_two(vp1, "x", fit_vanishing_point(s2, sigma_px=0, label="Y lines"), "y", p)
    >>> round(cal.focal_px, 6)
    1000.0
    """
    p = np.asarray(principal_point_px, dtype=float)
    warnings = []
    f = focal_from_two(vp1, vp2, p) if focal_px is None else _check_focal(focal_px)
    d1 = vp1.camera_direction(f, p)
    d2 = vp2.camera_direction(f, p)
    if focal_px is not None:
        warnings.extend(_angle_warning(d1, d2, vp1, vp2))
    warnings.extend(_principal_point_warning(p, image_size))
    return Calibration(f, p, rotation_from_directions([d1, d2], [axis1, axis2]), tuple(warnings))


def _check_focal(focal_px):
    f = float(focal_px)
    if not math.isfinite(f) or f <= 0:
        raise ResectionError(f"the focal length must be a positive number of pixels, got {focal_px}")
    return f


def orthocentre(a, b, c):
    """The orthocentre of triangle a, b, c: (h - a).(b - c) = 0 and (h - b).(a - c) = 0."""
    a, b, c = (np.asarray(x, dtype=float) for x in (a, b, c))
    m = np.array([b - c, a - c])
    rhs = np.array([a @ (b - c), b @ (a - c)])
    scale = max(np.linalg.norm(b - c), np.linalg.norm(a - c)) ** 2
    det = float(np.linalg.det(m))
    if abs(det) <= 1e-12 * scale:
        raise ResectionError(
            "the three vanishing points lie on one line, so they cannot give the principal point: "
            "one of the three directions is not perpendicular to the other two, or its lines are wrong"
        )
    return np.linalg.solve(m, rhs)


def calibrate_three(vps, axes, image_size=None):
    """Principal point (the orthocentre), focal length and rotation from three perpendicular axes.

    H&Z sec. 8.8 Example 8.27 and Caprile & Torre 1990: the principal point is the orthocentre of the
    vanishing points' triangle; f^2 = -(v1 - p).(v2 - p) (equal for every pair at the orthocentre).
    The rotation is the nearest one to all three back-projected directions.
    """
    if len(vps) != 3 or len(axes) != 3:
        raise ResectionError("three vanishing points and three axes are needed")
    pts = [finite_point(vp, "the principal point") for vp in vps]
    p = orthocentre(*pts)
    f = focal_from_two(vps[0], vps[1], p)
    for i, j in ((0, 2), (1, 2)):
        if not -float(np.dot(pts[i] - p, pts[j] - p)) > 0:
            raise ResectionError(
                f"{vps[i].label} and {vps[j].label} cannot be along perpendicular directions: the "
                "triangle of the three vanishing points must have only acute angles; check the axes"
            )
    dirs = [vp.camera_direction(f, p) for vp in vps]
    r = rotation_from_directions(dirs, axes)
    return Calibration(f, p, r, tuple(_principal_point_warning(p, image_size)))


def _principal_point_warning(p, image_size):
    if image_size is None:
        return ()
    w, h = image_size
    if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
        return (
            f"the principal point ({p[0]:.1f}, {p[1]:.1f}) px lies outside the {w} x {h} image: the "
            "vanishing lines are probably inaccurate or assigned to the wrong axes; keep the principal "
            "point at the image centre instead",
        )
    return ()


def calibrate_one(vp, axis, focal_px, principal_point_px, up_axis="z", horizon_direction=(1.0, 0.0)):
    """Rotation from one vanishing point of a horizontal axis, a known focal length and the horizon.

    The horizon is the vanishing line of horizontal planes (H&Z sec. 8.6.2): it passes through the
    horizontal vanishing point with the image direction ``horizon_direction`` (du, dv); (1, 0), the
    default, is zero roll. World up in the camera frame is the normal of the plane back-projected from
    the horizon, h x d (h the horizon's camera direction, d the vanishing direction), taken with h
    pointing right so that the camera is not upside down.
    """
    f = _check_focal(focal_px)
    p = np.asarray(principal_point_px, dtype=float)
    if up_axis not in AXIS_NAMES:
        axis_vector(up_axis)
    if axis.lstrip("-") == up_axis.lstrip("-"):
        raise ResectionError(
            f"{vp.label} are along the up axis ({up_axis}): one vertical vanishing point and the horizon "
            "leave the heading undetermined; draw lines along a horizontal axis"
        )
    hd = np.asarray(horizon_direction, dtype=float)
    if hd.shape != (2,) or not np.all(np.isfinite(hd)) or np.linalg.norm(hd) == 0:
        raise ResectionError("the horizon direction must be a non-zero image direction (du, dv)")
    if hd[0] < 0 or (hd[0] == 0 and hd[1] > 0):
        hd = -hd
    h_cam = np.array([hd[0], -hd[1], 0.0]) / np.linalg.norm(hd)
    d = vp.camera_direction(f, p)
    up = np.cross(h_cam, d)
    if np.linalg.norm(up) < 1e-9:
        raise ResectionError(
            f"{vp.label} run along the horizon line itself, so the horizon cannot fix the camera's tilt"
        )
    up /= np.linalg.norm(up)
    r = rotation_from_directions([d, up], [axis, up_axis])
    return Calibration(f, p, r, ())


def camera_ray(point_px, focal_px, principal_point_px):
    """The camera-frame ray (u - u0, -(v - v0), -f) of a pixel, scaled to unit depth (z = -1)."""
    u, v = np.asarray(point_px, dtype=float)
    return np.array([(u - principal_point_px[0]) / focal_px, -(v - principal_point_px[1]) / focal_px, -1.0])
