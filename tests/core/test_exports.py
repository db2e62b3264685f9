# SPDX-License-Identifier: GPL-3.0-or-later
"""Exports (core/formats/exports.py): OpenCV and COLMAP must reproject the control points onto their picks.

OpenCV is the oracle for its own files (FileStorage reads them, projectPoints projects through them);
COLMAP's text files are parsed back and projected with its camera models written out by hand.
"""

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from core import ResectionError, solve_json
from core.formats import exports
from core.geometry import rotation
from core.geometry.distortion import distort
from core.geometry.interior import photo_to_pixel
from synth import scenes

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "casa_grande.json"

SIZE = (640, 480)
CASA_PIXEL_MM = 0.015  # a 15 um scan of the 230 mm frame
CASA_SIZE = (15360, 15360)
# Known distortion cases: each selects a different COLMAP model.
DISTORTIONS = {
    "none": (0.0, 0.0, 0.0),
    "k1": (-0.08, 0.0, 0.0),
    "k1k2": (-0.08, 0.02, 0.0),
    "k1k2k3": (-0.08, 0.02, -0.005),
}
MODELS = {"none": "SIMPLE_PINHOLE", "k1": "SIMPLE_RADIAL", "k1k2": "RADIAL", "k1k2k3": "FULL_OPENCV"}


def _px_input(k, n=8, seed=5, pp_photo=(7.0, -4.0)):
    """A noise-free "px" problem: EPnP scene, principal point off centre, picks distorted by k."""
    s = scenes.epnp_scene(np.random.default_rng(seed), n)
    c = s.principal_distance
    photo = np.asarray(pp_photo) + c * distort(s.photo / c, np.asarray(k))
    px = photo_to_pixel(photo, SIZE)
    data = {
        "image_units": "px",
        "image_size": list(SIZE),
        "focal_length": c,
        "principal_point": [float(v) for v in photo_to_pixel(np.asarray(pp_photo), SIZE)],
        "points": [
            {"name": f"P{i}", "world": [float(x) for x in w], "image": [float(x) for x in p]}
            for i, (w, p) in enumerate(zip(s.world, px))
        ],
    }
    if any(k):
        data["distortion"] = dict(zip(("k1", "k2", "k3"), map(float, k)))
    return data


def _arrays(data):
    world = np.array([p["world"] for p in data["points"]])
    image = np.array([p["image"] for p in data["points"]])
    return world, image


def _residuals(result):
    return np.array([r["image"] for r in result["residuals"]])


@pytest.fixture(scope="module", params=sorted(DISTORTIONS))
def px_case(request):
    data = _px_input(DISTORTIONS[request.param])
    result = solve_json(data)
    assert result["rms"] < 1e-9
    return request.param, data, result


@pytest.fixture(scope="module")
def solved_case():
    """Focal length, principal point, k1 and k2 solved (noise free, 20 points)."""
    data = _px_input(DISTORTIONS["k1k2"], n=20, seed=9)
    del data["distortion"]
    data["focal_length"] = 700.0
    data["solve"] = {"focal_length": True, "principal_point": True, "distortion": ["k1", "k2"]}
    result = solve_json(data)
    assert sorted(result["solved"]) == ["focal_length", "k1", "k2", "principal_point"]
    assert result["rms"] < 1e-6
    return data, result


@pytest.fixture(scope="module")
def casa():
    data = json.loads(EXAMPLE.read_text())
    return data, solve_json(data)


@pytest.fixture(scope="module")
def aerial_mm():
    """A "mm" aerial photo in raw UTM, principal point off the fiducial centre, k1 and k2 known."""
    s = scenes.aerial_utm_scene(np.random.default_rng(8), 9)
    c, k, pp = s.principal_distance, np.array([-0.03, 0.01, 0.0]), np.array([0.21, -0.13])
    photo = pp + c * distort(s.photo / c, k)
    data = {
        "image_units": "mm",
        "focal_length": c,
        "principal_point": pp.tolist(),
        "distortion": {"k1": k[0], "k2": k[1]},
        "points": [
            {"name": f"A{i}", "world": w.tolist(), "image": p.tolist()}
            for i, (w, p) in enumerate(zip(s.world, photo))
        ],
    }
    result = solve_json(data)
    assert result["rms"] < 1e-9
    return data, result


