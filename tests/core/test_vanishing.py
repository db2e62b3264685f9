# SPDX-License-Identifier: GPL-3.0-or-later
"""Vanishing points, the camera they give, the position from an origin and a reference, and fSpy.

Synthetic scenes: a random camera (focal length, principal point, rotation, landscape or portrait)
sees segments along the world axes; their exact projections must give back f, R and the principal
point to about 1e-9. fSpy's own construction is re-implemented at the bottom of this file, from the
facts of its published solver, as the oracle for fSpy projects.
"""

import copy
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core import ResectionError
from core.closed_forms.fspy_camera import (
    camera_from_fspy,
    depth_from_axis_reference,
    depth_from_camera_height,
    depth_from_plane_points,
    station_from_origin,
)
from core.closed_forms.vanishing import (
    calibrate_one,
    calibrate_three,
    calibrate_two,
    fit_vanishing_point,
    focal_from_two,
    orthocentre,
)
from core.formats.fspy_file import load_fspy, read_fspy

DEFAULTS = Path(__file__).resolve().parents[1] / "data" / "fspy" / "defaults.fspy"
E = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


# --- synthetic cameras ---------------------------------------------------------------------------


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# A level camera looking along world +Y: camera x = world X, camera y = world Z, camera z = -world Y.
LEVEL = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])


class Cam:
    def __init__(self, size, f, pp, yaw, pitch, roll, station=(0.3, -12.0, 1.6)):
        self.size, self.f, self.pp = size, f, np.asarray(pp, float)
        # Yaw about world Z, pitch about world X (positive looks up), roll about the view axis.
        self.R = rot_z(yaw) @ rot_x(pitch) @ LEVEL @ rot_z(roll)
        self.C = np.asarray(station, float)

    def project(self, X):
        q = (np.atleast_2d(X) - self.C) @ self.R
        assert np.all(q[:, 2] < 0), "behind the camera"
        return np.stack(
            [self.pp[0] + self.f * q[:, 0] / -q[:, 2], self.pp[1] - self.f * q[:, 1] / -q[:, 2]], 1
        )

    def label(self, axis):
        """fSpy's convention: the axis sense that points into the scene (camera z < 0)."""
        return axis if (self.R.T @ E[axis])[2] < 0 else "-" + axis

    def point_in_front(self, rng, depth=(4.0, 20.0)):
        w, h = self.size
        u, v = rng.uniform(0.1 * w, 0.9 * w), rng.uniform(0.1 * h, 0.9 * h)
        ray = np.array([(u - self.pp[0]) / self.f, -(v - self.pp[1]) / self.f, -1.0])
        return self.C + self.R @ (rng.uniform(*depth) * ray)

    def segments(self, rng, axis, n):
        out = []
        while len(out) < n:
            p = self.point_in_front(rng)
            q = p + rng.uniform(1.0, 4.0) * rng.choice([-1, 1]) * E[axis]
            if ((q - self.C) @ self.R)[2] > -0.5:
                continue
            out.append(self.project(np.stack([p, q])))
        return np.array(out)

    def vp(self, axis):
        d = self.R.T @ E[axis]
        d = d if d[2] < 0 else -d
        return np.array([self.pp[0] + self.f * d[0] / -d[2], self.pp[1] - self.f * d[1] / -d[2]])


def random_cam(rng, portrait=None, pitch=None, yaw=None, roll=None):
    portrait = rng.random() < 0.3 if portrait is None else portrait
    w, h = (int(rng.integers(600, 5000)), int(rng.integers(400, 4000)))
    w, h = (min(w, h), max(w, h)) if portrait else (max(w, h), min(w, h))
    f = rng.uniform(0.4, 3.0) * max(w, h)
    pp = np.array([w, h]) * (0.5 + rng.uniform(-0.08, 0.08, 2))
    yaw = math.radians(rng.uniform(10, 80) * rng.choice([-1, 1]) if yaw is None else yaw)
    pitch = math.radians(rng.uniform(-70, 70) if pitch is None else pitch)
    roll = math.radians(rng.uniform(-30, 30) if roll is None else roll)
    return Cam((w, h), f, pp, yaw, pitch, roll)


def rot_err(a, b):
    return float(np.linalg.norm(a - b))


def test_the_synthetic_camera_projects_its_axes_to_their_vanishing_points():
    cam = random_cam(np.random.default_rng(0))
    seg = cam.segments(np.random.default_rng(1), "x", 1)[0]
    # The vanishing point lies on the segment's line.
    d1, d2 = seg[1] - seg[0], cam.vp("x") - seg[0]
    assert abs(d1[0] * d2[1] - d1[1] * d2[0]) / (np.linalg.norm(d1) * np.linalg.norm(d2)) < 1e-12


