# SPDX-License-Identifier: GPL-3.0-or-later
"""Build sample_blend/casa_grande.blend: Rampal's Casa Grande example (seed 000) as a photo match.

A blank frame of the 230 mm aerial format scanned at 25 um (9200 x 9200 px, packed), the four
control points of Rampal's Table 1 (UTM metres, imported through the add-on so that they keep
float64 and the scene gets a local origin), and the photo coordinates of Table 1 converted to
pixels: u = x / 0.025 + 4600, v = 4600 - y / 0.025. The camera has the 152.01 mm lens on a 230 mm
sensor. Its solve reproduces the core's Casa Grande result (README). Run with the oldest bpy, so
the file opens in Blender 4.2 and later:

    .venv-bpy42/bin/python sample_blend/make_casa_grande.py --zip dist/photo_resection-0.1.0.zip \\
        --out sample_blend/casa_grande.blend

This script is GPL-3.0-or-later; the data it writes is CC0.
"""

import argparse
import importlib
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PIXEL_MM = 0.025
FRAME_MM = 230.0
SIZE = round(FRAME_MM / PIXEL_MM)  # 9200


def pixel(x_mm, y_mm):
    return x_mm / PIXEL_MM + SIZE / 2, SIZE / 2 - y_mm / PIXEL_MM


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--zip", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    work = tempfile.mkdtemp(prefix="pr-casa-")
    os.environ["BLENDER_USER_RESOURCES"] = os.path.join(work, "user")
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.extensions.package_install_files(
        filepath=os.path.abspath(args.zip), repo="user_default", enable_on_install=True
    )
    api = importlib.import_module("bl_ext.user_default.photo_resection.addon.api")
    data = json.loads((ROOT / "examples" / "casa_grande.json").read_text())

    # The blank frame: mid grey (a scan of a film frame without its content), saved and packed.
    frame = os.path.join(work, "casa_grande_frame_80.png")
    img = bpy.data.images.new("casa_grande_frame_80.png", SIZE, SIZE)
    img.generated_color = (0.5, 0.5, 0.5, 1.0)
    img.filepath_raw = frame
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)

    control = os.path.join(work, "casa_grande_control.csv")
    with open(control, "w", encoding="utf-8") as f:
        f.write("name,X,Y,Z\n")
        for p in data["points"]:
            f.write(f"{p['name']},{p['world'][0]!r},{p['world'][1]!r},{p['world'][2]!r}\n")
    empties = {e.name: e for e in api.import_control_points(control)}
    cam = api.new_photo_match(frame)
    cam.name = "Photo 80"
    photo = cam.photo_match.image
    photo.pack()
    # Stored relative to the .blend, so the file names no folder of the machine that made it.
    photo.filepath_raw = "//" + os.path.basename(frame)
    cam.data.sensor_width = FRAME_MM
    cam.data.lens = data["focal_length"]
    for p in data["points"]:
        api.add_image_point(cam, empties[p["name"]], pixel(*p["image"]))
    # A generic start above the block; the solve finds the camera.
    cam.location = (0.0, 0.0, 3000.0)
    cam.rotation_euler = (0.0, 0.0, 0.0)
    bpy.context.scene.camera = cam
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args.out), compress=True)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    status = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(status)  # the bpy 4.2 module segfaults at exit after an add-on with property callbacks
