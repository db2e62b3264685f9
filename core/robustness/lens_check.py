# SPDX-License-Identifier: GPL-3.0-or-later
"""Is a residual pattern a wrong lens rather than a wrong pair?

A focal length held at a wrong value leaves residuals that grow with the distance from the
principal point (a scale error of the image, the part the pose cannot absorb); a wrong principal
point leaves a common shift where the depths vary. The blunder test reads either as "this pair
looks wrong", usually for a pair near the edge of the photo. The test here compares the two
explanations directly: the same pairs are
solved again with the focal length freed, then also the principal point, without the search for
wrong pairs. If that fit leaves all pairs far closer than the fixed-lens fit did, the lens is the
cause, and the message says so instead of blaming a pair. (A nested-model comparison: the extra
parameter must remove far more residual than the noise could.)

Input and output are those of the JSON contract (contract.py): `explain(data, result)`.
"""

import copy
import math

from ..contract import solve_json
from ..errors import ResectionError

# The freed lens must take the RMS below this fraction of the fixed-lens RMS...
RMS_RATIO = 0.3
# ... and leave no pair further off than this many times its own RMS (else a pair is wrong as well).
MAX_TO_RMS = 4.0
# Without flags or warnings, a pixel RMS above this is worth the second solve.
MIN_RMS_PX = 2.0


def _largest(result):
    residuals = result["residuals"]
    sizes = [math.hypot(*r["image"]) for r in residuals if r.get("image") and r.get("flag") != "check"]
    return max(sizes) if sizes else 0.0


def _refit(data, free_pp):
    trial = copy.deepcopy(data)
    solve = dict(trial.get("solve") or {})
    solve["focal_length"] = True
    if free_pp:
        solve["principal_point"] = True
    trial["solve"] = solve
    trial["detect_outliers"] = False
    trial["remove_outliers"] = False
    trial.pop("initial", None)
    try:
        return solve_json(trial)
    except ResectionError:
        return None  # e.g. a flat scene cannot give the principal point: not this explanation


def explain(data, result):
    """A message when a wrong focal length (or principal point) explains the residuals, else None.

    Only asked when the fixed-lens solve flagged pairs, left warnings or (in pixels) an RMS above
    MIN_RMS_PX: a clean fit needs no excuse. A wrong focal length often flags nothing at all: its
    pattern is smooth, so only the size of the RMS shows it.
    """
    solved = set(result.get("solved", []))
    rms = result["rms"]
    units = result.get("image_units", "px")
    if "focal_length" in solved or not (rms > 0.0 and math.isfinite(rms)):
        return None
    if not (result.get("outliers") or result.get("warnings") or (units == "px" and rms > MIN_RMS_PX)):
        return None
    for free_pp in (False, True):
        if free_pp and "principal_point" in solved:
            break
        fit = _refit(data, free_pp)
        if fit is None or not fit.get("converged", False):
            continue
        if fit["rms"] < RMS_RATIO * rms and _largest(fit) <= MAX_TO_RMS * max(fit["rms"], 1e-12):
            what = "focal length and principal point" if free_pp else "focal length"
            text = (
                f"the residuals follow a wrong {what}, not one wrong pair: with the {what} solved the "
                f"RMS drops from {rms:.2f} to {fit['rms']:.2f} {units} (focal length "
                f"{fit['focal_length']:.1f} instead of {result['focal_length']:.1f} {units}"
            )
            if free_pp:
                u0, v0 = fit["principal_point"]
                text += f", principal point {u0:.1f}, {v0:.1f}"
            return text + f"); solve the {what} (Camera Model) instead of removing pairs"
    return None