# --- noise-free recovery -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(60))
def test_two_vanishing_points_and_the_principal_point_give_f_and_the_rotation(seed):
    rng = np.random.default_rng(seed)
    cam = random_cam(rng)
    vx = fit_vanishing_point(cam.segments(rng, "x", 2 + seed % 4), sigma_px=0, label="X lines")
    vy = fit_vanishing_point(cam.segments(rng, "y", 2 + seed % 3), sigma_px=0, label="Y lines")
    assert not vx.at_infinity and not vy.at_infinity
    assert np.allclose(vx.point, cam.vp("x"), rtol=1e-9, atol=1e-7 * cam.f)
    assert vx.residuals.max() < 1e-7 and vy.residuals.max() < 1e-7
    cal = calibrate_two(vx, cam.label("x"), vy, cam.label("y"), cam.pp, image_size=cam.size)
    assert abs(cal.focal_px - cam.f) / cam.f < 1e-9
    assert rot_err(cal.cam_to_world, cam.R) < 1e-9
    assert abs(np.linalg.det(cal.cam_to_world) - 1) < 1e-12
    assert cal.warnings == ()


@pytest.mark.parametrize("seed", range(40))
def test_three_vanishing_points_give_the_principal_point_too(seed):
    rng = np.random.default_rng(100 + seed)
    pitch = rng.uniform(15, 60) * rng.choice([-1, 1])  # the Z vanishing point finite
    cam = random_cam(rng, pitch=pitch)
    vps = [fit_vanishing_point(cam.segments(rng, a, 3), sigma_px=0, label=f"{a} lines") for a in "xyz"]
    cal = calibrate_three(vps, [cam.label(a) for a in "xyz"], image_size=cam.size)
    assert np.linalg.norm(cal.principal_point_px - cam.pp) / cam.f < 1e-9
    assert abs(cal.focal_px - cam.f) / cam.f < 1e-9
    assert rot_err(cal.cam_to_world, cam.R) < 1e-9


@pytest.mark.parametrize("seed", range(30))
def test_one_vanishing_point_a_known_focal_length_and_a_level_horizon_give_the_rotation(seed):
    rng = np.random.default_rng(200 + seed)
    cam = random_cam(rng, roll=0.0)
    axis = "xy"[seed % 2]
    vp = fit_vanishing_point(cam.segments(rng, axis, 2), sigma_px=0, label=f"{axis} lines")
    cal = calibrate_one(vp, cam.label(axis), cam.f, cam.pp, up_axis="z")
    assert rot_err(cal.cam_to_world, cam.R) < 1e-9


def test_one_vanishing_point_with_a_tilted_horizon():
    rng = np.random.default_rng(5)
    cam = random_cam(rng, roll=12.0, portrait=True)
    vx = fit_vanishing_point(cam.segments(rng, "x", 3), sigma_px=0)
    # The horizon passes through both horizontal vanishing points.
    hd = cam.vp("y") - cam.vp("x")
    cal = calibrate_one(vx, cam.label("x"), cam.f, cam.pp, up_axis="z", horizon_direction=hd)
    assert rot_err(cal.cam_to_world, cam.R) < 1e-9


@pytest.mark.parametrize(
    ("kind", "portrait", "pitch", "yaw"),
    [
        ("portrait", True, 20.0, 35.0),
        ("looking up steeply", False, 75.0, 30.0),
        ("looking down steeply", True, -80.0, -50.0),
        ("nearly facing a wall (X vanishing point far away)", False, 5.0, 2.0),
        ("facing a wall within 0.2 deg (X vanishing point 290 f away)", False, 5.0, 0.2),
        ("nearly level (Z vanishing point far away)", False, 0.5, 40.0),
    ],
)
def test_hard_views(kind, portrait, pitch, yaw):
    rng = np.random.default_rng(7)
    cam = random_cam(rng, portrait=portrait, pitch=pitch, yaw=yaw)
    vx = fit_vanishing_point(cam.segments(rng, "x", 3), sigma_px=0)
    vy = fit_vanishing_point(cam.segments(rng, "y", 3), sigma_px=0)
    cal = calibrate_two(vx, cam.label("x"), vy, cam.label("y"), cam.pp)
    assert abs(cal.focal_px - cam.f) / cam.f < 1e-9, kind
    assert rot_err(cal.cam_to_world, cam.R) < 1e-9, kind


def test_a_given_focal_length_accepts_a_vanishing_point_at_infinity():
    rng = np.random.default_rng(3)
    cam = random_cam(rng, pitch=0.0, roll=0.0)  # level: vertical edges are parallel in the photo
    vz = fit_vanishing_point(cam.segments(rng, "z", 3), sigma_px=0)
    assert vz.at_infinity
    vx = fit_vanishing_point(cam.segments(rng, "x", 3), sigma_px=0)
    # The drawing order decides the sense at infinity: draw the vertical segments upwards (v falling).
    segs = cam.segments(rng, "z", 3)
    segs = np.array([s if s[1, 1] < s[0, 1] else s[::-1] for s in segs])
    vz = fit_vanishing_point(segs, sigma_px=0, label="Z lines")
    assert vz.at_infinity and vz.direction[1] < 0
    cal = calibrate_two(vx, cam.label("x"), vz, "z", cam.pp, focal_px=cam.f)
    assert rot_err(cal.cam_to_world, cam.R) < 1e-9


