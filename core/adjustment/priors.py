# SPDX-License-Identifier: GPL-3.0-or-later
"""Camera priors as pseudo-observations: known values with a standard deviation, one row each.

A prior says "this function of the camera is observed to be `value`, with standard deviation
`sigma`"; its whitened row is (value - computed) / sigma, stacked with the points and the segments in
lines.Model (the usual treatment of prior information as extra observations: Förstner & Wrobel,
"Photogrammetric Computer Vision", 2016, sec. 4.2.7; Mikhail, "Observations and Least Squares", 1976,
ch. 7). A focal length or principal point given as fixed (sigma 0) is held out of the unknowns
instead (solve.py); a fixed roll, height or reference distance, which are functions of several
unknowns, is a row with the small FIXED_SIGMA (relative to its value) instead of a hard constraint: no
smaller, since the normal equations square the weights, and a row a million times heavier than the
others leaves the directions it does not fix to rounding error (the refinement then crawls).

The functions (world frame, image units):

- focal_length: c; principal_point: (x0, y0) in the photo frame (y up);
- roll: the horizon's tilt, atan2(x_cam . up, y_cam . up) in degrees with up = world +Z: zero when
  the camera's x axis is horizontal (its y axis then points as far up as it can);
- height: Z0 - plane, the camera's height above the plane Z = plane;
- reference: fSpy's reference distance: the two image points' rays meet (nearest approach) the world
  line along the axis through the origin, or through the anchor (the point where the anchor pixel's
  ray meets the plane through the origin normal to the axis), at parameters s1, s2; the computed
  length is |s2 - s1|;
- origin (the block's: one photo observes the origin as an image point instead, line_solver.py): the
  photo point of the world origin, the collinearity equations (selfcal.predict) of a fixed point at
  (0, 0, 0), two rows as an image observation of weight 1 / sigma^2.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..closed_forms import vanishing
from . import selfcal

# A fixed soft prior's standard deviation, relative to its natural size (1 deg for the roll).
FIXED_SIGMA = 1e-4


def roll_deg(cam_to_world):
    """The roll (degrees) of a camera: atan2(x_cam . up, y_cam . up), up = +Z."""
    return math.degrees(math.atan2(cam_to_world[2, 0], cam_to_world[2, 1]))


def _wrap_deg(a):
    return (a + 180.0) % 360.0 - 180.0


def axis_parameters(station, cam_to_world, rays_cam, origin, axis):
    """Parameters s of the points of the line origin + s axis nearest each camera ray (world frame)."""
    out = []
    b = origin - station
    for ray in rays_cam:
        r = cam_to_world @ ray
        # Least squares in (t, s) of station + t r = origin + s axis: the 2x2 normal equations.
        rr, ra, aa = r @ r, r @ axis, axis @ axis
        det = rr * aa - ra * ra
        out.append(float((ra * (r @ b) - rr * (axis @ b)) / det) if det > 0.0 else math.nan)
    return out


@dataclass
class Prior:
    name: str  # "focal_length", "principal_point", "roll", "height", "reference", "origin"
    value: object
    sigma: float
    extra: dict = field(default_factory=dict)
    fixed: bool = False  # given with sigma 0: sigma is then FIXED_SIGMA of its size


def soft(name, value, sigma, natural, extra=None):
    """A Prior from the input's (value, sigma): sigma 0 (fixed) becomes FIXED_SIGMA * natural."""
    if sigma > 0.0:
        return Prior(name, value, sigma, extra or {})
    return Prior(name, value, FIXED_SIGMA * natural, extra or {}, fixed=True)


def reference(ref):
    """The Prior of a reference distance (line_input.PhotoPriors.reference)."""
    extra = {"axis": vanishing.axis_vector(ref["axis"]), "image": ref["image"], "anchor": ref.get("anchor")}
    return soft("reference", ref["length"], ref["sigma"], ref["length"], extra)


def photo_priors(spec, focal, principal_point):
    """The Prior items of a photo's line_input.PhotoPriors: the focal length and the principal point
    when `focal` and `principal_point` say they are priors (free with a sigma), then the roll, the
    height and the reference distance."""
    items = []
    if focal and spec.focal_length is not None:
        items.append(Prior("focal_length", spec.focal_length[0], spec.focal_length[1]))
    if principal_point and spec.principal_point is not None:
        items.append(Prior("principal_point", spec.principal_point[0], spec.principal_point[1]))
    if spec.roll is not None:
        items.append(soft("roll", spec.roll[0], spec.roll[1], 1.0))
    if spec.height is not None:
        value, sigma, plane = spec.height
        items.append(soft("height", value, sigma, value, {"plane": plane}))
    if spec.reference is not None:
        items.append(reference(spec.reference))
    return items


@dataclass
class Priors:
    """The priors of one photo, with the scaled frames they are computed in (lines.py)."""

    items: list
    centroid: np.ndarray
    scale: float
    c0: float
    pp0: np.ndarray

    def computed(self, prior, state):
        """The computed value of a prior (its units: image units, degrees, world units)."""
        if prior.name == "focal_length":
            return self.c0 * state.f
        if prior.name == "principal_point":
            return self.pp0 + self.c0 * state.p
        if prior.name == "roll":
            return roll_deg(state.cam_to_world)
        if prior.name == "height":
            return self.centroid[2] + self.scale * state.station[2] - prior.extra["plane"]
        if prior.name == "reference":
            scaled = (prior.extra["image"] - self.pp0) / self.c0
            rays = [np.array([x - state.p[0], y - state.p[1], -state.f]) for x, y in scaled]
            through = self.reference_point(prior, state)
            s = axis_parameters(state.station, state.cam_to_world, rays, through, prior.extra["axis"])
            return self.scale * abs(s[1] - s[0])
        if prior.name == "origin":
            pred, _ = selfcal.predict((-self.centroid / self.scale)[None], state)
            return np.full(2, math.nan) if pred is None else self.pp0 + self.c0 * pred[0]
        raise ValueError(prior.name)

    def reference_point(self, prior, state):
        """The scaled world point the reference's axis line passes through: the origin, or the anchor."""
        origin = -self.centroid / self.scale
        anchor = prior.extra.get("anchor")
        if anchor is None:
            return origin
        x, y = (anchor - self.pp0) / self.c0
        ray = state.cam_to_world @ np.array([x - state.p[0], y - state.p[1], -state.f])
        n = prior.extra["axis"]
        denom = float(n @ ray)
        # On the plane n . (X - origin) = 0; a ray parallel to it (never for a solved camera) stays put.
        t = float(n @ (origin - state.station)) / denom if denom != 0.0 else 0.0
        return state.station + t * ray

    def residual(self, prior, state):
        """value - computed, in the prior's units (the roll wrapped to +-180 deg)."""
        r = np.asarray(prior.value, dtype=float) - self.computed(prior, state)
        return _wrap_deg(r) if prior.name == "roll" else r

    def rows(self, state):
        out = [np.atleast_1d(self.residual(p, state)) / p.sigma for p in self.items]
        return np.concatenate(out) if out else np.zeros(0)

    @property
    def count(self):
        return sum(2 if p.name in ("principal_point", "origin") else 1 for p in self.items)
