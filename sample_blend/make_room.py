# SPDX-License-Identifier: GPL-3.0-or-later
"""Build sample_blend/room.blend: a room's corner photographed from inside, with lines along its
edges, the origin at a floor corner and a reference distance: a camera solved from lines alone.

The room (a floor, three walls, a door opening, a window opening and a table, every edge along
world X, Y or Z) is built with house.py's helpers. A TRUE camera (the constants below) stands
inside the room looking into the corner at the world origin, tilted down so that the vertical
edges converge too (three vanishing points), and renders the photo with Cycles. EDGES are the
stretches of the room's edges the true camera sees (checked by ray casts when the file is built:
the build stops if one is hidden or leaves the frame); each becomes a line on the photo match,
its endpoints the true projections plus NOISE_PX of seeded Gaussian noise (a user drawing them).
The origin and the two ends of the reference distance (REFERENCE_LENGTH along the back wall's floor edge)
are the exact projections: only the lines carry noise, so the solve's standard errors account for
all of it.

The saved file holds one photo match (as api.new_photo_match makes it) at a wrong pose with a
wrong lens, never solved, the true camera deleted. Tests import this module for the truth
(true_matrix_world(), true_principal_distance_px(), exact_lines()); importing it builds nothing.
Run with the bpy module of the oldest supported Blender (see house.check_version):

    .venv-bpy42/bin/python sample_blend/make_room.py --zip dist/photo_resection-0.1.0.zip \\
        --out sample_blend/room.blend

This script is GPL-3.0-or-later; the data it writes (room.blend, its photo) is CC0.
"""

import argparse
import math
import os
import random
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # house.py, beside this script
import house  # noqa: E402

# --- The room (metres, Z up): the corner at the origin, the floor x in [0, ROOM_X], y in [0, ROOM_Y]
ROOM_X, ROOM_Y, ROOM_H = 4.5, 4.0, 2.6
WALL = 0.12  # wall thickness, outside the room
WINDOW = (1.2, 2.6, 0.9, 2.0)  # in the back wall (y = 0): x0, x1, z0, z1
DOOR = (1.1, 2.0, 2.1)  # in the left wall (x = 0): y0, y1, top
TABLE = (1.5, 2.3, 1.7, 2.4, 0.6)  # a solid box: x0, x1, y0, y1, height

# --- The true camera (what a solve must recover) --------------------------------------------
TRUE_LOCATION = (3.6, 3.3, 1.6)
TRUE_ROTATION_EULER = (math.radians(72.0), math.radians(1.0), math.radians(138.0))  # XYZ
TRUE_LENS_MM = 18.0
SENSOR_WIDTH_MM = 36.0
RESOLUTION = (640, 480)  # principal point at the centre (no shift)

# --- The photo and the lines --------------------------------------------------------------
SAMPLES = 16
NOISE_PX = 0.3
NOISE_SEED = 2028
PHOTO_NAME = "room_photo.png"
START_LOCATION = (3.0, 3.0, 1.5)  # where the photo match starts: a generic pose, a wrong lens
START_ROTATION_EULER = (math.radians(80.0), 0.0, math.radians(135.0))
START_LENS_MM = 35.0
REFERENCE_AXIS, REFERENCE_LENGTH = "x", 3.0  # along the back wall's floor edge from the origin

_WX0, _WX1, _WZ0, _WZ1 = WINDOW
_DY0, _DY1, _DZ = DOOR
_TX0, _TX1, _TY0, _TY1, _TZ = TABLE

