# SPDX-License-Identifier: GPL-3.0-or-later
"""The sample house, and what the scripts that photograph it share (make_sample.py, make_block.py,
make_room.py, house_lines.py).

The house (a brick house with a slate roof, white window and door frames, a chimney, a doorstep
and a paved path, on a grass ground plane) is built from an empty factory scene with bmesh and
procedural shader nodes only. FEATURES names its corners (world metres, Z up), the points a user
would pick; each script takes its control and tie points from there. The rest: a camera with a
given interior and pose, which features a camera sees (in front, in the frame, not occluded) and
where (pixels), the true cameras' pinhole (principal point, principal distance, matrix_world and
the projection, as plain values), and the Cycles render of a photo.

The constants need no bpy; everything that builds or renders imports it when called. Not part of
the extension (sample_blend/ is left out of its zip). GPL-3.0-or-later; what it makes is CC0.
"""

import math
import os
import tempfile
import time

# --- The house (metres, Z up): footprint x in [-HX, HX], y in [-HY, HY] ---------------------
HX, HY = 4.0, 3.0
EAVE_Z, RIDGE_Z = 3.0, 5.0  # wall top at the long sides, ridge (gable apex) of the walls
ROOF_OVER_X, ROOF_OVER_Y = 0.3, 0.45  # roof overhang at the gables (x) and the eaves (y)
ROOF_THICK = 0.2  # vertical thickness of the roof slab (the fascia height)
FRAME_OUT = 0.06  # window and door frames stand this far out of the wall
FRAME_BAR = 0.1
SLOPE = (RIDGE_Z - EAVE_Z) / HY
ROOF_EDGE_Z = EAVE_Z - SLOPE * ROOF_OVER_Y  # underside of the roof at the eave overhang
RX, RY = HX + ROOF_OVER_X, HY + ROOF_OVER_Y
# Openings, as (centre, width, bottom, top): front windows and door on y = -HY, side on x = +HX.
FRONT_WINDOWS = {"Window L": (-2.5, 1.2, 1.0, 2.2), "Window R": (2.5, 1.2, 1.0, 2.2)}
DOOR = (0.0, 1.0, 0.0, 2.1)  # the opening; its frame adds FRAME_BAR left, right and on top
SIDE_WINDOWS = {"Side window": (-0.2, 1.2, 1.0, 2.2), "Attic window": (0.0, 0.7, 3.3, 3.9)}
CHIMNEY = (1.8, 2.4, 0.8, 1.4, 4.0, 6.2)  # x0, x1, y0, y1, z0, z1
STEP = (-0.8, 0.8, -HY - 0.5, -HY, 0.16)  # x0, x1, y0, y1, height
PATH = (-0.6, 0.6, -9.0, -HY - 0.5, 0.03)
GROUND_SIZE = 200.0

_FY = -HY - FRAME_OUT  # front face of the frames on the front wall
_SX = HX + FRAME_OUT  # front face of the frames on the side wall
_DX = DOOR[1] / 2 + FRAME_BAR
_DZ = DOOR[3] + FRAME_BAR

