# SPDX-License-Identifier: GPL-3.0-or-later
"""The solved camera is where Blender shows it: parents, constraints, drivers, keyframes, shared data.

Every test compares the camera's matrix_world, as Blender evaluates it (after a depsgraph update
and after a frame change), with the true camera that made the picks (noise-free, so the solve is
exact to float32 rounding), on the installed extension.
"""

import math

import bpy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mathutils import Euler, Matrix, Vector

from tests.blender import helpers

TOL = 2e-4  # metres and rotation-matrix entries: float32 rounding of a noise-free solve


@pytest.fixture
def match(api, tmp_image):
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=8)
    bpy.context.view_layer.objects.active = cam
    return cam, truth


def _evaluated(cam):
    """Where Blender's camera view is: matrix_world without the object's scale, which the view
    ignores (and a solve keeps: test_the_solve_keeps_the_cameras_scale_and_its_childrens_place)."""
    bpy.context.view_layer.update()
    mw = cam.matrix_world
    view = mw.to_3x3().normalized().to_4x4()
    view.translation = mw.translation
    return view


def _assert_at_truth(cam, truth):
    """Where Blender shows the camera, now and after moving to another frame and back."""
    scene = bpy.context.scene
    assert helpers.matrix_close(_evaluated(cam), truth.matrix_world, TOL)
    frame = scene.frame_current
    scene.frame_set(frame + 7)
    scene.frame_set(frame)
    assert helpers.matrix_close(_evaluated(cam), truth.matrix_world, TOL)
    # Blender's own projection of the control points lands on the picks.
    assert helpers.max_reprojection_px(scene, cam, _api()) < 0.05


def _api():
    import importlib

    from tests.blender.env import MODULE

    return importlib.import_module(MODULE + ".addon.api")


def _state(cam):
    d = cam.data
    return (
        [list(r) for r in cam.matrix_world],
        tuple(cam.location),
        tuple(cam.rotation_euler),
        tuple(cam.scale),
        d.name,
        d.lens,
        d.shift_x,
        d.shift_y,
        cam.photo_match.has_result,
        len(bpy.data.cameras),
        len(bpy.data.objects),
    )


def _parent(location=(1.0, 2.0, -0.5), rotation=(0.3, -0.2, 0.9), scale=(1.0, 1.0, 1.0)):
    parent = bpy.data.objects.new("Rig", None)
    bpy.context.scene.collection.objects.link(parent)
    parent.location, parent.rotation_euler, parent.scale = location, Euler(rotation), scale
    bpy.context.view_layer.update()
    return parent


@pytest.mark.parametrize(
    "scale",
    [(1.0, 1.0, 1.0), (2.5, 2.5, 2.5), (0.01, 0.01, 0.01), (-1.0, -1.0, -1.0), (-1.0, 1.0, 1.0)],
    ids=["rotated", "scaled", "tiny", "negated", "mirrored"],
)
@pytest.mark.parametrize("keep_transform", [False, True], ids=["plain", "parent-inverse"])
def test_parented_camera_is_placed_through_its_parent(api, match, scale, keep_transform):
    cam, truth = match
    parent = _parent(scale=scale)
    cam.parent = parent
    if keep_transform:  # what Ctrl+P (Object, Keep Transform) leaves: a parent inverse
        cam.matrix_parent_inverse = parent.matrix_world.inverted()
    api.solve(cam)
    _assert_at_truth(cam, truth)
    # Moving the parent afterwards carries the camera along, as a child should.
    parent.location.x += 1.0
    assert _evaluated(cam).translation.x == pytest.approx(truth.matrix_world.translation.x + 1.0, abs=1e-3)


def test_camera_with_delta_transforms(api, match):
    cam, truth = match
    cam.delta_location = (0.5, -1.0, 2.0)
    cam.delta_rotation_euler = (0.2, 0.1, -0.4)
    cam.delta_scale = (1.0, 1.0, 1.0)
    api.solve(cam)
    _assert_at_truth(cam, truth)


@pytest.mark.parametrize("scale", [(1.0, 2.0, 0.5), (3.0, 1.0, 1.0)])
def test_unevenly_scaled_rotated_parent_is_refused(api, match, scale):
    cam, _ = match
    cam.parent = _parent(scale=scale)
    bpy.context.view_layer.update()
    before = _state(cam)
    with pytest.raises(api.ResectionError, match="scaled unevenly.*Alt\\+P"):
        api.solve(cam)
    assert _state(cam) == before
    with pytest.raises(RuntimeError, match="scaled unevenly"):
        bpy.ops.resect.solve()
    assert _state(cam) == before


