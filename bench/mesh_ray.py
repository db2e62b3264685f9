# SPDX-License-Identifier: GPL-3.0-or-later
"""One click of the Place Control Point tool on a large mesh (issue 12): the ray cast and the snap.

Part of ``make bench``; by hand with a bpy interpreter:
``.venv-bpy50/bin/python -m bench.mesh_ray --zip dist/photo_resection-0.1.0.zip [--faces 1000000 5000000]``.
The extension is installed from the zip. For each size a grid of about that many quads with a
rough random relief (a stand-in for a scan) is built with bmesh; then, over random rays from a
view above it: the first Scene.ray_cast (Blender builds the mesh's BVH then), the median of the
next ones, and the tool's own steps (mesh_points.cast, and mesh_points.snap, which reads the hit
face's vertices from the evaluated mesh). Target: one ray cast well under a frame (16 ms).
The first cast after the mesh changes pays for the BVH: the tool's first click on a new scan.
"""

import argparse
import importlib
import math
import os
import statistics
import sys
import tempfile
import time

_RUN = tempfile.mkdtemp(prefix="pr-bench-mesh-")
os.environ["BLENDER_USER_RESOURCES"] = os.path.join(_RUN, "user")

import bpy  # noqa: E402  (after Blender's user folder is set)
import numpy as np  # noqa: E402
from mathutils import Vector  # noqa: E402

MODULE = "bl_ext.user_default.photo_resection"
SIZE = 100.0  # metres across the grid


def _install(zip_path):
    import addon_utils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.extensions.package_install_files(
        filepath=os.path.abspath(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        sys.exit(f"installing {zip_path} failed: {result}")
    addon_utils.enable(MODULE, default_set=True)
    return importlib.import_module(MODULE + ".addon.mesh_points")


def _terrain(faces, rng):
    """A grid mesh object of about `faces` quads, its vertices raised by up to 1 m at random."""
    import bmesh  # importable only once bpy is

    n = max(1, round(math.sqrt(faces)))
    start = time.perf_counter()
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=n, y_segments=n, size=SIZE / 2)
    mesh = bpy.data.meshes.new("Scan")
    bm.to_mesh(mesh)
    bm.free()
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    co[2::3] = rng.uniform(0.0, 1.0, len(mesh.vertices))
    mesh.vertices.foreach_set("co", co)
    mesh.update()
    obj = bpy.data.objects.new("Scan", mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.update()
    return obj, len(mesh.polygons), time.perf_counter() - start


def _rays(rng, count):
    """Rays from 30 m above the grid towards random points on it."""
    out = []
    for _ in range(count):
        target = Vector((*rng.uniform(-0.45 * SIZE, 0.45 * SIZE, 2), 0.5))
        origin = Vector((0.0, -40.0, 30.0))
        out.append((origin, (target - origin).normalized()))
    return out


def _ms(samples):
    return 1000.0 * statistics.median(samples)


def bench(mesh_points, faces, repeat, rng):
    obj, count, build_s = _terrain(faces, rng)
    scene, context = bpy.context.scene, bpy.context
    rays = _rays(rng, repeat + 1)
    depsgraph = context.evaluated_depsgraph_get()
    start = time.perf_counter()
    first = scene.ray_cast(depsgraph, *rays[0])
    first_s = time.perf_counter() - start
    assert first[0], "the first ray missed the grid"
    raw, tool_cast, tool_snap = [], [], []
    window = context.window
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    rv3d = area.spaces.active.region_3d
    for origin, direction in rays[1:]:
        t0 = time.perf_counter()
        scene.ray_cast(context.evaluated_depsgraph_get(), origin, direction)
        t1 = time.perf_counter()
        hit = mesh_points.cast(context, origin, direction)
        t2 = time.perf_counter()
        mesh_points.snap(context, region, rv3d, (100.0, 100.0), hit)
        t3 = time.perf_counter()
        raw.append(t1 - t0)
        tool_cast.append(t2 - t1)
        tool_snap.append(t3 - t2)
    # After a click the tool has added a control point: the mesh is not evaluated again, its BVH kept.
    mesh_points.place(context, "Bench", hit[0], hit[1], hit[3])
    context.view_layer.update()
    t0 = time.perf_counter()
    scene.ray_cast(context.evaluated_depsgraph_get(), *rays[1])
    after_s = time.perf_counter() - t0
    print(
        f"{count:>9,d} faces (built in {build_s:5.1f} s): first ray cast {first_s * 1000:8.1f} ms "
        f"(BVH built), then median Scene.ray_cast {_ms(raw):.3f} ms, "
        f"mesh_points.cast {_ms(tool_cast):.3f} ms, snap {_ms(tool_snap):.3f} ms (over {repeat} rays); "
        f"after a point was placed {after_s * 1000:.3f} ms"
    )
    bpy.data.objects.remove(obj)
    bpy.data.meshes.remove(bpy.data.meshes["Scan"])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--zip", required=True)
    parser.add_argument("--faces", type=int, nargs="+", default=[1_000_000, 5_000_000])
    parser.add_argument("--repeat", type=int, default=200)
    args = parser.parse_args(argv)
    mesh_points = _install(args.zip)
    rng = np.random.default_rng(12)
    print(f"Blender {bpy.app.version_string}, {os.cpu_count()} cores")
    for faces in args.faces:
        bench(mesh_points, faces, args.repeat, rng)


if __name__ == "__main__":
    main()
