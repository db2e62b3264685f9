# SPDX-License-Identifier: GPL-3.0-or-later
"""COLMAP's model (cameras, images, points3D: text, or binary through colmap_binary.py) to and from a
block of photos.

COLMAP's camera frame is OpenCV's (x right, y down, z forward) and its images.txt holds the
world-to-camera pose as a Hamilton quaternion QW QX QY QZ and a translation; its pixel convention is
ours (the centre of the top-left pixel is (0.5, 0.5)), and its radial models are Brown's polynomial in
coordinates divided by the focal length, as ours (core/formats/exports.py says the same for one camera, and
owns the conversions used here: FLIP and colmap_model; the quaternion is core/geometry/rotation.py's).

- :func:`read` turns a model into the input of ``adjust_json`` (one lens per COLMAP camera, one photo
  per image, one tie point per 3D point, named ``P<POINT3D_ID>``; add the control points), and gives
  COLMAP's poses and points beside it.
- :func:`write` writes an adjusted block (the input and the output of ``adjust_json``) as a model with
  its tracks, for COLMAP or OpenDroneMap to take over.
Models read: SIMPLE_PINHOLE, PINHOLE and OPENCV with fx = fy, SIMPLE_RADIAL, RADIAL, and FULL_OPENCV
without tangential or rational terms; others are refused by name when an image of the model uses
them (or when the model has no other camera).
"""

import math
import re
from pathlib import Path

import numpy as np

from ..errors import ResectionError
from ..geometry.rotation import quaternion_from_matrix
from ..validation import MAX_COORDINATE, MAX_DISTORTION
from . import colmap_binary
from .bounded_read import read_bounded, size_text
from .exports import FLIP, colmap_folder, colmap_model, write_colmap

FILES = ("cameras.txt", "images.txt", "points3D.txt")
# The most bytes one file of a model may hold. A real model of a few thousand photos has an images.txt
# of hundreds of MB (its POINTS2D lines: some 30 bytes a keypoint; images.bin 24 bytes); 1 GiB takes
# those, and stops a runaway file (a log or a disk image named images.txt) before it fills the memory:
# read as text and split into lines it needs several times its size.
MAX_MODEL_BYTES = 1 << 30
# (focal parameters, then the indices of k1, k2, k3 after the principal point, and the indices that
# must be zero: tangential and rational terms), by model.
MODELS = {
    "SIMPLE_PINHOLE": (1, (), ()),
    "PINHOLE": (2, (), ()),
    "SIMPLE_RADIAL": (1, (0,), ()),
    "RADIAL": (1, (0, 1), ()),
    "OPENCV": (2, (0, 1), (2, 3)),
    "FULL_OPENCV": (2, (0, 1, 4), (2, 3, 5, 6, 7)),
}
# Every model name of COLMAP's (colmap_binary.py): those not in MODELS are refused by name.
COLMAP_MODELS = frozenset(name for name, _ in colmap_binary.MODEL_IDS.values())
N_PARAMS = {
    "SIMPLE_PINHOLE": 3,
    "PINHOLE": 4,
    "SIMPLE_RADIAL": 4,
    "RADIAL": 5,
    "OPENCV": 8,
    "FULL_OPENCV": 12,
}


def matrix_from_quaternion(q):
    """Rotation matrix of a unit quaternion (w, x, y, z), Hamilton convention."""
    q = np.asarray(q, dtype=float)
    q = q / np.max(np.abs(q))  # first to the largest component: the norm of huge ones would overflow
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _too_large(path):
    return ResectionError(
        f"{path} is larger than {size_text(MAX_MODEL_BYTES)}, the limit for one file of a COLMAP model "
        "(a model of thousands of photos stays below it): is it the right file?"
    )


def _bytes(path):
    """The bytes of one file of a model, at most MAX_MODEL_BYTES."""
    return read_bounded(path, MAX_MODEL_BYTES, lambda: _too_large(path))


_ASCII_BLANKS = re.compile(r"[ \t\n\r\f\v]+")
# An image line's NAME: the rest of the line after nine fields (a name may hold blanks).
_NAME = re.compile(r"(?:[^ \t]+[ \t]+){9}(.*)")  # the fields as _split splits them


def _split(line):
    """The fields of a stripped line at ASCII blanks: a no-break space or U+202F (in macOS screenshot
    names) is part of a name, as COLMAP reads it."""
    return line.split() if line.isascii() else [f for f in _ASCII_BLANKS.split(line) if f]


