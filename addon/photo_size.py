# SPDX-License-Identifier: GPL-3.0-or-later
"""The photo's size when its points were picked, so a photo replaced on disk cannot go unnoticed.

Picked pixels only mean something on the photo they were picked on. The size of that photo is kept
on the camera (an ID property, saved in the .blend). If the photo's file is later replaced by one of
another size, the points are scaled when the new photo is a resized copy (pixel coordinates with the
origin at the corner scale exactly), and the solve is refused when it has another shape (a crop or
another photo: the picks would be silently wrong) or is too small to carry them.

A resized copy has each side the old one times one scale s, rounded to whole pixels by whatever rule
the resizer used (nearest, down or up): |s * old - new| < 1 on both sides for some s. Each side's pick
is scaled by that side's own new / old, so the rounding moves a carried pick by up to one pixel of the
new photo; on a photo under MIN_SIDE px a side (a 1 x 1 or 8 x 8 placeholder, a thumbnail) that is
more than 1 % of it, coarser than any pick: refused as well.
"""

from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from . import state

KEY = "photo_resection_photo_size"
# The smallest side of a replaced photo the picks are carried to (see the module's docstring).
MIN_SIDE = 100


def pixel_size(image):
    """(width, height) in pixels of a photo; ResectionError when it has no pixels (its file missing
    or moved: Blender gives it the size 0 x 0)."""
    size = state.image_size(image)
    if size is None or min(size) <= 0:
        raise ResectionError(
            rpt_("the photo '{photo}' has no pixels (is the file '{path}' missing?)").format(
                photo=image.name, path=image.filepath
            )
        )
    return size


def record(cam, size):
    cam[KEY] = [int(size[0]), int(size[1])]


def picked_size(cam):
    """The size the picks were made on, or None when unknown (never recorded, or not a positive size:
    a script's edit of the property)."""
    stored = cam.get(KEY)
    try:
        size = (int(stored[0]), int(stored[1]))
    except (TypeError, ValueError, IndexError, KeyError):
        return None
    return size if min(size) > 0 else None


def one_scale(old, new):
    """Whether new is old times one scale, each side rounded to whole pixels: some s with
    |s * old - new| < 1 on both sides (the module's docstring)."""
    low = max((n - 1) / o for n, o in zip(new, old))
    high = min((n + 1) / o for n, o in zip(new, old))
    return low < high


def stale_picks(cam, data):
    """Compare the photo's size with the one the points were picked on; scale data's picks (and the
    principal point) in place when it only changed scale. Returns (old, new) or None; raises
    ResectionError when the photo has no pixels, or changed shape, or is too small to carry them."""
    old, new = picked_size(cam), tuple(data["image_size"])
    if old is None or old == new:
        return None
    pm = cam.photo_match
    if min(new) <= 0:  # Blender's size of a photo whose file is missing: never a division by zero
        pixel_size(pm.image)
    if len(pm.points) or len(pm.lines):
        carried(pm, old, new)
    sx, sy = new[0] / old[0], new[1] / old[1]
    for point in data["points"]:
        point["image"] = [point["image"][0] * sx, point["image"][1] * sy]
    # The lines' endpoints, the origin and the reference distance were drawn on the same photo.
    for line in data.get("lines", []):
        line["endpoints"] = [[u * sx, v * sy] for u, v in line["endpoints"]]
    priors = data.get("priors", {})
    if "origin" in priors:
        u, v = priors["origin"]["image"]
        priors["origin"]["image"] = [u * sx, v * sy]
    if "reference" in priors:
        priors["reference"]["image"] = [[u * sx, v * sy] for u, v in priors["reference"]["image"]]
        if "anchor" in priors["reference"]:
            u, v = priors["reference"]["anchor"]
            priors["reference"]["anchor"] = [u * sx, v * sy]
    if not pm.use_image_centre:
        data["principal_point"] = [data["principal_point"][0] * sx, data["principal_point"][1] * sy]
    return old, new


def carried(pm, old, new):
    """ResectionError unless points picked on a photo of size `old` carry over to the size `new`: a
    resized copy (one scale) of at least MIN_SIDE px a side."""
    sizes = {"photo": pm.image.name, "width": new[0], "height": new[1], "old_width": old[0]}
    sizes["old_height"] = old[1]
    if min(new) < MIN_SIDE:
        raise ResectionError(
            rpt_(
                "the photo '{photo}' is now {width} x {height} px, but its points were picked on a "
                "{old_width} x {old_height} px photo (was the file replaced?); under {min_side} px a "
                "side it is too small to carry the points over (the rounding of its size alone moves "
                "them by over 1% of the photo): load the original photo again, or remove the pairs "
                "and pick anew"
            ).format(min_side=MIN_SIDE, **sizes)
        )
    if not one_scale(old, new):
        raise ResectionError(
            rpt_(
                "the photo '{photo}' is now {width} x {height} px, but its points were picked on a "
                "{old_width} x {old_height} px photo (was the file replaced?); its shape differs, so "
                "the points cannot be carried over: load the original photo again, or remove the "
                "pairs and pick anew"
            ).format(**sizes)
        )


def same_photo(cam, size):
    """ResectionError when the photo (now `size`) is not the one the camera was solved on, nor a
    resized copy of it: a camera solved for one frame projects another photo wrongly."""
    old = picked_size(cam)
    if old is not None and tuple(old) != tuple(size):
        carried(cam.photo_match, old, size)


def apply_rescale(cam, rescale):
    """Write the scaling found by stale_picks (or record the size); returns a message or None."""
    pm = cam.photo_match
    if rescale is None:
        if picked_size(cam) is None:
            record(cam, state.image_size(pm.image))
        return None
    old, new = rescale
    sx, sy = new[0] / old[0], new[1] / old[1]
    for pair in pm.points:
        pair.image = (pair.image[0] * sx, pair.image[1] * sy)
    for line in pm.lines:
        line.endpoint_a = (line.endpoint_a[0] * sx, line.endpoint_a[1] * sy)
        line.endpoint_b = (line.endpoint_b[0] * sx, line.endpoint_b[1] * sy)
    ref = pm.reference
    for name in ("origin", "point_a", "point_b", "anchor"):
        u, v = getattr(ref, name)
        setattr(ref, name, (u * sx, v * sy))
    pm.principal_point = (pm.principal_point[0] * sx, pm.principal_point[1] * sy)
    record(cam, new)
    if not len(pm.points) and not len(pm.lines):
        return None
    return rpt_(
        "The photo '{photo}' is now {width} x {height} px; its {n} points were picked on "
        "{old_width} x {old_height} px and are scaled by {sx:.4g} to match"
    ).format(
        photo=pm.image.name,
        width=new[0],
        height=new[1],
        n=len(pm.points),
        old_width=old[0],
        old_height=old[1],
        sx=sx,
    )


def sync(cam):
    """Bring the picks up to the photo's current size before a new point is picked on it (so old and
    new picks share one size); returns a message or None, raises as stale_picks."""
    pm = cam.photo_match
    size = state.image_size(pm.image)
    if size is None:
        return None
    data = {
        "image_size": list(size),
        "points": [{"image": [p.image[0], p.image[1]]} for p in pm.points],
        "principal_point": [pm.principal_point[0], pm.principal_point[1]],
    }
    return apply_rescale(cam, stale_picks(cam, data))