# name -> (direction, start, end): visible stretches of the room's edges. The lines' directions
# are given with fSpy's sign (the first axis runs into the scene: -x and -y here, see README).
EDGES = {
    "Back floor edge": ("-x", (0.3, 0.0, 0.0), (3.6, 0.0, 0.0)),
    "Back wall top": ("-x", (0.3, 0.0, ROOM_H), (2.4, 0.0, ROOM_H)),
    "Window sill": ("-x", (_WX0 + 0.1, 0.0, _WZ0), (_WX1 - 0.1, 0.0, _WZ0)),
    "Window head": ("-x", (_WX0 + 0.1, 0.0, _WZ1), (_WX1 - 0.1, 0.0, _WZ1)),
    "Table top edge X": ("-x", (_TX0 + 0.05, _TY1, _TZ), (_TX1 - 0.05, _TY1, _TZ)),
    "Table foot edge X": ("-x", (_TX0 + 0.05, _TY1, 0.0), (_TX1 - 0.05, _TY1, 0.0)),
    "Left floor edge": ("-y", (0.0, 0.3, 0.0), (0.0, _DY0 - 0.1, 0.0)),
    "Left wall top": ("-y", (0.0, 0.3, ROOM_H), (0.0, 2.1, ROOM_H)),
    "Door head": ("-y", (0.0, _DY0 + 0.08, _DZ), (0.0, _DY1 - 0.08, _DZ)),
    "Table top edge Y": ("-y", (_TX1, _TY0 + 0.05, _TZ), (_TX1, _TY1 - 0.05, _TZ)),
    "Table foot edge Y": ("-y", (_TX1, _TY0 + 0.05, 0.0), (_TX1, _TY1 - 0.05, 0.0)),
    "Corner": ("z", (0.0, 0.0, 0.2), (0.0, 0.0, ROOM_H - 0.2)),
    "Window left jamb": ("z", (_WX0, 0.0, _WZ0 + 0.1), (_WX0, 0.0, _WZ1 - 0.1)),
    "Window right jamb": ("z", (_WX1, 0.0, _WZ0 + 0.1), (_WX1, 0.0, _WZ1 - 0.1)),
    "Door front jamb": ("z", (0.0, _DY0, 0.2), (0.0, _DY0, _DZ - 0.1)),
    "Door back jamb": ("z", (0.0, _DY1, 0.2), (0.0, _DY1, _DZ - 0.1)),
    "Table corner": ("z", (_TX1, _TY1, 0.05), (_TX1, _TY1, _TZ - 0.05)),
}
ORIGIN = (0.0, 0.0, 0.0)
REFERENCE_END = (REFERENCE_LENGTH, 0.0, 0.0)


# --- The truth as plain values (no bpy needed) ---------------------------------------------


def true_principal_point():
    """(u0, v0) in pixels (top-left origin, v down): the centre, the true camera has no shift."""
    return house.principal_point_px(RESOLUTION)


def true_principal_distance_px():
    return house.principal_distance_px(TRUE_LENS_MM, SENSOR_WIDTH_MM, RESOLUTION)


def true_matrix_world():
    """matrix_world of the true camera (4x4 nested list, rows): R = Rz Ry Rx (Blender's XYZ Euler)."""
    return house.matrix_world(TRUE_LOCATION, TRUE_ROTATION_EULER)


def project(world):
    """Pixel (u, v) of a world point through the true camera (the pinhole the extension uses)."""
    return house.project(world, true_matrix_world(), true_principal_distance_px(), true_principal_point())


def exact_lines():
    """[(name, direction, pixel a, pixel b)]: the edges through the true camera, noise-free."""
    return [(name, d, project(a), project(b)) for name, (d, a, b) in EDGES.items()]


def noisy_lines(noise_px=NOISE_PX, seed=NOISE_SEED):
    """exact_lines() with seeded Gaussian noise of noise_px on each endpoint coordinate."""
    rng = random.Random(seed)
    return [
        (name, d, *((u + rng.gauss(0.0, noise_px), v + rng.gauss(0.0, noise_px)) for u, v in (a, b)))
        for name, d, a, b in exact_lines()
    ]


# --- Building the scene (bpy from here on) --------------------------------------------------


def _build_walls(bm):
    """Three walls as boxes outside the room's faces, the openings left out."""
    box, t, h = house._add_box, WALL, ROOM_H
    box(bm, -t, _WX0, -t, 0.0, 0.0, h)  # back wall (y = 0), around the window
    box(bm, _WX1, ROOM_X + t, -t, 0.0, 0.0, h)
    box(bm, _WX0, _WX1, -t, 0.0, 0.0, _WZ0)
    box(bm, _WX0, _WX1, -t, 0.0, _WZ1, h)
    box(bm, -t, 0.0, 0.0, _DY0, 0.0, h)  # left wall (x = 0), around the door
    box(bm, -t, 0.0, _DY1, ROOM_Y, 0.0, h)
    box(bm, -t, 0.0, _DY0, _DY1, _DZ, h)
    box(bm, ROOM_X, ROOM_X + t, 0.0, ROOM_Y, 0.0, h)  # right wall (x = ROOM_X)


def _build_floor(bm):
    s = 40.0  # the floor runs on outside, seen through the door and the window
    vs = [bm.verts.new((x, y, 0.0)) for x, y in ((-s, -s), (s, -s), (s, s), (-s, s))]
    bm.faces.new(vs)