# name -> (x, y, z): the house's corners a user would pick. Whether one is seen in a photo is
# decided by visible_pixels (ray casts), never assumed.
FEATURES = {
    "Wall FL base": (-HX, -HY, 0.0),
    "Wall FR base": (HX, -HY, 0.0),
    "Wall BR base": (HX, HY, 0.0),
    "Wall BL base": (-HX, HY, 0.0),
    "Eave FL": (-RX, -RY, ROOF_EDGE_Z),
    "Eave FR": (RX, -RY, ROOF_EDGE_Z),
    "Eave BR": (RX, RY, ROOF_EDGE_Z),
    "Eave BL": (-RX, RY, ROOF_EDGE_Z),
    "Eave top FL": (-RX, -RY, ROOF_EDGE_Z + ROOF_THICK),
    "Eave top FR": (RX, -RY, ROOF_EDGE_Z + ROOF_THICK),
    "Eave top BR": (RX, RY, ROOF_EDGE_Z + ROOF_THICK),
    "Eave top BL": (-RX, RY, ROOF_EDGE_Z + ROOF_THICK),
    "Ridge L": (-RX, 0.0, RIDGE_Z + ROOF_THICK),
    "Ridge R": (RX, 0.0, RIDGE_Z + ROOF_THICK),
    "Ridge under L": (-RX, 0.0, RIDGE_Z),
    "Ridge under R": (RX, 0.0, RIDGE_Z),
    "Chimney FL": (CHIMNEY[0], CHIMNEY[2], CHIMNEY[5]),
    "Chimney FR": (CHIMNEY[1], CHIMNEY[2], CHIMNEY[5]),
    "Chimney BR": (CHIMNEY[1], CHIMNEY[3], CHIMNEY[5]),
    "Chimney BL": (CHIMNEY[0], CHIMNEY[3], CHIMNEY[5]),
    # Where the chimney's vertical edges come out of the back slope of the roof.
    "Chimney foot FL": (CHIMNEY[0], CHIMNEY[2], RIDGE_Z + ROOF_THICK - SLOPE * CHIMNEY[2]),
    "Chimney foot FR": (CHIMNEY[1], CHIMNEY[2], RIDGE_Z + ROOF_THICK - SLOPE * CHIMNEY[2]),
    "Chimney foot BR": (CHIMNEY[1], CHIMNEY[3], RIDGE_Z + ROOF_THICK - SLOPE * CHIMNEY[3]),
    "Chimney foot BL": (CHIMNEY[0], CHIMNEY[3], RIDGE_Z + ROOF_THICK - SLOPE * CHIMNEY[3]),
    **{
        f"{name} {zw} {xw}": (cx + sx * w / 2, _FY, z)
        for name, (cx, w, z0, z1) in FRONT_WINDOWS.items()
        for zw, z in (("top", z1), ("bottom", z0))
        for xw, sx in (("left", -1), ("right", 1))
    },
    **{  # the inner corners of the frames (the glass's corners, seen over the frame's depth)
        f"{name} glass {zw} {xw}": (cx + sx * (w / 2 - FRAME_BAR), _FY, z - sz * FRAME_BAR)
        for name, (cx, w, z0, z1) in FRONT_WINDOWS.items()
        for zw, z, sz in (("top", z1, 1), ("bottom", z0, -1))
        for xw, sx in (("left", -1), ("right", 1))
    },
    "Door top left": (-_DX, _FY, _DZ),
    "Door top right": (_DX, _FY, _DZ),
    "Door foot left": (-_DX, _FY, STEP[4]),
    "Door foot right": (_DX, _FY, STEP[4]),
    "Door opening top left": (DOOR[0] - DOOR[1] / 2, _FY, DOOR[3]),
    "Door opening top right": (DOOR[0] + DOOR[1] / 2, _FY, DOOR[3]),
    "Step front left": (STEP[0], STEP[2], STEP[4]),
    "Step front right": (STEP[1], STEP[2], STEP[4]),
    "Step foot left": (STEP[0], STEP[2], 0.0),
    "Step foot right": (STEP[1], STEP[2], 0.0),
    "Path end left": (PATH[0], PATH[2], PATH[4]),
    "Path end right": (PATH[1], PATH[2], PATH[4]),
    **{  # on the gable wall at x = +HX: "front" towards -y
        f"{name} {zw} {yw}": (_SX, cy + sy * w / 2, z)
        for name, (cy, w, z0, z1) in SIDE_WINDOWS.items()
        for zw, z in (("top", z1), ("bottom", z0))
        for yw, sy in (("front", -1), ("back", 1))
    },
}


# --- Building the scene (bpy from here on) --------------------------------------------------


def _planar_uvs(bm):
    """UVs in metres on every face: u horizontal along the face, v up it (bricks stay level)."""
    from mathutils import Vector

    uv = bm.loops.layers.uv.verify()
    up = Vector((0.0, 0.0, 1.0))
    for face in bm.faces:
        n = face.normal
        u_axis = up.cross(n)
        if u_axis.length < 1e-6:  # horizontal face
            u_axis = Vector((1.0, 0.0, 0.0))
        u_axis.normalize()
        v_axis = n.cross(u_axis)
        for loop in face.loops:
            co = loop.vert.co
            loop[uv].uv = (co.dot(u_axis), co.dot(v_axis))