def test_unevenly_scaled_parent_aligned_with_the_camera_is_exact(api, tmp_image):
    """Uneven scale along the camera's own axes is a plain scale of the camera: representable."""
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=8)
    parent = _parent(location=(0, 0, 0), rotation=truth.rotation_euler, scale=(2.0, 0.5, 3.0))
    cam.parent = parent
    api.solve(cam)
    _assert_at_truth(cam, truth)


@pytest.mark.parametrize("kind", ["TRACK_TO", "COPY_LOCATION", "CHILD_OF", "DAMPED_TRACK"])
def test_constraints_are_refused_with_their_names(api, match, kind):
    cam, _ = match
    target = _parent()
    con = cam.constraints.new(kind)
    con.target = target
    bpy.context.view_layer.update()
    before = _state(cam)
    with pytest.raises(api.ResectionError) as info:
        api.solve(cam)
    assert con.name in str(info.value) and "mute them" in str(info.value)
    assert _state(cam) == before
    # The panel says it before Solve is pressed.
    solving = __import__(api.__name__.rsplit(".", 1)[0] + ".solving", fromlist=["solving"])
    assert any(con.name in note for note in solving.diagnose(bpy.context, cam))


def test_muted_constraint_does_not_stop_the_solve(api, match):
    cam, truth = match
    con = cam.constraints.new("TRACK_TO")
    con.target = _parent()
    con.mute = True
    api.solve(cam)
    _assert_at_truth(cam, truth)


def test_driver_on_the_pose_is_refused(api, match):
    cam, _ = match
    fc = cam.driver_add("location", 0)
    fc.driver.expression = "1.0"
    bpy.context.view_layer.update()
    before = _state(cam)
    with pytest.raises(api.ResectionError, match="drivers on its transform .*location"):
        api.solve(cam)
    assert _state(cam) == before


def test_driver_on_the_lens_is_refused(api, match):
    cam, _ = match
    cam.data.driver_add("lens").driver.expression = "35.0"
    with pytest.raises(api.ResectionError, match="drivers on its lens"):
        api.solve(cam)


@pytest.mark.parametrize("mode", ["XYZ", "QUATERNION", "AXIS_ANGLE", "ZXY"])
def test_animated_camera_gets_the_solved_pose_keyframed(api, match, mode):
    cam, truth = match
    scene = bpy.context.scene
    cam.rotation_mode = mode
    paths = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}
    rot = paths.get(mode, "rotation_euler")
    for frame, x in ((1, 0.0), (40, 5.0)):
        cam.location.x = x
        cam.keyframe_insert("location", frame=frame)
        cam.keyframe_insert(rot, frame=frame)
    cam.data.keyframe_insert("lens", frame=1)
    scene.frame_set(12)
    result, messages = _solving(api).solve_camera(bpy.context, cam)
    assert any("keyframed at frame 12" in m for m in messages)
    _assert_at_truth(cam, truth)
    # The other keys are untouched: frame 40 is where it was keyed.
    scene.frame_set(40)
    assert _evaluated(cam).translation.x == pytest.approx(5.0, abs=1e-5)
    scene.frame_set(12)
    assert cam.data.lens == pytest.approx(truth.data.lens, rel=1e-5)


def test_fcurve_modifier_is_refused(api, match):
    cam, _ = match
    cam.keyframe_insert("location", frame=1)
    fc = next(iter(_fcurves(cam)))
    fc.modifiers.new("NOISE")
    before = _state(cam)
    with pytest.raises(api.ResectionError, match="F-curve modifiers"):
        api.solve(cam)
    assert _state(cam) == before


def _fcurves(obj):
    action = obj.animation_data.action
    try:
        from bpy_extras import anim_utils

        return anim_utils.action_get_channelbag_for_slot(action, obj.animation_data.action_slot).fcurves
    except (ImportError, AttributeError):
        return action.fcurves


def _solving(api):
    import importlib

    return importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".solving")


def test_shared_camera_data_is_never_written(api, match):
    cam, truth = match
    other = bpy.data.objects.new("Witness", cam.data)
    bpy.context.scene.collection.objects.link(other)
    shared = cam.data
    shared.lens = 20.0
    cam.photo_match.solve_focal = True
    result, messages = _solving(api).solve_camera(bpy.context, cam)
    assert cam.data != shared and other.data == shared
    assert shared.lens == pytest.approx(20.0)  # the other camera's lens is not the solved one
    assert cam.data.lens == pytest.approx(truth.data.lens, rel=1e-3)
    assert any("was shared with 'Witness'" in m for m in messages)
    _assert_at_truth(cam, truth)