def build_scene(scene):
    """The room, a sun through its open top and a sky colour."""
    import bpy

    plaster = house._plain_material("Plaster", (0.62, 0.57, 0.5), 0.8)
    tiles = house._brick_material(
        "Tiles", (0.36, 0.3, 0.24), (0.42, 0.35, 0.27), (0.2, 0.18, 0.16), 0.5, 0.5, 0.01, 0.6
    )
    wood = house._plain_material("Table", (0.25, 0.12, 0.05), 0.5)
    coll = bpy.data.collections.new("Room")
    scene.collection.children.link(coll)
    house._mesh_object("Floor", _build_floor, [tiles], coll)
    house._mesh_object("Walls", _build_walls, [plaster], coll)
    house._mesh_object("Table", lambda bm: house._add_box(bm, _TX0, _TX1, _TY0, _TY1, 0.0, _TZ), [wood], coll)

    house.add_sun(coll, 3.0, math.radians(2.0), (0.5, 0.9, 1.6))
    house.set_sky(scene, (0.55, 0.68, 0.86, 1.0), 1.0)


def check_edges(scene, cam, samples=9):
    """Raise unless the true camera sees every EDGES stretch: points along each, by ray casts."""
    points = {
        f"{name} @{k}": tuple(a[i] + (b[i] - a[i]) * k / (samples - 1) for i in range(3))
        for name, (_, a, b) in EDGES.items()
        for k in range(samples)
    }
    points.update({"Origin": ORIGIN, "Reference end": REFERENCE_END})
    _, hidden = house.visible_pixels(scene, cam, points, true_principal_point(), true_principal_distance_px())
    if hidden:
        raise RuntimeError("not visible: " + "; ".join(f"{name} is {why}" for name, why in hidden.items()))


def make_room(zip_path, out_path, photo_path=None):
    """Build, render and save the sample; returns a dict of what was done (for the report)."""
    import bpy

    house.check_version()
    api = house.install_extension(zip_path)
    scene = bpy.context.scene
    build_scene(scene)
    true_cam = house.add_camera(
        scene,
        "TRUE camera",
        TRUE_LENS_MM,
        SENSOR_WIDTH_MM,
        (0.0, 0.0),
        TRUE_LOCATION,
        TRUE_ROTATION_EULER,
        RESOLUTION,
    )
    check_edges(scene, true_cam)
    render_path = os.path.join(tempfile.mkdtemp(), PHOTO_NAME)
    seconds = house.render_photo(scene, render_path, SAMPLES, NOISE_SEED)
    if photo_path:
        shutil.copyfile(render_path, photo_path)
    house.remove_camera(scene, true_cam)  # the truth stays in this script only

    cam = api.new_photo_match(render_path)
    image = cam.photo_match.image
    image.pack()
    image.filepath_raw = "//" + PHOTO_NAME
    cam.location, cam.rotation_euler = START_LOCATION, START_ROTATION_EULER
    cam.data.lens, cam.data.sensor_width = START_LENS_MM, SENSOR_WIDTH_MM
    pm = cam.photo_match
    pm.solve_focal = True  # the lens is unknown
    pm.live_solve = False
    for name, direction, a, b in noisy_lines():
        line = pm.lines[api.add_line(cam, a, b, direction)]
        line.name = name
        line.sigma = NOISE_PX
    ref = pm.reference
    ref.use_origin, ref.origin = True, project(ORIGIN)
    ref.use_distance, ref.axis, ref.length = True, REFERENCE_AXIS, REFERENCE_LENGTH
    ref.point_a, ref.point_b = project(ORIGIN), project(REFERENCE_END)

    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = RESOLUTION
    house.look_through_camera()
    bpy.context.view_layer.update()
    if any(c.name.startswith("TRUE") for c in bpy.data.cameras):
        raise RuntimeError("the true camera's data is still in the file")
    house.save(out_path)
    return {"render_seconds": seconds, "lines": len(pm.lines), "photo": photo_path or "packed only"}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", required=True, help="the built extension, dist/photo_resection-*.zip")
    parser.add_argument(
        "--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "room.blend")
    )
    parser.add_argument("--photo", help="also copy the rendered PNG there (it is packed in the .blend)")
    args = parser.parse_args(argv)
    run_dir = house.isolate_blender()  # before bpy is imported
    try:
        info = make_room(args.zip, args.out, args.photo)
    finally:
        shutil.rmtree(run_dir, ignore_errors=True)
    print(
        f"wrote {args.out}: {info['lines']} lines, "
        f"photo rendered in {info['render_seconds']:.1f} s ({info['photo']})"
    )
    return 0


if __name__ == "__main__":
    house.exit_without_teardown(main())
