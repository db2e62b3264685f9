# SPDX-License-Identifier: GPL-3.0-or-later
"""Control points on a model (mesh_points.py, mesh_tool.py) on the sample house, the installed extension.

The house's meshes are the model; sample_blend/make_sample.py holds its true corners and the true
camera. Clicks go through the tool's operator with a `mouse` position in the sample's 3D View, whose
view matrices are stored in the file (a headless Blender never redraws them). Headless bpy 5.0
segfaults when an operator runs with an undo push inside a 3D View override (Blender's own
object.empty_add does too), so clicks run without it and the undo test pushes the step itself.
"""

import importlib
import math

import bpy
import numpy as np
import pytest
from bpy_extras import view3d_utils
from mathutils import Matrix, Vector

from tests.blender import helpers
from tests.blender.env import MODULE, ROOT
from tests.blender.test_mistakes import snapshot, undo_intact

SAMPLE = ROOT / "sample_blend" / "sample.blend"


T = helpers.sample_script("make_sample")


@pytest.fixture
def house(api):
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLE))
    return api


def _view():
    window = bpy.context.window
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return dict(window=window, area=area, region=region), region, area.spaces.active.region_3d


def _screen(point):
    _, region, rv3d = _view()
    return view3d_utils.location_3d_to_region_2d(region, rv3d, Vector(point))


def _click(mouse, snap=False):
    """The tool's click at region pixel `mouse`; the new objects."""
    override, _, _ = _view()
    before = set(bpy.data.objects.keys())
    with bpy.context.temp_override(**override):
        result = bpy.ops.resect.place_control_point("EXEC_DEFAULT", mouse=tuple(mouse), snap=snap)
    assert result == {"FINISHED"}
    return [bpy.data.objects[n] for n in sorted(set(bpy.data.objects.keys()) - before)]


# Corners of the house with a direction into a face that has them as a vertex (a click there,
# a few pixels from the corner, is on that face). Vertex corners first, then two edge midpoints.
HX, HY = T.house.HX, T.house.HY
CORNERS = [
    ("Wall FL base", T.CONTROL_POINTS["Wall FL base"], (0.03, 0.0, 0.03)),
    ("Wall FR base", T.CONTROL_POINTS["Wall FR base"], (-0.03, 0.0, 0.03)),
    ("Eave FR", T.CONTROL_POINTS["Eave FR"], (0.0, 0.03, 0.03)),
    ("Chimney FR", T.CONTROL_POINTS["Chimney FR"], (-0.03, 0.03, 0.0)),
    ("Side window top front", T.CONTROL_POINTS["Side window top front"], (0.0, 0.02, -0.02)),
    ("front wall, left edge midpoint", (-HX, -HY, T.house.EAVE_Z / 2), (0.03, 0.0, 0.01)),
    ("side wall, bottom edge midpoint", (HX, 0.0, 0.0), (0.0, 0.02, 0.03)),
]


def test_snapped_clicks_land_on_the_true_corners(house):
    for label, corner, into_face in CORNERS:
        # The click is 2.5 pixels off the corner (within the snapping radius of 8), on the face.
        step = Vector(into_face)
        near = Vector(corner) + step * (2.5 / (_screen(Vector(corner) + step) - _screen(corner)).length)
        mouse = _screen(near)
        assert (mouse - _screen(corner)).length == pytest.approx(2.5, abs=0.1), label
        (empty,) = _click(mouse, snap=True)
        bpy.context.view_layer.update()
        error = (empty.matrix_world.translation - Vector(corner)).length
        assert error < 1e-4, (label, error, tuple(empty.matrix_world.translation))
        # Without the snapping key the same click stays where the ray meets the face.
        # (Blender's view3d_utils unprojects in single precision: about 0.4 px here.)
        (free,) = _click(mouse, snap=False)
        bpy.context.view_layer.update()
        assert (_screen(free.matrix_world.translation) - mouse).length < 0.6, label
        assert (_screen(free.matrix_world.translation) - _screen(corner)).length > 1.5, label