def test_two_photo_matches_sharing_camera_data(api, tmp_image):
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=8)
    cam2 = api.new_photo_match(tmp_image(800, 600, "second.png"))
    old = cam2.data
    cam2.data = cam.data
    bpy.data.cameras.remove(old)
    cam.data.lens = 50.0  # both show 50 mm; the solve finds the true 35 mm for the first only
    cam.photo_match.solve_focal = True
    bpy.ops.resect.activate_photo_match(camera=cam.name)
    assert bpy.ops.resect.solve() == {"FINISHED"}
    assert cam.data != cam2.data
    assert cam2.data.lens == pytest.approx(50.0)
    assert cam.data.lens == pytest.approx(truth.data.lens, rel=1e-5)


def test_lens_under_blenders_minimum_is_written_through_the_sensor(api, tmp_image):
    """A very wide photo on a small sensor: lens under 1 mm, which Blender would clamp silently."""
    truth = helpers.true_camera(lens=9.0, location=(0.0, -2.0, 0.0), rotation=(math.pi / 2, 0.0, 0.0))
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=10)
    cam.data.sensor_width = 3.0  # lens / sensor must come out 9 / 36: a lens of 0.75 mm
    cam.photo_match.solve_focal = True
    result, messages = _solving(api).solve_camera(bpy.context, cam)
    assert any("under Blender's 1 mm lens limit" in m for m in messages)
    assert cam.data.lens >= 1.0
    assert cam.data.lens / cam.data.sensor_width == pytest.approx(9.0 / 36.0, rel=1e-5)
    _assert_at_truth(cam, truth)


def test_matrix_world_is_the_core_result(api, match):
    """The matrix Blender shows is the core's position and rotation (not only close to the truth)."""
    cam, _ = match
    cam.parent = _parent(scale=(2.0, 2.0, 2.0))
    result = api.solve(cam)
    mw = _evaluated(cam)
    assert (mw.translation - Vector(result["position"])).length < 1e-4
    rot = Matrix(result["rotation"])
    assert all(abs(mw[i][j] - rot[i][j]) < 1e-5 for i in range(3) for j in range(3))


def test_nla_strips_are_refused(api, match):
    cam, _ = match
    cam.keyframe_insert("location", frame=1)
    action = cam.animation_data.action
    track = cam.animation_data.nla_tracks.new()
    track.strips.new("Walk", 1, action)
    cam.animation_data.action = None
    before = _state(cam)
    with pytest.raises(api.ResectionError, match="NLA strips"):
        api.solve(cam)
    assert _state(cam) == before


def test_one_undo_restores_an_animated_camera_and_its_keys(api, match):
    cam, truth = match
    scene = bpy.context.scene
    cam.keyframe_insert("location", frame=1)
    cam.keyframe_insert("rotation_euler", frame=1)
    scene.frame_set(5)
    bpy.ops.ed.undo_push(message="before solve")
    name, before = cam.name, [list(r) for r in _evaluated(cam)]
    assert bpy.ops.resect.solve("EXEC_DEFAULT", True) == {"FINISHED"}
    cam = bpy.data.objects[name]
    assert helpers.matrix_close(_evaluated(cam), truth.matrix_world, TOL)
    assert sorted(k.co.x for k in _fcurves(cam)[0].keyframe_points) == [1.0, 5.0]
    bpy.ops.ed.undo()
    cam = bpy.data.objects[name]  # undo invalidates Python references
    assert [list(r) for r in _evaluated(cam)] == before
    assert sorted(k.co.x for k in _fcurves(cam)[0].keyframe_points) == [1.0]
    assert not cam.photo_match.has_result


_angle = st.floats(-math.pi, math.pi)
_scale = st.floats(0.05, 20.0) | st.floats(-20.0, -0.05)


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    rotation=st.tuples(_angle, _angle, _angle),
    scale=st.one_of(_scale.map(lambda s: (s, s, s)), st.tuples(_scale, _scale, _scale)),
    location=st.tuples(*[st.floats(-50.0, 50.0)] * 3),
    keep_transform=st.booleans(),
)
def test_any_parent_places_the_camera_exactly_or_is_refused(
    api, match, rotation, scale, location, keep_transform
):
    """Random parents: the camera lands on the solved pose, or the solve is refused and changes nothing
    (only for uneven scale, which Blender cannot always hold)."""
    cam, truth = match
    parent = bpy.data.objects.get("Rig") or _parent()
    parent.location, parent.rotation_euler, parent.scale = location, Euler(rotation), scale
    cam.parent = parent
    bpy.context.view_layer.update()
    cam.matrix_parent_inverse = parent.matrix_world.inverted() if keep_transform else Matrix.Identity(4)
    cam.matrix_world = Matrix.Translation((0.0, -10.0, 2.0))  # a start away from the truth
    bpy.context.view_layer.update()
    before = _state(cam)
    uneven = max(abs(s) for s in scale) / min(abs(s) for s in scale) > 1.0 + 1e-6
    try:
        api.solve(cam)
    except api.ResectionError as exc:
        assert uneven and "scaled unevenly" in str(exc)
        assert _state(cam) == before
        return
    bpy.context.view_layer.update()
    assert helpers.matrix_close(
        cam.matrix_world, truth.matrix_world, 5e-4 * max(1.0, max(abs(s) for s in scale))
    )


