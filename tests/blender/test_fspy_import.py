# SPDX-License-Identifier: GPL-3.0-or-later
"""Import of fSpy projects: fSpy's real default project (tests/data/fspy, byte-identical to the one in
/work/shared/data/fspy) and variants of it, solved by our adjustment; damaged files refused whole."""

import importlib
import json
import math
import os
import struct
import tempfile
from pathlib import Path

import bpy
import numpy as np
import pytest

from core.closed_forms.fspy_camera import camera_from_fspy
from core.formats.fspy_file import read_fspy
from tests.blender import helpers
from tests.blender.env import MODULE

DATA = Path(__file__).resolve().parents[1] / "data" / "fspy"
DEFAULTS = DATA / "defaults.fspy"
RAW = DEFAULTS.read_bytes()


def _split(raw):
    _, state_size, image_size = struct.unpack_from("<III", raw, 4)
    return json.loads(raw[16 : 16 + state_size]), raw[16 + state_size :]


def _pack(state, image, version=1):
    body = json.dumps(state).encode()
    return b"fspy" + struct.pack("<III", version, len(body), len(image)) + body + image


def _variant(tmp_path, name, edit):
    state, image = _split(RAW)
    edit(state)
    path = tmp_path / f"{name}.fspy"
    path.write_bytes(_pack(state, image))
    return path


def _import(path):
    return bpy.ops.resect.import_fspy("EXEC_DEFAULT", filepath=str(path))


def _camera_focal_px(cam):
    photo_problem = importlib.import_module(f"{MODULE}.addon.photo_problem")
    return photo_problem.camera_principal_distance(cam, tuple(cam.photo_match.image.size))