# --- diagnostics ---------------------------------------------------------------------------------


def test_parallel_segments_report_a_direction_and_the_focal_length_asks_for_a_prior():
    segs = [[[100, 100], [400, 200]], [[100, 300], [400, 400]], [[50, 600], [650, 800]]]
    vp = fit_vanishing_point(segs, sigma_px=0, label="the X lines")
    assert vp.at_infinity and vp.point is None
    assert np.allclose(vp.direction, np.array([3, 1]) / math.sqrt(10), atol=1e-12)
    other = fit_vanishing_point(
        [[[0, 0], [10, 100]], [[500, 0], [490, 100]]], sigma_px=0, label="the Y lines"
    )
    with pytest.raises(ResectionError) as info:
        focal_from_two(vp, other, [500, 400])
    msg = str(info.value)
    assert "the X lines are parallel" in msg and "infinity" in msg and "prior" in msg


def test_nearly_parallel_noisy_segments_count_as_parallel_within_their_noise():
    rng = np.random.default_rng(9)
    base = np.array([[[100, 100], [600, 100]], [[100, 400], [600, 400]], [[100, 700], [600, 700]]], float)
    hits = sum(
        fit_vanishing_point(base + rng.normal(0, 1.0, base.shape), sigma_px=1.0).at_infinity
        for _ in range(200)
    )
    assert 180 <= hits <= 200  # a 95 % test
    # Clearly converging segments are not parallel at the same noise.
    conv = np.array([[[100, 100], [600, 150]], [[100, 400], [600, 400]], [[100, 700], [600, 650]]], float)
    assert not any(
        fit_vanishing_point(conv + rng.normal(0, 1.0, conv.shape), sigma_px=1.0).at_infinity
        for _ in range(50)
    )


def test_directions_that_cannot_be_perpendicular_are_named():
    # Both vanishing points on the same side of the principal point: f^2 < 0.
    v1 = fit_vanishing_point([[[0, 0], [100, 10]], [[0, 100], [100, 90]]], sigma_px=0, label="the X lines")
    v2 = fit_vanishing_point([[[0, 0], [100, 20]], [[0, 200], [100, 180]]], sigma_px=0, label="the Y lines")
    with pytest.raises(ResectionError) as info:
        calibrate_two(v1, "x", v2, "y", [400, 300])
    msg = str(info.value)
    assert "the X lines and the Y lines cannot be along perpendicular directions" in msg and "f^2" in msg


def test_a_principal_point_outside_the_image_is_warned_about():
    rng = np.random.default_rng(11)
    cam = random_cam(rng, pitch=30.0)
    cam.pp = np.array([cam.size[0] * 1.4, cam.size[1] * 0.5])  # a shift no real lens has
    vps = [fit_vanishing_point(cam.segments(rng, a, 2), sigma_px=0) for a in "xyz"]
    cal = calibrate_three(vps, [cam.label(a) for a in "xyz"], image_size=cam.size)
    assert np.allclose(cal.principal_point_px, cam.pp)
    assert len(cal.warnings) == 1 and "lies outside the" in cal.warnings[0]


def test_a_focal_length_that_does_not_fit_two_vanishing_points_is_warned_about():
    rng = np.random.default_rng(12)
    cam = random_cam(rng)
    vx, vy = (fit_vanishing_point(cam.segments(rng, a, 2), sigma_px=0) for a in "xy")
    assert calibrate_two(vx, cam.label("x"), vy, cam.label("y"), cam.pp, focal_px=cam.f).warnings == ()
    cal = calibrate_two(vx, cam.label("x"), vy, cam.label("y"), cam.pp, focal_px=cam.f * 1.5)
    assert "not 90" in cal.warnings[0]
    assert abs(np.linalg.det(cal.cam_to_world) - 1) < 1e-12


def test_collinear_vanishing_points_have_no_orthocentre():
    with pytest.raises(ResectionError, match="lie on one line"):
        orthocentre([0, 0], [1, 1], [5, 5])


def test_a_vertical_vanishing_point_and_the_horizon_leave_the_heading_open():
    rng = np.random.default_rng(4)
    cam = random_cam(rng, pitch=30.0)
    vz = fit_vanishing_point(cam.segments(rng, "z", 2), sigma_px=0, label="the Z lines")
    with pytest.raises(ResectionError, match="heading undetermined"):
        calibrate_one(vz, cam.label("z"), cam.f, cam.pp, up_axis="z")


@pytest.mark.parametrize(
    ("segments", "words"),
    [
        ([[[0, 0], [1, 1]]], "at least 2 segments"),
        ([[[0, 0], [1, 1]], [[5, 5], [5, 5]]], "segment(s) 2 have no length"),
        ([[[0, 0], [1, 1]], [[5, 5], [7, float("nan")]]], "non-finite"),
        ([[[0, 0], [1, 1]], [[2, 2], [3, 3]], [[-4, -4], [-1, -1]]], "all lie on one image line"),
        ([[0, 0], [1, 1]], "expected segments"),
    ],
)
def test_bad_segments_are_refused_with_a_reason(segments, words):
    with pytest.raises(ResectionError) as info:
        fit_vanishing_point(segments, label="the X lines")
    assert words in str(info.value) and "the X lines" in str(info.value)