def _read_opencv(path):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    out = {
        name: fs.getNode(name).mat() for name in ("camera_matrix", "distortion_coefficients", "rvec", "tvec")
    }
    out["size"] = (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real()))
    fs.release()
    return out


def _cv_project(world, cam):
    proj, _ = cv2.projectPoints(
        world, cam["rvec"], cam["tvec"], cam["camera_matrix"], cam["distortion_coefficients"]
    )
    return proj.reshape(-1, 2)


def _assert_reprojects(proj, picks, residuals, tol=1e-6):
    """proj lands on the picks minus the solution's residuals (observed - computed), to tol pixels."""
    assert np.abs(proj - (picks - residuals)).max() < tol
    assert np.allclose(np.linalg.norm(proj - picks, axis=1), np.linalg.norm(residuals, axis=1), atol=tol)


# --- OpenCV ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("form", ["yaml", "json"])
def test_opencv_file_reprojects_onto_the_picks(px_case, form, tmp_path):
    _, data, result = px_case
    world, picks = _arrays(data)
    path = tmp_path / f"camera.{'yml' if form == 'yaml' else 'json'}"
    path.write_text(
        exports.opencv_yaml(result, SIZE) if form == "yaml" else exports.opencv_json(result, SIZE)
    )
    cam = _read_opencv(path)
    assert cam["size"] == SIZE
    assert cam["camera_matrix"].shape == (3, 3) and cam["distortion_coefficients"].shape == (1, 5)
    assert cam["rvec"].shape == (3, 1) and cam["tvec"].shape == (3, 1)
    # OpenCV's pixel (0, 0) is the centre of the top-left pixel: our picks minus half a pixel.
    _assert_reprojects(_cv_project(world, cam), picks - 0.5, _residuals(result))


def test_opencv_values_are_exact_and_conventional(px_case, tmp_path):
    name, _, result = px_case
    cv = exports.opencv(result, SIZE)
    (tmp_path / "c.yml").write_text(exports.opencv_yaml(result, SIZE))
    cam = _read_opencv(tmp_path / "c.yml")
    # Shortest-repr numbers read back bit for bit.
    for key in ("camera_matrix", "distortion_coefficients", "rvec", "tvec"):
        assert np.array_equal(cam[key].ravel(), np.ravel(cv[key]))
    assert json.loads(exports.opencv_json(result, SIZE))["rvec"]["data"] == cv["rvec"]
    u0, v0 = result["principal_point"]
    assert cv["camera_matrix"] == [[800.0, 0.0, u0 - 0.5], [0.0, 800.0, v0 - 0.5], [0.0, 0.0, 1.0]]
    k1, k2, k3 = DISTORTIONS[name]
    assert cv["distortion_coefficients"] == pytest.approx([k1, k2, 0.0, 0.0, k3], abs=1e-12)
    r_cv, _ = cv2.Rodrigues(np.array(cv["rvec"]))
    cam_to_world = np.array(result["rotation"])
    assert np.abs(r_cv - np.diag([1.0, -1.0, -1.0]) @ cam_to_world.T).max() < 1e-12
    assert np.allclose(-r_cv.T @ np.array(cv["tvec"]), result["position"], rtol=0, atol=1e-12)


def test_opencv_solved_intrinsics(solved_case, tmp_path):
    data, result = solved_case
    world, picks = _arrays(data)
    (tmp_path / "c.yml").write_text(exports.opencv_yaml(result, SIZE))
    _assert_reprojects(_cv_project(world, _read_opencv(tmp_path / "c.yml")), picks - 0.5, _residuals(result))


def _mm_pixels(data, result):
    """Picks and residuals of a "mm" problem in pixels (x right, y up mm -> u right, v down px)."""
    world, photo = _arrays(data)
    picks = np.stack([photo[:, 0], -photo[:, 1]], axis=1) / CASA_PIXEL_MM + 0.5 * np.array(CASA_SIZE)
    res = _residuals(result) * np.array([1.0, -1.0]) / CASA_PIXEL_MM
    return world, picks, res