def test_a_click_lands_on_the_surface_and_follows_the_object(house):
    on_wall = Vector((-1.2, -HY, 1.5))  # brick between the left window and the door
    (empty,) = _click(_screen(on_wall))
    bpy.context.view_layer.update()
    walls = bpy.data.objects["Walls"]
    assert empty.photo_control.is_control
    assert empty.name == "Walls.001"  # named after the object, never taking its name
    assert empty.parent == walls
    hit = empty.matrix_world.translation.copy()
    assert abs(hit.y + HY) < 1e-5  # on the plane of the front wall
    assert (_screen(hit) - _screen(on_wall)).length < 0.6
    # A second click on the same object gets the next name.
    (second,) = _click(_screen((1.2, -HY, 0.6)))
    assert second.name == "Walls.002"
    # A point snapped to a vertex follows the vertex itself (vertex parenting): an edit of the mesh.
    corner = Vector(T.CONTROL_POINTS["Wall FL base"])
    (on_vertex,) = _click(_screen(corner + Vector((0.1, 0.0, 0.1))), snap=True)
    bpy.context.view_layer.update()
    assert on_vertex.parent == walls and on_vertex.parent_type == "VERTEX"
    vertex = walls.data.vertices[on_vertex.parent_vertices[0]]
    assert (walls.matrix_world @ vertex.co - on_vertex.matrix_world.translation).length < 1e-5
    vertex.co.z -= 0.5
    walls.data.update()
    bpy.context.view_layer.update()
    assert (walls.matrix_world @ vertex.co - on_vertex.matrix_world.translation).length < 1e-5
    assert (on_vertex.matrix_world.translation - corner).length == pytest.approx(0.5, abs=1e-5)
    # Moving (and turning) the walls takes the point along, through matrix_world.
    local = walls.matrix_world.inverted() @ hit
    walls.matrix_world = (
        Matrix.Translation((1.0, 2.0, 0.5)) @ Matrix.Rotation(0.3, 4, "Z") @ walls.matrix_world
    )
    bpy.context.view_layer.update()
    assert (empty.matrix_world.translation - walls.matrix_world @ local).length < 1e-5
    assert (empty.matrix_world.translation - hit).length > 1.0
    moved_vertex = walls.matrix_world @ vertex.co
    assert (on_vertex.matrix_world.translation - moved_vertex).length < 1e-5
    # The solve reads the moved position (georef.world, the one reader of control points).
    georef = importlib.import_module(MODULE + ".addon.georef")
    assert Vector(georef.world(empty, bpy.context.scene)) == empty.matrix_world.translation


def _miss():
    """A click where the view shows only sky (the ground hidden): refused, one message, nothing changed."""
    override, region, _ = _view()
    before = snapshot()
    with bpy.context.temp_override(**override), pytest.raises(RuntimeError) as info:
        bpy.ops.resect.place_control_point("EXEC_DEFAULT", mouse=(1.0, region.height - 1.0))
    message = str(info.value)
    assert "no surface under the mouse" in message
    assert sum(line.startswith("Error:") for line in message.splitlines()) == 1, message
    assert snapshot() == before


def test_a_miss_changes_nothing_and_undo_restores(house):
    bpy.data.objects["Ground"].hide_viewport = True
    on_wall = _screen((-1.2, -HY, 1.5))
    tool = importlib.import_module(MODULE + ".addon.mesh_tool")
    assert {"REGISTER", "UNDO"} <= tool.RESECT_OT_place_control_point.bl_options

    def place():
        _click(on_wall, snap=True)
        bpy.ops.ed.undo_push(message="Place Control Point")  # what the operator's 'UNDO' makes Blender do

    undo_intact(place, _miss)


def test_the_tool_is_greyed_out_without_a_mesh(house):
    override, _, _ = _view()
    for obj in bpy.data.objects:
        if obj.type == "MESH":
            obj.hide_viewport = True
    with bpy.context.temp_override(**override):
        assert not bpy.ops.resect.place_control_point.poll()
        with pytest.raises(RuntimeError, match="the scene shows no mesh"):
            bpy.ops.resect.place_control_point("EXEC_DEFAULT", mouse=(10.0, 10.0))


