# SPDX-License-Identifier: GPL-3.0-or-later
"""Exports of a solved camera: a self-describing JSON report, OpenCV (YAML / JSON) and COLMAP text.

Every function takes the output dict of :func:`core.solve_json` and returns plain data or text; only
:func:`write` touches the file system. Conventions of the targets, against ours (README, Conventions):

- **Our result**: ``rotation`` is camera-to-world with camera axes x right, y up, z backwards; "px"
  has its origin at the image's top-left corner, v down, and the centre of the top-left pixel at
  (0.5, 0.5); "mm" is the photo frame, x right, y up, origin at the fiducial centre.
- **OpenCV**: camera x right, y down, z forward; ``rvec``, ``tvec`` map world to camera,
  ``x_cam = R_cv X + t`` with ``R_cv = diag(1, -1, -1) rotation^T`` and ``t = -R_cv position``.
  OpenCV puts pixel (0, 0) at the *centre* of the top-left pixel, so its principal point is ours
  minus half a pixel: ``cx = u0 - 0.5``, ``cy = v0 - 0.5`` (the focal length is unchanged).
  Its distortion ``[k1, k2, p1, p2, k3]`` is the same Brown polynomial in coordinates divided by the
  focal length as ours; the tangential terms p1, p2 are zero.
- **COLMAP**: the same camera frame as OpenCV (quaternion QW QX QY QZ, Hamilton, and translation,
  world to camera), but the centre of the top-left pixel is (0.5, 0.5), as ours: no offset. The
  camera model is the simplest that represents the camera exactly (see :func:`colmap_model`).

A "mm" result is converted to pixels with ``pixel_size_mm`` and ``image_size``, the fiducial centre
being the image centre: ``u = w / 2 + x / pixel_size_mm``, ``v = h / 2 - y / pixel_size_mm`` (y up in
mm, v down in pixels: :func:`core.geometry.interior.photo_to_pixel` of the photo coordinates in pixels); the
focal length becomes ``focal_length / pixel_size_mm``, the distortion coefficients are unit-free and
stay as they are.
"""

import contextlib
import copy
import json
import math
import numbers
import os
from pathlib import Path

import numpy as np

from ..errors import ResectionError
from ..geometry import interior, rotation

REPORT_FORMAT = "photo_resection.report/1"
FORMATS = ("json", "opencv-yaml", "opencv-json", "colmap")
# Our camera axes (y up, z backwards) -> OpenCV's and COLMAP's (y down, z forward).
FLIP = np.diag([1.0, -1.0, -1.0])

CONVENTIONS = """\
World: the right-handed frame of the control points, in their units.
Image 'px': origin at the top-left corner of the image, u right, v down, in pixels; the centre of the \
top-left pixel is (0.5, 0.5). Image 'mm': photo coordinates, x right, y up, origin at the fiducial \
centre.
Camera frame: x right, y up, z backwards; the camera looks along -z (Blender's camera).
rotation: 3x3 camera-to-world, rows listed; its columns are the camera's x, y, z axes in world \
coordinates. position: the projection centre in world coordinates.
omega_phi_kappa: degrees, world-to-image matrix M = R3(kappa) R2(phi) R1(omega) = rotation transposed.
focal_length and principal_point: in image units of the image convention above.
distortion: Brown's radial model x_d = x_u (1 + k1 r^2 + k2 r^4 + k3 r^6) in image coordinates \
reduced to the principal point and divided by the focal length.
residuals: observed minus computed, in image units and the image axes above ('px': v down)."""


