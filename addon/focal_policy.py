# SPDX-License-Identifier: GPL-3.0-or-later
"""Whether the focal length is solved: known lenses are held, an unknown one is freed when it can be.

New Photo Match marks the lens unknown (``focal_unknown``) when the photo's EXIF gives no focal
length: Blender's default 50 mm is then a guess. The solve frees an unknown focal length as soon as
there are enough pairs to determine it (``MIN_PAIRS_FREE``), until then holds it and says what is
needed. Lines on the photo free it too once two axes have two lines each (two vanishing points fix
the focal length, Caprile & Torre 1990). The user unticks "Lens Unknown" when the value is right;
"Solve" frees it whatever its source. A camera made by a script keeps the lens the script gave it.
"""

from bpy.app.translations import pgettext_iface as iface_
from bpy.app.translations import pgettext_rpt as rpt_

# Pose (6) and focal (1) from at least 6 pairs leaves 5 degrees of freedom for the blunder test.
MIN_PAIRS_FREE = 6


def is_known(pm):
    return not pm.focal_unknown


def usable(pm):
    return sum(1 for p in pm.points if p.enabled and not p.held_out and not p.is_check)


def vanishing_axes(pm):
    """How many world axes have two or more enabled lines: each gives a vanishing point."""
    counts = {}
    for line in pm.lines:
        if line.enabled and not line.use_through and line.direction != "POINTS":
            axis = line.direction.lstrip("-")
            counts[axis] = counts.get(axis, 0) + 1
    return sum(1 for n in counts.values() if n >= 2)


def determined(pm):
    """Whether the pairs or the lines can determine an unknown focal length."""
    return usable(pm) >= MIN_PAIRS_FREE or vanishing_axes(pm) >= 2


def solve_focal(cam):
    """True when the focal length is a parameter of the next solve."""
    pm = cam.photo_match
    if pm.solve_focal:
        return True
    return not is_known(pm) and determined(pm)


def model_text(cam):
    """One short line for the panel: the focal length, fixed or solved, and where it came from."""
    pm = cam.photo_match
    lens = cam.data.lens
    if pm.solve_focal:
        return iface_("Focal {mm:.1f} mm: solved").format(mm=lens)
    if is_known(pm):
        return iface_("Focal {mm:.1f} mm: fixed ({source})").format(mm=lens, source=_source_word(pm))
    if determined(pm):
        return iface_("Focal {mm:.1f} mm: solved (no EXIF)").format(mm=lens)
    return iface_("Focal unknown: solved from {n} pairs").format(n=MIN_PAIRS_FREE)


def _source_word(pm):
    """Where a held focal length came from, in a word: focal_source is exif.describe's "EXIF: ...", an
    importer's sentence naming COLMAP or fSpy, or "" for a lens the user (or a script) set."""
    source = pm.focal_source
    if not source:
        return iface_("as set")
    if source.startswith("EXIF"):
        return "EXIF"
    for tool in ("COLMAP", "fSpy"):
        if tool in source:
            return tool
    return iface_("imported")


def hint(cam):
    """What is needed before an unknown focal length can be solved, or ''."""
    pm = cam.photo_match
    if pm.solve_focal or is_known(pm):
        return ""
    n = usable(pm)
    if determined(pm):
        return ""
    return iface_(
        "No EXIF focal length: {mm:.0f} mm is a guess. It is solved once {n} pairs are spread over "
        "the photo ({have} now), or two axes have two lines each; or untick 'Unknown' if {mm:.0f} mm "
        "is right"
    ).format(mm=cam.data.lens, n=MIN_PAIRS_FREE, have=n)


def solve_note(cam, result):
    """A suffix for the solve report when the focal length was freed because it was unknown."""
    pm = cam.photo_match
    if "focal_length" in result.get("solved", []) and not pm.solve_focal and not is_known(pm):
        return rpt_("; focal length solved (no EXIF): {mm:.1f} mm").format(mm=cam.data.lens)
    return ""