def test_opencv_from_mm_casa_grande(casa, tmp_path):
    data, result = casa
    world, picks, res = _mm_pixels(data, result)
    assert np.abs(res).max() > 0.01  # real residuals: the check is against them, not against zero
    (tmp_path / "casa.yml").write_text(exports.opencv_yaml(result, CASA_SIZE, pixel_size_mm=CASA_PIXEL_MM))
    cam = _read_opencv(tmp_path / "casa.yml")
    k = cam["camera_matrix"]
    assert k[0, 0] == pytest.approx(152.01 / CASA_PIXEL_MM, rel=1e-14)
    assert (k[0, 2], k[1, 2]) == (7679.5, 7679.5)  # principal point at the fiducial centre
    _assert_reprojects(_cv_project(world, cam), picks - 0.5, res)


def test_opencv_from_mm_off_centre_principal_point(aerial_mm, tmp_path):
    data, result = aerial_mm
    world, picks, res = _mm_pixels(data, result)
    (tmp_path / "a.yml").write_text(exports.opencv_yaml(result, CASA_SIZE, pixel_size_mm=CASA_PIXEL_MM))
    cam = _read_opencv(tmp_path / "a.yml")
    # x0 = 0.21 mm right of and y0 = -0.13 mm below the centre: v grows downwards.
    assert cam["camera_matrix"][0, 2] == pytest.approx(7680 + 14 - 0.5, abs=1e-9)
    assert cam["camera_matrix"][1, 2] == pytest.approx(7680 + 0.13 / CASA_PIXEL_MM - 0.5, abs=1e-9)
    _assert_reprojects(_cv_project(world, cam), picks - 0.5, res)


# --- COLMAP ---------------------------------------------------------------------------------------


def _quaternion_matrix(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _parse_colmap(files):
    cams = [ln.split() for ln in files["cameras.txt"].splitlines() if ln and not ln.startswith("#")]
    assert len(cams) == 1
    cam_id, model, w, h, *params = cams[0]
    lines = [ln for ln in files["images.txt"].splitlines() if not ln.startswith("#")]
    assert len(lines) == 2 and lines[1] == ""  # the pose line, then an empty POINTS2D line
    image_id, *pose, image_cam, name = lines[0].split()
    assert image_cam == cam_id
    assert [ln for ln in files["points3D.txt"].splitlines() if not ln.startswith("#")] == []
    pose = np.array(pose, dtype=float)
    return {
        "model": model,
        "size": (int(w), int(h)),
        "params": np.array(params, dtype=float),
        "q": pose[:4],
        "t": pose[4:],
        "name": name,
        "ids": (int(cam_id), int(image_id)),
    }


def _colmap_project(world, cam):
    """COLMAP's ImgFromCam for the models the export writes (colmap/sensor/models.h)."""
    p = world @ _quaternion_matrix(cam["q"]).T + cam["t"]
    assert np.all(p[:, 2] > 0)
    u, v = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    r2 = u * u + v * v
    prm = cam["params"]
    if cam["model"] == "FULL_OPENCV":
        fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6 = prm
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        ud = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u)
        vd = v * radial + 2 * p2 * u * v + p1 * (r2 + 2 * v * v)
        return np.stack([fx * ud + cx, fy * vd + cy], axis=1)
    f, cx, cy, *k = prm
    radial = {
        "SIMPLE_PINHOLE": lambda: 1.0,
        "SIMPLE_RADIAL": lambda: 1 + k[0] * r2,
        "RADIAL": lambda: 1 + k[0] * r2 + k[1] * r2 * r2,
    }[cam["model"]]()
    return np.stack([f * u * radial + cx, f * v * radial + cy], axis=1)


def test_colmap_reprojects_onto_the_picks(px_case):
    name, data, result = px_case
    world, picks = _arrays(data)
    cam = _parse_colmap(exports.colmap(result, SIZE, "IMG_0001.JPG", camera_id=3, image_id=7))
    assert cam["model"] == MODELS[name]
    assert (cam["size"], cam["name"], cam["ids"]) == (SIZE, "IMG_0001.JPG", (3, 7))
    # COLMAP's top-left pixel centre is (0.5, 0.5), like ours: the picks as they are.
    _assert_reprojects(_colmap_project(world, cam), picks, _residuals(result))
    # The projection centre -R^T t is our position.
    centre = -_quaternion_matrix(cam["q"]).T @ cam["t"]
    assert np.allclose(centre, result["position"], rtol=0, atol=1e-12)


