# SPDX-License-Identifier: GPL-3.0-or-later
"""Interior orientation and image coordinates: the one conversion between pixel, photo and camera frames.

Frames
------
- pixel ("px"): origin at the top-left corner of the image, u right, v down, in pixels; the centre of
  the top-left pixel is (0.5, 0.5).
- photo ("mm", or pixels re-expressed): x right, y up, origin at the fiducial centre (for "px": the
  image centre), in image units. Internally the core works in this frame only.
- camera: x right, y up, z backwards; the camera looks along -z. A point at photo coordinates (x, y)
  lies on the ray (x - x0, y - y0, -c), where c is the principal distance and (x0, y0) the principal
  point in the photo frame.
"""

import numpy as np


def pixel_to_photo(points_px, image_size):
    """(u, v) pixels, top-left origin, v down -> (x, y) photo frame, image-centre origin, y up."""
    p = np.asarray(points_px, dtype=float)
    w, h = image_size
    return np.stack([p[..., 0] - 0.5 * w, 0.5 * h - p[..., 1]], axis=-1)


def photo_to_pixel(points_photo, image_size):
    """Inverse of :func:`pixel_to_photo`."""
    p = np.asarray(points_photo, dtype=float)
    w, h = image_size
    return np.stack([p[..., 0] + 0.5 * w, 0.5 * h - p[..., 1]], axis=-1)


def photo_vectors_to_pixel(vectors_photo):
    """A displacement (residual) in the photo frame -> the same displacement in pixel axes (v down)."""
    v = np.asarray(vectors_photo, dtype=float)
    return np.stack([v[..., 0], -v[..., 1]], axis=-1)


def reduced_coordinates(points_photo, principal_distance, principal_point):
    """Photo coordinates reduced to the principal point and divided by the principal distance.

    The result (x - x0) / c, (y - y0) / c is dimensionless, so the solver works the same way for mm and
    pixel input; residuals are scaled back by c.
    """
    p = np.asarray(points_photo, dtype=float)
    return (p - np.asarray(principal_point, dtype=float)) / principal_distance


def rays(reduced):
    """Unit camera-frame rays (x, y, -1)/norm for reduced photo coordinates, shape (N, 3)."""
    r = np.empty((len(reduced), 3))
    r[:, :2] = reduced
    r[:, 2] = -1.0
    return r / np.sqrt(np.add.reduce(r * r, axis=1))[:, None]  # np.linalg.norm(r, axis=1), its sum