def _lines(path, keep_line=False):
    """(line number, fields split at blanks) of every line but comments, with the line itself too when
    keep_line; blank lines kept (an image's POINTS2D line may be empty). As COLMAP's reader, a comment
    is a line whose first non-blank is '#'."""
    raw = _bytes(path)
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark (Windows editors) is no data
    except UnicodeDecodeError:
        raise ResectionError(f"{path} is not UTF-8 text") from None
    lines = ((i + 1, line.strip(" \t\n\r\f\v")) for i, line in enumerate(text.splitlines()))
    # Split a line at a time: the fields of all lines of a large model take several times its size.
    if keep_line:
        return ((number, _split(line), line) for number, line in lines if not line.startswith("#"))
    return ((number, _split(line)) for number, line in lines if not line.startswith("#"))


def _floats(fields, path, number, count=None, limit=MAX_COORDINATE):
    """The numbers of fields: finite, at most `limit` in size (validation.MAX_COORDINATE: no camera or
    point of a model is that large, and the solve refuses them)."""
    try:
        values = list(map(float, fields))
        # float() also reads "3_07" as 307 and other scripts' digits, which no COLMAP writes. The
        # binary reader's numbers are floats already: only text is checked (not turned into text).
        joined = "".join(f for f in fields if type(f) is str)
        if "_" in joined or not joined.isascii():
            raise ValueError
    except ValueError:
        bad = next(f for f in fields if not _is_float(f))
        raise ResectionError(f"{_where(path, number)}: expected numbers, got {bad[:60]!r}") from None
    if count is not None and len(values) != count:
        raise ResectionError(f"{_where(path, number)}: expected {count} numbers, got {len(values)}")
    if not all(map(math.isfinite, values)):
        raise ResectionError(f"{_where(path, number)}: expected {count or len(values)} finite numbers")
    if values and max(map(abs, values)) > limit:
        huge = [f for f, v in zip(fields, values) if abs(v) > limit]
        raise ResectionError(
            f"{_where(path, number)}: the value {str(huge[0])[:30]} is beyond {limit:g}, larger than any "
            "camera or point of a model: the model is damaged"
        )
    return values


def _is_float(text):
    try:
        float(text)
    except ValueError:
        return False
    return not isinstance(text, str) or ("_" not in text and text.isascii())


# A focal length below this share of the image's larger side sees more than 179.7 degrees across.
MIN_FOCAL_SHARE = 1e-3


def _camera(fields, path, number):
    if len(fields) < 4:
        raise ResectionError(f"{_where(path, number)}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]")
    cam_id, model = fields[0], fields[1]
    if model not in MODELS:
        raise ResectionError(
            f"{_where(path, number)}: camera {cam_id} has the model {model}, which has no exact form here "
            f"(supported: {', '.join(MODELS)}): undistort the images in COLMAP first"
        )
    w, h, *params = _floats(fields[2:], path, number, 2 + N_PARAMS[model])
    n_focal, ks, zeros = MODELS[model]
    focal = params[:n_focal]
    if not (w >= 1 and h >= 1 and focal[0] > 0):
        raise ResectionError(
            f"{_where(path, number)}: camera {cam_id} needs a positive width, height and focal length"
        )
    if focal[0] < MIN_FOCAL_SHARE * max(w, h):
        raise ResectionError(
            f"{_where(path, number)}: camera {cam_id} has the focal length {focal[0]:g} px, far too short "
            f"for its {w:g} x {h:g} images (no lens sees 179.7 degrees across): the model is damaged"
        )
    if abs(focal[-1] - focal[0]) > 1e-9 * abs(focal[0]):
        raise ResectionError(
            f"{_where(path, number)}: camera {cam_id} has fx != fy, which this camera model lacks"
        )
    extra = params[n_focal + 2 :]
    if any(extra[i] != 0.0 for i in zeros):
        raise ResectionError(
            f"{_where(path, number)}: camera {cam_id} has tangential or rational distortion terms, which "
            "Brown's radial model here lacks"
        )
    k = [extra[i] for i in ks] + [0.0] * (3 - len(ks))
    if any(abs(v) > MAX_DISTORTION for v in k):
        raise ResectionError(
            f"{_where(path, number)}: camera {cam_id} has radial distortion beyond any lens "
            f"(|k| <= {MAX_DISTORTION:g}): the model is damaged"
        )
    lens = {
        "name": f"camera {cam_id}",
        "focal_length": focal[0],
        "principal_point": params[n_focal : n_focal + 2],
        "distortion": dict(zip(("k1", "k2", "k3"), k)),
    }
    return cam_id, lens, [w, h]


