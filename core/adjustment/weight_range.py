# SPDX-License-Identifier: GPL-3.0-or-later
"""The range of standard deviations one photo's least squares can weigh against each other in float64.

The adjustment works on the normal equations N = J^T W J, whose condition is that of the whitened
Jacobian W^1/2 J squared (Golub & Van Loan, "Matrix Computations", 4th ed., 2013, sec. 5.3): a row
weighted 1e10 times the others (its sigma 1e-5 of theirs) leaves every direction it does not fix to
rounding error, and the rank test (line_checks.undetermined) then finds the focal length or the
position undetermined when the lines fix them. Only the ratio of the weights matters (a photo in mm
has sigmas a hundred times smaller than in px), so an image-unit sigma is compared with the median of
the photo's image-unit sigmas (lines, points, origin): one below MIN_RATIO times it already makes its
row as good as exact (its weight a million times the others'), and is held there. A roll, height or
reference distance sigma below the fixed one (priors.FIXED_SIGMA of its natural size, what sigma 0
gives) is held as fixed. The solution is the limit of a vanishing sigma to well within the others'
noise; a warning names each sigma held.
"""

import dataclasses

import numpy as np

from .priors import FIXED_SIGMA

# An image-unit sigma below this times the median of the photo's image-unit sigmas is held there.
MIN_RATIO = 1e-3


def held(segments, spec, point_weights):
    """(segments, spec, point_weights, warnings) with each too small sigma held at the smallest one
    the solve can weigh: copies, the inputs are left as they were."""
    sigmas = [s.sigma for s in segments if s.enabled] + list(1.0 / np.sqrt(point_weights))
    if spec.origin is not None:
        sigmas.append(spec.origin[1])
    median = float(np.median(sigmas)) if sigmas else 0.0
    floor = MIN_RATIO * median
    warnings = []

    def below_the_others(what, sigma):
        warnings.append(
            f"{what} sigma {sigma:.3g} is below {MIN_RATIO:g} times the median sigma of the lines and points "
            f"({median:.3g}), more than float64 can weigh against them: it is held at {floor:.3g}, "
            "as good as exact"
        )

    def below_fixed(what, sigma, fixed):
        warnings.append(f"{what} sigma {sigma:.3g} is below the fixed one ({fixed:.3g}): it is held fixed")

    out = []
    for s in segments:
        if s.enabled and s.sigma < floor:
            below_the_others(f"line {s.name}'s", s.sigma)
            s = dataclasses.replace(s, sigma=floor)
        out.append(s)
    weights = np.asarray(point_weights, dtype=float)
    if len(weights) and np.any(weights > 1.0 / floor**2):
        below_the_others("a point's", float(1.0 / np.sqrt(weights.max())))
        weights = np.minimum(weights, 1.0 / floor**2)
    spec = dataclasses.replace(spec)
    if spec.origin is not None and spec.origin[1] < floor:
        below_the_others("the origin's", spec.origin[1])
        spec.origin = (spec.origin[0], floor)
    if spec.roll is not None and 0.0 < spec.roll[1] < FIXED_SIGMA:
        below_fixed("the roll's", spec.roll[1], FIXED_SIGMA)
        spec.roll = (spec.roll[0], 0.0)
    if spec.height is not None and 0.0 < spec.height[1] < FIXED_SIGMA * spec.height[0]:
        below_fixed("the camera height's", spec.height[1], FIXED_SIGMA * spec.height[0])
        spec.height = (spec.height[0], 0.0, spec.height[2])
    ref = spec.reference
    if ref is not None and 0.0 < ref["sigma"] < FIXED_SIGMA * ref["length"]:
        below_fixed("the reference distance's", ref["sigma"], FIXED_SIGMA * ref["length"])
        spec.reference = ref | {"sigma": 0.0}
    return out, spec, weights, warnings
