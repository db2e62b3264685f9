# SPDX-License-Identifier: GPL-3.0-or-later
"""Lines along the sample house's edges (X, Y and Z), for its photo match (issue 11).

The segments are the house's straight edges (sample_blend/house.py builds the house and make_sample.py
the photo; their constants are read from there, not copied) as the true camera sees them, with the same seeded
picking noise as the control points: what a user drawing them with the Draw Lines tool would get.
Each segment keeps away from its edge's ends, where the roof, the step or the chimney hides them.

Tests call `house_lines(make_sample)` and `add_to(cam, add_line, make_sample)`; run as a script with
Blender's Python module to write a copy of the sample with its lines (sample.blend is left as it is):

    .venv-bpy42/bin/python sample_blend/house_lines.py --zip dist/photo_resection-0.1.0.zip \\
        --sample sample_blend/sample.blend --out /tmp/sample_lines.blend

This script is GPL-3.0-or-later; the data it writes is CC0 like the sample.
"""

import argparse
import importlib
import importlib.util
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def load_make_sample():
    spec = importlib.util.spec_from_file_location("make_sample", os.path.join(HERE, "make_sample.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def house_edges(ms):
    """{name: (axis, start (x, y, z), end (x, y, z))}: visible stretches of the house's edges."""
    h = ms.house  # the geometry's constants (sample_blend/house.py)
    hx, hy, eave = h.HX, h.HY, h.EAVE_Z
    rx, ry, edge_z = h.RX, h.RY, h.ROOF_EDGE_Z
    ridge = h.RIDGE_Z + h.ROOF_THICK
    return {
        "Front base": ("x", (-hx + 0.3, -hy, 0.0), (-1.2, -hy, 0.0)),
        "Front eave": ("x", (-rx + 0.3, -ry, edge_z), (rx - 0.3, -ry, edge_z)),
        "Ridge": ("x", (-rx + 0.5, 0.0, ridge), (rx - 0.3, 0.0, ridge)),
        "Side base": ("y", (hx, -hy + 0.3, 0.0), (hx, hy - 0.3, 0.0)),
        "Side eave": ("y", (rx, -ry + 0.3, edge_z), (rx, ry - 0.3, edge_z)),
        "Corner FL": ("z", (-hx, -hy, 0.3), (-hx, -hy, eave - 0.6)),
        "Corner FR": ("z", (hx, -hy, 0.3), (hx, -hy, eave - 0.6)),
        "Corner BR": ("z", (hx, hy, 0.3), (hx, hy, eave - 0.6)),
    }


def _project(ms, world):
    """Pixel (u, v) of a world point through the sample's true camera (make_sample.project)."""
    return ms.project(world)


def house_lines(ms, noise_px=None, seed=None):
    """[(name, axis, pixel a, pixel b)]: the edges through the true camera, with picking noise."""
    import random

    rng = random.Random(ms.NOISE_SEED + 11 if seed is None else seed)
    sigma = ms.NOISE_PX if noise_px is None else noise_px
    out = []
    for name, (axis, a, b) in house_edges(ms).items():
        pa, pb = (_project(ms, p) for p in (a, b))
        pa, pb = ((u + rng.gauss(0.0, sigma), v + rng.gauss(0.0, sigma)) for u, v in (pa, pb))
        out.append((name, axis, pa, pb))
    return out


def add_to(cam, add_line, ms, noise_px=None):
    """The house's lines on the sample's photo match `cam` (add_line: the Draw Lines tool's)."""
    for name, axis, a, b in house_lines(ms, noise_px):
        add_line(cam, a, b, direction=axis).name = name
    return cam.photo_match.lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", required=True, help="the built extension zip")
    parser.add_argument("--sample", default=os.path.join(HERE, "sample.blend"))
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    import bpy

    bpy.ops.extensions.package_install_files(filepath=os.path.abspath(args.zip), repo="user_default")
    bpy.ops.wm.open_mainfile(filepath=args.sample)
    import addon_utils

    addon_utils.enable("bl_ext.user_default.photo_resection", default_set=True)
    line_tool = importlib.import_module("bl_ext.user_default.photo_resection.addon.line_tool")
    ms = load_make_sample()
    lines = add_to(bpy.context.scene.camera, line_tool.add_line, ms)
    if os.path.abspath(args.out) == os.path.abspath(args.sample):
        raise SystemExit("write the copy elsewhere: sample.blend is made by make_sample.py")
    bpy.ops.wm.save_as_mainfile(filepath=args.out, copy=True)
    print(f"{len(lines)} lines written to {args.out}")


if __name__ == "__main__":
    main()
