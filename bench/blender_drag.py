# SPDX-License-Identifier: GPL-3.0-or-later
"""The picking tool's costs inside Blender (bpy module): one drag step, and the solve on release.

Run with a bpy interpreter: ``.venv-bpy50/bin/python -m bench.blender_drag --zip dist/...zip``.
The extension is installed from the zip as a user would; the photo match is built through its
scripting API. A drag step is what the tool does at each mouse move: move the pair, solve the pose
(live.DragSolver.step: no search for wrong pairs, the lens held), place the camera, then compute and
draw the Image Editor overlay into an off-screen buffer (Mesa's software OpenGL here; a GPU draws it
faster). The release is live.release: the full solve with the search for wrong pairs.
Targets (issue 9): a drag step at 60 Hz or more for 200 pairs; the release within 16 ms for 50.
"""

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

_RUN = tempfile.mkdtemp(prefix="pr-bench-blender-")
os.environ["BLENDER_USER_RESOURCES"] = os.path.join(_RUN, "user")

import bpy  # noqa: E402  (after Blender's user folder is set)
import numpy as np  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Euler, Vector  # noqa: E402

MODULE = "bl_ext.user_default.photo_resection"
WIDTH, HEIGHT = 1600, 1200


def _install(zip_path):
    import addon_utils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.extensions.package_install_files(
        filepath=os.path.abspath(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        sys.exit(f"error: could not install {zip_path}")
    addon_utils.enable(MODULE, default_set=True, handle_error=None)
    return __import__(MODULE + ".addon", fromlist=["api", "live", "overlay"])


def _photo():
    image = bpy.data.images.new("photo", WIDTH, HEIGHT)
    path = os.path.join(_RUN, "photo.png")
    image.filepath_raw = path
    image.file_format = "PNG"
    image.save()
    bpy.data.images.remove(image)
    return path


def _match(addon, n, seed):
    """A photo match of n pairs, picked at the true camera's pixels with 0.5 px noise."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    truth = bpy.data.objects.new("Truth", bpy.data.cameras.new("Truth"))
    scene.collection.objects.link(truth)
    truth.data.lens = 35.0
    truth.location, truth.rotation_euler = (4.0, -9.0, 3.0), Euler((1.25, 0.0, 0.4))
    bpy.context.view_layer.update()
    cam = addon.api.new_photo_match(_photo())
    cam.data.lens = 35.0
    cam.photo_match.live_solve = True
    rng = np.random.default_rng(seed)
    inv = truth.matrix_world.inverted()
    i = 0
    while i < n:
        p = Vector(rng.uniform(-3.0, 3.0, 3))
        view = world_to_camera_view(scene, truth, p)
        if (inv @ p).z > -1.0 or not (0.02 < view.x < 0.98 and 0.02 < view.y < 0.98):
            continue
        empty = addon.api.add_control_point(f"P{i:03d}", tuple(p))
        uv = (view.x * WIDTH + rng.normal(0, 0.5), (1.0 - view.y) * HEIGHT + rng.normal(0, 0.5))
        addon.api.add_image_point(cam, empty, uv)
        i += 1
    addon.api.solve(cam)
    return cam


def _offscreen():
    """GPU drawing works headless once one Workbench render has run (a 4x4 one)."""
    scene = bpy.context.scene
    saved = scene.render.resolution_x, scene.render.resolution_y, scene.render.engine
    scene.render.resolution_x = scene.render.resolution_y = 4
    scene.render.engine = "BLENDER_WORKBENCH"
    bpy.ops.render.render()
    scene.render.resolution_x, scene.render.resolution_y, scene.render.engine = saved
    import gpu

    return gpu.types.GPUOffScreen(WIDTH, HEIGHT)


def _median(samples):
    return statistics.median(samples)


def drag_steps(addon, n, steps):
    cam = _match(addon, n, seed=n)
    offscreen = _offscreen()
    scene, pair = bpy.context.scene, cam.photo_match.points[0]
    solver = addon.live.DragSolver()
    start = tuple(pair.image)
    times, solves = [], []

    def to_region(u, v):
        return u, HEIGHT - v

    for k in range(steps):
        t = time.perf_counter()
        pair.image = (start[0] + 0.3 * (k % 7), start[1] - 0.2 * (k % 5))
        solver.step(bpy.context, cam)
        geo = addon.overlay.geometry(cam, scene, to_region)
        with offscreen.bind():
            addon.overlay.draw_geometry(geo)
        times.append(time.perf_counter() - t)
        solves.append(cam.photo_match.last_solve_ms / 1000.0)
    offscreen.free()
    return {
        "pairs": n,
        "step_ms": 1000 * _median(times),
        "solve_ms": 1000 * _median(solves),
        "hz": 1.0 / _median(times),
        "skipped": solver.skipped,
    }


def releases(addon, n, repeat):
    cam = _match(addon, n, seed=1000 + n)
    name = cam.photo_match.points[0].name
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        outcome = addon.live.release(bpy.context, cam, name)
        times.append(time.perf_counter() - t)
    return {"pairs": n, "release_ms": 1000 * _median(times), "outcome": outcome[1] if outcome else None}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--zip", required=True)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args(argv)
    addon = _install(args.zip)
    out = {"blender": bpy.app.version_string, "drag": [], "release": []}
    for n in (26, 50, 200):
        out["drag"].append(drag_steps(addon, n, args.steps))
        out["release"].append(releases(addon, n, max(5, args.steps // 4)))
    print(f"Blender {out['blender']} (bpy module), one drag step of the picking tool:")
    for row in out["drag"]:
        print(
            f"  {row['pairs']:4d} pairs: {row['step_ms']:6.2f} ms per step ({row['hz']:5.0f} Hz; "
            f"of which the solve {row['solve_ms']:.2f} ms; steps skipped {row['skipped']})"
        )
    print("The solve on release (with the search for wrong pairs):")
    for row in out["release"]:
        print(f"  {row['pairs']:4d} pairs: {row['release_ms']:6.2f} ms   [{row['outcome']}]")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