def test_colmap_solved_and_mm(solved_case, casa, aerial_mm):
    data, result = solved_case
    world, picks = _arrays(data)
    cam = _parse_colmap(exports.colmap(result, SIZE))
    assert cam["model"] == "RADIAL"
    _assert_reprojects(_colmap_project(world, cam), picks, _residuals(result))
    data, result = casa
    world, picks, res = _mm_pixels(data, result)
    cam = _parse_colmap(exports.colmap(result, CASA_SIZE, pixel_size_mm=CASA_PIXEL_MM))
    assert cam["model"] == "SIMPLE_PINHOLE" and tuple(cam["params"][1:]) == (7680.0, 7680.0)
    _assert_reprojects(_colmap_project(world, cam), picks, res)
    data, result = aerial_mm
    world, picks, res = _mm_pixels(data, result)
    cam = _parse_colmap(exports.colmap(result, CASA_SIZE, pixel_size_mm=CASA_PIXEL_MM))
    assert cam["model"] == "RADIAL"
    _assert_reprojects(_colmap_project(world, cam), picks, res)


def test_colmap_headers_as_colmap_writes_them():
    result = solve_json(_px_input(DISTORTIONS["k1"]))
    files = exports.colmap(result, SIZE)
    assert files["cameras.txt"].startswith(
        "# Camera list with one line of data per camera:\n"
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        "# Number of cameras: 1\n1 SIMPLE_RADIAL 640 480 800.0 "
    )
    assert files["images.txt"].startswith(
        "# Image list with two lines of data per image:\n"
        "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
        "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
        "# Number of images: 1, mean observations per image: 0\n1 "
    )
    assert files["images.txt"].endswith(" 1 photo.jpg\n\n")
    assert files["points3D.txt"] == (
        "# 3D point list with one line of data per point:\n"
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        "# Number of points: 0, mean track length: 0\n"
    )


# --- rotation vector and quaternion (core/geometry/rotation.py, used by the exports) -----------------------


def _axes(rng):
    axes = [np.eye(3)[i] for i in range(3)] + [np.array([1.0, 1.0, 1.0]) / math.sqrt(3)]
    axes += [a / np.linalg.norm(a) for a in rng.normal(size=(4, 3))]
    return axes


def test_rotation_vector_matches_opencv_for_random_rotations():
    rng = np.random.default_rng(2)
    for _ in range(200):
        r = scenes.random_rotation(rng)
        expected, _ = cv2.Rodrigues(r)
        assert np.abs(rotation.rotation_vector(r) - expected.ravel()).max() < 1e-12


@pytest.mark.parametrize("angle", [0.0, 1e-300, 1e-15, 1e-10, 1e-6, 1e-3])
def test_rotation_vector_near_zero(angle):
    assert np.array_equal(rotation.rotation_vector(np.eye(3)), np.zeros(3))
    for axis in _axes(np.random.default_rng(3)):
        r, _ = cv2.Rodrigues(axis * angle)
        v = rotation.rotation_vector(r)
        assert np.allclose(v, axis * angle, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("gap", [0.0, 1e-12, 1e-9, 1e-6, 1e-3])
def test_rotation_vector_near_pi(gap):
    angle = math.pi - gap
    for axis in _axes(np.random.default_rng(4)):
        # R = 2 a a^T - I at exactly pi; Rodrigues' formula otherwise.
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        r = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
        v = rotation.rotation_vector(r)
        assert np.linalg.norm(v) <= math.pi + 1e-15
        assert abs(np.linalg.norm(v) - angle) < 1e-12
        back, _ = cv2.Rodrigues(v)
        assert np.abs(back - r).max() < 1e-12
        if gap > 0:  # below pi the sign of the axis is determined
            assert np.allclose(v, axis * angle, atol=1e-12)


def test_quaternion_rebuilds_the_matrix_on_every_branch():
    rng = np.random.default_rng(6)
    rotations = [scenes.random_rotation(rng) for _ in range(200)]
    rotations += [np.diag(d) for d in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))]
    for r in rotations:
        q = rotation.quaternion_from_matrix(r)
        assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-15
        assert np.abs(_quaternion_matrix(q) - r).max() < 1e-14