def test_the_worst_segment_is_flagged_with_its_residual():
    rng = np.random.default_rng(21)
    cam = random_cam(rng)
    segs = cam.segments(rng, "x", 6)
    rng2 = np.random.default_rng(22)
    segs = segs + rng2.normal(0, 0.3, segs.shape)
    bad = segs[3].copy()
    along = (bad[1] - bad[0]) / np.linalg.norm(bad[1] - bad[0])
    bad[1] += 25.0 * np.array([-along[1], along[0]])  # one endpoint 25 px off the edge
    segs[3] = bad
    vp = fit_vanishing_point(segs, sigma_px=0.3)
    assert vp.worst == 3
    # Least squares smears the blunder over every residual; the deletion residuals less so.
    others = np.delete(vp.deletion_residuals, 3)
    print("\nresiduals", vp.residuals.round(2), "deletion residuals", vp.deletion_residuals.round(2))
    assert vp.deletion_residuals[3] > 10.0 and vp.deletion_residuals[3] > others.max()
    assert vp.rms_without[3] < 0.5 < np.delete(vp.rms_without, 3).min()
    assert vp.residuals[3] == vp.residuals.max()
    clean = fit_vanishing_point(np.delete(segs, 3, axis=0), sigma_px=0.3)
    print("without it", clean.deletion_residuals.round(2))
    assert clean.deletion_residuals.max() < 2.0


# --- noise: more segments, better estimates -------------------------------------------------------


def test_more_segments_per_vanishing_point_give_better_estimates():
    """1 px endpoint noise, 150 cameras, the same cameras for each count: median errors fall with n."""
    rows = []
    for n in (2, 4, 8, 16):
        f_err, r_err = [], []
        for seed in range(150):
            rng = np.random.default_rng(1000 + seed)
            cam = random_cam(rng, pitch=rng.uniform(-40, 40))
            noise = np.random.default_rng(5000 + seed)
            vps = []
            for a in "xy":
                s = cam.segments(rng, a, n)
                vps.append(fit_vanishing_point(s + noise.normal(0, 1.0, s.shape), sigma_px=0))
            try:
                cal = calibrate_two(vps[0], cam.label("x"), vps[1], cam.label("y"), cam.pp)
            except ResectionError:
                f_err.append(np.inf)
                r_err.append(np.inf)
                continue
            f_err.append(abs(cal.focal_px - cam.f) / cam.f)
            cos = (np.trace(cal.cam_to_world.T @ cam.R) - 1) / 2
            r_err.append(math.degrees(math.acos(max(-1.0, min(1.0, cos)))))
        rows.append((n, np.median(f_err), np.median(r_err), sum(np.isinf(f_err))))
    print("\nsegments per VP | median focal error | median rotation error | failures (f^2 <= 0)")
    for n, fe, re, fails in rows:
        print(f"{n:>15} | {100 * fe:>17.3f}% | {re:>17.4f} deg | {fails}")
    fe = [r[1] for r in rows]
    re = [r[2] for r in rows]
    assert fe[0] > fe[1] > fe[2] > fe[3] and re[0] > re[1] > re[2] > re[3]
    assert fe[3] < 0.5 * fe[0] and re[3] < 0.5 * re[0]


# --- position from the origin and a reference ------------------------------------------------------


def scene_for_position(seed):
    """A camera looking down at the floor z = 0, the world origin 8-15 units in front of it."""
    rng = np.random.default_rng(300 + seed)
    cam = random_cam(rng, pitch=rng.uniform(-50, -15))
    w, h = cam.size
    uv = np.array([w, h]) * rng.uniform(0.3, 0.7, 2)
    ray = np.array([(uv[0] - cam.pp[0]) / cam.f, -(uv[1] - cam.pp[1]) / cam.f, -1.0])
    cam.C = -cam.R @ (rng.uniform(8.0, 15.0) * ray)
    assert cam.C[2] > 0
    return rng, cam


@pytest.mark.parametrize("seed", range(20))
def test_the_station_follows_from_the_origin_and_an_axis_reference(seed):
    rng, cam = scene_for_position(seed)
    origin_px = cam.project(np.zeros(3))[0]
    depth_true = -((np.zeros(3) - cam.C) @ cam.R)[2]
    assert np.allclose(station_from_origin(cam.R, cam.f, cam.pp, origin_px, depth_true), cam.C, atol=1e-9)
    # fSpy's reference: an anchor on the floor, two handles on the vertical through it, 1 m apart.
    foot = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0])
    a, b = 0.3, 1.3
    anchor_px = cam.project(foot)[0]
    handles = cam.project(np.stack([foot + a * E["z"], foot + b * E["z"]]))
    depth = depth_from_axis_reference(cam.R, cam.f, cam.pp, origin_px, "z", anchor_px, handles, b - a)
    assert abs(depth - depth_true) / depth_true < 1e-9
    # Two points on the floor, independent of the origin's axis.
    pts = np.array(
        [[rng.uniform(-2, 2), rng.uniform(-2, 2), 0.0], [rng.uniform(-2, 2), rng.uniform(-2, 2), 0.0]]
    )
    d = float(np.linalg.norm(pts[1] - pts[0]))
    depth2 = depth_from_plane_points(cam.R, cam.f, cam.pp, origin_px, "z", cam.project(pts), d)
    assert abs(depth2 - depth_true) / depth_true < 1e-9
    # The camera's height above the floor.
    depth3 = depth_from_camera_height(cam.R, cam.f, cam.pp, origin_px, "z", cam.C[2])
    assert abs(depth3 - depth_true) / depth_true < 1e-9


