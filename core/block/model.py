# SPDX-License-Identifier: GPL-3.0-or-later
"""The collinearity model of a block: predicted image points of all observations and their derivatives.

For an observation of point P in a photo with station X0, rotation R (cam_to_world) and a lens with
principal distance c, principal point pp and Brown's radial terms k (distortion.py):

    q = R^T (P - X0),   x_u = -q_xy / q_z,   predicted = pp + c * distort(x_u, k),

the same model as the single-photo self-calibration (selfcal.py), in image units. The derivatives
with respect to the station and the local rotation are Boge's, in the closed form of
collinearity.jacobian, here evaluated for every observation at once (each with its own R); since q
depends on P - X0 only, d(predicted)/dP = -d(predicted)/dX0. The lens derivatives are
d/dc = distort(x_u, k), d/dpp = I and d/dk = c * d(distort)/dk (distortion.distort_jacobian).

World coordinates here are the adjustment's centred and scaled ones (lm.py).
"""

from dataclasses import dataclass

import numpy as np

from ..geometry import collinearity, distortion, rotation

# The interior parameters of a lens, in the order of its unknowns.
LENS_PARAMETERS = ("focal_length", "x0", "y0", "k1", "k2", "k3")


@dataclass
class State:
    """Every unknown of the block (scaled world frame for stations and points; image units)."""

    stations: np.ndarray  # (n_photos, 3)
    rotations: np.ndarray  # (n_photos, 3, 3) cam_to_world
    focal: np.ndarray  # (n_lenses,)
    pp: np.ndarray  # (n_lenses, 2) principal point, photo frame
    k: np.ndarray  # (n_lenses, 3)
    points: np.ndarray  # (n_points, 3)

    def copy(self):
        arrays = (self.stations, self.rotations, self.focal, self.pp, self.k, self.points)
        return State(*(a.copy() for a in arrays))

    def interior(self, lens):
        """The six interior values of a lens in the order of LENS_PARAMETERS."""
        return np.concatenate([[self.focal[lens]], self.pp[lens], self.k[lens]])


def camera_coordinates(state, photos, points):
    """q = R^T (P - X0) of every observation (photo index and point position per row), (n, 3)."""
    d = points - state.stations[photos]
    r = state.rotations[photos]
    return d[:, 0:1] * r[:, 0, :] + d[:, 1:2] * r[:, 1, :] + d[:, 2:3] * r[:, 2, :]


def predicted(state, lenses, q):
    """Predicted photo coordinates (n, 2) of camera-frame points q (one lens index per row)."""
    xu = -q[:, :2] / q[:, 2:3]
    k = state.k[lenses].T
    return state.pp[lenses] + state.focal[lenses][:, None] * distortion.distort(xu, k)


def jacobians(state, photos, lenses, q):
    """d(predicted)/d(pose) (n, 2, 6), d/d(lens) (n, 2, 6) and d/d(point) (n, 2, 3) at q."""
    inv_z = 1.0 / q[:, 2]
    x = -q[:, 0] * inv_z
    y = -q[:, 1] * inv_z
    xu = np.stack([x, y], axis=1)
    geo = collinearity.jacobian(q, state.rotations[photos])  # one rotation per row
    k = state.k[lenses].T
    c = state.focal[lenses][:, None]
    d_xu, d_k = distortion.distort_jacobian(xu, k)
    pose = c[:, :, None] * (d_xu[:, :, 0:1] * geo[:, 0:1, :] + d_xu[:, :, 1:2] * geo[:, 1:2, :])
    lens_jac = np.empty((len(q), 2, 6))
    lens_jac[:, :, 0] = distortion.distort(xu, k)
    lens_jac[:, :, 1] = (1.0, 0.0)
    lens_jac[:, :, 2] = (0.0, 1.0)
    lens_jac[:, :, 3:] = c[:, :, None] * d_k
    return pose, lens_jac, -pose[:, :, :3]


def update_rotation(cam_to_world, local):
    """R expm([d]x): the local rotation update of refine.py."""
    return cam_to_world @ rotation.expm_so3(local)