def _roof_front(x, y):
    """A point on the front slope of the roof (its top surface) above (x, y)."""
    return (x, y, T.house.ROOF_EDGE_Z + T.house.ROOF_THICK + T.house.SLOPE * (y + T.house.RY))


# Features on the model that are picked on the photo only (no control point): off every edge.
SURFACE_POINTS = [
    (-1.2, -HY, 1.5),
    (1.3, -HY, 0.6),
    (-3.6, -HY, 2.5),
    (3.5, -HY, 0.5),
    (1.3, -HY, 2.5),
    (HX, 2.0, 1.5),
    (HX, -2.0, 2.5),
    (HX, 1.5, 0.4),
    (HX, -1.5, 3.5),
    _roof_front(1.0, -1.5),
    _roof_front(-2.0, -1.0),
    _roof_front(3.0, -2.5),
    (6.0, -6.0, 0.0),
    (-2.0, -7.0, 0.0),
]


def _true_camera():
    return helpers.true_camera(
        lens=T.TRUE_LENS_MM, shift=T.TRUE_SHIFT, location=T.TRUE_LOCATION, rotation=T.TRUE_ROTATION_EULER
    )


def _rotation_error_deg(a, b):
    ra = np.array([[a[i][j] for j in range(3)] for i in range(3)])
    rb = np.array([[b[i][j] for j in range(3)] for i in range(3)])
    chord = np.linalg.norm(ra - rb) / (2.0 * math.sqrt(2.0))
    return math.degrees(2.0 * math.asin(min(1.0, chord)))


def _rough_solve_and_projected_picks(api):
    """The sample solved roughly (six modelled points picked 2 px off), then SURFACE_POINTS picked
    on the photo only (at their true pixels) and projected onto the house. Returns (camera, names of
    the picks, names of the modelled pairs, the six true picks {name: uv}, {pick: derived Empty})."""
    scene = bpy.context.scene
    cam = scene.camera
    truth = _true_camera()
    pm = cam.photo_match
    modelled = [pair.name for pair in pm.points]
    saved = {name: tuple(pm.points[name].image) for name in modelled[:6]}
    for name in modelled[6:]:
        pm.points[name].enabled = False
    for name, (u, v) in saved.items():
        pm.points[name].image = (u + 2.0, v - 1.0)
    api.solve(cam)
    # Then features picked on the photo only (a pair without a control point cannot be solved).
    depsgraph = bpy.context.evaluated_depsgraph_get()
    picks = []
    for p in SURFACE_POINTS:  # the true camera sees each point (nothing in front of it)
        ray = Vector(p) - truth.location
        hit = scene.ray_cast(depsgraph, truth.location, ray.normalized(), distance=ray.length - 0.01)[0]
        assert not hit, p
        u, v = helpers.pixel_of(scene, truth, p)
        assert 10 < u < T.RESOLUTION[0] - 10 and 10 < v < T.RESOLUTION[1] - 10, p
        picks.append(api.add_image_point(cam, None, (u, v)))
    bpy.data.objects.remove(truth)
    bpy.context.view_layer.objects.active = cam
    assert bpy.ops.resect.project_picks("EXEC_DEFAULT", True) == {"FINISHED"}
    derived = {pair.name: pair.control_point for pair in pm.points if pair.name in picks}
    return cam, picks, modelled, saved, derived


def _errors(picks, derived):
    """Distance of each derived point from the true surface point it was picked at."""
    bpy.context.view_layer.update()
    return [
        (derived[n].matrix_world.translation - Vector(p)).length
        for n, p in zip(picks, SURFACE_POINTS, strict=True)
    ]


def _reprojection_px(cam, picks, derived):
    """Largest distance between a pick and Blender's projection of its derived point through cam."""
    bpy.context.view_layer.update()
    pm = cam.photo_match
    worst = 0.0
    for name in picks:
        u, v = helpers.pixel_of(bpy.context.scene, cam, derived[name].matrix_world.translation)
        worst = max(worst, math.hypot(u - pm.points[name].image[0], v - pm.points[name].image[1]))
    return worst


