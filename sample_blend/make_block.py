# SPDX-License-Identifier: GPL-3.0-or-later
"""Build sample_blend/block.blend: the sample house photographed from several positions, one block.

The house of house.py (the one of sample.blend) is photographed by the TRUE cameras below, all
with one lens, each photo rendered with Cycles and packed into the .blend as a photo match of one
lens group. The picked points are the house's corners (house.FEATURES) that each true camera sees
(in front, in the frame, not occluded: ray casts), at their projection through the true camera
plus seeded Gaussian "picking" noise of NOISE_PX. A few corners are control points (known world
positions, Empties in "Control Points"); every other corner seen in two or more photos is a tie
point (an Empty in "Tie Points" at the origin, its position unknown). No photo has to see four
control points: Solve Block orients the rest through the tie points.

The saved file holds the photo matches at a wrong pose and a wrong focal length (START_LENS_MM,
which the block solves: the lens group shares it), never solved: the true cameras are deleted
before saving; the sensor and the principal point (the centre) are the true ones. Tests and `make
demo` import this module for the truth (true_cameras(), LENS_MM, CONTROL, house.FEATURES);
importing it builds nothing. Run with the bpy module of the oldest supported Blender (see
make_sample.py):

    .venv-bpy42/bin/python sample_blend/make_block.py --zip dist/photo_resection-0.1.0.zip \\
        --out sample_blend/block.blend

This script is GPL-3.0-or-later; the data it writes (block.blend, the photos) is CC0.
"""

import argparse
import math
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # house.py, beside this script
import house  # noqa: E402

# --- The true cameras (what Solve Block must recover) ----------------------------------------
# name -> (exposure station, the point it looks at, roll in degrees), world metres; the front of
# the house faces -y. One lens for all: principal point at the centre of the photo.
TRUE_CAMERAS = {
    "Front left": ((-9.5, -11.5, 1.8), (-0.5, 0.0, 2.2), 2.0),
    "Front": ((1.5, -14.0, 2.6), (0.0, 0.0, 2.0), -1.0),
    "Front right": ((10.5, -10.0, 2.2), (0.5, 0.0, 2.4), 1.5),
    "Right": ((14.5, 1.5, 3.2), (0.0, 0.0, 2.6), 0.0),
    "Back right": ((9.5, 11.5, 2.0), (0.0, 0.5, 2.4), -2.0),
    "Back left": ((-10.0, 10.5, 3.6), (0.0, 0.0, 2.2), 1.0),
    "Left": ((-14.5, -2.0, 2.4), (0.0, 0.0, 2.5), -1.5),
}
LENS_MM = 24.0
SENSOR_WIDTH_MM = 36.0
RESOLUTION = (640, 480)
LENS_GROUP = "Sample camera"
# The photo matches start from this focal length and solve it: one lens for all seven photos.
START_LENS_MM = 26.0

# --- The photos and the picking ----------------------------------------------------------------
SAMPLES = 16
NOISE_PX = 0.3
NOISE_SEED = 2027
# Control points (known positions) among the features; the other features seen twice are tie points.
CONTROL = ("Wall FL base", "Wall BR base", "Ridge L", "Chimney FR")


def principal_point():
    """(u0, v0) in pixels (top-left origin, v down): the centre of the photo."""
    return house.principal_point_px(RESOLUTION)


def principal_distance_px():
    return house.principal_distance_px(LENS_MM, SENSOR_WIDTH_MM, RESOLUTION)


