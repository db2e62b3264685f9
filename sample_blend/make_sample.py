# SPDX-License-Identifier: GPL-3.0-or-later
"""Build sample_blend/sample.blend: a small house, its photo, control points and picked image points.

The house is built by house.py (shared with make_block.py). A TRUE camera (the constants below)
renders the "photo" with Cycles; the photo is packed into the .blend. Every control point (an
Empty at a building corner) is paired with its projection through the true camera plus seeded
Gaussian "picking" noise of NOISE_PX.

The saved file holds a photo-match camera with the true interior orientation (lens, sensor,
principal point) at a wrong pose, never solved: the true camera is deleted before saving. Tests
import this module for the truth (true_camera(), true_matrix_world(), CONTROL_POINTS); importing
it builds nothing. Run with Blender's Python module (bpy), of the oldest supported version: a .blend
saved by Blender 4.5 or later does not open in 4.2 to 4.4 ("open it with Blender 4.5 or later"),
one saved by 4.2 opens in all of them:

    .venv-bpy42/bin/python sample_blend/make_sample.py --zip dist/photo_resection-0.1.0.zip \\
        --out sample_blend/sample.blend [--photo sample_blend/photo_preview.png]

This script is GPL-3.0-or-later; the data it writes (sample.blend, the photo) is CC0.
"""

import argparse
import math
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # house.py, beside this script
import house  # noqa: E402

# --- The true camera (what a solve must recover) --------------------------------------------
TRUE_LOCATION = (9.8, -12.6, 2.3)
TRUE_ROTATION_EULER = (math.radians(88.0), math.radians(1.5), math.radians(41.0))  # XYZ
TRUE_LENS_MM = 28.0
SENSOR_WIDTH_MM = 36.0
TRUE_SHIFT = (0.04, -0.03)  # (shift_x, shift_y), in units of the frame width (sensor fit AUTO)
RESOLUTION = (1200, 800)

# --- The photo and the picking -------------------------------------------------------------
SAMPLES = 32
NOISE_PX = 0.3
NOISE_SEED = 2026
PHOTO_NAME = "house_photo.png"
# Where the photo-match camera starts: a generic pose looking at the house, not the true one.
START_LOCATION = (0.0, -15.0, 3.0)
START_ROTATION_EULER = (math.radians(84.0), 0.0, 0.0)

# The control points: corners visible in the photo (checked by ray casts when the sample is built).
CONTROL_POINTS = {
    name: house.FEATURES[name]
    for name in (
        "Wall FL base",
        "Wall FR base",
        "Wall BR base",
        "Eave FL",
        "Eave FR",
        "Eave BR",
        "Ridge L",
        "Ridge R",
        "Chimney FL",
        "Chimney FR",
        "Chimney BR",
        "Window L top left",
        "Window L bottom left",
        "Window L bottom right",
        "Window R top right",
        "Window R bottom left",
        "Door top left",
        "Door top right",
        "Step front left",
        "Step front right",
        "Path end left",
        "Path end right",
        "Side window top front",
        "Side window bottom back",
        "Attic window top back",
        "Attic window bottom front",
    )
}


def true_camera():
    """The true camera as plain values (no bpy needed)."""
    return {
        "location": TRUE_LOCATION,
        "rotation_euler": TRUE_ROTATION_EULER,
        "lens": TRUE_LENS_MM,
        "sensor_width": SENSOR_WIDTH_MM,
        "shift": TRUE_SHIFT,
        "resolution": RESOLUTION,
    }


def true_principal_point():
    """(u0, v0) in pixels (top-left origin, v down) of the true camera (landscape, sensor fit AUTO)."""
    return house.principal_point_px(RESOLUTION, TRUE_SHIFT)


def true_principal_distance_px():
    return house.principal_distance_px(TRUE_LENS_MM, SENSOR_WIDTH_MM, RESOLUTION)