def test_project_picks_makes_derived_control_points_that_follow_the_solve(house, tmp_image):
    api = house
    scene = bpy.context.scene
    cam, picks, modelled, saved, derived = _rough_solve_and_projected_picks(api)
    pm = cam.photo_match
    assert all(e is not None and e.get("photo_resection_derived") == cam for e in derived.values())
    assert all(e.parent is not None for e in derived.values())  # attached to the mesh hit
    assert not any(pm.points[n].enabled for n in picks)  # out of this photo's solve (see README)

    rough = _errors(picks, derived)
    print(f"\nderived points after the rough solve: max {max(rough) * 1000:.1f} mm off the truth")
    assert 0.005 < max(rough) < 0.3
    # Every modelled pick as it was, all in: the solve casts the derived points again.
    for name in modelled:
        pm.points[name].enabled = True
    for name, uv in saved.items():
        pm.points[name].image = uv
    result = api.solve(cam)
    bpy.context.view_layer.update()
    final = _errors(picks, derived)
    print(f"derived points after the full solve: max {max(final) * 1000:.2f} mm off the truth")
    # As close as the solve from the 26 modelled picks (0.3 px noise) allows: a few millimetres,
    # more on the ground far off at a grazing angle.
    assert max(final) < 0.02 and max(final) < max(rough) / 4
    true_mw = T.true_matrix_world()
    pos_error = math.dist(result["position"], [row[3] for row in true_mw[:3]])
    print(f"camera: {pos_error * 1000:.1f} mm, {_rotation_error_deg(cam.matrix_world, true_mw):.4f} deg off")
    assert pos_error < 0.05
    assert _rotation_error_deg(cam.matrix_world, true_mw) < 0.1
    # The derived points were cast through this camera: Blender's projection lands on their picks.
    assert _reprojection_px(cam, picks, derived) < 0.01
    # The derived points as control for another photo of the house, taken from elsewhere (picked
    # exactly): its solve from them alone matches that photo's true camera.
    station = Vector((4.0, -15.0, 3.5))
    turn = (Vector((0.5, 0.0, 1.5)) - station).to_track_quat("-Z", "Y").to_euler()
    truth = helpers.true_camera(lens=T.TRUE_LENS_MM, location=station, rotation=turn)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    other = api.new_photo_match(tmp_image(*T.RESOLUTION, name="other.png"))
    other.data.lens, other.data.sensor_width = T.TRUE_LENS_MM, T.SENSOR_WIDTH_MM
    for name, p in zip(picks, SURFACE_POINTS, strict=True):
        ray = Vector(p) - station
        if scene.ray_cast(depsgraph, station, ray.normalized(), distance=ray.length - 0.01)[0]:
            continue  # hidden from this station
        u, v = helpers.pixel_of(scene, truth, p)
        if 10 < u < T.RESOLUTION[0] - 10 and 10 < v < T.RESOLUTION[1] - 10:
            api.add_image_point(other, derived[name], (u, v))
    other_true = truth.matrix_world.copy()
    bpy.data.objects.remove(truth)
    assert len(other.photo_match.points) >= 8
    result = api.solve(other)
    pos_error = (Vector(result["position"]) - other_true.translation).length
    rot_error = _rotation_error_deg(other.matrix_world, other_true)
    n = len(other.photo_match.points)
    print(f"another photo from {n} derived points: {pos_error * 1000:.1f} mm, {rot_error:.4f} deg off")
    assert pos_error < 0.05 and rot_error < 0.1


