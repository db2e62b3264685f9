# SPDX-License-Identifier: GPL-3.0-or-later
"""Image projection: world points through a camera onto its photo, and picked points undistorted.

The one projection that the solver's residuals, the Blender overlay and the report image share. It
is made of the core's own pieces, in this order:

1. camera coordinates q = M (P - X0), M = cam_to_world^T (collinearity.py; in front when q_z < 0);
2. reduced photo coordinates x_u = -q_xy / q_z (collinearity.py: Boge's collinearity equations);
3. Brown's radial distortion x_d = x_u (1 + k1 r^2 + k2 r^4 + k3 r^6) (distortion.py);
4. photo coordinates p + c x_d, with the principal point p and the principal distance c
   (interior.py), and for pixels the photo frame -> pixel conversion of interior.py.

The ``*_undistorted`` functions run steps 4 and 3 backwards: where a camera of the same principal
distance and point but without distortion sees what the photo shows at a given point (Blender's
undistorted photo is that camera's view).

Names: ``points_world`` (N, 3); ``station`` (3,); ``cam_to_world`` (3, 3), the camera's axes as
columns (Blender's camera frame: x right, y up, looking along -z); ``principal_distance`` c and
``principal_point`` in the image units of the frame (photo frame: x right, y up, centre origin;
pixel frame: top-left origin, v down, see interior.py); ``image_size`` (width, height) in pixels;
``k`` (k1, k2, k3).
"""

import numpy as np

from . import collinearity, distortion, interior


def world_to_photo(points_world, station, cam_to_world, principal_distance, principal_point, k):
    """Photo coordinates (x, y) where the camera sees each world point, shape (N, 2); NaN for a point
    behind the camera or in its plane (q_z >= 0), which no photo shows.

    >>> import numpy as np
    >>> world_to_photo([[1.0, 0.5, -10.0], [0.0, 0.0, 1.0]], [0, 0, 0], np.eye(3), 800.0, (0, 0), (0, 0, 0))
    array([[80., 40.],
           [nan, nan]])
    """
    world = np.asarray(points_world, dtype=float).reshape(-1, 3)
    q = collinearity.camera_coordinates(world, np.asarray(station, dtype=float), np.asarray(cam_to_world))
    out = np.full((len(world), 2), np.nan)
    front = q[:, 2] < 0.0
    if np.any(front):
        seen = distortion.distort(collinearity.project(q[front]), np.asarray(k, dtype=float).reshape(3))
        out[front] = np.asarray(principal_point, dtype=float) + principal_distance * seen
    return out


def photo_to_undistorted(points_photo, principal_distance, principal_point, k):
    """The photo coordinates (N, 2) at which the distortion-free camera sees what the photo shows at
    `points_photo` (N, 2): the inverse of the distortion step of world_to_photo."""
    pp = np.asarray(principal_point, dtype=float)
    photo = np.asarray(points_photo, dtype=float).reshape(-1, 2)
    seen = interior.reduced_coordinates(photo, principal_distance, pp)
    return pp + principal_distance * distortion.undistort(seen, np.asarray(k, dtype=float).reshape(3))


def world_to_pixel(points_world, station, cam_to_world, principal_distance, principal_point, image_size, k):
    """world_to_photo in the pixel frame: principal distance and point in pixels, result (u, v).

    >>> import numpy as np
    >>> world_to_pixel([[1.0, 0.5, -10.0]], [0, 0, 0], np.eye(3), 800.0, (320, 240), (640, 480), (0, 0, 0))
    array([[400., 200.]])
    """
    pp_photo = interior.pixel_to_photo(principal_point, image_size)
    photo = world_to_photo(points_world, station, cam_to_world, principal_distance, pp_photo, k)
    return interior.photo_to_pixel(photo, image_size)


def pixel_to_undistorted(points_px, principal_distance, principal_point, image_size, k):
    """photo_to_undistorted in the pixel frame: picked pixels (N, 2) -> the undistorted photo's pixels.

    >>> import numpy as np
    >>> args = [[1.0, 0.5, -10.0]], [0, 0, 0], np.eye(3), 800.0, (320, 240), (640, 480)
    >>> seen = world_to_pixel(*args, (0.1, 0, 0))  # 0.125 % further out: r^2 = 0.0125
    >>> seen
    array([[400.1 , 199.95]])
    >>> bool(np.allclose(pixel_to_undistorted(seen, 800.0, (320, 240), (640, 480), (0.1, 0, 0)),
    ...                  world_to_pixel(*args, (0, 0, 0))))
    True
    """
    pp_photo = interior.pixel_to_photo(principal_point, image_size)
    photo = interior.pixel_to_photo(np.asarray(points_px, dtype=float).reshape(-1, 2), image_size)
    return interior.photo_to_pixel(photo_to_undistorted(photo, principal_distance, pp_photo, k), image_size)