def _angle_deg(a, b):
    """The rotation angle between two rotation matrices, degrees."""
    c = (np.trace(np.asarray(a).T @ np.asarray(b)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _cam_to_world(cam):
    return np.array(cam.matrix_world.to_3x3().normalized())


def _check_as_fspy(cam, fspy, scale=1.0):
    """The Blender camera is fSpy's (closed form): focal within 1e-3 relative, rotation 0.05 deg."""
    assert _camera_focal_px(cam) == pytest.approx(fspy.focal_px, rel=1e-3)
    assert _angle_deg(_cam_to_world(cam), fspy.cam_to_world) < 0.05
    station = np.array(cam.matrix_world.translation)
    assert np.linalg.norm(station - scale * fspy.station) <= 1e-3 * np.linalg.norm(scale * fspy.station)


def _only_photo_match():
    cams = [o for o in bpy.data.objects if o.type == "CAMERA" and o.photo_match.is_photo_match]
    assert len(cams) == 1
    return cams[0]


@pytest.mark.parametrize("path", sorted(DATA.glob("*.fspy")), ids=lambda p: p.name)
def test_fspy_projects_give_fspys_camera_then_our_least_squares(api, path):
    project = read_fspy(path.read_bytes())
    fspy = camera_from_fspy(project)
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    pm = cam.photo_match
    # The photo is packed into the .blend, with fSpy's lines along their axes, and the origin.
    assert pm.image.packed_file is not None and tuple(pm.image.size) == project.image_size
    assert [line.direction for line in pm.lines] == [
        v.axis for v in project.vanishing_points for _ in range(2)
    ]
    assert pm.reference.use_origin and pm.reference.use_distance
    assert pm.use_image_centre and not pm.solve_principal_point and pm.solve_focal
    # Then solved by the least squares: for two segments per vanishing point it is fSpy's camera.
    assert pm.has_result, pm.error
    _check_as_fspy(cam, fspy)
    assert bpy.context.scene.camera == cam


def test_without_a_reference_fspys_scale_is_kept_and_said(api):
    fspy_import = importlib.import_module(f"{MODULE}.addon.fspy_import")
    cam, fspy, result, messages = fspy_import.import_fspy(bpy.context, str(DEFAULTS))
    ref = cam.photo_match.reference
    assert result is not None and ref.use_distance and not ref.use_anchor
    assert (ref.axis, ref.length) == ("x", 1.0) and tuple(ref.point_a) == pytest.approx(tuple(ref.origin))
    assert any("kept as a reference distance of 1 along X" in m for m in messages), messages
    _check_as_fspy(cam, fspy)


def _with_reference(state):
    base = state["calibrationSettingsBase"]
    base["referenceDistanceAxis"] = "zPositive"
    base["referenceDistance"] = 250
    base["referenceDistanceUnit"] = "Centimeters"


def test_a_reference_distance_in_centimetres_scales_to_the_scenes_metres(api, tmp_path):
    path = _variant(tmp_path, "room", _with_reference)
    project = read_fspy(path.read_bytes())
    fspy = camera_from_fspy(project)
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    assert cam.photo_match.has_result, cam.photo_match.error
    # 250 cm is 2.5 Blender units in a metric scene of unit scale 1.
    assert cam.photo_match.reference.length == pytest.approx(2.5)
    _check_as_fspy(cam, fspy, scale=0.01)


def test_principal_point_from_the_third_vanishing_point_is_solved(api, tmp_path):
    def third(state):
        state["calibrationSettings2VP"]["principalPointMode"] = "FromThirdVanishingPoint"

    path = _variant(tmp_path, "third", third)
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    pm = cam.photo_match
    assert len(pm.lines) == 6 and pm.solve_principal_point
    assert pm.has_result, pm.error
    _check_as_fspy(cam, fspy)
    u0, v0 = json.loads(pm.result_json)["principal_point"]
    assert np.hypot(u0 - fspy.principal_point_px[0], v0 - fspy.principal_point_px[1]) < 0.5


def test_one_vanishing_point_mode_holds_the_focal_length_and_the_horizon(api, tmp_path):
    def one(state):
        state["globalSettings"]["calibrationMode"] = "OneVanishingPoint"
        state["controlPointsState1VP"]["horizon"] = [{"x": 0.2, "y": 0.55}, {"x": 0.8, "y": 0.47}]
        _with_reference(state)

    path = _variant(tmp_path, "one", one)
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    pm = cam.photo_match
    assert len(pm.lines) == 2 and not pm.solve_focal and pm.priors.use_roll
    assert pm.has_result, pm.error
    # fSpy's 24 mm on its 35 mm film preset (36 mm across the photo's longer side).
    assert cam.data.lens / cam.data.sensor_width == pytest.approx(24.0 / 36.0, rel=1e-6)
    _check_as_fspy(cam, fspy, scale=0.01)


def test_manual_principal_point_is_held_where_fspy_has_it(api, tmp_path):
    def manual(state):
        state["calibrationSettings2VP"]["principalPointMode"] = "Manual"
        state["controlPointsStateBase"]["principalPoint"] = {"x": 0.53, "y": 0.47}

    path = _variant(tmp_path, "manual", manual)
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    pm = cam.photo_match
    assert not pm.use_image_centre and not pm.solve_principal_point
    assert tuple(pm.principal_point) == pytest.approx((0.53 * 993, 0.47 * 577))
    assert pm.has_result, pm.error
    _check_as_fspy(cam, fspy)


def _axes(first, second, reference=None, distance=None):
    def edit(state):
        base = state["calibrationSettingsBase"]
        base["firstVanishingPointAxis"], base["secondVanishingPointAxis"] = first, second
        if reference is not None:
            base["referenceDistanceAxis"], base["referenceDistance"] = reference, distance

    return edit


def test_a_reference_along_an_axis_running_back_at_the_camera_is_fspys(api, tmp_path):
    """First vanishing point along -X, so +X comes towards the camera. fSpy's handles (from its anchor
    towards the vanishing point, 3 m apart) are in view; 3 m from the origin along +X would end behind
    the camera. The import keeps fSpy's anchor and handles and gives fSpy's camera."""

    def edit(state):
        _axes("xNegative", "yNegative", "xPositive", 3.0)(state)
        state["controlPointsStateBase"]["referenceDistanceHandleOffsets"] = [0.0, 0.6]

    path = _variant(tmp_path, "towards", edit)
    project = read_fspy(path.read_bytes())
    fspy = camera_from_fspy(project)
    far = fspy.cam_to_world.T @ (np.array([3.0, 0.0, 0.0]) - fspy.station)
    assert far[2] > 0  # behind fSpy's camera, which looks along its -z
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    ref = cam.photo_match.reference
    assert ref.use_anchor and tuple(ref.anchor) == pytest.approx(
        tuple(project.to_pixels(project.reference.anchor))
    )
    assert 0 < ref.point_b[0] < 993 and 0 < ref.point_b[1] < 577 and ref.length == pytest.approx(3.0)
    assert cam.photo_match.has_result, cam.photo_match.error
    _check_as_fspy(cam, fspy)


@pytest.mark.parametrize(
    ("first", "second"), [("xNegative", "yPositive"), ("yPositive", "xPositive"), ("xPositive", "zNegative")]
)
def test_axis_choices_where_z_does_not_rise_keep_fspys_camera_after_the_solve(api, tmp_path, first, second):
    """fSpy's axes point towards their vanishing points as chosen; where that leaves world +Z falling
    (or horizontal, a Y-up project), the least squares must not turn fSpy's camera half a turn."""
    path = _variant(tmp_path, f"{first}{second}", _axes(first, second))
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    assert fspy.cam_to_world[2, 1] < 0  # world +Z falls in fSpy's photo
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    assert cam.photo_match.has_result, cam.photo_match.error
    assert cam.photo_match.signed_directions
    _check_as_fspy(cam, fspy)
    # Solved again (as Solve or a drag does, from the settings alone), it stays fSpy's camera.
    solving = importlib.import_module(f"{MODULE}.addon.solving")
    solving.solve_camera(bpy.context, cam)
    _check_as_fspy(cam, fspy)
    cam.photo_match.signed_directions = False
    result, _ = solving.solve_camera(bpy.context, cam)
    angle = _angle_deg(_cam_to_world(cam), fspy.cam_to_world)
    if fspy.cam_to_world[2, 1] < -0.5:
        # Without fSpy's rule the camera with world +Z clearly rising in the photo is chosen: half a turn
        # away.
        assert angle == pytest.approx(180.0, abs=0.05)
    else:
        # A Y-up project: world Z runs across the photo, so nothing tells fSpy's camera from it turned
        # upside down. The one above the origin is taken (fSpy's here), and a warning says so.
        assert angle == pytest.approx(0.0, abs=0.05)
        assert any("cannot tell" in w and "upside down" in w for w in result["warnings"]), result["warnings"]


def test_one_vanishing_point_with_the_horizon_along_minus_y_keeps_fspys_roll(api, tmp_path):
    """One-point mode, horizon axis -Y: fSpy's camera has +Z falling (roll near 180 deg about +Z)."""

    def edit(state):
        state["globalSettings"]["calibrationMode"] = "OneVanishingPoint"
        state["controlPointsState1VP"]["horizon"] = [{"x": 0.2, "y": 0.55}, {"x": 0.8, "y": 0.47}]
        _axes("xPositive", "yNegative", "zPositive", 2.0)(state)

    path = _variant(tmp_path, "upside", edit)
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    pm = cam.photo_match
    assert pm.priors.use_roll and abs(pm.priors.roll_deg) > 150
    assert pm.has_result, pm.error
    _check_as_fspy(cam, fspy)


def test_one_vanishing_point_along_z_keeps_fspys_camera_and_says_why(api, tmp_path):
    """One-point mode with the vanishing point along -Z (a Y-up corridor): a roll about Z cannot fix
    the turn about the vanishing direction, so the least squares cannot solve; the import keeps fSpy's
    camera, and its messages say both why and what to do."""

    def edit(state):
        state["globalSettings"]["calibrationMode"] = "OneVanishingPoint"
        state["controlPointsState1VP"]["horizon"] = [{"x": 0.2, "y": 0.55}, {"x": 0.8, "y": 0.47}]
        _axes("zNegative", "xPositive", "yPositive", 2.0)(state)

    path = _variant(tmp_path, "corridor", edit)
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    fspy_import = importlib.import_module(f"{MODULE}.addon.fspy_import")
    cam, _, result, messages = fspy_import.import_fspy(bpy.context, str(path))
    assert result is None and not cam.photo_match.priors.use_roll
    assert any("along -Z" in m and "second axis" in m for m in messages), messages
    assert any("the camera is fSpy's" in m for m in messages), messages
    _check_as_fspy(cam, fspy)


def test_fspys_anchor_follows_the_photo_scaled_to_another_size(api, tmp_path):
    """The photo replaced by one twice the size: the lines, the origin, fSpy's handles and its anchor
    are scaled with it, so the camera stays fSpy's (the anchor left behind would change the scale)."""
    path = _variant(tmp_path, "room", _with_reference)
    fspy = camera_from_fspy(read_fspy(path.read_bytes()))
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    anchor = tuple(cam.photo_match.reference.anchor)
    cam.photo_match.image.scale(2 * 993, 2 * 577)
    solving = importlib.import_module(f"{MODULE}.addon.solving")
    solving.solve_camera(bpy.context, cam)
    assert tuple(cam.photo_match.reference.anchor) == pytest.approx((2 * anchor[0], 2 * anchor[1]))
    assert _angle_deg(_cam_to_world(cam), fspy.cam_to_world) < 0.05
    station = np.array(cam.matrix_world.translation)
    assert np.linalg.norm(station - 0.01 * fspy.station) <= 1e-3 * np.linalg.norm(0.01 * fspy.station)


def test_a_reference_drawn_anew_drops_fspys_anchor(api, tmp_path):
    """Redrawing the reference with Draw Lines (Mode Reference) measures from the origin again."""
    path = _variant(tmp_path, "room", _with_reference)
    assert _import(path) == {"FINISHED"}
    cam = _only_photo_match()
    assert cam.photo_match.reference.use_anchor
    cam.photo_match.live_solve = False
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        result = bpy.ops.resect.draw_line(
            "EXEC_DEFAULT", mode="REFERENCE", pixel_a=(500.0, 400.0), pixel_b=(600.0, 350.0)
        )
    assert result == {"FINISHED"}
    ref = cam.photo_match.reference
    assert not ref.use_anchor and tuple(ref.point_a) == (500.0, 400.0)


def test_the_import_is_one_undo_step(api):
    bpy.ops.ed.undo_push(message="before")
    before = _scene_state()
    assert bpy.ops.resect.import_fspy("EXEC_DEFAULT", True, filepath=str(DEFAULTS)) == {"FINISHED"}
    assert _scene_state() != before
    bpy.ops.ed.undo()
    assert _scene_state() == before
    bpy.ops.ed.redo()
    assert _only_photo_match().photo_match.has_result


def _scene_state():
    return (
        sorted(o.name for o in bpy.data.objects),
        sorted(i.name for i in bpy.data.images),
        sorted(c.name for c in bpy.data.cameras),
        bpy.context.scene.render.resolution_x,
    )


@pytest.mark.parametrize(
    ("name", "damage", "words"),
    [
        ("truncated", lambda raw: raw[: len(raw) // 2], "truncated"),
        ("version", lambda raw: raw[:4] + struct.pack("<I", 2) + raw[8:], "version 2"),
        ("notfspy", lambda raw: b"PK\x03\x04" + raw[4:], "not an fSpy project"),
        ("json", lambda raw: raw[:16] + b"!" + raw[17:], "not valid JSON"),
    ],
)
def test_a_damaged_project_is_refused_with_one_message_and_the_scene_untouched(
    api, tmp_path, capsys, name, damage, words
):
    path = tmp_path / f"{name}.fspy"
    path.write_bytes(damage(RAW))
    _assert_refused(path, words)


def _assert_refused(path, words):
    """One "Nothing imported" message naming the cause; no object, image or photo file left behind."""
    before = _scene_state()
    folder = tempfile.gettempdir()  # where an unsaved .blend's imported photo goes
    files = set(os.listdir(folder))
    with pytest.raises(RuntimeError) as info:
        _import(path)
    message = str(info.value)
    assert "Nothing imported:" in message and words in message, message
    assert message.count("Nothing imported") == 1
    assert _scene_state() == before
    assert set(os.listdir(folder)) == files  # no photo written either


def _no_image(tmp_path):
    state, _ = _split(RAW)
    path = tmp_path / "noimage.fspy"
    path.write_bytes(_pack(state, b""))
    return path


def _gif(tmp_path):
    state, _ = _split(RAW)
    path = tmp_path / "gif.fspy"
    path.write_bytes(_pack(state, b"GIF89a" + bytes(40)))
    return path


def _near_parallel(state):
    state["controlPointsStateBase"]["firstVanishingPoint"]["lineSegments"] = [
        [{"x": 0.1, "y": 0.2}, {"x": 0.4, "y": 0.3}],
        [{"x": 0.1, "y": 0.5}, {"x": 0.4, "y": 0.6 + 1e-13}],
    ]


def _hostile_number(state):
    state["controlPointsStateBase"]["origin"]["x"] = "0.5"


def _handle_at_the_vanishing_point(state):
    _with_reference(state)
    state["calibrationSettingsBase"]["referenceDistanceAxis"] = "xPositive"
    state["controlPointsStateBase"]["referenceDistanceHandleOffsets"] = [0.2, 0.2]


@pytest.mark.parametrize(
    ("name", "make", "words"),
    [
        ("noimage", _no_image, "holds no photo"),
        ("gif", _gif, "not a PNG or JPEG"),
        ("sameaxis", lambda tmp: _variant(tmp, "same", _axes("xPositive", "xNegative")), "same axis line"),
        ("parallel", lambda tmp: _variant(tmp, "parallel", _near_parallel), "are parallel"),
        ("hostile", lambda tmp: _variant(tmp, "hostile", _hostile_number), "origin.x is a string"),
        ("handles", lambda tmp: _variant(tmp, "handles", _handle_at_the_vanishing_point), "coincide"),
    ],
)
def test_a_project_that_cannot_be_solved_as_fspy_is_refused_before_anything_is_made(
    api, tmp_path, name, make, words
):
    """Missing or unreadable photo, wrong axes, near-parallel lines, a wrong value, a reference of no
    length: refused by the core's reading or conversion, before the first change to the scene."""
    _assert_refused(make(tmp_path), words)


def test_scripting_api_imports_a_project(api, tmp_path):
    cam = api.import_fspy(str(DEFAULTS))
    assert cam.photo_match.has_result and len(cam.photo_match.lines) == 4
    with pytest.raises(api.ResectionError, match="truncated"):
        bad = tmp_path / "cut.fspy"
        bad.write_bytes(RAW[:100])
        api.import_fspy(str(bad))
    assert len([o for o in bpy.data.objects if o.type == "CAMERA"]) == 1


def _cut_photo(tmp_path):
    """The PNG inside cut after its header (its IHDR still gives 993 x 577): a photo Blender cannot
    show, whatever the size fSpy's file announces."""
    state, image = _split(RAW)
    path = tmp_path / "cutphoto.fspy"
    path.write_bytes(_pack(state, image[:64]))
    return path


def _jpeg_header_only(tmp_path):
    """A JPEG of a start-of-frame header (993 x 577) and no scan."""
    state, _ = _split(RAW)
    sof = b"\xff\xc0\x00\x11\x08" + struct.pack(">HH", 577, 993) + b"\x03\x01\x22\x00\x02\x11\x01\x03\x11\x01"
    path = tmp_path / "sofonly.fspy"
    path.write_bytes(_pack(state, b"\xff\xd8" + sof + b"\xff\xd9"))
    return path


@pytest.mark.parametrize("make", [_cut_photo, _jpeg_header_only], ids=["png", "jpeg"])
def test_a_photo_inside_that_blender_cannot_read_is_refused_and_not_left_on_disk(api, tmp_path, make):
    _assert_refused(make(tmp_path), "photo")