def true_matrix_world():
    """matrix_world of the true camera (4x4 nested list, rows), from the constants alone: Blender's
    own (float32) where bpy is importable, as the true camera object has it."""
    return house.blender_matrix_world(TRUE_LOCATION, TRUE_ROTATION_EULER)


def project(world):
    """Pixel (u, v) of a world point through the true camera (the pinhole the extension uses)."""
    return house.project(world, true_matrix_world(), true_principal_distance_px(), true_principal_point())


def make_sample(zip_path, out_path, photo_path=None):
    """Build, render and save the sample; returns a dict of what was done (for the report)."""
    import bpy
    import numpy as np

    house.check_version()
    api = house.install_extension(zip_path)
    scene = bpy.context.scene
    house.build_scene(scene)
    true_cam = house.add_camera(
        scene,
        "TRUE camera",
        TRUE_LENS_MM,
        SENSOR_WIDTH_MM,
        TRUE_SHIFT,
        TRUE_LOCATION,
        TRUE_ROTATION_EULER,
        RESOLUTION,
    )
    exact, hidden = house.visible_pixels(
        scene, true_cam, CONTROL_POINTS, true_principal_point(), true_principal_distance_px()
    )
    if hidden:
        raise RuntimeError(
            "control points not visible: " + "; ".join(f"{name} is {why}" for name, why in hidden.items())
        )

    render_path = os.path.join(tempfile.mkdtemp(), PHOTO_NAME)  # the file name names the camera
    seconds = house.render_photo(scene, render_path, SAMPLES, NOISE_SEED)
    if photo_path:
        shutil.copyfile(render_path, photo_path)
    house.remove_camera(scene, true_cam)  # the truth leaves the file: only the photo and the picks keep it
    cam = api.new_photo_match(render_path)
    image = cam.photo_match.image
    image.pack()
    image.filepath_raw = "//" + PHOTO_NAME  # no temporary path in the file
    cam.location = START_LOCATION
    cam.rotation_euler = START_ROTATION_EULER
    cam.data.lens = TRUE_LENS_MM
    cam.data.sensor_width = SENSOR_WIDTH_MM
    cam.data.shift_x, cam.data.shift_y = TRUE_SHIFT
    cam.photo_match.use_image_centre = False
    cam.photo_match.principal_point = true_principal_point()

    rng = np.random.default_rng(NOISE_SEED)
    noise = rng.normal(0.0, NOISE_PX, size=(len(CONTROL_POINTS), 2))
    for (name, xyz), (du, dv) in zip(CONTROL_POINTS.items(), noise):
        empty = api.add_control_point(name, xyz)
        u, v = exact[name]
        api.add_image_point(cam, empty, (u + du, v + dv))

    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = RESOLUTION
    house.look_through_camera()
    bpy.context.view_layer.update()
    true_m = true_matrix_world()
    for obj in bpy.data.objects:
        if all(abs(obj.matrix_world[i][j] - true_m[i][j]) < 1e-3 for i in range(4) for j in range(4)):
            raise RuntimeError(f"{obj.name} has the true camera's matrix")
    if any(c.name.startswith("TRUE") for c in bpy.data.cameras):
        raise RuntimeError("the true camera's data is still in the file")

    house.save(out_path)
    return {"render_seconds": seconds, "photo": photo_path or "packed only", "points": len(CONTROL_POINTS)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", required=True, help="the built extension, dist/photo_resection-*.zip")
    parser.add_argument("--out", required=True, help="the .blend to write")
    parser.add_argument("--photo", help="also copy the rendered PNG there (it is packed in the .blend)")
    args = parser.parse_args(argv)
    run_dir = house.isolate_blender()  # before bpy is imported
    try:
        info = make_sample(args.zip, args.out, args.photo)
    finally:
        shutil.rmtree(run_dir, ignore_errors=True)
    print(
        f"wrote {args.out}: {info['points']} control points, photo rendered in "
        f"{info['render_seconds']:.1f} s ({info['photo']})"
    )
    return 0


if __name__ == "__main__":
    house.exit_without_teardown(main())