def _look_at(station, target, roll_deg):
    """cam_to_world rotation (3x3 rows) of a camera at station looking at target, world Z up on the
    photo, turned by roll about its viewing axis (Blender's camera looks down its -Z, +Y up)."""
    back = [s - t for s, t in zip(station, target)]  # the camera's +Z
    n = math.sqrt(sum(c * c for c in back))
    z = [c / n for c in back]
    x = [-z[1], z[0], 0.0]  # (0, 0, 1) x z: horizontal
    n = math.hypot(x[0], x[1])
    x = [c / n for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    r = math.radians(roll_deg)
    x, y = (
        [math.cos(r) * a + math.sin(r) * b for a, b in zip(x, y)],
        [-math.sin(r) * a + math.cos(r) * b for a, b in zip(x, y)],
    )
    return [[x[i], y[i], z[i]] for i in range(3)]  # columns: the camera's axes in the world


def true_cameras():
    """name -> {"location", "rotation" (cam_to_world 3x3 rows), "matrix_world" (4x4 rows)}, from the
    constants alone (no bpy needed)."""
    out = {}
    for name, (station, target, roll) in TRUE_CAMERAS.items():
        rot = _look_at(station, target, roll)
        mw = [rot[i] + [station[i]] for i in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
        out[name] = {"location": tuple(station), "rotation": rot, "matrix_world": mw}
    return out


def photo_name(camera_name):
    return camera_name.lower().replace(" ", "_") + ".png"


def make_block(zip_path, out_path):
    """Build, render and save the block; returns a dict of what was done (for the report)."""
    import bpy
    import numpy as np
    from mathutils import Matrix

    house.check_version()
    api = house.install_extension(zip_path)
    scene = bpy.context.scene
    house.build_scene(scene)
    folder = tempfile.mkdtemp()
    photos, seconds = [], 0.0
    for name, truth in true_cameras().items():
        euler = Matrix(truth["rotation"]).to_euler("XYZ")
        cam = house.add_camera(
            scene, "TRUE " + name, LENS_MM, SENSOR_WIDTH_MM, (0.0, 0.0), truth["location"], euler, RESOLUTION
        )
        seen, _ = house.visible_pixels(scene, cam, house.FEATURES, principal_point(), principal_distance_px())
        path = os.path.join(folder, photo_name(name))  # the file name names the photo match
        seconds += house.render_photo(scene, path, SAMPLES, NOISE_SEED)
        house.remove_camera(scene, cam)  # the truth leaves the file: only the photos and picks keep it
        photos.append((name, path, seen))

    views = {}
    for _, _, seen in photos:
        for point in seen:
            views[point] = views.get(point, 0) + 1
    missing = [name for name in CONTROL if name not in views]
    if missing:
        raise RuntimeError(f"control points seen in no photo: {', '.join(missing)}")
    points = {name: None for name in house.FEATURES if name in CONTROL or views.get(name, 0) >= 2}
    for name in points:  # Empties in the order of house.FEATURES
        xyz = house.FEATURES[name]
        points[name] = api.add_control_point(name, xyz) if name in CONTROL else api.add_tie_point(name)

    rng = np.random.default_rng(NOISE_SEED)
    for name, path, seen in photos:
        cam = api.new_photo_match(path)
        cam.name = name
        image = cam.photo_match.image
        image.pack()
        image.filepath_raw = "//" + photo_name(name)  # no temporary path in the file
        cam.data.lens = START_LENS_MM
        cam.photo_match.solve_focal = True
        cam.data.sensor_fit = "AUTO"
        cam.data.sensor_width = SENSOR_WIDTH_MM
        cam.photo_match.use_image_centre = True
        cam.photo_match.lens_group = LENS_GROUP
        for point, (u, v) in seen.items():
            if point in points:
                du, dv = rng.normal(0.0, NOISE_PX, 2)
                api.add_image_point(cam, points[point], (u + du, v + dv))

    scene.camera = bpy.data.objects[photos[0][0]]
    scene.render.resolution_x, scene.render.resolution_y = RESOLUTION
    house.look_through_camera()
    bpy.context.view_layer.update()
    for truth in true_cameras().values():
        true_m = truth["matrix_world"]
        for obj in bpy.data.objects:
            if all(abs(obj.matrix_world[i][j] - true_m[i][j]) < 1e-3 for i in range(4) for j in range(4)):
                raise RuntimeError(f"{obj.name} has a true camera's matrix")
    if any(c.name.startswith("TRUE") for c in bpy.data.cameras):
        raise RuntimeError("a true camera's data is still in the file")
    house.save(out_path)
    return {
        "render_seconds": seconds,
        "photos": {name: sum(1 for p in seen if p in points) for name, _, seen in photos},
        "control": {name: sum(1 for p in seen if p in CONTROL) for name, _, seen in photos},
        "ties": len(points) - len(CONTROL),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", required=True, help="the built extension, dist/photo_resection-*.zip")
    parser.add_argument("--out", required=True, help="the .blend to write")
    args = parser.parse_args(argv)
    run_dir = house.isolate_blender()  # before bpy is imported
    try:
        info = make_block(args.zip, args.out)
    finally:
        shutil.rmtree(run_dir, ignore_errors=True)
    print(
        f"wrote {args.out}: {len(info['photos'])} photos rendered in {info['render_seconds']:.1f} s, "
        f"{len(CONTROL)} control points, {info['ties']} tie points"
    )
    for name, count in info["photos"].items():
        print(f"  {name}: {count} points, {info['control'][name]} of them control")
    return 0


if __name__ == "__main__":
    house.exit_without_teardown(main())