def _mesh_object(name, build, materials, collection):
    """A mesh object from build(bm) (which may set face material indices), with planar UVs."""
    import bmesh
    import bpy

    bm = bmesh.new()
    build(bm)
    bmesh.ops.recalc_face_normals(bm, faces=bm.faces[:])
    bm.normal_update()
    _planar_uvs(bm)
    mesh = bpy.data.meshes.new(name)
    bm.to_mesh(mesh)
    bm.free()
    for mat in materials:
        mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    return obj


def _add_box(bm, x0, x1, y0, y1, z0, z1, material=0):
    vs = [bm.verts.new((x, y, z)) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    quads = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
    for q in quads:
        bm.faces.new([vs[i] for i in q]).material_index = material


def _build_walls(bm):
    """The walls as one closed prism: a box with gable pentagons at x = -HX and x = +HX."""
    section = [(-HY, 0.0), (HY, 0.0), (HY, EAVE_Z), (0.0, RIDGE_Z), (-HY, EAVE_Z)]
    left = [bm.verts.new((-HX, y, z)) for y, z in section]
    right = [bm.verts.new((HX, y, z)) for y, z in section]
    bm.faces.new(left)
    bm.faces.new(right)
    for i in range(5):
        j = (i + 1) % 5
        bm.faces.new((left[i], left[j], right[j], right[i]))


def _build_roof(bm):
    """The roof slab: slate on the two slopes (material 0), white trim everywhere else (material 1)."""
    # Cross-section (y, z): eave bottom, eave top, ridge top, eave top, eave bottom, ridge bottom.
    section = [
        (-RY, ROOF_EDGE_Z),
        (-RY, ROOF_EDGE_Z + ROOF_THICK),
        (0.0, RIDGE_Z + ROOF_THICK),
        (RY, ROOF_EDGE_Z + ROOF_THICK),
        (RY, ROOF_EDGE_Z),
        (0.0, RIDGE_Z),
    ]
    left = [bm.verts.new((-RX, y, z)) for y, z in section]
    right = [bm.verts.new((RX, y, z)) for y, z in section]
    for side in (left, right):  # the concave end split into two quads
        bm.faces.new((side[0], side[1], side[2], side[5])).material_index = 1
        bm.faces.new((side[5], side[2], side[3], side[4])).material_index = 1
    for i in range(6):
        j = (i + 1) % 6
        face = bm.faces.new((left[i], left[j], right[j], right[i]))
        face.material_index = 0 if i in (1, 2) else 1


def _build_front_frames(bm):
    """Window frames (white, 0), glass (1), the door frame (0) and the door (2) on the front wall."""
    y_frame, y_glass = -HY - FRAME_OUT, -HY - 0.01
    for cx, w, z0, z1 in FRONT_WINDOWS.values():
        x0, x1 = cx - w / 2, cx + w / 2
        _add_box(bm, x0, x1, y_frame, -HY, z0, z0 + FRAME_BAR)
        _add_box(bm, x0, x1, y_frame, -HY, z1 - FRAME_BAR, z1)
        _add_box(bm, x0, x0 + FRAME_BAR, y_frame, -HY, z0 + FRAME_BAR, z1 - FRAME_BAR)
        _add_box(bm, x1 - FRAME_BAR, x1, y_frame, -HY, z0 + FRAME_BAR, z1 - FRAME_BAR)
        _add_box(bm, cx - 0.03, cx + 0.03, y_frame + 0.02, -HY, z0 + FRAME_BAR, z1 - FRAME_BAR)
        _add_box(bm, x0 + FRAME_BAR, x1 - FRAME_BAR, y_glass, -HY, z0 + FRAME_BAR, z1 - FRAME_BAR, 1)
    cx, w, z0, z1 = DOOR
    x0, x1 = cx - w / 2, cx + w / 2
    _add_box(bm, x0 - FRAME_BAR, x0, y_frame, -HY, STEP[4], z1 + FRAME_BAR)
    _add_box(bm, x1, x1 + FRAME_BAR, y_frame, -HY, STEP[4], z1 + FRAME_BAR)
    _add_box(bm, x0, x1, y_frame, -HY, z1, z1 + FRAME_BAR)
    _add_box(bm, x0, x1, -HY - 0.02, -HY, STEP[4], z1, 2)


def _build_side_frames(bm):
    """Window frames (0) and glass (1) on the gable wall at x = +HX."""
    x_frame, x_glass = HX + FRAME_OUT, HX + 0.01
    for cy, w, z0, z1 in SIDE_WINDOWS.values():
        y0, y1 = cy - w / 2, cy + w / 2
        _add_box(bm, HX, x_frame, y0, y1, z0, z0 + FRAME_BAR)
        _add_box(bm, HX, x_frame, y0, y1, z1 - FRAME_BAR, z1)
        _add_box(bm, HX, x_frame, y0, y0 + FRAME_BAR, z0 + FRAME_BAR, z1 - FRAME_BAR)
        _add_box(bm, HX, x_frame, y1 - FRAME_BAR, y1, z0 + FRAME_BAR, z1 - FRAME_BAR)
        _add_box(bm, HX, x_glass, y0 + FRAME_BAR, y1 - FRAME_BAR, z0 + FRAME_BAR, z1 - FRAME_BAR, 1)


def _build_ground(bm):
    h = GROUND_SIZE / 2
    vs = [bm.verts.new((x, y, 0.0)) for x, y in ((-h, -h), (h, -h), (h, h), (-h, h))]
    bm.faces.new(vs)


# --- Materials: procedural nodes only --------------------------------------------------------


def _socket(sockets, identifier):
    return next(s for s in sockets if s.identifier == identifier)


def _material(name):
    """A material with an empty node tree but for the output and a Principled BSDF."""
    import bpy

    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender 4.x; 5.x materials always have their node tree
        mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    mat.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat, bsdf


def _uv_node(mat):
    node = mat.node_tree.nodes.new("ShaderNodeTexCoord")
    return node.outputs["UV"]


def _brick_material(name, color1, color2, mortar, width, height, mortar_size, roughness, bias=0.0):
    mat, bsdf = _material(name)
    brick = mat.node_tree.nodes.new("ShaderNodeTexBrick")
    brick.offset = 0.5
    brick.squash_frequency = 1
    mat.node_tree.links.new(_uv_node(mat), brick.inputs["Vector"])
    for key, value in (
        ("Color1", color1),
        ("Color2", color2),
        ("Mortar", mortar),
        ("Scale", 1.0),
        ("Mortar Size", mortar_size),
        ("Bias", bias),
        ("Brick Width", width),
        ("Row Height", height),
    ):
        brick.inputs[key].default_value = (*value, 1.0) if isinstance(value, tuple) else value
    mat.node_tree.links.new(brick.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = roughness
    return mat


def _plain_material(name, color, roughness):
    mat, bsdf = _material(name)
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    return mat


def _grass_material():
    """Two greens mixed by a large noise, with a fine noise for texture."""
    mat, bsdf = _material("Grass")
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    uv = _uv_node(mat)
    coarse = nodes.new("ShaderNodeTexNoise")
    coarse.inputs["Scale"].default_value = 0.35
    coarse.inputs["Detail"].default_value = 4.0
    fine = nodes.new("ShaderNodeTexNoise")
    fine.inputs["Scale"].default_value = 12.0
    fine.inputs["Detail"].default_value = 2.0
    links.new(uv, coarse.inputs["Vector"])
    links.new(uv, fine.inputs["Vector"])
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].position = 0.35
    ramp.color_ramp.elements[0].color = (0.10, 0.22, 0.04, 1.0)
    ramp.color_ramp.elements[1].position = 0.65
    ramp.color_ramp.elements[1].color = (0.24, 0.33, 0.08, 1.0)
    links.new(coarse.outputs["Fac"], ramp.inputs["Fac"])
    mix = nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.blend_type = "MULTIPLY"
    _socket(mix.inputs, "Factor_Float").default_value = 0.5
    links.new(ramp.outputs["Color"], _socket(mix.inputs, "A_Color"))
    links.new(fine.outputs["Color"], _socket(mix.inputs, "B_Color"))
    links.new(_socket(mix.outputs, "Result_Color"), bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.95
    return mat


def _materials():
    return {
        "brick": _brick_material(
            "Brick", (0.42, 0.11, 0.05), (0.56, 0.2, 0.09), (0.72, 0.7, 0.64), 0.25, 0.08, 0.012, 0.85, 0.1
        ),
        "slate": _brick_material(
            "Slate", (0.07, 0.08, 0.1), (0.13, 0.14, 0.17), (0.02, 0.02, 0.025), 0.4, 0.25, 0.02, 0.6
        ),
        "paving": _brick_material(
            "Paving", (0.5, 0.49, 0.45), (0.6, 0.58, 0.53), (0.25, 0.24, 0.22), 0.6, 0.4, 0.015, 0.8
        ),
        "trim": _plain_material("White trim", (0.85, 0.85, 0.82), 0.4),
        "glass": _plain_material("Glass", (0.02, 0.035, 0.05), 0.08),
        "door": _plain_material("Door", (0.03, 0.17, 0.09), 0.45),
        "grass": _grass_material(),
    }


def build_scene(scene):
    """The house, the ground, a sun and a sky colour in the scene."""
    import bpy

    m = _materials()
    coll = bpy.data.collections.new("House")
    scene.collection.children.link(coll)
    _mesh_object("Ground", _build_ground, [m["grass"]], coll)
    _mesh_object("Walls", _build_walls, [m["brick"]], coll)
    _mesh_object("Roof", _build_roof, [m["slate"], m["trim"]], coll)
    _mesh_object("Chimney", lambda bm: _add_box(bm, *CHIMNEY), [m["brick"]], coll)
    _mesh_object("Front frames", _build_front_frames, [m["trim"], m["glass"], m["door"]], coll)
    _mesh_object("Side frames", _build_side_frames, [m["trim"], m["glass"]], coll)
    for name, (x0, x1, y0, y1, top) in (("Step", STEP), ("Path", PATH)):
        _mesh_object(name, lambda bm, b=(x0, x1, y0, y1, 0.0, top): _add_box(bm, *b), [m["paving"]], coll)

    sun = add_sun(coll, 2.8, math.radians(1.5), (-0.3, -1.0, 0.85))
    sun.location = (0.0, 0.0, 12.0)
    set_sky(scene, (0.52, 0.66, 0.85, 1.0), 0.7)


def add_sun(collection, energy, angle, to_sun):
    """A sun lamp in collection shining from the direction to_sun (x, y, z), its disc angle in radians."""
    import bpy
    from mathutils import Vector

    sun_data = bpy.data.lights.new("Sun", "SUN")
    sun_data.energy = energy
    sun_data.angle = angle
    sun = bpy.data.objects.new("Sun", sun_data)
    sun.rotation_euler = Vector(to_sun).normalized().to_track_quat("Z", "Y").to_euler()  # shines along -Z
    collection.objects.link(sun)
    return sun


def set_sky(scene, color, strength):
    """The scene's world background: one colour (RGBA) at a strength."""
    import bpy

    world = scene.world or bpy.data.worlds.new("Sky")
    scene.world = world
    if world.node_tree is None:  # Blender 4.x
        world.use_nodes = True
    bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    bg.inputs["Color"].default_value = color
    bg.inputs["Strength"].default_value = strength


def exit_without_teardown(status):
    """Leave with status, past Python's and Blender's teardown: bpy 4.2 crashes (SIGSEGV) while tearing
    down at exit once the extension has been enabled, after everything is saved, so that the exit
    status would not be ours."""
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


# --- The true cameras as plain values (no bpy needed): what a solve must recover ----------------


def principal_point_px(resolution, shift=(0.0, 0.0)):
    """(u0, v0) in pixels (top-left origin, v down) of a landscape photo, sensor fit AUTO: Blender's
    shift is in units of the frame width, +y up."""
    width, height = resolution
    return width / 2.0 - shift[0] * width, height / 2.0 + shift[1] * width


def principal_distance_px(lens_mm, sensor_width_mm, resolution):
    """The principal distance in pixels of a landscape photo (sensor fit AUTO: the width is the sensor's)."""
    return lens_mm / sensor_width_mm * resolution[0]


def matrix_world(location, rotation_euler):
    """matrix_world (4x4 nested list, rows) of an object at location turned by an XYZ Euler:
    R = Rz Ry Rx, in float64 (Blender's own matrices are float32: see blender_matrix_world)."""
    cx, cy, cz = (math.cos(a) for a in rotation_euler)
    sx, sy, sz = (math.sin(a) for a in rotation_euler)
    r = [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
    return [r[i] + [location[i]] for i in range(3)] + [[0.0, 0.0, 0.0, 1.0]]


def blender_matrix_world(location, rotation_euler):
    """The same matrix as Blender computes it (mathutils, float32) where bpy is importable: what a
    camera object built from these values has; matrix_world without Blender."""
    try:
        import bpy  # noqa: F401  (mathutils is importable only after bpy)
        from mathutils import Euler, Matrix
    except ImportError:
        return matrix_world(location, rotation_euler)
    m = Matrix.Translation(location) @ Euler(rotation_euler, "XYZ").to_matrix().to_4x4()
    return [list(row) for row in m]


def project(world, matrix_world, principal_distance, principal_point):
    """Pixel (u, v) of a world point through a pinhole camera (the model the extension uses): the
    camera looks along its -Z, +Y up on the photo."""
    m = matrix_world
    rel = [world[k] - m[k][3] for k in range(3)]
    cam = [sum(m[k][i] * rel[k] for k in range(3)) for i in range(3)]  # R^T (X - C)
    c = principal_distance
    u0, v0 = principal_point
    return u0 + c * cam[0] / -cam[2], v0 - c * cam[1] / -cam[2]


# --- Cameras, what they see, and the photos --------------------------------------------------


def add_camera(scene, name, lens, sensor_width, shift, location, rotation_euler, resolution):
    """A camera object (sensor fit AUTO, shift in units of the frame width), made the scene camera,
    with the render resolution set to the photo's."""
    import bpy

    data = bpy.data.cameras.new(name)
    data.lens = lens
    data.sensor_width = sensor_width
    data.sensor_fit = "AUTO"
    data.shift_x, data.shift_y = shift
    cam = bpy.data.objects.new(name, data)
    cam.location = location
    cam.rotation_euler = rotation_euler
    scene.collection.objects.link(cam)
    scene.camera = cam
    render = scene.render
    render.resolution_x, render.resolution_y = resolution
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    bpy.context.view_layer.update()
    return cam


def remove_camera(scene, cam):
    """Delete a camera and its data (the truth must not stay in a sample's file)."""
    import bpy

    if scene.camera == cam:
        scene.camera = None
    data = cam.data
    bpy.data.objects.remove(cam)
    bpy.data.cameras.remove(data)


def visible_pixels(scene, cam, points, principal_point, principal_distance, margin=8.0):
    """({name: exact (u, v)} of the points cam sees, {name: why not} of the others).

    Pixels have their origin at the top-left corner, v down. A point is seen when it is in front
    of the camera, inside the frame (margin px) and not occluded: a ray from the camera towards it
    hits nothing more than 1 cm before it. Blender's projection is checked against the pinhole
    model the extension uses (principal point and distance in pixels), which catches a wrong
    principal point.
    """
    import bpy
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    width, height = scene.render.resolution_x, scene.render.resolution_y
    u0, v0 = principal_point
    c = principal_distance
    to_cam = cam.matrix_world.inverted()
    origin = cam.matrix_world.translation
    depsgraph = bpy.context.evaluated_depsgraph_get()
    seen, hidden = {}, {}
    for name, xyz in points.items():
        p = Vector(xyz)
        ndc = world_to_camera_view(scene, cam, p)
        u, v = ndc.x * width, (1.0 - ndc.y) * height
        q = to_cam @ p
        if q.z >= 0:
            hidden[name] = "behind the camera"
            continue
        u_pin, v_pin = u0 + c * q.x / -q.z, v0 - c * q.y / -q.z
        if math.hypot(u - u_pin, v - v_pin) > 1e-3:
            raise RuntimeError(f"{name}: Blender projects to ({u}, {v}), the pinhole to ({u_pin}, {v_pin})")
        ray = p - origin
        dist = ray.length
        hit, loc, _, _, obj, _ = scene.ray_cast(depsgraph, origin, ray.normalized(), distance=dist - 0.01)
        if not (margin <= u <= width - margin and margin <= v <= height - margin):
            hidden[name] = f"outside the frame at ({u:.1f}, {v:.1f})"
        elif hit:
            hidden[name] = f"hidden by {obj.name} at {(loc - origin).length:.3f} of {dist:.3f} m"
        else:
            seen[name] = (u, v)
    return seen, hidden


def render_photo(scene, path, samples, seed):
    """Render the photo through the scene camera with Cycles on the CPU (OpenImageDenoise when this
    Blender has it); returns the seconds taken."""
    import _cycles  # Cycles' own module, importable once bpy is
    import bpy

    render = scene.render
    render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.use_adaptive_sampling = True
    cycles.adaptive_threshold = 0.02
    cycles.max_bounces = 3
    cycles.diffuse_bounces = 2
    cycles.glossy_bounces = 2
    cycles.transmission_bounces = 0
    cycles.transparent_max_bounces = 2
    cycles.seed = seed
    cycles.use_denoising = bool(getattr(_cycles, "with_openimagedenoise", False))
    if cycles.use_denoising:
        cycles.denoiser = "OPENIMAGEDENOISE"
        cycles.denoising_prefilter = "FAST"  # "ACCURATE" (the default) doubles the render time
        cycles.denoising_quality = "BALANCED"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    for prop in dir(render):  # no metadata (camera name, lens, date, ...) in the photo
        if prop.startswith("use_stamp"):
            setattr(render, prop, False)
    settings = render.image_settings
    settings.file_format = "PNG"
    settings.color_mode = "RGB"
    settings.color_depth = "8"
    settings.compression = 90
    render.filepath = path
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - start


def look_through_camera():
    """3D Views of the saved screens look through the scene camera (shows the photo behind)."""
    import bpy

    for screen in bpy.data.screens:
        for area in screen.areas:
            if area.type == "VIEW_3D":
                area.spaces.active.region_3d.view_perspective = "CAMERA"


def check_version():
    """Warn when this Blender writes a .blend the oldest supported Blender cannot open."""
    import sys

    import bpy

    if bpy.app.version >= (4, 5, 0):
        print(
            f"warning: Blender {bpy.app.version_string} writes a .blend that needs Blender 4.5 or later; "
            "build the sample with bpy 4.2 so that it opens in every version the extension supports",
            file=sys.stderr,
        )


def install_extension(zip_path):
    """An empty factory scene with the built extension installed and enabled; returns its api."""
    import importlib

    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.extensions.package_install_files(
        filepath=os.path.abspath(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        raise RuntimeError(f"installing {zip_path} failed: {result}")
    return importlib.import_module("bl_ext.user_default.photo_resection.addon.api")


def isolate_blender():
    """Blender's user folders and temporary files in a new folder, out of $HOME; returns it.

    Call before bpy is imported."""
    run_dir = tempfile.mkdtemp(prefix="pr-sample-")
    os.environ["BLENDER_USER_RESOURCES"] = os.path.join(run_dir, "user")
    os.environ["TMPDIR"] = os.path.join(run_dir, "tmp")
    os.makedirs(os.environ["TMPDIR"])
    tempfile.tempdir = os.environ["TMPDIR"]
    return run_dir


def save(path):
    """Save the open file compressed, without a .blend1 beside it."""
    import bpy

    bpy.context.preferences.filepaths.save_version = 0
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(path), compress=True)
