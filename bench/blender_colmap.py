# SPDX-License-Identifier: GPL-3.0-or-later
"""Import COLMAP Model inside Blender (bpy module): seconds for models of growing size.

Run with a bpy interpreter: ``.venv-bpy50/bin/python -m bench.blender_colmap --zip dist/...zip``.
The models are aerial blocks (synth/block_scenes.grid) written with their true poses by the core's
COLMAP writer; the photo files are left out, so every photo match gets a blank image of its size (as
for a model whose photos are elsewhere). Timed: the operator as a user runs it (reading, checks,
Empties, photo matches, picks), in a fresh scene each time.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

_RUN = tempfile.mkdtemp(prefix="pr-bench-colmap-")
os.environ["BLENDER_USER_RESOURCES"] = os.path.join(_RUN, "user")

import bpy  # noqa: E402  (after Blender's user folder is set)
import numpy as np  # noqa: E402

from core.formats import colmap_text  # noqa: E402
from synth import block_scenes  # noqa: E402

MODULE = "bl_ext.user_default.photo_resection"
SIZES = ((2, 5, 1000), (4, 10, 5000), (5, 20, 20000))  # rows, columns, points


def _install(zip_path):
    import addon_utils

    result = bpy.ops.extensions.package_install_files(
        filepath=os.path.abspath(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        sys.exit(f"error: could not install {zip_path}")
    addon_utils.enable(MODULE, default_set=True, handle_error=None)


def _model(rows, cols, n_points, folder):
    blk = block_scenes.grid(np.random.default_rng(0), rows, cols, n_points)
    data = blk.to_json()
    truth = blk.true_result(data)
    colmap_text.write(data, truth, folder)
    return len(data["photos"]), sum(len(p["points"]) for p in data["photos"])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--zip", required=True)
    args = parser.parse_args(argv)
    _install(args.zip)
    print(f"Blender {bpy.app.version_string} (bpy module), Import COLMAP Model:")
    for rows, cols, n_points in SIZES:
        folder = Path(_RUN) / f"model_{rows}x{cols}_{n_points}"
        photos, picks = _model(rows, cols, n_points, folder)
        _fresh()
        start = time.perf_counter()
        result = bpy.ops.resect.import_colmap("EXEC_DEFAULT", filepath=str(folder))
        seconds = time.perf_counter() - start
        ties = len(bpy.data.collections["Tie Points"].objects)
        # The same through the scripting API, then Blender's own update of the new objects apart
        # (bpy.ops runs it after every operator that finished).
        api = _fresh()
        start = time.perf_counter()
        api.import_colmap(folder)
        ours = time.perf_counter() - start
        start = time.perf_counter()
        bpy.context.view_layer.update()
        update = time.perf_counter() - start
        print(
            f"  {photos:4d} photos, {ties:6d} tie points, {picks:7d} picks: operator {seconds:6.2f} s "
            f"[{result}]; through the API: import {ours:5.2f} s, then Blender's update {update:5.2f} s"
        )


def _fresh():
    import importlib

    import addon_utils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable(MODULE, default_set=True, handle_error=None)
    return importlib.import_module(MODULE + ".addon.api")


if __name__ == "__main__":
    main()