def test_a_reference_above_the_horizon_is_refused():
    _, cam = scene_for_position(0)
    origin_px = cam.project(np.zeros(3))[0]
    sky = cam.project(cam.C + cam.R @ np.array([0.0, 0.5, -1.0]) * 50 + np.array([0, 0, 0]))[0]
    with pytest.raises(ResectionError, match="above the horizon"):
        depth_from_plane_points(cam.R, cam.f, cam.pp, origin_px, "z", [sky, origin_px], 1.0)
    with pytest.raises(ResectionError, match="positive"):
        depth_from_camera_height(cam.R, cam.f, cam.pp, origin_px, "z", -1.0)


# --- fSpy: its construction as the oracle ----------------------------------------------------------
# Facts from fSpy's solver (stuffmatic/fSpy, src/gui/solver): its 'image plane' frame maps the relative
# (0..1, y down) image to x in [-1, 1], y up, scaled by the aspect ratio on the shorter side; vanishing
# points are intersections of two lines; the focal length follows Guillou et al. (their sec. 3.2) via
# the projection Puv of the principal point on the line Fu Fv: f^2 = |Fv Puv| |Fu Puv| - |P Puv|^2;
# the rotation's columns are (F - P, -f) normalised and their cross product, times the axis assignment
# (rows: the two axes and their cross product); the origin is put 10 units in front of the camera,
# scaled by the reference distance between two handles on the line from the anchor to the axis's
# vanishing point. Written here from those facts, without importing anything from core.


def _ip(pt, w, h):
    a = w / h
    x, y = pt
    return np.array([(-1 + 2 * x) * a, 1 - 2 * y]) if a <= 1 else np.array([-1 + 2 * x, (1 - 2 * y) / a])


def _rel(pt, w, h):
    a = w / h
    x, y = pt
    return (
        np.array([0.5 * (x / a + 1), 0.5 * (1 - y)])
        if a <= 1
        else np.array([0.5 * (x + 1), 0.5 * (1 - y * a)])
    )


def _intersect(s1, s2):
    (x1, y1), (x2, y2) = s1
    (x3, y3), (x4, y4) = s2
    den = (x1 - x2) * (y3 - y4) - (y1 - y2) * (x3 - x4)
    a, b = x1 * y2 - y1 * x2, x3 * y4 - y3 * x4
    return np.array([(a * (x3 - x4) - (x1 - x2) * b) / den, (a * (y3 - y4) - (y1 - y2) * b) / den])


def _axis(name):
    return {
        "xPositive": E["x"],
        "xNegative": -E["x"],
        "yPositive": E["y"],
        "yNegative": -E["y"],
        "zPositive": E["z"],
        "zNegative": -E["z"],
    }[name]


def _ortho(a, b, c):
    # Intersection of the altitudes from a and b: (h - a).(c - b) = 0, (h - b).(c - a) = 0.
    m = np.array([c - b, c - a])
    return np.linalg.solve(m, [a @ (c - b), b @ (c - a)])


def _third_vertex(a, b, o):
    # c on the altitude through o perpendicular to ab, with (c - b).(o - a) = 0.
    n = np.array([b[1] - a[1], a[0] - b[0]])
    t = -((o - b) @ (o - a)) / (n @ (o - a))
    return o + t * n


