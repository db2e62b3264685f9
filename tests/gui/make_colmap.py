# SPDX-License-Identifier: GPL-3.0-or-later
"""The GUI test's COLMAP model: the block sample's true cameras as COLMAP would hand them over.

Written by run_gui.sh before Blender starts (plain Python with numpy, no Blender), with the core's
writer (core/formats/colmap_text.py), in COLMAP's layout: OUT/input/colmap/sparse/0/{cameras,images,
points3D}.txt; the photos (the block sample's, extracted by run_gui.sh) go to OUT/input/colmap/images.
The cameras are make_block.py's true ones, one lens; the 3D points are the house's corners that are
no control point (house.FEATURES), each observed, at its exact projection, in every photo whose frame
holds it in front of the camera (a COLMAP track need not be free of occlusion). A corner seen by
fewer than two photos is left out.

    python3 tests/gui/make_colmap.py FOLDER      (FOLDER/sparse/0 is written)
"""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)  # the checkout's core (the add-on's, before it was zipped)
sys.path.insert(0, os.path.join(ROOT, "sample_blend"))  # the sample scripts (no bpy at import)

import house  # noqa: E402
import make_block  # noqa: E402

from core.formats import colmap_text  # noqa: E402


def project(mb, truth, world):
    """(u, v) of a world point through a true camera (top-left, v down), or None behind or outside."""
    m = truth["matrix_world"]
    depth = -sum(m[i][2] * (world[i] - m[i][3]) for i in range(3))  # along the view (-Z)
    if depth < 0.1:
        return None
    u, v = house.project(world, m, mb.principal_distance_px(), mb.principal_point())
    w, h = mb.RESOLUTION
    return (u, v) if 5.0 < u < w - 5.0 and 5.0 < v < h - 5.0 else None


def model(mb):
    """(adjust_json-like input, result) for colmap_text.write: the true block."""
    cams = mb.true_cameras()
    ties = {n: xyz for n, xyz in house.FEATURES.items() if n not in mb.CONTROL}
    seen = {name: {} for name in cams}
    for name, truth in cams.items():
        for point, xyz in ties.items():
            px = project(mb, truth, xyz)
            if px is not None:
                seen[name][point] = px
    count = {}
    for picks in seen.values():
        for point in picks:
            count[point] = count.get(point, 0) + 1
    kept = sorted(p for p, n in count.items() if n >= 2)
    photos = [
        {
            "name": mb.photo_name(name),
            "image_size": list(mb.RESOLUTION),
            "points": [{"name": p, "image": list(seen[name][p])} for p in kept if p in seen[name]],
        }
        for name in cams
    ]
    lens = {
        "name": "lens",
        "focal_length": mb.principal_distance_px(),
        "principal_point": list(mb.principal_point()),
        "distortion": {"k1": 0.0, "k2": 0.0, "k3": 0.0},
    }
    result = {
        "lenses": [lens],
        "photos": [
            {
                "name": mb.photo_name(name),
                "lens": "lens",
                "image_units": "px",
                "oriented": True,
                "position": list(truth["location"]),
                "rotation": truth["rotation"],
                "residuals": [],
            }
            for name, truth in cams.items()
        ],
        "points": [{"name": p, "world": list(ties[p])} for p in kept],
    }
    return {"photos": photos}, result


def main(folder):
    data, result = model(make_block)
    written = colmap_text.write(data, result, os.path.join(folder, "sparse", "0"))
    print(f"make_colmap.py: {len(result['photos'])} images, {len(result['points'])} points: {written}")


if __name__ == "__main__":
    main(sys.argv[1])
