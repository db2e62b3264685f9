# SPDX-License-Identifier: GPL-3.0-or-later
"""Bad input: one clear error, the camera untouched, the scene not half-changed."""

import bpy
import pytest

from tests.blender import helpers


def _snapshot(cam):
    d = cam.data
    return ([list(r) for r in cam.matrix_world], d.lens, d.shift_x, d.shift_y, cam.photo_match.has_result)


@pytest.fixture
def match(api, tmp_image):
    path = tmp_image(800, 600)
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, path, truth, n=6)
    bpy.context.view_layer.objects.active = cam
    return cam, empties


def _assert_rejected(api, cam, *words):
    before = _snapshot(cam)
    with pytest.raises(api.ResectionError) as info:
        api.solve(cam)
    for w in words:
        assert w in str(info.value)
    assert _snapshot(cam) == before
    # The operator reports the same message once, as an error, and cancels; in the GUI the advice to
    # give an initial approximation names the panel's button that gives one (issue 14).
    gui = str(info.value).replace(
        ", or give an initial approximation to solve from three",
        ", or place the camera near the photo's pose and click From Current Pose",
    )
    with pytest.raises(RuntimeError) as op:
        bpy.ops.resect.solve()
    assert gui in str(op.value) and "initial approximation" not in str(op.value)
    assert _snapshot(cam) == before
    assert cam.photo_match.error == gui


def test_fewer_than_four_pairs(api, match):
    cam, _ = match
    while len(cam.photo_match.points) > 3:
        cam.photo_match.points.remove(0)
    _assert_rejected(api, cam, "4 enabled points are needed", "got 3")


def test_disabled_pairs_leave_too_few(api, match):
    cam, _ = match
    for pair in list(cam.photo_match.points)[:3]:
        pair.enabled = False
    _assert_rejected(api, cam, "got 3")


def test_deleted_empty(api, match):
    cam, empties = match
    name = empties[2].name
    bpy.data.objects.remove(empties[2])
    # Blender clears pointers to a removed object: the pair is now unpaired.
    _assert_rejected(api, cam, "has no control point")
    assert name not in bpy.data.objects


def test_empty_unlinked_from_the_scene(api, match):
    cam, empties = match
    for coll in list(empties[1].users_collection):
        coll.objects.unlink(empties[1])
    _assert_rejected(api, cam, empties[1].name, "not in the scene")


def test_unpaired_point(api, match):
    cam, _ = match
    cam.photo_match.points[0].control_point = None
    _assert_rejected(api, cam, cam.photo_match.points[0].name, "has no control point")


def test_missing_image(api, match):
    cam, _ = match
    image = cam.photo_match.image
    image.filepath = "//does/not/exist.png"
    image.reload()
    _assert_rejected(api, cam, "has no pixels")


def test_no_image(api, match):
    cam, _ = match
    cam.photo_match.image = None
    _assert_rejected(api, cam, "has no photo")


def test_degenerate_geometry(api, match):
    cam, empties = match
    for k, e in enumerate(empties):
        e.location = (k * 1.0, k * 0.5, 0.2 * k)  # all on one line
    _assert_rejected(api, cam, "lie on one line")


def test_same_control_point_twice(api, match):
    cam, empties = match
    cam.photo_match.points[1].control_point = empties[0]
    _assert_rejected(api, cam, "same world coordinates")


def test_mirrored_picks_are_never_solved_behind_the_camera(api, match):
    """Picks mirrored left-right: either a camera with all points in front, or a clear error."""
    cam, _ = match
    for pair in cam.photo_match.points:
        pair.image = (800 - pair.image[0], pair.image[1])
    try:
        api.solve(cam)
    except api.ResectionError as exc:
        assert "behind the camera" in str(exc) or "did not converge" in str(exc)
    else:
        inv = cam.matrix_world.inverted()
        assert all((inv @ p.control_point.matrix_world.translation).z < 0 for p in cam.photo_match.points)


def test_poll_messages_say_why_buttons_are_greyed_out(api):
    assert not bpy.ops.resect.solve.poll()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.solve()
    assert "photo-match camera" in str(info.value)
    assert not bpy.ops.resect.mark_control_points.poll()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.mark_control_points()
    assert "Select one or more Empties" in str(info.value)


def test_new_photo_match_with_a_missing_file(api, tmp_path):
    cams = len(bpy.data.cameras)
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.new_photo_match(filepath=str(tmp_path / "nope.jpg"))
    assert "does not exist" in str(info.value)
    assert len(bpy.data.cameras) == cams