def fspy_oracle(state, w, h):
    base = state["calibrationSettingsBase"]
    cp = state["controlPointsStateBase"]

    def pts(seg):
        return [np.array([q["x"], q["y"]]) for q in seg]

    def vp_of(vp_state):
        s = vp_state["lineSegments"]
        return _ip(_intersect(pts(s[0]), pts(s[1])), w, h)

    mode = state["globalSettings"]["calibrationMode"]
    fu = vp_of(cp["firstVanishingPoint"])
    if mode == "TwoVanishingPoints":
        settings = state["calibrationSettings2VP"]
        cp2 = state["controlPointsState2VP"]
        fv = vp_of(cp2["secondVanishingPoint"])
        p = np.zeros(2)
        if settings["principalPointMode"] == "Manual":
            p = _ip(pts([cp["principalPoint"]])[0], w, h)
        elif settings["principalPointMode"] == "FromThirdVanishingPoint":
            p = _ortho(fu, fv, vp_of(cp2["thirdVanishingPoint"]))
        d = (fu - fv) / np.linalg.norm(fu - fv)
        puv = fv + d * (d @ (p - fv))
        f = math.sqrt(np.linalg.norm(fv - puv) * np.linalg.norm(fu - puv) - np.linalg.norm(p - puv) ** 2)
    else:
        settings = state["calibrationSettings1VP"]
        cam = base["cameraData"]
        sw, sh = cam["customSensorWidth"], cam["customSensorHeight"]
        if cam["presetId"] == "35_mm_film":
            sw, sh = 36.0, 24.0
        f = 2 * settings["absoluteFocalLength"] / (sw if sw / sh > 1 else sh)
        p = (
            np.zeros(2)
            if settings["principalPointMode"] == "Default"
            else _ip(pts([cp["principalPoint"]])[0], w, h)
        )
        hz = state["controlPointsState1VP"]["horizon"]
        hd = _ip(pts(hz)[1], w, h) - _ip(pts(hz)[0], w, h)
        hd /= np.linalg.norm(hd)
        fup = fu - p
        k = -(fup @ fup + f * f) / (fup @ hd)
        fv = fup + k * hd + p
    c1 = np.array([*(fu - p), -f])
    c2 = np.array([*(fv - p), -f])
    c1, c2 = c1 / np.linalg.norm(c1), c2 / np.linalg.norm(c2)
    m = np.stack([c1, c2, np.cross(c1, c2)], axis=1)
    r1, r2 = _axis(base["firstVanishingPointAxis"]), _axis(base["secondVanishingPointAxis"])
    a = np.stack([r1, r2, np.cross(r1, r2)])
    view = m @ a  # world -> camera rotation
    o = _ip(pts([cp["origin"]])[0], w, h)
    origin3d = 10 * np.array([*((o - p) / f), -1.0])  # tan(hfov / 2) = 1 / f in this frame
    ref_axis = base["referenceDistanceAxis"]
    if ref_axis:
        wv = _axis(ref_axis)
        axes = [r1, r2, np.cross(r1, r2)]
        vps = [fu, fv, _third_vertex(fu, fv, p)]
        idx = next(i for i, ax in enumerate(axes) if abs(ax @ wv) == 1)
        vp_rel = _rel(vps[idx], w, h)
        anchor = pts([cp["referenceDistanceAnchor"]])[0]
        u = (vp_rel - anchor) / np.linalg.norm(vp_rel - anchor)
        handles = [anchor + off * u for off in cp["referenceDistanceHandleOffsets"]]
        cam_c = -view.T @ origin3d  # camera centre in the world

        def ray(rel_pt):
            q = _ip(rel_pt, w, h)
            return view.T @ np.array([*((q - p) / f), -1.0])

        ra = ray(anchor)
        pa = cam_c + (-(wv @ cam_c) / (wv @ ra)) * ra
        h3 = []
        for hp in handles:
            rh = ray(hp)
            # Closest point of the handle ray to the line pa + s wv (normal equations).
            mm = np.array([[rh @ rh, -(rh @ wv)], [rh @ wv, -(wv @ wv)]])
            t, _ = np.linalg.solve(mm, [rh @ (pa - cam_c), wv @ (pa - cam_c)])
            h3.append(cam_c + t * rh)
        origin3d = origin3d * base["referenceDistance"] / np.linalg.norm(h3[0] - h3[1])
    cam_to_world = view.T
    station = -cam_to_world @ origin3d
    f_px = f * (0.5 * w if w / h > 1 else 0.5 * h)
    return f_px, _rel(p, w, h) * [w, h], cam_to_world, station


RAW = DEFAULTS.read_bytes()
STATE = json.loads(RAW[16 : 16 + struct.unpack("<I", RAW[8:12])[0]])
IMAGE = RAW[16 + struct.unpack("<I", RAW[8:12])[0] :]


def png_of_size(w, h):
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + struct.pack(">II", w, h) + bytes(9)


def pack(state, image):
    body = json.dumps(state).encode()
    return b"fspy" + struct.pack("<III", 1, len(body), len(image)) + body + image


def assert_same_camera(ours, oracle, tol=1e-9):
    f, p, r, c = oracle
    assert abs(ours.focal_px - f) / f < tol
    assert np.allclose(ours.principal_point_px, p, atol=tol * f)
    assert rot_err(ours.cam_to_world, r) < tol
    assert np.linalg.norm(ours.station - c) < tol * max(1.0, np.linalg.norm(c))


