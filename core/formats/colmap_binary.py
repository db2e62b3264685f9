# SPDX-License-Identifier: GPL-3.0-or-later
"""COLMAP's binary model (cameras.bin, images.bin, points3D.bin), read as the lines of its text model.

COLMAP writes a binary model by default (``sparse/0``). Its records hold what the text model's lines
hold, field for field, so they are turned into the fields of those lines here (ids and counts as their
text, every float64 as a Python float: the value its ``repr`` in a text model reads back as) and
colmap_text.py reads and checks both forms alike. A model holds millions of POINTS2D: their fields are
built from whole arrays (``tolist``), one record at a time.

The layout, little-endian, as COLMAP's src/colmap/scene/reconstruction_io.cc writes it:

- cameras.bin: uint64 count; per camera uint32 CAMERA_ID, int32 MODEL_ID, uint64 WIDTH, uint64 HEIGHT,
  float64 PARAMS[] (their number fixed by the model);
- images.bin: uint64 count; per image uint32 IMAGE_ID, float64 QW QX QY QZ TX TY TZ, uint32 CAMERA_ID,
  NAME ending in a zero byte, uint64 POINTS2D count, then per point float64 X, Y and int64 POINT3D_ID
  (-1: none);
- points3D.bin: uint64 count; per point uint64 POINT3D_ID, float64 X Y Z, uint8 R G B, float64 ERROR,
  uint64 track length, then per element uint32 IMAGE_ID and uint32 POINT2D_IDX.
"""

import struct

import numpy as np

from ..errors import ResectionError

# COLMAP's model ids (src/colmap/sensor/models.h): name and number of parameters.
MODEL_IDS = {
    0: ("SIMPLE_PINHOLE", 3),
    1: ("PINHOLE", 4),
    2: ("SIMPLE_RADIAL", 4),
    3: ("RADIAL", 5),
    4: ("OPENCV", 8),
    5: ("OPENCV_FISHEYE", 8),
    6: ("FULL_OPENCV", 12),
    7: ("FOV", 5),
    8: ("SIMPLE_RADIAL_FISHEYE", 4),
    9: ("RADIAL_FISHEYE", 5),
    10: ("THIN_PRISM_FISHEYE", 12),
    11: ("RAD_TAN_THIN_PRISM_FISHEYE", 16),
    # Models of newer COLMAP releases (ids as in pycolmap 4.2.1).
    12: ("SIMPLE_DIVISION", 4),
    13: ("DIVISION", 5),
    14: ("SIMPLE_FISHEYE", 3),
    15: ("FISHEYE", 4),
    16: ("EUCM", 6),
    17: ("EQUIRECTANGULAR", 2),
}
_CAMERA = struct.Struct("<IiQQ")  # COLMAP's ids (camera_t, image_t, point2D_t) are unsigned
_IMAGE = struct.Struct("<I7dI")
_POINT = struct.Struct("<Q3d3Bd")
_COUNT = struct.Struct("<Q")
_POINT2D = np.dtype([("x", "<f8"), ("y", "<f8"), ("id", "<i8")])
_TRACK = np.dtype([("image", "<u4"), ("index", "<u4")])
MAX_NAME = 4096  # bytes of an image name: a longer one is a damaged file, not a path


class _Reader:
    """Sequential reads from the bytes of one file; a read past the end is a damaged file."""

    def __init__(self, data, path):
        self.data, self.path, self.at = data, path, 0

    def take(self, fmt):
        if self.at + fmt.size > len(self.data):
            raise self.cut()
        values = fmt.unpack_from(self.data, self.at)
        self.at += fmt.size
        return values

    def array(self, dtype, count):
        if count > (len(self.data) - self.at) // dtype.itemsize:
            raise self.cut()
        out = np.frombuffer(self.data, dtype, count, self.at)
        self.at += count * dtype.itemsize
        return out

    def doubles(self, count):
        return self.array(np.dtype("<f8"), count)

    def name(self):
        end = self.data.find(b"\0", self.at, self.at + MAX_NAME)
        if end < 0:
            raise self.cut()
        raw, self.at = self.data[self.at : end], end + 1
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ResectionError(f"{self.path}: an image name at byte {self.at} is not UTF-8") from None

    def cut(self):
        return ResectionError(f"{self.path} is cut short or damaged (at byte {self.at} of {len(self.data)})")

    def count(self, smallest):
        """A record count, which the file's size must be able to hold at `smallest` bytes each."""
        (n,) = self.take(_COUNT)
        if n > (len(self.data) - self.at) // smallest:
            raise ResectionError(
                f"{self.path} says it holds {n} records, more than its {len(self.data)} bytes can: "
                "it is cut short or damaged"
            )
        return n

    def end(self):
        if self.at != len(self.data):
            raise ResectionError(
                f"{self.path} has {len(self.data) - self.at} bytes after its last record: it is damaged"
            )


def camera_lines(data, path):
    """cameras.txt's lines (record number, fields) of the bytes of cameras.bin."""
    r, lines = _Reader(data, path), []
    for k in range(r.count(_CAMERA.size)):
        cam_id, model_id, width, height = r.take(_CAMERA)
        if model_id not in MODEL_IDS:
            raise ResectionError(
                f"{path} record {k + 1}: camera {cam_id} has the unknown model id {model_id}"
            )
        model, n_params = MODEL_IDS[model_id]
        params = r.doubles(n_params)
        lines.append((k + 1, [str(cam_id), model, str(width), str(height), *params.tolist()]))
    r.end()
    return lines


def _points2d(points):
    """The fields X, Y, POINT3D_ID, ... of a POINTS2D line, of their records."""
    fields = [None] * (3 * len(points))
    fields[0::3] = points["x"].tolist()
    fields[1::3] = points["y"].tolist()
    fields[2::3] = map(str, points["id"].tolist())
    return fields


def image_lines(data, path):
    """images.txt's two lines per image (record number, fields) of the bytes of images.bin, one image
    at a time (the fields of all would take more memory than the file)."""
    r = _Reader(data, path)
    for k in range(r.count(_IMAGE.size + 1 + _COUNT.size)):
        image_id, *q_t, cam_id = r.take(_IMAGE)
        name = r.name()
        if not name.strip() or "\n" in name or "\r" in name:
            # Any other name is kept exactly (blanks too), as COLMAP's binary reader keeps it.
            raise ResectionError(
                f"{path} record {k + 1}: image {image_id} has the name {name!r}: no file is named so"
            )
        (n,) = r.take(_COUNT)
        points = r.array(_POINT2D, n)
        yield k + 1, [str(image_id), *q_t, str(cam_id), name]
        yield k + 1, _points2d(points)
    r.end()


def point_lines(data, path):
    """points3D.txt's lines (record number, fields) of the bytes of points3D.bin, one at a time."""
    r = _Reader(data, path)
    for k in range(r.count(_POINT.size + _COUNT.size)):
        pid, x, y, z, red, green, blue, error = r.take(_POINT)
        (n,) = r.take(_COUNT)
        track = r.array(_TRACK, n)  # IMAGE_ID, POINT2D_IDX pairs: as uint32 in a row, the TRACK[] fields
        fields = [str(pid), x, y, z, str(red), str(green), str(blue), error]
        fields += map(str, track.view("<u4").tolist())
        yield k + 1, fields
    r.end()


READERS = {"cameras.bin": camera_lines, "images.bin": image_lines, "points3D.bin": point_lines}
