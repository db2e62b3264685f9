# SPDX-License-Identifier: GPL-3.0-or-later
"""Peak memory of the report image (Write Report Image) for large photos, on the installed extension.

    PR_ZIP=dist/photo_resection-0.1.0.zip .venv-bpy50/bin/python -m scripts.report_memory 12 50

For each size in megapixels: a photo of that size (4:3) with a solved photo match; the peak resident
memory while writing the report image, above the resident memory just before (the photo already
loaded by Blender), from Linux's VmHWM after resetting it (/proc/self/clear_refs), in MB and in
bytes per pixel.
"""

import importlib
import math
import sys
import time

import numpy as np

from tests.blender import env, helpers


def _status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def measure(megapixels, folder):
    import bpy

    api = env.reset()
    report_image = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".report_image")
    height = int(round(math.sqrt(megapixels * 1e6 * 3 / 4)))
    width = height * 4 // 3
    path = f"{folder}/photo_{megapixels:g}mp.png"
    img = bpy.data.images.new("make", width, height)
    img.pixels.foreach_set(np.full(width * height * 4, 0.5, dtype=np.float32))
    img.filepath_raw, img.file_format = path, "PNG"
    img.save()
    bpy.data.images.remove(img)
    truth = helpers.true_camera()
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = width, height
    cam, _ = helpers.make_match(api, path, truth, n=8)
    api.solve(cam)
    report_image.ensure_gpu(bpy.context.scene)
    # Blender loads the photo's pixels on first use: load them before the baseline.
    probe = np.empty(width * height * 4, dtype=np.float32)
    cam.photo_match.image.pixels.foreach_get(probe)
    del probe
    base = _status("VmRSS")
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")  # reset VmHWM to the current RSS
    start = time.perf_counter()
    api.write_report_image(cam, f"{folder}/report_{megapixels:g}mp.png")
    seconds = time.perf_counter() - start
    peak = _status("VmHWM") - base
    return width, height, peak, seconds


def main(sizes):
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        for mp in sizes:
            width, height, peak, seconds = measure(float(mp), folder)
            print(
                f"{width} x {height} ({width * height / 1e6:.1f} MP): peak {peak / 1e6:.0f} MB above "
                f"baseline, {peak / (width * height):.1f} B/pixel, {seconds:.1f} s"
            )


if __name__ == "__main__":
    main(sys.argv[1:] or ["12", "50"])