def test_defaults_fspy_gives_fspy_camera_and_a_sane_one():
    project = load_fspy(DEFAULTS)
    cam = camera_from_fspy(project)
    assert_same_camera(cam, fspy_oracle(STATE, 993, 577))
    hfov = math.degrees(2 * math.atan(0.5 * 993 / cam.focal_px))
    print(f"\ndefaults.fspy: f = {cam.focal_px:.3f} px, horizontal FOV {hfov:.2f} deg, station {cam.station}")
    assert 30 < hfov < 120 and cam.warnings == ()
    r = cam.cam_to_world
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12) and abs(np.linalg.det(r) - 1) < 1e-12
    # The world origin projects onto fSpy's origin point, 10 units in front of the camera.
    q = r.T @ (np.zeros(3) - cam.station)
    assert abs(q[2] + 10) < 1e-9
    uv = cam.principal_point_px + cam.focal_px * np.array([q[0], -q[1]]) / -q[2]
    assert np.allclose(uv, project.to_pixels(project.origin), atol=1e-9)
    # World +X and +Y point into the scene towards their vanishing points.
    for axis, vp in zip("xy", cam.vanishing_points):
        d = r.T @ E[axis]
        assert d[2] < 0
        assert np.allclose(cam.principal_point_px + cam.focal_px * np.array([d[0], -d[1]]) / -d[2], vp.point)


def synthetic_state(seed, mode="TwoVanishingPoints", pp_mode="Default", ref_axis="zPositive"):
    rng = np.random.default_rng(400 + seed)
    portrait = seed % 3 == 0
    cam = random_cam(rng, portrait=portrait, pitch=rng.uniform(-45, -12), roll=rng.uniform(-10, 10))
    cam.C = np.array([rng.uniform(-3, 3), rng.uniform(-15, -8), rng.uniform(1.5, 5.0)])
    w, h = cam.size
    if pp_mode == "Default":
        cam.pp = np.array([w / 2, h / 2])
    s = copy.deepcopy(STATE)
    s["globalSettings"]["calibrationMode"] = mode
    base, cp, cp2 = s["calibrationSettingsBase"], s["controlPointsStateBase"], s["controlPointsState2VP"]
    first, second = ("x", "y") if seed % 2 else ("y", "x")
    sign = {"x": "Positive", "-x": "Negative", "y": "Positive", "-y": "Negative"}
    base["firstVanishingPointAxis"] = first + sign[cam.label(first)]
    base["secondVanishingPointAxis"] = second + sign[cam.label(second)]
    base["referenceDistanceAxis"] = ref_axis

    def rel(px):
        return {"x": float(px[0] / w), "y": float(px[1] / h)}

    def lines(axis):
        return {"lineSegments": [[rel(a), rel(b)] for a, b in cam.segments(rng, axis, 2)]}

    cp["firstVanishingPoint"] = lines(first)
    cp2["secondVanishingPoint"] = lines(second)
    cp2["thirdVanishingPoint"] = lines("z")
    cp["origin"] = rel(cam.project(np.zeros(3))[0])
    cp["principalPoint"] = rel(cam.pp)
    cp["referenceDistanceAnchor"] = rel(
        cam.project(np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0]))[0]
    )
    cp["referenceDistanceHandleOffsets"] = [float(rng.uniform(0.0, 0.05)), float(rng.uniform(0.1, 0.2))]
    s["calibrationSettings2VP"]["principalPointMode"] = pp_mode
    s["calibrationSettings1VP"]["principalPointMode"] = "Default" if pp_mode == "Default" else "Manual"
    base["cameraData"]["presetId"] = None
    base["cameraData"]["customSensorWidth"] = 36.0
    base["cameraData"]["customSensorHeight"] = 36.0 * min(w, h) / max(w, h)
    s["calibrationSettings1VP"]["absoluteFocalLength"] = cam.f / max(w, h) * 36.0
    horizon = [cam.vp(first), cam.vp(first) + (cam.vp(second) - cam.vp(first)) * 0.1]
    s["controlPointsState1VP"]["horizon"] = [rel(q) for q in horizon]
    return s, cam


@pytest.mark.parametrize("pp_mode", ["Default", "Manual", "FromThirdVanishingPoint"])
@pytest.mark.parametrize("seed", range(12))
def test_fspy_projects_give_the_camera_fspy_gives(seed, pp_mode):
    s, cam = synthetic_state(seed, pp_mode=pp_mode)
    w, h = cam.size
    project = read_fspy(pack(s, png_of_size(w, h)))
    ours = camera_from_fspy(project)
    assert_same_camera(ours, fspy_oracle(s, w, h))
    # fSpy's two-point solution is exact here: the true camera, up to the reference distance's scale.
    assert abs(ours.focal_px - cam.f) / cam.f < 1e-9
    assert rot_err(ours.cam_to_world, cam.R) < 1e-9


@pytest.mark.parametrize("seed", range(12))
def test_fspy_one_vanishing_point_projects(seed):
    s, cam = synthetic_state(seed, mode="OneVanishingPoint", pp_mode="Manual", ref_axis=None)
    w, h = cam.size
    project = read_fspy(pack(s, png_of_size(w, h)))
    ours = camera_from_fspy(project)
    assert_same_camera(ours, fspy_oracle(s, w, h))
    assert rot_err(ours.cam_to_world, cam.R) < 1e-9


def test_an_fspy_reference_distance_scales_the_station():
    s, cam = synthetic_state(3)
    w, h = cam.size
    near = camera_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    s["calibrationSettingsBase"]["referenceDistance"] *= 3
    far = camera_from_fspy(read_fspy(pack(s, png_of_size(w, h))))
    assert np.allclose(far.station, 3 * near.station, rtol=1e-12)
    assert abs(far.depth / near.depth - 3) < 1e-12