def _where(path, number):
    """A fault's place: the line of a text file, the record of a binary one."""
    return f"{path} {'record' if path.suffix == '.bin' else 'line'} {number}"


def _model_files(folder, form):
    """{text file name: path} of the model's text files (form "txt") or binary ones ("bin"); form None
    takes the binary model when it is complete, as COLMAP's own reader does, else the text model."""
    binary = {f: folder / f.replace(".txt", ".bin") for f in FILES}
    if form is None:
        whole = all(p.is_file() for p in binary.values())
        # Part of a binary model and no text file: name what the binary model lacks.
        some = any(p.is_file() for p in binary.values()) and not any((folder / f).is_file() for f in FILES)
        form = "bin" if whole or some else "txt"
    paths = binary if form == "bin" else {f: folder / f for f in FILES}
    missing = [p.name for p in paths.values() if not p.is_file()]
    if missing:
        kind = "binary" if form == "bin" else "text"
        raise ResectionError(f"{folder} is not a COLMAP {kind} model: {', '.join(missing)} missing")
    return paths


def _model_lines(path, keep_line=False):
    """(line or record number, fields) of the text model's lines of one file, or of the records of
    the binary file when `path` is one (colmap_binary.py: its numbers as the floats their text reads
    as, so both forms go through the one reading and checking below); with keep_line, a third item:
    the text line, or None for a record (whose NAME is one field)."""
    if path.suffix != ".bin":
        return _lines(path, keep_line)
    records = colmap_binary.READERS[path.name](_bytes(path), path)
    return ((number, fields, None) for number, fields in records) if keep_line else records