def _plain(value):
    """JSON-ready copy: numpy scalars and arrays become Python numbers and lists."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def json_report(result, names_world=None):
    """The result as a self-describing report: ``format``, ``conventions`` text, then every result key.

    names_world, optional: the world coordinates of the points, either a mapping name -> [X, Y, Z] or
    the input's ``points`` list; each residual entry then also gets its ``world``.
    """
    report = {"format": REPORT_FORMAT, "conventions": CONVENTIONS}
    report.update(_plain(copy.deepcopy(result)))
    if names_world is not None:
        if not isinstance(names_world, dict):
            names_world = {p["name"]: p["world"] for p in names_world}
        for entry in report.get("residuals", []):
            if entry["name"] in names_world:
                entry["world"] = [float(x) for x in names_world[entry["name"]]]
    return report


def _image_size(result, image_size, what):
    """[width, height] in whole pixels, from the argument or the result; explicit and stored must agree."""
    stored = result.get("image_size")
    if image_size is None:
        image_size = stored
    if image_size is None:
        raise ResectionError(
            f"the {what} export needs image_size [width, height] in pixels; the result does not hold it"
        )
    if (
        not isinstance(image_size, (list, tuple, np.ndarray))
        or len(image_size) != 2
        or any(isinstance(v, bool) or not isinstance(v, numbers.Real) for v in image_size)
    ):
        raise ResectionError(f"image_size must be [width, height] in pixels, got {image_size!r}")
    w, h = (float(v) for v in image_size)
    if not (w > 0 and h > 0 and w.is_integer() and h.is_integer()):
        raise ResectionError(f"image_size must be two positive whole numbers of pixels, got {image_size!r}")
    if stored is not None and [float(v) for v in stored] != [w, h]:
        raise ResectionError(f"image_size {list(image_size)} disagrees with the result's {list(stored)}")
    return int(w), int(h)


def _finite(values, what):
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ResectionError(f"the result's {what} is not finite: {values!r}")
    return a


def pixel_camera(result, image_size=None, pixel_size_mm=None, what="OpenCV"):
    """The camera in our pixel convention: dict with ``size`` (w, h), ``focal`` (px), ``principal_point``
    (u0, v0; top-left pixel centre at (0.5, 0.5)), ``k`` (k1, k2, k3), ``R_cv`` and ``t`` (world to the
    OpenCV/COLMAP camera frame)."""
    units = result.get("image_units")
    size = _image_size(result, image_size, what)
    focal = float(_finite(result["focal_length"], "focal_length"))
    pp = _finite(result["principal_point"], "principal_point")
    if units == "px":
        if pixel_size_mm is not None:
            raise ResectionError("pixel_size_mm applies to 'mm' results only; this result is in pixels")
    elif units == "mm":
        if pixel_size_mm is None:
            raise ResectionError(
                f"the {what} export of a 'mm' result needs pixel_size_mm (the pixel pitch in mm) and "
                "image_size, to put the photo coordinates into pixels"
            )
        if (
            isinstance(pixel_size_mm, bool)
            or not isinstance(pixel_size_mm, numbers.Real)
            or not (math.isfinite(pixel_size_mm) and pixel_size_mm > 0.0)
        ):
            raise ResectionError(f"pixel_size_mm must be a positive number, got {pixel_size_mm!r}")
        ps = float(pixel_size_mm)
        # The fiducial centre is the image centre; y up in mm is v down in pixels.
        focal = focal / ps
        pp = interior.photo_to_pixel(pp / ps, size)
    else:
        raise ResectionError(f"the result's image_units must be 'mm' or 'px', got {units!r}")
    dist = result.get("distortion") or {}
    k = _finite([dist.get(name, 0.0) for name in ("k1", "k2", "k3")], "distortion")
    rot = _finite(result["rotation"], "rotation")
    if rot.shape != (3, 3) or np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
        raise ResectionError("the result's rotation is not a 3x3 rotation matrix")
    position = _finite(result["position"], "position")
    r_cv = FLIP @ rot.T
    return {
        "size": size,
        "focal": focal,
        "principal_point": pp,
        "k": k,
        "R_cv": r_cv,
        "t": -r_cv @ position,
    }


def opencv(result, image_size=None, pixel_size_mm=None):
    """The camera for OpenCV: ``camera_matrix`` (3x3), ``distortion_coefficients`` [k1, k2, p1, p2, k3],
    ``rvec``, ``tvec`` (world to OpenCV camera), ``image_width``, ``image_height``.

    ``cv2.projectPoints(world, rvec, tvec, camera_matrix, distortion_coefficients)`` then gives OpenCV
    pixels, i.e. our "px" coordinates minus 0.5. A "mm" result needs ``pixel_size_mm`` and
    ``image_size`` (module docstring).
    """
    cam = pixel_camera(result, image_size, pixel_size_mm, "OpenCV")
    f = cam["focal"]
    # OpenCV's pixel (0, 0) is the centre of the top-left pixel, ours is (0.5, 0.5).
    cx, cy = (float(c) - 0.5 for c in cam["principal_point"])
    k1, k2, k3 = (float(v) for v in cam["k"])
    return {
        "image_width": cam["size"][0],
        "image_height": cam["size"][1],
        "camera_matrix": [[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]],
        "distortion_coefficients": [k1, k2, 0.0, 0.0, k3],
        "rvec": [float(v) for v in rotation.rotation_vector(cam["R_cv"])],
        "tvec": [float(v) for v in cam["t"]],
    }


# name -> (rows, cols) as OpenCV's calibration samples store them.
_MATRICES = {"camera_matrix": (3, 3), "distortion_coefficients": (1, 5), "rvec": (3, 1), "tvec": (3, 1)}


def _flat(value):
    return [float(x) for x in np.ravel(np.asarray(value, dtype=float))]


def opencv_yaml(result, image_size=None, pixel_size_mm=None):
    """:func:`opencv` as OpenCV FileStorage YAML (read it with ``cv2.FileStorage(path, READ)``)."""
    cv = opencv(result, image_size, pixel_size_mm)
    lines = [
        "%YAML:1.0",
        "---",
        "# Photo Resection camera. rvec, tvec: world to camera (x right, y down, z forward);",
        "# pixel (0, 0) is the centre of the top-left pixel.",
        f"image_width: {cv['image_width']}",
        f"image_height: {cv['image_height']}",
    ]
    for name, (rows, cols) in _MATRICES.items():
        # repr is the shortest text that reads back to the same double.
        data = ", ".join(repr(x) for x in _flat(cv[name]))
        lines += [
            f"{name}: !!opencv-matrix",
            f"   rows: {rows}",
            f"   cols: {cols}",
            "   dt: d",
            f"   data: [ {data} ]",
        ]
    return "\n".join(lines) + "\n"


def opencv_json(result, image_size=None, pixel_size_mm=None):
    """:func:`opencv` as JSON, in FileStorage's JSON layout (matrices as ``{"type_id": "opencv-matrix",
    "rows", "cols", "dt", "data"}``), so both ``json.loads`` and ``cv2.FileStorage`` read it."""
    cv = opencv(result, image_size, pixel_size_mm)
    doc = {"image_width": cv["image_width"], "image_height": cv["image_height"]}
    for name, (rows, cols) in _MATRICES.items():
        data = _flat(cv[name])
        doc[name] = {"type_id": "opencv-matrix", "rows": rows, "cols": cols, "dt": "d", "data": data}
    return json.dumps(doc, indent=4) + "\n"


def colmap_model(k):
    """The simplest COLMAP model that holds focal length f, principal point and radial k1, k2, k3 exactly.

    Every COLMAP model has a principal point; fx = fy here, so PINHOLE and OPENCV are never needed:
    no distortion -> SIMPLE_PINHOLE; k1 only -> SIMPLE_RADIAL; k1, k2 -> RADIAL; k3 -> FULL_OPENCV
    (the only one with k3; its rational denominator k4-k6 and tangential p1, p2 are zero). Returns the
    model name and the parameter list after f, cx, cy ... as the model orders them.
    """
    k1, k2, k3 = (float(v) for v in k)
    if k3 != 0.0:
        return "FULL_OPENCV", [k1, k2, 0.0, 0.0, k3, 0.0, 0.0, 0.0]
    if k2 != 0.0:
        return "RADIAL", [k1, k2]
    if k1 != 0.0:
        return "SIMPLE_RADIAL", [k1]
    return "SIMPLE_PINHOLE", []


def _positive_int(value, what):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ResectionError(f"{what} must be a positive whole number, got {value!r}")
    return int(value)


def colmap(result, image_size=None, image_name="photo.jpg", camera_id=1, image_id=1, pixel_size_mm=None):
    """COLMAP's text model: ``{"cameras.txt": ..., "images.txt": ..., "points3D.txt": ...}``.

    images.txt holds the world-to-camera pose in COLMAP's camera frame (= OpenCV's) and an empty
    POINTS2D line; points3D.txt holds the headers only. COLMAP's pixel convention is ours.
    """
    camera_id = _positive_int(camera_id, "camera_id")
    image_id = _positive_int(image_id, "image_id")
    if not isinstance(image_name, str) or not image_name or any(c.isspace() for c in image_name):
        # COLMAP reads the name as one space-separated field.
        raise ResectionError(f"the COLMAP image name must be non-empty, without spaces, got {image_name!r}")
    cam = pixel_camera(result, image_size, pixel_size_mm, "COLMAP")
    model, extra = colmap_model(cam["k"])
    w, h = cam["size"]
    f = cam["focal"]
    params = [f, *(float(c) for c in cam["principal_point"])]
    if model == "FULL_OPENCV":
        params = [f, *params]  # fx, fy, cx, cy
    params += extra
    q = rotation.quaternion_from_matrix(cam["R_cv"])
    t = cam["t"]
    cameras = (
        "# Camera list with one line of data per camera:\n"
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        "# Number of cameras: 1\n"
        f"{camera_id} {model} {w} {h} {' '.join(repr(float(p)) for p in params)}\n"
    )
    pose = " ".join(repr(float(v)) for v in (*q, *t))
    images = (
        "# Image list with two lines of data per image:\n"
        "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
        "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
        "# Number of images: 1, mean observations per image: 0\n"
        f"{image_id} {pose} {camera_id} {image_name}\n"
        "\n"
    )
    points = (
        "# 3D point list with one line of data per point:\n"
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        "# Number of points: 0, mean track length: 0\n"
    )
    return {"cameras.txt": cameras, "images.txt": images, "points3D.txt": points}


COLMAP_FILES = ("cameras.txt", "images.txt", "points3D.txt")
# A model's other files: COLMAP (and colmap_text.read) take a complete binary model before the text
# one, and COLMAP 3.12's rigs and frames give cameras and poses of their own, so a text model written
# over a model leaves none of them behind.
COLMAP_OTHER_FILES = (
    "cameras.bin",
    "images.bin",
    "points3D.bin",
    "rigs.txt",
    "frames.txt",
    "rigs.bin",
    "frames.bin",
)
# A folder holding any of these already holds a COLMAP model.
COLMAP_MODEL_FILES = (*COLMAP_FILES, *COLMAP_OTHER_FILES)


def write_colmap(files):
    """write_files of a text model's files (colmap_folder), then the folder's other model files
    removed (they exist only where overwriting was confirmed)."""
    write_files(files)
    folder = next(iter(files)).parent
    for name in COLMAP_OTHER_FILES:
        stale = folder / name
        try:
            if stale.is_file():
                stale.unlink()
        except OSError as exc:
            raise ResectionError(
                f"wrote the text model in {folder}, but cannot remove the old {name} ({_reason(exc)}), "
                "which COLMAP would read instead: remove it"
            ) from None


def target_path(path_or_folder):
    if isinstance(path_or_folder, bytes) or not isinstance(path_or_folder, (str, os.PathLike)):
        raise ResectionError(f"the export path must be a file or folder name, got {path_or_folder!r}")
    text = os.fspath(path_or_folder)
    if not text.strip():
        raise ResectionError("the export path is empty: give a file name (or, for COLMAP, a folder)")
    if "\0" in text:
        raise ResectionError("the export path contains a NUL character")
    return Path(text)


def check_folder(path):
    """ResectionError unless the folder that is to hold the file `path` is there."""
    folder = path.parent
    if folder.is_dir():
        return
    if folder.exists():
        raise ResectionError(f"cannot write {path}: {folder} is a file, not a folder")
    raise ResectionError(f"cannot write {path}: the folder {folder} does not exist")


def _reason(exc):
    return exc.strerror or str(exc) if isinstance(exc, OSError) else str(exc)


def write_files(files):
    """Write {path: text}, each to a temporary file beside it first, then moved into place, so a full
    disk or a refused permission leaves every existing file as it was. OSError -> ResectionError."""
    temps = []
    current = None
    try:
        for path, text in files.items():
            current = path
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            temps.append(tmp)
            with open(tmp, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
        for tmp, path in zip(temps, files):
            current = path
            os.replace(tmp, path)
    except OSError as exc:
        raise ResectionError(f"cannot write {current}: {_reason(exc)}") from None
    finally:
        for tmp in temps:
            with contextlib.suppress(OSError):
                tmp.unlink()


def write(
    result,
    path_or_folder,
    fmt,
    image_size=None,
    image_name="photo.jpg",
    pixel_size_mm=None,
    overwrite=False,
):
    """Write one export: fmt "json" (the report), "opencv-yaml", "opencv-json" (one file at the path) or
    "colmap" (a folder with cameras.txt, images.txt, points3D.txt). Returns the paths written.

    An existing file, or a folder that already holds a COLMAP model, is replaced only with
    ``overwrite=True`` (e.g. after a file browser asked). Raises ResectionError, before writing
    anything, on an unknown format, a missing image size, an empty path or a refused overwrite, and
    for every file-system error (no permission, a folder where a file should be, a full disk), in
    which case the files already there are left as they were.
    """
    if fmt not in FORMATS:
        raise ResectionError(f"unknown export format {fmt!r}: use one of {', '.join(FORMATS)}")
    path = target_path(path_or_folder)
    try:
        files = _files(result, path, fmt, image_size, image_name, pixel_size_mm, overwrite)
    except OSError as exc:  # e.g. a name too long for the file system
        raise ResectionError(f"cannot write {path}: {_reason(exc)}") from None
    (write_colmap if fmt == "colmap" else write_files)(files)
    return list(files)


def colmap_folder(path, texts, overwrite):
    """{path: text} of a COLMAP text model ({file name: text}) in the folder `path`, created if need be.

    A folder that already holds a COLMAP model (text or binary) is written into only with
    ``overwrite=True`` (write_colmap then removes its other files); a file of that name is refused."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ResectionError(f"{path} is a file: the COLMAP export writes a folder; give a folder name")
    held = [name for name in COLMAP_MODEL_FILES if (path / name).exists()]
    if held and not overwrite:
        raise ResectionError(
            f"the folder {path} already holds a COLMAP model ({', '.join(held)}): choose another "
            "folder, or confirm overwriting it"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResectionError(f"cannot create the folder {path}: {_reason(exc)}") from None
    return {path / name: texts[name] for name in COLMAP_FILES}


def _files(result, path, fmt, image_size, image_name, pixel_size_mm, overwrite):
    """{path: text} of one export, after every check that can refuse it."""
    if fmt == "colmap":
        texts = colmap(result, image_size, image_name, pixel_size_mm=pixel_size_mm)
        files = colmap_folder(path, texts, overwrite)
    else:
        if fmt == "json":
            text = json.dumps(json_report(result), indent=2) + "\n"
        elif fmt == "opencv-yaml":
            text = opencv_yaml(result, image_size, pixel_size_mm)
        else:
            text = opencv_json(result, image_size, pixel_size_mm)
        if path.is_dir():
            raise ResectionError(f"{path} is a folder: give a file name for the {fmt} export")
        if path.exists() and not path.is_file():
            raise ResectionError(f"{path} is not a regular file: give a file name for the {fmt} export")
        if path.exists() and not overwrite:
            raise ResectionError(f"{path} already exists: choose another name, or confirm overwriting it")
        check_folder(path)
        files = {path: text}
    return files