def test_camera_parented_to_a_bone(api, match):
    cam, truth = match
    arm = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", arm)
    bpy.context.scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    bone = arm.edit_bones.new("Head")
    bone.head, bone.tail, bone.roll = (0.0, 0.0, 0.0), (0.3, 0.2, 1.5), 0.4
    bpy.ops.object.mode_set(mode="OBJECT")
    rig.location, rig.rotation_euler = (1.0, -2.0, 0.5), Euler((0.1, 0.2, 0.7))
    rig.pose.bones["Head"].rotation_mode = "XYZ"
    rig.pose.bones["Head"].rotation_euler = (0.3, -0.1, 0.2)
    cam.parent, cam.parent_type, cam.parent_bone = rig, "BONE", "Head"
    bpy.context.view_layer.objects.active = cam
    api.solve(cam)
    _assert_at_truth(cam, truth)


def test_animated_parent_brings_the_camera_back_on_the_solved_frame(api, match):
    cam, truth = match
    scene = bpy.context.scene
    parent = _parent()
    cam.parent = parent
    for frame, x in ((1, 0.0), (30, 4.0)):
        parent.location.x = x
        parent.keyframe_insert("location", frame=frame)
    scene.frame_set(10)
    api.solve(cam)
    _assert_at_truth(cam, truth)  # frame 17 and back to 10: the rig moves, and returns with the camera


@pytest.mark.parametrize("parent_scale", [None, 2.5], ids=["no-parent", "scaled-parent"])
@pytest.mark.parametrize("scale", [(2.0, 2.0, 2.0), (1.0, 3.0, 0.5)], ids=["uniform", "uneven"])
def test_the_solve_keeps_the_cameras_scale_and_its_childrens_place(api, match, scale, parent_scale):
    """A camera scaled for display, with a child 5 units in front of it (a plate, a rig): the solve
    used to reset the Scale to 1, pulling the child to half its distance. The view ignores the scale."""
    cam, truth = match
    scene = bpy.context.scene
    if parent_scale is not None:
        cam.parent = _parent(scale=(parent_scale,) * 3)
    cam.scale = scale
    child = bpy.data.objects.new("Plate", None)
    scene.collection.objects.link(child)
    child.parent = cam
    child.location = (0.0, 0.0, -5.0)
    bpy.context.view_layer.update()
    in_camera = (cam.matrix_world.inverted() @ child.matrix_world).translation
    api.solve(cam)
    _assert_at_truth(cam, truth)
    assert tuple(cam.scale) == pytest.approx(scale, rel=1e-6)
    assert tuple((cam.matrix_world.inverted() @ child.matrix_world).translation) == pytest.approx(
        tuple(in_camera), abs=1e-5
    )
    world_scale = cam.matrix_world.to_scale()
    expected = truth.matrix_world @ Vector([in_camera[k] * world_scale[k] for k in range(3)])
    assert (child.matrix_world.translation - expected).length < 1e-3
    # Through the camera with the scene's render settings, the photo lines up.
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < 0.05


@pytest.mark.parametrize("follow", [False, True], ids=["path", "path-follow"])
def test_camera_on_a_rail_with_path_animation(api, match, follow):
    """A camera parented to a curve with Path Animation (a dolly rail): Blender moves the child along
    the path, which the parent's matrix_world does not hold. The solve was 363 px off (600 with
    Follow) through the camera; at another point of the path it moves with the rail, as a child does."""
    cam, truth = match
    curve = bpy.data.curves.new("Rail", "CURVE")
    curve.dimensions = "3D"
    spline = curve.splines.new("POLY")
    spline.points.add(1)
    spline.points[0].co, spline.points[1].co = (0.0, 0.0, 0.0, 1.0), (10.0, 0.0, 2.0, 1.0)
    curve.use_path, curve.use_path_follow = True, follow
    curve.path_duration, curve.eval_time = 100, 30.0
    rail = bpy.data.objects.new("Rail", curve)
    bpy.context.scene.collection.objects.link(rail)
    rail.location, rail.rotation_euler = (1.0, -1.0, 0.5), Euler((0.0, 0.1, 0.5))
    cam.parent = rail
    api.solve(cam)
    _assert_at_truth(cam, truth)
    assert helpers.max_seen_error_px(bpy.context.scene, cam, api, (800, 600)) < 0.05
    at = _evaluated(cam).translation.copy()
    curve.eval_time = 60.0
    assert (_evaluated(cam).translation - at).length > 1.0