def read(folder, form=None):
    """(adjust_json input without control, {"photos": {name: {position, rotation}}, "points": {name:
    world}, "notes": [what was left out]}) of the COLMAP model in `folder`: form "txt" (cameras.txt,
    images.txt, points3D.txt), "bin" (cameras.bin, ...), or None, the binary one if it is complete,
    else the text one.
    ResectionError names the file and line (or record) of a fault."""
    folder = Path(folder)
    paths = _model_files(folder, form)
    cameras, refused = {}, {}
    path = paths["cameras.txt"]
    for number, fields in _model_lines(path):
        if fields:
            if fields[0] in cameras or fields[0] in refused:
                raise ResectionError(f"{_where(path, number)}: camera {fields[0]} twice")
            try:
                cam_id, lens, size = _camera(fields, path, number)
            except ResectionError as exc:
                if len(fields) < 2 or fields[1] not in COLMAP_MODELS:
                    raise
                # A camera of COLMAP's that no image of the model uses (a fisheye of images that were
                # not registered) stays out of the way; the first image that uses it is refused.
                refused[fields[0]] = exc
                continue
            cameras[cam_id] = (lens, size)
    if refused and not cameras:  # no camera to read: name the first
        raise next(iter(refused.values()))
    photos, poses, images = [], {}, {}
    path = paths["images.txt"]
    lines = iter(_model_lines(path, keep_line=True))
    duplicated = []  # images that see a 3D point twice
    for number, fields, line in lines:
        if not fields:
            continue
        if len(fields) < 10:
            raise ResectionError(
                f"{_where(path, number)}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"
            )
        q_t = _floats(fields[1:8], path, number, 7)
        cam_id = fields[8]
        # The name exactly as written (blanks in it kept), as the binary model gives it.
        rest = None if line is None or len(fields) == 10 else _NAME.fullmatch(line)
        name = fields[9] if rest is None else rest.group(1)
        if fields[0] in images or name in poses:
            raise ResectionError(f"{_where(path, number)}: image {fields[0]} ({name}) twice")
        if np.linalg.norm(q_t[:4]) < 1e-12:
            raise ResectionError(f"{_where(path, number)}: image {name} has a zero quaternion QW QX QY QZ")
        if cam_id in refused:
            raise refused[cam_id]
        if cam_id not in cameras:
            raise ResectionError(
                f"{_where(path, number)}: image {name} names camera {cam_id}, which "
                f"{paths['cameras.txt'].name} lacks"
            )
        # The POINTS2D line; a file may end without the last image's (empty) one.
        points_number, xs, _ = next(lines, (number + 1, [], None))
        if len(xs) % 3:
            raise ResectionError(
                f"{_where(path, points_number)}: POINTS2D must be triples (X, Y, POINT3D_ID); each image "
                f"has two lines, the second its POINTS2D (empty when it has none): is that of image {name} "
                "missing?"
            )
        ids = xs[2::3]  # the POINT3D_ID of each POINT2D, for the tracks
        images[fields[0]] = (name, ids)
        # The first POINT2D of each 3D point is its pick (read backwards, the first one is kept).
        first = dict(zip(reversed(ids), range(len(ids) - 1, -1, -1)))
        first.pop("-1", None)
        if len(first) < len(ids) - ids.count("-1"):
            duplicated.append(name)
        picked = sorted(first.values())
        uv = _floats([xs[3 * k + j] for k in picked for j in (0, 1)], path, points_number)
        points = [{"name": f"P{ids[k]}", "image": uv[2 * n : 2 * n + 2]} for n, k in enumerate(picked)]
        lens, size = cameras[cam_id]
        if points:
            photos.append(
                {
                    "name": name,
                    "lens": lens["name"],
                    "image_units": "px",
                    "image_size": size,
                    "points": points,
                }
            )
        r_cv = matrix_from_quaternion(q_t[:4])
        rotation = r_cv.T @ FLIP  # cam_to_world: R_cv = FLIP R^T
        poses[name] = {"position": (-r_cv.T @ np.array(q_t[4:])).tolist(), "rotation": rotation.tolist()}
    # tracked: how many (image, point) pairs the tracks give. _check_track makes each one an
    # observation of images.txt, so they all are there exactly when as many as the images' own.
    points, tracked = {}, 0
    path = paths["points3D.txt"]
    for number, fields in _model_lines(path):
        if fields:
            if len(fields) < 8 or len(fields) % 2:
                raise ResectionError(
                    f"{_where(path, number)}: expected POINT3D_ID X Y Z R G B ERROR and TRACK[] pairs"
                )
            if f"P{fields[0]}" in points:
                raise ResectionError(f"{_where(path, number)}: point {fields[0]} twice")
            points[f"P{fields[0]}"] = _floats(fields[1:4], path, number, 3)
            _check_track(fields, images, path, number, paths["images.txt"].name)
            tracked += len(set(fields[8::2]))
    # A partial images.txt or points3D.txt (cut short, or from two models) leaves an observation
    # without its point or a track without its image: the tracks and POINTS2D must agree, both ways.
    for photo in photos:
        lost = [p["name"][1:] for p in photo["points"] if p["name"] not in points]
        if lost:
            raise ResectionError(
                f"{paths['images.txt']}: image {photo['name']} sees the points {', '.join(lost[:5])}, "
                f"which {path.name} lacks (is it complete?)"
            )
    if tracked != sum(len(set(ids) - {"-1"}) for _, ids in images.values()):
        _untracked(images, paths)
    used = {c["lens"] for c in photos}
    lenses = [lens for lens, _ in cameras.values() if lens["name"] in used]
    notes = []
    if duplicated:
        # COLMAP's merged tracks can hold that; one pick of a point per photo is what a block takes.
        notes.append(
            f"{len(duplicated)} image(s) see a 3D point twice ({', '.join(duplicated[:5])}"
            f"{' ...' if len(duplicated) > 5 else ''}): the first observation of each is used, the "
            "others left out"
        )
    block = {"lenses": lenses, "control_points": [], "photos": photos}
    return block, {"photos": poses, "points": points, "notes": notes}


def _untracked(images, paths):
    """Name an image that sees a point whose track leaves it out (read again: rare, so no memory is
    spent on every model for it)."""
    tracked = set()
    for _, fields in _model_lines(paths["points3D.txt"]):
        tracked.update((image_id, fields[0]) for image_id in fields[8::2])
    for image_id, (name, ids) in images.items():
        pid = next(p for p in [*ids, None] if p is None or (p != "-1" and (image_id, p) not in tracked))
        if pid is not None:
            raise ResectionError(
                f"{paths['images.txt']}: image {name} sees the point {pid}, whose track in "
                f"{paths['points3D.txt'].name} leaves the image out (are the files from one model?)"
            )


def _check_track(fields, images, path, number, images_file):
    """Every (IMAGE_ID, POINT2D_IDX) of a point's track must name an image of images_file and an
    observation there of this point."""
    pid = fields[0]
    for image_id, index in zip(fields[8::2], fields[9::2]):
        if image_id not in images:
            raise ResectionError(
                f"{_where(path, number)}: the track of point {pid} names image {image_id}, which "
                f"{images_file} lacks (is it complete?)"
            )
        name, ids = images[image_id]
        # More digits than any count of observations (int() refuses 4300 and more) is no index here.
        digits = index.isascii() and index.isdigit() and len(index.lstrip("0")) <= len(str(len(ids)))
        if not digits or int(index) >= len(ids) or ids[int(index)] != pid:
            raise ResectionError(
                f"{_where(path, number)}: the track of point {pid} names observation {index[:20]} of "
                f"image {name}, which {images_file} does not give to this point (is it complete?)"
            )