@pytest.mark.parametrize("seed", range(10))
def test_a_segment_drawn_along_the_wrong_axis_is_the_worst(seed):
    rng = np.random.default_rng(600 + seed)
    cam = random_cam(rng)
    segs = cam.segments(rng, "x", 5)
    segs = segs + np.random.default_rng(seed).normal(0, 0.5, segs.shape)
    segs[2] = cam.segments(rng, "y", 1)[0]  # a Y edge among the X edges
    vp = fit_vanishing_point(segs, sigma_px=0.5)
    assert vp.worst == 2
    # Without it the others fit to their noise; without any other segment they do not.
    assert vp.rms_without[2] < 1.0 and np.delete(vp.rms_without, 2).min() > 3 * vp.rms_without[2]


def test_an_fspy_project_with_parallel_lines_is_one_clear_error():
    s = copy.deepcopy(STATE)
    s["controlPointsStateBase"]["firstVanishingPoint"]["lineSegments"] = [
        [{"x": 0.1, "y": 0.2}, {"x": 0.4, "y": 0.3}],
        [{"x": 0.1, "y": 0.5}, {"x": 0.4, "y": 0.6}],
    ]
    project = read_fspy(pack(s, png_of_size(993, 577)))
    with pytest.raises(ResectionError, match="first vanishing point's lines .x. are parallel"):
        camera_from_fspy(project)


# --- any input: a result with finite numbers, or one ResectionError ------------------------------

coord = st.floats(-1e5, 1e5, allow_nan=False, allow_infinity=False)
segments_st = st.lists(st.tuples(coord, coord, coord, coord), min_size=1, max_size=6).map(
    lambda rows: np.array(rows, dtype=float).reshape(-1, 2, 2)
)


@given(segments_st, st.sampled_from([0.0, 0.5, 1.0]))
def test_any_segments_give_a_finite_vanishing_point_or_one_error(segs, sigma):
    try:
        vp = fit_vanishing_point(segs, sigma_px=sigma)
    except ResectionError as exc:
        assert str(exc)
        return
    assert np.all(np.isfinite(vp.homogeneous)) and np.all(np.isfinite(vp.direction))
    assert np.all(np.isfinite(vp.residuals)) and 0 <= vp.worst < len(segs)
    assert vp.point is None or np.all(np.isfinite(vp.point))


@given(segments_st, segments_st, st.tuples(coord, coord), st.one_of(st.none(), st.floats(1.0, 1e5)))
def test_any_two_sets_give_a_rotation_or_one_error(s1, s2, pp, f):
    try:
        cal = calibrate_two(fit_vanishing_point(s1), "x", fit_vanishing_point(s2), "-y", pp, focal_px=f)
    except ResectionError as exc:
        assert str(exc)
        return
    r = cal.cam_to_world
    assert math.isfinite(cal.focal_px) and cal.focal_px > 0
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-9) and abs(np.linalg.det(r) - 1) < 1e-9


rel = st.floats(-0.5, 1.5, allow_nan=False, allow_infinity=False)
rel_pt = st.builds(lambda x, y: {"x": x, "y": y}, rel, rel)
rel_lines = st.builds(lambda a, b, c, d: {"lineSegments": [[a, b], [c, d]]}, rel_pt, rel_pt, rel_pt, rel_pt)


@given(
    rel_lines,
    rel_lines,
    rel_lines,
    rel_pt,
    rel_pt,
    st.sampled_from(["Default", "Manual", "FromThirdVanishingPoint"]),
    st.sampled_from([None, "xPositive", "yPositive", "zPositive"]),
    st.sampled_from(["TwoVanishingPoints", "OneVanishingPoint"]),
)
def test_any_fspy_lines_give_a_finite_camera_or_one_error(
    l1, l2, l3, origin, anchor, pp_mode, ref_axis, mode
):
    s = copy.deepcopy(STATE)
    s["globalSettings"]["calibrationMode"] = mode
    cp, cp2 = s["controlPointsStateBase"], s["controlPointsState2VP"]
    cp["firstVanishingPoint"], cp2["secondVanishingPoint"], cp2["thirdVanishingPoint"] = l1, l2, l3
    cp["origin"], cp["referenceDistanceAnchor"] = origin, anchor
    s["calibrationSettings2VP"]["principalPointMode"] = pp_mode
    s["calibrationSettingsBase"]["referenceDistanceAxis"] = ref_axis
    project = read_fspy(pack(s, png_of_size(993, 577)))
    try:
        cam = camera_from_fspy(project)
    except ResectionError as exc:
        assert str(exc)
        return
    r = cam.cam_to_world
    assert math.isfinite(cam.focal_px) and cam.focal_px > 0 and math.isfinite(cam.depth) and cam.depth > 0
    assert np.all(np.isfinite(cam.station)) and np.all(np.isfinite(cam.principal_point_px))
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-9) and abs(np.linalg.det(r) - 1) < 1e-9