def test_a_pick_on_the_photo_casts_the_derived_points_again(house):
    """The picking tool's solve on release (live.release) re-casts them too, as the Solve button does."""
    api = house
    cam, picks, modelled, saved, derived = _rough_solve_and_projected_picks(api)
    pm = cam.photo_match
    rough = _errors(picks, derived)
    for name in modelled:
        pm.points[name].enabled = True
    for name, uv in saved.items():
        pm.points[name].image = uv
    # A new control point, picked on the photo with the picking tool (its true pixel).
    truth = _true_camera()
    corner = (HX, 2.5, 0.3)
    pixel = helpers.pixel_of(bpy.context.scene, truth, corner)
    bpy.data.objects.remove(truth)
    api.add_control_point("Extra", corner)
    pm.next_control = bpy.data.objects["Extra"]
    assert pm.live_solve
    with bpy.context.temp_override(**helpers.image_editor(pm.image)):
        assert bpy.ops.resect.pick_point("EXEC_DEFAULT", pixel=pixel) == {"FINISHED"}
    assert pm.points[-1].control_point.name == "Extra" and pm.has_result
    # Cast again through the moved camera (left where they were, they would stay as far off as before).
    assert _reprojection_px(cam, picks, derived) < 0.01
    assert max(_errors(picks, derived)) < max(rough) / 4


def test_project_picks_refuses_without_open_picks(house):
    cam = bpy.context.scene.camera
    bpy.context.view_layer.objects.active = cam
    assert not bpy.ops.resect.project_picks.poll()  # not solved yet
    house.solve(cam)
    before = snapshot()
    with pytest.raises(RuntimeError, match="has a control point"):
        bpy.ops.resect.project_picks("EXEC_DEFAULT", True)
    assert snapshot() == before


def _view_tool_ids():
    from bl_ui.space_toolsystem_common import ToolSelectPanelHelper

    cls = ToolSelectPanelHelper._tool_class_from_space_type("VIEW_3D")
    ids = []
    for group in cls._tools["OBJECT"]:
        items = (group,) if hasattr(group, "idname") or group is None else group
        ids += [item.idname for item in items if item is not None]
    return ids


def test_the_tool_is_unregistered_with_the_extension(api):
    import addon_utils

    from tests.blender.env import enable

    tool = importlib.import_module(MODULE + ".addon.mesh_tool")
    assert all(c.is_registered for c in tool.classes)
    assert tool.TOOL in _view_tool_ids()
    addon_utils.disable(MODULE, default_set=True)
    assert not any(c.is_registered for c in tool.classes)
    assert tool.TOOL not in _view_tool_ids()
    enable()
    assert tool.TOOL in _view_tool_ids()


def test_clicks_hit_modifier_and_instanced_geometry(api):
    """The evaluated scene: a copy made by an Array modifier and a collection instance are hit."""
    import bmesh

    mesh = bpy.data.meshes.new("Block")
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=1.0)
    bm.to_mesh(mesh)
    bm.free()
    block = bpy.data.objects.new("Block", mesh)
    bpy.context.scene.collection.objects.link(block)
    array = block.modifiers.new("Array", "ARRAY")
    array.count, array.relative_offset_displace = 3, (0.0, 0.0, 2.0)  # copies at z = 2 and 4
    # The top copy's corner (0.5, -0.5, 4.5) exists only in the evaluated mesh.
    corner = Vector((0.5, -0.5, 4.5))
    mouse = _screen(corner + Vector((-0.02, 0.0, -0.02)))
    assert 1.0 < (mouse - _screen(corner)).length < 8.0
    (empty,) = _click(mouse, snap=True)
    bpy.context.view_layer.update()
    assert (empty.matrix_world.translation - corner).length < 1e-5
    assert empty.parent == block and empty.name == "Block.001"
    # A collection instance: its geometry is hit, and the point is not parented to the source object
    # (which sits elsewhere); it keeps its world position.
    source = bpy.data.collections.new("Source")
    pillar = bpy.data.objects.new("Pillar", mesh)
    source.objects.link(pillar)
    instancer = bpy.data.objects.new("Instance", None)
    instancer.instance_type, instancer.instance_collection = "COLLECTION", source
    instancer.location = (-3.0, 0.0, 0.0)
    bpy.context.scene.collection.objects.link(instancer)
    bpy.context.view_layer.update()
    corner = Vector((-2.5, -0.5, 0.5))
    mouse = _screen(corner + Vector((-0.02, 0.0, -0.02)))
    (placed,) = _click(mouse, snap=True)
    bpy.context.view_layer.update()
    assert (placed.matrix_world.translation - corner).length < 1e-5
    assert placed.name == "Pillar.001" and placed.parent is None
