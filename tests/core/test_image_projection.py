# SPDX-License-Identifier: GPL-3.0-or-later
"""The one image projection (core/geometry/image_projection.py): the solver's residuals, OpenCV's view of the
exported camera and the projection agree, and its undistortion undoes its distortion.

OpenCV (`cv2.projectPoints`) is the independent oracle; the scene is made here (a camera looking at
a box of points) so that the test does not depend on the other tests' scene generators.
"""

import cv2
import numpy as np
import pytest

from core import solve_json
from core.formats import exports
from core.geometry.image_projection import pixel_to_undistorted, world_to_photo, world_to_pixel

SIZE = (1200, 800)
K_TRUE = (-0.12, 0.03, -0.004)
C_TRUE = 1000.0
PP_TRUE = (611.0, 392.5)


def _look_at(station, target):
    """cam_to_world of a camera at `station` looking at `target`, z up (its columns: x, y, z axes)."""
    back = np.asarray(station, float) - np.asarray(target, float)
    z = back / np.linalg.norm(back)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _opencv_pixels(world, station, cam_to_world, c, pp, k):
    """OpenCV's projection of the same camera, in our pixel convention (OpenCV's + 0.5)."""
    flip = np.diag([1.0, -1.0, -1.0])  # Blender's camera (y up, looking along -z) -> OpenCV's
    r_cv = flip @ cam_to_world.T
    rvec, _ = cv2.Rodrigues(r_cv)
    tvec = -r_cv @ station
    matrix = np.array([[c, 0.0, pp[0] - 0.5], [0.0, c, pp[1] - 0.5], [0.0, 0.0, 1.0]])
    dist = np.array([k[0], k[1], 0.0, 0.0, k[2]])
    out, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, tvec, matrix, dist)
    return out.reshape(-1, 2) + 0.5


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(3)
    station = np.array([14.0, -21.0, 6.0])
    cam_to_world = _look_at(station, [0.0, 0.0, 1.0])
    world = rng.uniform([-6.0, -6.0, 0.0], [6.0, 6.0, 5.0], size=(30, 3))
    return station, cam_to_world, world


def test_projection_is_opencvs_with_brown_distortion(scene):
    station, cam_to_world, world = scene
    ours = world_to_pixel(world, station, cam_to_world, C_TRUE, PP_TRUE, SIZE, K_TRUE)
    oracle = _opencv_pixels(world, station, cam_to_world, C_TRUE, PP_TRUE, K_TRUE)
    assert np.abs(ours - oracle).max() < 1e-7
    # The distortion matters here (the test would not see a missing step otherwise).
    ideal = world_to_pixel(world, station, cam_to_world, C_TRUE, PP_TRUE, SIZE, (0.0, 0.0, 0.0))
    assert np.abs(ours - ideal).max() > 1.0


def test_points_behind_the_camera_have_no_pixel(scene):
    station, cam_to_world, world = scene
    behind = station + (station - world[:3])  # mirrored through the station
    px = world_to_pixel(np.vstack([world[:2], behind]), station, cam_to_world, C_TRUE, PP_TRUE, SIZE, K_TRUE)
    assert np.all(np.isfinite(px[:2])) and np.all(np.isnan(px[2:]))


def test_undistortion_undoes_the_distortion(scene):
    station, cam_to_world, world = scene
    seen = world_to_pixel(world, station, cam_to_world, C_TRUE, PP_TRUE, SIZE, K_TRUE)
    ideal = world_to_pixel(world, station, cam_to_world, C_TRUE, PP_TRUE, SIZE, (0.0, 0.0, 0.0))
    assert np.abs(pixel_to_undistorted(seen, C_TRUE, PP_TRUE, SIZE, K_TRUE) - ideal).max() < 1e-9
    # Without distortion a pixel stays where it is.
    assert np.array_equal(pixel_to_undistorted(seen, C_TRUE, PP_TRUE, SIZE, (0, 0, 0)), seen)


def test_the_solvers_residuals_and_the_export_are_this_projection(scene):
    """A noisy photo with the focal length, principal point, k1 and k2 solved: every residual is the
    pick minus this projection through the solved camera, and OpenCV sees the exported camera so."""
    station, cam_to_world, world = scene
    rng = np.random.default_rng(8)
    picks = world_to_pixel(world, station, cam_to_world, C_TRUE, PP_TRUE, SIZE, K_TRUE)
    picks += rng.normal(0.0, 0.5, picks.shape)
    data = {
        "image_units": "px",
        "image_size": list(SIZE),
        "focal_length": 900.0,
        "points": [
            {"name": f"P{i}", "world": [float(v) for v in w], "image": [float(v) for v in p]}
            for i, (w, p) in enumerate(zip(world, picks))
        ],
        "solve": {"focal_length": True, "principal_point": True, "distortion": ["k1", "k2"]},
        "detect_outliers": False,
    }
    result = solve_json(data)
    assert set(result["solved"]) >= {"focal_length", "principal_point", "k1", "k2"}
    assert 0.3 < result["rms"] < 1.0
    k = [result["distortion"][name] for name in ("k1", "k2", "k3")]
    args = (result["position"], np.array(result["rotation"]), result["focal_length"])
    projected = world_to_pixel(world, *args, result["principal_point"], SIZE, k)
    residuals = np.array([r["image"] for r in result["residuals"]])
    assert np.abs(picks - projected - residuals).max() < 1e-9
    cv = exports.opencv(result, image_size=SIZE)
    out, _ = cv2.projectPoints(
        world.reshape(-1, 1, 3),
        np.array(cv["rvec"]),
        np.array(cv["tvec"]),
        np.array(cv["camera_matrix"]),
        np.array(cv["distortion_coefficients"]),
    )
    assert np.abs(out.reshape(-1, 2) + 0.5 - projected).max() < 1e-7


def test_photo_frame_and_pixel_frame_agree(scene):
    station, cam_to_world, world = scene
    pp_photo = (PP_TRUE[0] - SIZE[0] / 2, SIZE[1] / 2 - PP_TRUE[1])
    photo = world_to_photo(world, station, cam_to_world, C_TRUE, pp_photo, K_TRUE)
    px = world_to_pixel(world, station, cam_to_world, C_TRUE, PP_TRUE, SIZE, K_TRUE)
    assert np.abs(photo - np.column_stack([px[:, 0] - SIZE[0] / 2, SIZE[1] / 2 - px[:, 1]])).max() < 1e-9