# --- JSON report and write ------------------------------------------------------------------------


def test_json_report(px_case):
    _, data, result = px_case
    before = json.dumps(result)
    report = exports.json_report(result, names_world=data["points"])
    assert json.dumps(result) == before  # the result is left as it was
    assert report["format"] == "photo_resection.report/1"
    assert "camera-to-world" in report["conventions"] and "(0.5, 0.5)" in report["conventions"]
    for key, value in result.items():
        if key != "residuals":
            assert report[key] == value
    for entry, point in zip(report["residuals"], data["points"]):
        assert entry["name"] == point["name"] and entry["world"] == point["world"]
    json.dumps(report, allow_nan=False)
    by_name = exports.json_report(result, {"P1": (1, 2, 3)})
    assert by_name["residuals"][1]["world"] == [1.0, 2.0, 3.0] and "world" not in by_name["residuals"][0]


def test_write_every_format(tmp_path):
    result = solve_json(_px_input(DISTORTIONS["k1k2"]))
    (p,) = exports.write(result, tmp_path / "report.json", "json")
    assert json.loads(p.read_text())["format"] == "photo_resection.report/1"
    (p,) = exports.write(result, tmp_path / "cam.yml", "opencv-yaml", image_size=SIZE)
    assert _read_opencv(p)["size"] == SIZE
    (p,) = exports.write(result, tmp_path / "cam.json", "opencv-json", image_size=SIZE)
    assert json.loads(p.read_text())["camera_matrix"]["rows"] == 3
    assert _read_opencv(p)["size"] == SIZE
    written = exports.write(result, tmp_path / "sparse" / "0", "colmap", image_size=SIZE, image_name="a.png")
    assert sorted(q.name for q in written) == ["cameras.txt", "images.txt", "points3D.txt"]
    assert _parse_colmap({q.name: q.read_text() for q in written})["name"] == "a.png"
    # The size stored in the result is used when none is given.
    assert exports.opencv(dict(result, image_size=[640, 480]))["image_width"] == 640


def test_errors(casa, tmp_path):
    result = solve_json(_px_input(DISTORTIONS["none"]))
    with pytest.raises(ResectionError, match="unknown export format 'ply'"):
        exports.write(result, tmp_path / "x", "ply", image_size=SIZE)
    with pytest.raises(ResectionError, match="needs image_size"):
        exports.opencv(result)
    with pytest.raises(ResectionError, match="needs image_size"):
        exports.write(result, tmp_path / "colmap", "colmap")
    assert not (tmp_path / "colmap").exists()  # nothing written on error
    with pytest.raises(ResectionError, match="needs image_size"):
        exports.write(result, tmp_path / "c.yml", "opencv-yaml")
    with pytest.raises(ResectionError, match="whole numbers"):
        exports.opencv(result, (640.5, 480))
    with pytest.raises(ResectionError, match="width, height"):
        exports.opencv(result, (640,))
    with pytest.raises(ResectionError, match="disagrees"):
        exports.opencv(dict(result, image_size=[640, 480]), (800, 600))
    with pytest.raises(ResectionError, match="'mm' results only"):
        exports.opencv(result, SIZE, pixel_size_mm=0.01)
    with pytest.raises(ResectionError, match="without spaces"):
        exports.colmap(result, SIZE, "my photo.jpg")
    with pytest.raises(ResectionError, match="camera_id"):
        exports.colmap(result, SIZE, camera_id=0)
    _, mm = casa
    with pytest.raises(ResectionError, match="needs pixel_size_mm"):
        exports.opencv(mm, CASA_SIZE)
    with pytest.raises(ResectionError, match="needs pixel_size_mm"):
        exports.write(mm, tmp_path / "sparse", "colmap", image_size=CASA_SIZE)
    for bad in (0.0, -0.015, math.nan, True):
        with pytest.raises(ResectionError, match="pixel_size_mm must be a positive number"):
            exports.opencv(mm, CASA_SIZE, pixel_size_mm=bad)
    with pytest.raises(ResectionError, match="needs image_size"):
        exports.opencv(mm, pixel_size_mm=CASA_PIXEL_MM)
