# SPDX-License-Identifier: GPL-3.0-or-later
"""The block as arrays: lenses, photos, points and the image observations that tie them together.

Glossary
--------
- control point: a point with a known world position, fixed (``CONTROL``) or with a standard
  deviation (``WEIGHTED``: its position is an unknown with that prior).
- tie point (``TIE``): a point whose name is not a control point; its world position is unknown and
  found from the photos that see it.
- observation: one image point of one point in one photo, in the photo frame (interior.py: x right,
  y up, image units), with its weight; a check observation is kept out of the adjustment.
- lens: the interior orientation shared by every photo taken with it; each of its six parameters
  (model.LENS_PARAMETERS) is free or locked.
"""

from dataclasses import dataclass, field

import numpy as np

TIE, CONTROL, WEIGHTED = 0, 1, 2
KIND_NAMES = {TIE: "tie", CONTROL: "control", WEIGHTED: "weighted control"}


@dataclass
class Lens:
    name: str
    units: str  # "mm" or "px", as its photos
    size: tuple | None  # image size in pixels (px only)
    focal: float | None  # principal distance, image units; None until found
    pp: np.ndarray  # principal point, photo frame
    k: np.ndarray  # k1, k2, k3
    free: tuple = ()  # indices into model.LENS_PARAMETERS
    photos: list = field(default_factory=list)  # indices of its photos


@dataclass
class Block:
    lenses: list
    photo_names: list
    photo_lens: np.ndarray  # (n_photos,) lens index
    point_names: list
    point_kind: np.ndarray  # (n_points,) TIE, CONTROL or WEIGHTED
    point_world: np.ndarray  # (n_points, 3) known positions (NaN for tie points)
    point_sigma: np.ndarray  # (n_points, 3) standard deviations of weighted control (0 otherwise)
    obs_photo: np.ndarray  # (n_obs,) photo index
    obs_point: np.ndarray  # (n_obs,) point index
    obs_xy: np.ndarray  # (n_obs, 2) photo frame, image units
    obs_weight: np.ndarray  # (n_obs,)
    obs_enabled: np.ndarray  # (n_obs,) bool
    obs_check: np.ndarray  # (n_obs,) bool
    point_index: dict = field(default_factory=dict)  # name -> index
    # Per photo: its segments along directions and its camera priors (camera_rows.PhotoRows) or None.
    camera_rows: list = field(default_factory=list)
    # Distances and axes between two points (point_priors.PointPrior).
    point_priors: list = field(default_factory=list)
    # What the input said that the adjustment changed (weight_range.held: sigmas held).
    warnings: list = field(default_factory=list)

    @property
    def n_photos(self):
        return len(self.photo_names)

    @property
    def n_points(self):
        return len(self.point_names)

    def usable(self):
        """Observations that may enter the adjustment: enabled and not check observations."""
        return self.obs_enabled & ~self.obs_check

    def label(self, o):
        """'point P in photo A' for observation o, as the messages name it."""
        return f"{self.point_names[self.obs_point[o]]} in {self.photo_names[self.obs_photo[o]]}"


MIN_PHOTO_OBSERVATIONS = 3


def participating(block, active):
    """The observations among `active` (bool) that can take part in an adjustment.

    A tie point needs observations in 2 photos, a photo 3 observations: others are dropped, repeatedly,
    since dropping one can leave another below its minimum.
    """
    active = active.copy()
    tie = block.point_kind[block.obs_point] == TIE
    while True:
        counts = np.bincount(block.obs_point[active], minlength=block.n_points)
        drop = active & tie & (counts[block.obs_point] < 2)
        per_photo = np.bincount(block.obs_photo[active & ~drop], minlength=block.n_photos)
        drop |= active & (per_photo[block.obs_photo] < MIN_PHOTO_OBSERVATIONS)
        if not drop.any():
            return active
        active &= ~drop