def _text(value):
    return repr(float(value))


def write(data, result, folder, overwrite=False):
    """Write the adjusted block (adjust_json's input `data` and output `result`) to `folder` as a
    COLMAP text model; returns the paths written. Photos not oriented are left out; every point with
    a position becomes a 3D point with its track. As for one photo's export (exports.colmap_folder):
    a folder that already holds a model is written into only with ``overwrite=True`` (and then holds
    this model alone: its binary, rigs and frames files are removed), and each file is written whole
    or not at all. Cameras, images and points are numbered from 1 (the block input has names)."""
    folder = Path(folder)
    lens_ids = {lens["name"]: i + 1 for i, lens in enumerate(result["lenses"])}
    oriented = [p for p in result["photos"] if p["oriented"]]
    sizes = {p["name"]: p.get("image_size") for p in data["photos"]}
    picks = {p["name"]: p["points"] for p in data["photos"]}
    for photo in oriented:
        if photo["image_units"] != "px":
            raise ResectionError(f"photo {photo['name']} is in mm: COLMAP needs pixel coordinates")
        if any(c in " \t\n\r\f\v" for c in photo["name"]):  # COLMAP splits its lines at these
            raise ResectionError(f"photo {photo['name']!r}: COLMAP reads an image name without spaces")
    point_ids = {p["name"]: i + 1 for i, p in enumerate(result["points"]) if p["world"] is not None}
    cameras = []
    for lens in result["lenses"]:
        users = [p for p in oriented if p["lens"] == lens["name"]]
        if not users:
            continue
        model, extra = colmap_model([lens["distortion"][k] for k in ("k1", "k2", "k3")])
        f = lens["focal_length"]
        params = ([f, f] if model == "FULL_OPENCV" else [f]) + list(lens["principal_point"]) + extra
        w, h = sizes[users[0]["name"]]
        cameras.append(
            f"{lens_ids[lens['name']]} {model} {int(round(w))} {int(round(h))} "
            + " ".join(_text(p) for p in params)
        )
    images, tracks, errors = [], {}, {}
    for photo in oriented:
        image_id = next(i + 1 for i, p in enumerate(result["photos"]) if p["name"] == photo["name"])
        r = np.array(photo["rotation"])
        r_cv = FLIP @ r.T
        t = -r_cv @ np.array(photo["position"])
        q = quaternion_from_matrix(r_cv)
        images.append(
            f"{image_id} {' '.join(_text(v) for v in (*q, *t))} {lens_ids[photo['lens']]} {photo['name']}"
        )
        residual = {r["name"]: r["image"] for r in photo["residuals"]}
        xs = []
        for k, pt in enumerate(picks[photo["name"]]):
            pid = point_ids.get(pt["name"], -1)
            xs.append(f"{_text(pt['image'][0])} {_text(pt['image'][1])} {pid}")
            if pid != -1:
                tracks.setdefault(pid, []).append(f"{image_id} {k}")
                v = residual.get(pt["name"])
                if v is not None:
                    errors.setdefault(pid, []).append(math.hypot(*v))
        images.append(" ".join(xs))
    points = []
    for p in result["points"]:
        pid = point_ids.get(p["name"])
        if pid is None or pid not in tracks:
            continue
        err = float(np.sqrt(np.mean(np.square(errors[pid])))) if errors.get(pid) else 0.0
        points.append(
            f"{pid} {' '.join(_text(c) for c in p['world'])} 128 128 128 {_text(err)} {' '.join(tracks[pid])}"
        )
    texts = {
        "cameras.txt": "# Camera list with one line of data per camera:\n"
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        f"# Number of cameras: {len(cameras)}\n" + "".join(c + "\n" for c in cameras),
        "images.txt": "# Image list with two lines of data per image:\n"
        "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
        "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
        f"# Number of images: {len(oriented)}\n" + "".join(x + "\n" for x in images),
        "points3D.txt": "# 3D point list with one line of data per point:\n"
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        f"# Number of points: {len(points)}\n" + "".join(x + "\n" for x in points),
    }
    files = colmap_folder(folder, texts, overwrite)
    write_colmap(files)
    return list(files)
