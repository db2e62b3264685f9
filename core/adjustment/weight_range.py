# SPDX-License-Identifier: GPL-3.0-or-later
"""The range of standard deviations a least squares can weigh against each other in float64.

The adjustment works on the normal equations N = J^T W J, whose condition is that of the whitened
Jacobian W^1/2 J squared (Golub & Van Loan, "Matrix Computations", 4th ed., 2013, sec. 5.3): a row
weighted 1e10 times the others (its sigma 1e-5 of theirs) leaves every direction it does not fix to
rounding error, and the rank test (line_checks.undetermined) then finds the focal length or the
position undetermined when the lines fix them; a row weighted 1e-10 of the others is lost in their
rounding error the same way, where it alone fixes a direction (a photo's pose, the origin's ray).
Only the ratio of the weights matters (a photo in mm has sigmas a hundred times smaller than in px),
so an image-unit sigma is compared with the median of the image-unit sigmas (lines, points, origin)
of the photo, or of the whole block (whose normal equations weigh every photo's rows together): one
below MIN_RATIO times it already makes its row as good as exact (its weight a million times the
others'), and is held there; one above 1 / MIN_RATIO times it makes its row as good as weightless,
and is held there, as is a reference distance's sigma above 1 / MIN_RATIO times its length. A roll,
height, reference distance, distance or axis sigma below the fixed one (priors.FIXED_SIGMA of its
natural size, what sigma 0 gives) is held as fixed. The solution is the limit of a vanishing (or
growing) sigma to well within the others' noise; a warning names each sigma held.
"""

import dataclasses

import numpy as np

from .priors import FIXED_SIGMA

# An image-unit sigma below this times the median of the image-unit sigmas is held there (and one
# above its inverse times the median, there).
MIN_RATIO = 1e-3
# For one photo's points alone: its pose refinement (refine.py) converges within its 100 iterations
# for weights up to about 1e4 times the others' (measured, 7 points: 14 iterations at 1e4, none of
# 100 at 1e6: the weighted cost is a narrow curved valley), so its sigmas are held within 1e-2.
POINTS_RATIO = 1e-2


def image_sigmas(segments, spec, point_weights):
    """The image-unit sigmas of one photo: its enabled segments', its points' (1 / sqrt(weight)) and
    its origin's."""
    sigmas = [s.sigma for s in segments if s.enabled] + list(1.0 / np.sqrt(point_weights))
    if spec.origin is not None:
        sigmas.append(spec.origin[1])
    return sigmas


def held_point_weights(weights, names):
    """(weights, warnings) of a photo of points alone (the pose refinement's, refine.py): each weight
    more than POINTS_RATIO^-2 times the median weight (or less than POINTS_RATIO^2 times it) held
    there, named in a warning; a copy, `weights` is left as it was."""
    median = float(np.median(weights))
    most, least = median / POINTS_RATIO**2, median * POINTS_RATIO**2
    out, warnings = np.clip(weights, least, most), []
    for name, w in zip(names, np.asarray(weights).tolist()):
        if w > most:
            warnings.append(
                f"point {name}'s weight {w:.3g} is over {POINTS_RATIO**-2:g} times the median weight of the "
                f"points ({median:.3g}), more than the refinement can weigh against them: it is held at "
                f"{most:.3g}, as good as exact"
            )
        elif w < least:
            warnings.append(
                f"point {name}'s weight {w:.3g} is under {POINTS_RATIO**2:g} times the median weight of the "
                f"points ({median:.3g}), more than the refinement can weigh against them: it is held at "
                f"{least:.3g}, as good as weightless"
            )
    return out, warnings


def held(segments, spec, point_weights, median=None, where=""):
    """(segments, spec, point_weights, warnings) with each too small (or too large) sigma held at the
    smallest (largest) one the solve can weigh: copies, the inputs are left as they were. ``median``:
    that of the whole block's image-unit sigmas (default: the photo's own); ``where`` starts each
    warning ("photo P1: ")."""
    if median is None:
        sigmas = image_sigmas(segments, spec, point_weights)
        median = float(np.median(sigmas)) if sigmas else 0.0
    floor, ceiling = MIN_RATIO * median, median / MIN_RATIO
    warnings = []

    def below_the_others(what, sigma):
        warnings.append(
            f"{where}{what} sigma {sigma:.3g} is below {MIN_RATIO:g} times the median sigma of the lines and "
            f"points ({median:.3g}), more than float64 can weigh against them: it is held at {floor:.3g}, "
            "as good as exact"
        )

    def above_the_others(what, sigma):
        warnings.append(
            f"{where}{what} sigma {sigma:.3g} is above {1.0 / MIN_RATIO:g} times the median sigma of the "
            f"lines and points ({median:.3g}), more than float64 can weigh against them: it is held at "
            f"{ceiling:.3g}, as good as weightless"
        )

    def below_fixed(what, sigma, fixed):
        warnings.append(
            f"{where}{what} sigma {sigma:.3g} is below the fixed one ({fixed:.3g}): it is held fixed"
        )

    def image(what, sigma):
        if sigma < floor:
            below_the_others(what, sigma)
            return floor
        if sigma > ceiling:
            above_the_others(what, sigma)
            return ceiling
        return sigma

    out = []
    for s in segments:
        if s.enabled:
            sigma = image(f"line {s.name}'s", s.sigma)
            if sigma != s.sigma:
                s = dataclasses.replace(s, sigma=sigma)
        out.append(s)
    weights = np.asarray(point_weights, dtype=float)
    with np.errstate(over="ignore", divide="ignore"):  # a bound beyond float64 is inf or 0: no bound
        most, least = np.float64(1.0) / np.float64(floor) ** 2, np.float64(1.0) / np.float64(ceiling) ** 2
    if len(weights) and np.any(weights > most):
        below_the_others("a point's", float(1.0 / np.sqrt(weights.max())))
        weights = np.minimum(weights, most)
    if len(weights) and np.any(weights < least):
        above_the_others("a point's", float(1.0 / np.sqrt(weights.min())))
        weights = np.maximum(weights, least)
    spec = dataclasses.replace(spec)
    if spec.origin is not None:
        spec.origin = (spec.origin[0], image("the origin's", spec.origin[1]))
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
    elif ref is not None and ref["sigma"] > ref["length"] / MIN_RATIO:
        # The only scale of a photo without control points: weightless beside the lines, it leaves
        # the position undetermined to rounding error.
        top = ref["length"] / MIN_RATIO
        warnings.append(
            f"{where}the reference distance's sigma {ref['sigma']:.3g} is above {1.0 / MIN_RATIO:g} times "
            f"its length ({ref['length']:.3g}), more than float64 can weigh against the lines: it is held "
            f"at {top:.3g}, as good as weightless"
        )
        spec.reference = ref | {"sigma": top}
    # Between two points of a block (point_priors.py): a distance's natural size is its value, an
    # axis's 1 degree (its sigma's unit).
    spec.distances = [_fixed_pair(d, d[2], "distance", below_fixed) for d in spec.distances]
    spec.axes = [_fixed_pair(d, 1.0, "axis", below_fixed) for d in spec.axes]
    return out, spec, weights, warnings


def _fixed_pair(prior, natural, kind, below_fixed):
    a, b, value, sigma = prior
    if 0.0 < sigma < FIXED_SIGMA * natural:
        below_fixed(f"the {kind} {a}-{b}'s", sigma, FIXED_SIGMA * natural)
        return (a, b, value, 0.0)
    return prior
