# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic resection scenes shared by the tests and the benchmark, and OpenCV as an oracle.

A scene is a true camera (station, cam_to_world, principal distance) and control points placed in
front of it, with their exact photo coordinates (photo frame: x right, y up). The kinds are those the
benchmark compares against OpenCV, PoseLib and COLMAP (README, Benchmark): the EPnP paper's protocol
(640 x 480 px, f = 800 px, points with x, y in [-2, 2] and depth 4-8 in front of a randomly posed
camera), exactly planar control, oblique views (60-85 deg off nadir) and a vertical aerial photo
(f = 152 mm, 230 mm format at 15 um, 4500-5000 m flying height) in raw UTM coordinates, where
solvers that do not centre their coordinates lose precision. Here, not under tests/, because
``make bench`` uses them too.
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Scene:
    station: np.ndarray
    cam_to_world: np.ndarray
    principal_distance: float
    world: np.ndarray
    photo: np.ndarray  # exact photo coordinates, principal point at the origin
    pixel_size: float = 1.0  # image units per pixel, to express noise in pixels

    def noisy(self, rng, sigma_px):
        return self.photo + rng.normal(scale=sigma_px * self.pixel_size, size=self.photo.shape)


def random_rotation(rng):
    """A rotation drawn uniformly from SO(3) (normalised quaternion)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def look_at(station, target, up=(0.0, 0.0, 1.0)):
    """cam_to_world of a camera at station looking at target (camera -z towards the target)."""
    back = np.asarray(station, float) - np.asarray(target, float)
    back /= np.linalg.norm(back)
    up = np.asarray(up, float)
    if abs(back @ up) > 0.999:
        up = np.array([0.0, 1.0, 0.0])
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(back, right), back], axis=1)


def project(world, station, cam_to_world, c):
    q = (world - station) @ cam_to_world
    return -c * q[:, :2] / q[:, 2:3], q


def camera_points(rng, n, cam_to_world, station, depth=(4.0, 8.0), half_width=2.0):
    """Points in front of a camera: x, y in +-half_width, depth along the view (EPnP protocol)."""
    q = np.empty((n, 3))
    q[:, 0] = rng.uniform(-half_width, half_width, n)
    q[:, 1] = rng.uniform(-half_width, half_width, n)
    q[:, 2] = -rng.uniform(*depth, n)
    return station + q @ cam_to_world.T


def epnp_scene(rng, n, cam_to_world=None):
    """EPnP protocol: 640x480, f = 800 px, points in [-2, 2]^2 x [4, 8] in front, random pose."""
    rot = random_rotation(rng) if cam_to_world is None else cam_to_world
    station = rng.uniform(-10.0, 10.0, 3)
    world = camera_points(rng, n, rot, station)
    photo, _ = project(world, station, rot, 800.0)
    return Scene(station, rot, 800.0, world, photo)


def planar_scene(rng, n, tilt_deg=None):
    """Exactly planar control (z = 0, 10 x 10 m) seen by an 800 px camera from 8-15 m, tilted."""
    tilt = math.radians(rng.uniform(0.0, 60.0) if tilt_deg is None else tilt_deg)
    azimuth = rng.uniform(0.0, 2 * math.pi)
    dist = rng.uniform(8.0, 15.0)
    target = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0])
    station = target + dist * np.array(
        [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)]
    )
    rot = look_at(station, target, up=(math.cos(azimuth + 1.0), math.sin(azimuth + 1.0), 0.0))
    world = _in_view_on_plane(rng, n, station, rot, 800.0, (320.0, 240.0))
    photo, _ = project(world, station, rot, 800.0)
    return Scene(station, rot, 800.0, world, photo)


def _in_view_on_plane(rng, n, station, rot, c, half_size):
    """Points on z = 0 whose images fall inside the frame (rays cast from random image points)."""
    pts = []
    while len(pts) < n:
        x, y = rng.uniform(-half_size[0], half_size[0]), rng.uniform(-half_size[1], half_size[1])
        d = rot @ np.array([x, y, -c])
        if d[2] >= -1e-6:
            continue
        t = -station[2] / d[2]
        pts.append(station + t * d)
    pts = np.array(pts)
    pts[:, 2] = 0.0  # exactly planar (the images are computed from these points afterwards)
    return pts


def oblique_scene(rng, n, off_nadir_deg=None):
    """An oblique photo, 60-85 deg off nadir, over terrain with 5 m relief (800 px camera)."""
    off = math.radians(rng.uniform(60.0, 85.0) if off_nadir_deg is None else off_nadir_deg)
    azimuth = rng.uniform(0.0, 2 * math.pi)
    height = rng.uniform(50.0, 150.0)
    station = np.array([0.0, 0.0, height])
    target = np.array([math.cos(azimuth), math.sin(azimuth), 0.0]) * height * math.tan(off)
    target[2] = 0.0
    rot = look_at(station, target)
    world = _in_view_on_plane(rng, n, station, rot, 800.0, (320.0, 240.0))
    world[:, 2] += rng.uniform(-2.5, 2.5, n)
    photo, _ = project(world, station, rot, 800.0)
    return Scene(station, rot, 800.0, world, photo)


def aerial_utm_scene(rng, n, relief=5.0):
    """Vertical aerial photo: f = 152 mm, 230 mm format (15 um pixels), 4500-5000 m, raw UTM."""
    c = 152.0
    height = rng.uniform(4500.0, 5000.0)
    centre = np.array([430000.0 + rng.uniform(0, 2000), 3634000.0 + rng.uniform(0, 2000), 400.0])
    station = centre + np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), height])
    tilt = np.radians(rng.uniform(-2.0, 2.0, 3))
    from core.geometry import rotation

    rot = rotation.world_to_image_from_opk(*tilt).T
    pts = []
    while len(pts) < n:
        x, y = rng.uniform(-105.0, 105.0, 2)
        d = rot @ np.array([x, y, -c])
        z = centre[2] + rng.uniform(-relief, relief)
        t = (z - station[2]) / d[2]
        pts.append(station + t * d)
    world = np.array(pts)
    photo, _ = project(world, station, rot, c)
    return Scene(station, rot, c, world, photo, pixel_size=0.015)


KINDS = {
    "general": epnp_scene,
    "planar": planar_scene,
    "oblique": oblique_scene,
    "aerial-utm": aerial_utm_scene,
}


def hostile_photo(rng, kind, n):
    """(scene, photo, wrong): n points of a scene of `kind` at 0.3-2 px noise, either clean or with
    1-3 wrong pairs (as many as leave 6 good points): image points moved by up to 12 or 80 px, paired
    with another point's image position, or two of them swapped. wrong: their sorted indices."""
    s = KINDS[kind](rng, n)
    photo = s.noisy(rng, float(rng.choice([0.3, 1.0, 2.0]))) / s.pixel_size
    count = min(int(rng.choice([0, 0, 1, 1, 2, 3])), max(0, (n - 6) // 2))
    wrong = rng.choice(n, count, replace=False)
    how = rng.choice(["offset", "offset", "pairing", "swap"])
    moved = wrong
    if how == "swap" and count >= 2:
        photo[wrong[:2]] = photo[wrong[1::-1]]
        moved = wrong[2:]
    largest = float(rng.choice([12.0, 80.0]))
    for i in moved:
        if how == "pairing":
            photo[i] = photo[rng.integers(n)] + rng.normal(0.0, 1.0, 2)
        else:
            photo[i] += rng.choice([-1.0, 1.0], 2) * rng.uniform(1.0, largest, 2)
    return s, photo * s.pixel_size, sorted(int(i) for i in wrong)


def rotation_error_deg(r_a, r_b):
    """Angle of r_a^T r_b in degrees, accurate for tiny angles (|R_a - R_b|_F = 2 sqrt2 sin(a/2))."""
    chord = np.linalg.norm(r_a - r_b) / (2.0 * math.sqrt(2.0))
    return math.degrees(2.0 * math.asin(min(1.0, chord)))


def opencv_refined(world, photo, c, principal_point=(0.0, 0.0)):
    """OpenCV's best: SQPnP then solvePnPRefineLM, on centred world coordinates.

    Returns (station, cam_to_world, sum of squared residuals in image units) or None. OpenCV's camera
    has y down and z forward, so the photo y is flipped and the axes converted.
    """
    import cv2

    centroid = world.mean(axis=0)
    obj = np.ascontiguousarray(world - centroid, dtype=np.float64)
    img = np.ascontiguousarray(
        np.stack([photo[:, 0] - principal_point[0], principal_point[1] - photo[:, 1]], axis=1)
    )
    k = np.array([[c, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, 1.0]])
    ok, rvec, tvec = cv2.solvePnP(obj, img, k, None, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        return None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 200, 1e-15)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, k, None, rvec, tvec, crit)
    r_cv, _ = cv2.Rodrigues(rvec)
    station = centroid - r_cv.T @ tvec.ravel()
    # OpenCV camera axes (x right, y down, z forward) -> ours (x right, y up, z backwards).
    cam_to_world = r_cv.T @ np.diag([1.0, -1.0, -1.0])
    proj, _ = cv2.projectPoints(obj, rvec, tvec, k, None)
    ssr = float(np.sum((proj.reshape(-1, 2) - img) ** 2))
    return station, cam_to_world, ssr


# Boge's fictitious photography: XL = 50 000 ft, YL = 30 000 ft, ZL = 20 000 ft, nine evenly spread
# photo points with arbitrary ground elevations, ground coordinates by intersection (his "Church
# intersection"). The paper gives neither the focal length nor the elevations: a 6 in (152.4 mm)
# lens on a 9 x 9 in photo and elevations of a few hundred feet are assumed.
BOGE_STATION = np.array([50000.0, 30000.0, 20000.0])
BOGE_FOCAL_MM = 152.4
BOGE_ELEVATIONS_FT = [120.0, 340.0, 80.0, 510.0, 260.0, 30.0, 400.0, 190.0, 620.0]
# Tables 3 and 4: test number -> (tilt, swing, azimuth) in degrees, Boge's iterations, and his
# approximate omega, phi, kappa (degrees) used as initial values with the position 1000 ft off.
BOGE_TESTS = {
    13: ((1, 180, 0), 4, (1, 0, 0)),
    14: ((5, 180, 0), 4, (5, 0, 0)),
    15: ((10, 180, 0), 5, (10, 0, 0)),
    16: ((20, 180, 0), 6, (20, 0, 0)),
    17: ((30, 180, 0), 9, (30, 0, 0)),
    18: ((5, 0, 180), 4, (5, 0, 0)),
    19: ((5, 30, 180), 6, (4.5, 2.5, 30)),
    20: ((5, 150, 0), 6, (4.5, 2.5, 30)),
    21: ((5, 210, 0), 6, (4.5, 2.5, 30)),
    22: ((5, 300, 180), 9, (2.5, 4.5, 60)),
    23: ((5, 180, 10), 4, (5, 0, 10)),
    24: ((5, 180, 30), 6, (5, 0, 30)),
    25: ((5, 180, 60), 8, (5, 0, 60)),
    26: ((1, 45, 150), 8, (43 / 60, 43 / 60, 75)),
    27: ((2, 45, 180), 7, (1.5, 1.5, 45)),
    28: ((5, 30, 210), 4, (4.5, 2.5, 0)),
    29: ((10, 30, 270), 12, (9, 5, 60)),
    30: ((20, 30, 150), 13, (17.5, 10, 59)),
    31: ((1, 90, 210), 7, (0, 1, 60)),
    32: ((2, 150, 210), 7, (2, 1, 60)),
    33: ((5, 200, 45), 6, (4.75, 1.5, 25)),
    34: ((10, 270, 150), 10, (0, 10, 45)),
    35: ((20, 300, 150), 9, (10.5, 17.5, 29)),
}


def boge_scene(tilt_deg, swing_deg, azimuth_deg):
    """The nine-point fictitious photo for one attitude (feet; photo coordinates in mm)."""
    from core.geometry import rotation

    m = rotation.world_to_image_from_tsa(*np.radians([tilt_deg, swing_deg, azimuth_deg]))
    rot = m.T
    grid = np.array([(x, y) for y in (88.9, 0.0, -88.9) for x in (-88.9, 0.0, 88.9)])
    world = []
    for (x, y), z in zip(grid, BOGE_ELEVATIONS_FT):
        d = rot @ np.array([x, y, -BOGE_FOCAL_MM])
        t = (z - BOGE_STATION[2]) / d[2]
        world.append(BOGE_STATION + t * d)
    world = np.array(world)
    photo, _ = project(world, BOGE_STATION, rot, BOGE_FOCAL_MM)
    return Scene(BOGE_STATION.copy(), rot, BOGE_FOCAL_MM, world, photo, pixel_size=0.01)


def boge_initial(test):
    """Boge's start for a test: position 1000 ft off in X, Y, Z; his approximate angles, signed as
    the true ones (his tables print magnitudes)."""
    from core.geometry import rotation

    (t, s, a), _, approx = BOGE_TESTS[test]
    true = np.degrees(
        rotation.opk_from_world_to_image(rotation.world_to_image_from_tsa(*np.radians([t, s, a])))
    )
    signed = [math.copysign(abs(v), tv) for v, tv in zip(approx, true)]
    return BOGE_STATION + 1000.0, signed
