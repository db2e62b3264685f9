# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene, camera and render states a user may have when solving: the photo lines up through the
solved camera, or the solve is refused with one message and nothing changes.

"Lines up" is checked as a user sees it: each control point's world position projected through the
Blender camera with the scene's render settings (bpy_extras' world_to_camera_view: resolution,
pixel aspect, shift, sensor fit), on the photo fitted into that frame, against its picked pixel.
"""

import struct
import zlib

import bpy
import pytest
from mathutils import Euler

from tests.blender import helpers
from tests.blender.test_mistakes import snapshot

LINED_UP = 0.05  # pixels: a noise-free solve, float32 rounding only


def _match(api, path, size, truth, n=8):
    """A photo match of `truth` picked on a photo of `size` (the resolution set to it while picking)."""
    scene = bpy.context.scene
    kept = scene.render.resolution_x, scene.render.resolution_y
    scene.render.resolution_x, scene.render.resolution_y = size
    cam, empties = helpers.make_match(api, path, truth, n=n)
    scene.render.resolution_x, scene.render.resolution_y = kept
    return cam, empties


@pytest.fixture
def two_matches(api, tmp_image):
    """'A' (a landscape 800 x 600 photo, solved, the scene camera) and 'B' (a portrait 600 x 900 photo of
    the same control points, not solved), with the resolution at A's photo."""
    scene = bpy.context.scene
    truth_a = helpers.true_camera(location=(4.0, -9.0, 3.0), rotation=(1.25, 0.0, 0.4))
    a, empties = _match(api, tmp_image(800, 600, "a.png"), (800, 600), truth_a)
    a.name = "A"
    scene.camera = a
    scene.render.resolution_x, scene.render.resolution_y = 800, 600
    api.solve(a)
    truth_b = helpers.true_camera(location=(-6.0, -7.0, 2.0), rotation=(1.3, 0.0, -0.7))
    b = api.new_photo_match(tmp_image(600, 900, "b.png"))
    b.name = "B"
    b.data.lens = truth_b.data.lens
    scene.render.resolution_x, scene.render.resolution_y = 600, 900
    for e in empties:
        api.add_image_point(b, e, helpers.pixel_of(scene, truth_b, e.matrix_world.translation))
    scene.render.resolution_x, scene.render.resolution_y = 800, 600
    assert scene.camera == a and helpers.max_seen_error_px(scene, a, api, (800, 600)) < LINED_UP
    return a, b


def test_solving_another_photo_match_keeps_the_scene_cameras_photo_lined_up(two_matches, api):
    """Solve on the active photo match B used to set the resolution to B's photo while the view and
    the render still go through A: A's photo was then 130 px off, with nothing said about A."""
    a, b = two_matches
    scene = bpy.context.scene
    bpy.context.view_layer.objects.active = b
    reports = _solve_reports(b)
    assert (scene.render.resolution_x, scene.render.resolution_y) == (800, 600)
    assert helpers.max_seen_error_px(scene, a, api, (800, 600)) < LINED_UP
    assert any("stays 800 x 600 px for the scene camera 'A': activate 'B'" in r for r in reports)
    # Activating B makes it the scene camera; the resolution follows and B's photo lines up.
    assert bpy.ops.resect.activate_photo_match(camera="B") == {"FINISHED"}
    assert scene.camera == b and (scene.render.resolution_x, scene.render.resolution_y) == (600, 900)
    assert helpers.max_seen_error_px(scene, b, api, (600, 900)) < LINED_UP


def test_solve_all_leaves_the_resolution_to_the_scene_camera(two_matches, api):
    """Solve All solves A, then B (by name): the resolution used to end at the last one's photo."""
    a, b = two_matches
    scene = bpy.context.scene
    assert bpy.ops.resect.solve_all() == {"FINISHED"}
    assert b.photo_match.has_result
    assert (scene.render.resolution_x, scene.render.resolution_y) == (800, 600)
    assert helpers.max_seen_error_px(scene, a, api, (800, 600)) < LINED_UP
    assert bpy.ops.resect.activate_photo_match(camera="B") == {"FINISHED"}
    assert helpers.max_seen_error_px(scene, b, api, (600, 900)) < LINED_UP


def test_solving_the_scene_camera_still_sets_the_resolution_to_its_photo(two_matches, api):
    a, _ = two_matches
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    scene.render.pixel_aspect_x = 2.0
    bpy.context.view_layer.objects.active = a
    reports = _solve_reports(a)
    assert (scene.render.resolution_x, scene.render.resolution_y) == (800, 600)
    assert scene.render.pixel_aspect_x == 1.0
    assert any("Render resolution set to 800 x 600 px" in r for r in reports)
    assert helpers.max_seen_error_px(scene, a, api, (800, 600)) < LINED_UP


def _solve_reports(cam):
    """Solve as the Solve button does (solving.solve_camera); returns the messages it reports."""
    import importlib

    from tests.blender.env import MODULE

    solving = importlib.import_module(MODULE + ".addon.solving")
    _, messages = solving.solve_camera(bpy.context, cam)
    return messages


@pytest.fixture
def on_a_site(api, tmp_image):
    """A photo match whose control points are children of a 'Site' Empty, and its true camera."""
    scene = bpy.context.scene
    site = bpy.data.objects.new("Site", None)
    scene.collection.objects.link(site)
    site.location, site.rotation_euler = (0.5, -0.3, 0.2), Euler((0.1, -0.2, 0.3))
    bpy.context.view_layer.update()
    truth = helpers.true_camera()
    scene.render.resolution_x, scene.render.resolution_y = 800, 600
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=8, parent=site)
    scene.camera = cam
    return cam, empties, site, truth


def _hide(how, empties):
    coll = bpy.data.collections["Control Points"]
    layer = bpy.context.view_layer.layer_collection.children[coll.name]
    if how == "collection disabled in viewports":
        coll.hide_viewport = True
    elif how == "collection excluded":
        layer.exclude = True
    else:
        for e in empties:
            e.hide_viewport = True
    bpy.context.view_layer.update()

    def show():
        coll.hide_viewport = layer.exclude = False
        for e in empties:
            e.hide_viewport = False
        bpy.context.view_layer.update()

    return show


HIDDEN = ["collection disabled in viewports", "collection excluded", "objects disabled in viewports"]


@pytest.mark.parametrize("how", HIDDEN)
def test_control_points_moved_while_hidden_are_solved_where_they_are(api, on_a_site, how):
    """Hidden control points are not evaluated: their matrix_world stays where it was when they were
    hidden. The site moved since (and the photo picked there) used to give a camera 1 m off."""
    cam, empties, site, truth = on_a_site
    scene = bpy.context.scene
    show = _hide(how, empties)
    site.location.x += 1.0
    truth.location.x += 1.0
    bpy.context.view_layer.update()
    for pair in cam.photo_match.points:
        e = pair.control_point
        pair.image = helpers.pixel_of(scene, truth, site.matrix_world @ e.matrix_parent_inverse @ e.location)
    api.solve(cam)
    show()
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 2e-4)
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP


def test_control_points_reimported_while_hidden_are_solved_where_the_file_puts_them(api, tmp_image, tmp_path):
    scene = bpy.context.scene
    truth = helpers.true_camera()
    scene.render.resolution_x, scene.render.resolution_y = 800, 600
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=8)
    show = _hide("collection excluded", empties)
    # The survey is corrected: every point 0.5 m higher; the camera was 0.5 m higher too.
    rows = [f"{e.name},{e.location.x},{e.location.y},{e.location.z + 0.5}" for e in empties]
    (tmp_path / "cp.csv").write_text("\n".join(rows) + "\n")
    api.import_control_points(str(tmp_path / "cp.csv"))
    truth.location.z += 0.5
    api.solve(cam)
    show()
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 2e-4)
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP


@pytest.mark.parametrize("what", ["constraint", "path parent"])
def test_a_hidden_control_point_blender_places_by_more_is_refused_and_nothing_changes(api, on_a_site, what):
    """A constraint, or a parent curve with Path Animation, places it beyond what can be composed."""
    cam, empties, site, _ = on_a_site
    if what == "constraint":
        empties[0].constraints.new("COPY_LOCATION").target = site
    else:
        curve = bpy.data.curves.new("Path", "CURVE")
        curve.splines.new("POLY").points.add(1)
        curve.use_path = True
        path = bpy.data.objects.new("Path", curve)
        bpy.context.scene.collection.objects.link(path)
        empties[0].parent = path
    _hide("collection disabled in viewports", empties)
    before = snapshot()
    with pytest.raises(api.ResectionError, match=f"'{empties[0].name}' is hidden in viewports.*show it"):
        api.solve(cam)
    assert snapshot() == before


@pytest.mark.parametrize("kind,shown", [("ORTHO", "Orthographic"), ("PANO", "Panoramic")])
def test_a_camera_that_is_not_perspective_is_refused_saying_how_to_fix_it(api, on_a_site, kind, shown):
    """The type is the user's (an orthographic scale or a panorama may be set up on purpose): Solve
    says what to change rather than change it, and the panel says it before Solve is pressed."""
    cam, *_ = on_a_site
    cam.data.type = kind
    bpy.context.view_layer.objects.active = cam
    before = snapshot()
    with pytest.raises(RuntimeError, match=f"is {shown}, but a photo is a perspective view: set its Type"):
        bpy.ops.resect.solve()
    assert snapshot() == before and cam.data.type == kind
    import importlib

    from tests.blender.env import MODULE

    solving = importlib.import_module(MODULE + ".addon.solving")
    assert any("set its Type to Perspective" in note for note in solving.diagnose(bpy.context, cam))
    cam.data.type = "PERSP"
    assert bpy.ops.resect.solve() == {"FINISHED"}
    assert helpers.max_seen_error_px(bpy.context.scene, cam, api, (800, 600)) < LINED_UP


def test_another_scene_looking_through_the_camera_at_another_shape_is_named(api, on_a_site):
    cam, *_ = on_a_site
    other = bpy.data.scenes.new("Comp")
    other.collection.objects.link(cam)
    other.camera = cam
    other.render.resolution_x, other.render.resolution_y = 1920, 1080
    same = bpy.data.scenes.new("Half")  # the photo's shape at half size: lines up there too
    same.collection.objects.link(cam)
    same.camera = cam
    same.render.resolution_x, same.render.resolution_y = 400, 300
    messages = _solve_reports(cam)
    assert any("also the camera of the scene Comp," in m for m in messages)
    assert not any("Half" in m for m in messages)
    assert (other.render.resolution_x, other.render.resolution_y) == (1920, 1080)  # the user's
    assert helpers.max_seen_error_px(same, cam, api, (800, 600)) < LINED_UP


@pytest.mark.parametrize(
    "setting,value,named",
    [("offset", (0.1, -0.05), "offset"), ("scale", 1.2, "scale"), ("rotation", 0.1, "rotation")]
    + [("use_flip_x", True, "flip x"), ("use_flip_y", True, "flip y")],
)
def test_a_background_photo_moved_off_the_frame_is_fitted_again(
    api, on_a_site, tmp_image, setting, value, named
):
    """A photo nudged by hand in the camera's Background Images (before solving, say) stayed off the
    solved view: the camera was right, the photo seen through it was not."""
    cam, *_ = on_a_site
    photo_bg = cam.data.background_images[0]
    setattr(photo_bg, setting, value)
    own = cam.data.background_images.new()  # a background of the user's own is left alone
    own.image = bpy.data.images.load(tmp_image(64, 64, "logo.png"))
    setattr(own, setting, value)
    messages = _solve_reports(cam)
    assert any(f"had its {named} changed" in m and "reset to fit the camera frame" in m for m in messages)
    assert tuple(photo_bg.offset) == (0.0, 0.0) and photo_bg.scale == 1.0 and photo_bg.rotation == 0.0
    assert not photo_bg.use_flip_x and not photo_bg.use_flip_y
    kept = getattr(own, setting)
    assert (tuple(kept) if setting == "offset" else kept) == pytest.approx(value)
    assert helpers.max_seen_error_px(bpy.context.scene, cam, api, (800, 600)) < LINED_UP
    # Solved again, nothing to reset: nothing said.
    assert not any("background image" in m for m in _solve_reports(cam))


def test_control_points_shown_only_through_a_collection_instance_are_refused_naming_the_collection(
    api, on_a_site
):
    """The Empties are seen in the viewport (instanced, moved by the instance), but their collection
    is not in the scene: the message used to ask whether they were deleted."""
    cam, empties, _, _ = on_a_site
    scene = bpy.context.scene
    points = bpy.data.collections["Control Points"]
    scene.collection.children.unlink(points)
    instance = bpy.data.objects.new("Survey", None)
    instance.instance_type, instance.instance_collection = "COLLECTION", points
    instance.location = (3.0, 0.0, 0.0)
    scene.collection.objects.link(instance)
    before = snapshot()
    with pytest.raises(api.ResectionError, match="its collection 'Control Points' is not linked to it"):
        api.solve(cam)
    assert snapshot() == before
    scene.collection.children.link(points)
    api.solve(cam)
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP


@pytest.mark.parametrize("how", ["disabled in viewports", "excluded"])
def test_a_hidden_camera_on_a_rig_moved_while_hidden_lines_up_once_shown(api, tmp_image, how):
    """A photo match (not the scene camera) and its rig in a collection that is hidden: the rig's
    matrix_world is stale, and the camera was placed under the old rig: 495 px off once shown."""
    scene = bpy.context.scene
    truth = helpers.true_camera()
    cam, _ = _match(api, tmp_image(800, 600), (800, 600), truth)
    scene.camera = None
    rig = bpy.data.objects.new("Rig", None)
    crew = bpy.data.collections.new("Crew")
    scene.collection.children.link(crew)
    crew.objects.link(rig)
    scene.collection.objects.unlink(cam)
    crew.objects.link(cam)
    cam.parent = rig
    bpy.context.view_layer.update()
    layer = bpy.context.view_layer.layer_collection.children["Crew"]
    if how == "excluded":
        layer.exclude = True
    else:
        crew.hide_viewport = True
    bpy.context.view_layer.update()
    rig.location, rig.rotation_euler = (1.0, 2.0, 3.0), Euler((0.2, 0.3, 0.4))
    bpy.context.view_layer.update()
    api.solve(cam)
    layer.exclude = crew.hide_viewport = False
    bpy.context.view_layer.update()
    assert cam.parent == rig
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP


def test_control_points_linked_from_a_survey_library_pair_and_solve(api, tmp_image, tmp_path):
    """Control points kept in a survey .blend and linked into the shot (marked there): the scripting
    API refused to pair them ("cannot be marked"), though they need no marking."""
    scene = bpy.context.scene
    truth = helpers.true_camera()
    cam, empties = _match(api, tmp_image(800, 600), (800, 600), truth)
    scene.camera = cam
    picks = [(p.control_point.name, tuple(p.image)) for p in cam.photo_match.points]
    library = str(tmp_path / "survey.blend")
    bpy.data.libraries.write(library, set(empties))
    cam.photo_match.points.clear()
    for e in empties:
        bpy.data.objects.remove(e)
    with bpy.data.libraries.load(library, link=True) as (source, target):
        target.objects = list(source.objects)
    survey = bpy.data.collections.new("Survey")
    scene.collection.children.link(survey)
    for obj in target.objects:
        survey.objects.link(obj)
    assert all(o.library is not None and o.photo_control.is_control for o in target.objects)
    for name, uv in picks:
        api.add_image_point(cam, bpy.data.objects[name], uv)
    api.solve(cam)
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 2e-4)
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP
    # A linked Empty that is not a control point yet still cannot be marked (it is read-only).
    bpy.data.libraries.write(str(tmp_path / "props.blend"), {bpy.data.objects.new("Post", None)})
    with bpy.data.libraries.load(str(tmp_path / "props.blend"), link=True) as (source, target):
        target.objects = ["Post"]
    survey.objects.link(target.objects[0])
    with pytest.raises(api.ResectionError, match="'Post' is linked from a library and cannot be marked"):
        api.add_image_point(cam, target.objects[0], (10.0, 10.0))
    assert len(cam.photo_match.points) == len(picks)


def _png(path, width, height):
    """A grey 8-bit RGB PNG written directly (Blender 4.2 cannot save an image over 65536 px wide)."""
    row = b"\x00" + b"\x80" * (3 * width)  # filter type 0, then the pixels

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(row * height))
        + chunk(b"IEND", b"")
    )
    return str(path)


@pytest.mark.parametrize("size", [(70000, 100), (3, 400)])
def test_a_photo_beyond_blenders_render_resolution_is_refused_and_leaves_nothing(api, tmp_path, size):
    """A 70 000 px wide photo (a stitched one): the render resolution was clamped to 65 536 px, so the
    camera frame was 6 % narrower than the photo, silently (and a 3 px side became 4)."""
    path = _png(tmp_path / "stitched.png", *size)
    before = snapshot()
    words = f"is {size[0]} x {size[1]} px, but Blender renders 4 to 65536 px a side"
    with pytest.raises(RuntimeError, match=words):
        bpy.ops.resect.new_photo_match(filepath=path)
    assert snapshot() == before


@pytest.mark.parametrize("change", ["resolution", "pixel aspect"])
def test_the_panel_says_when_the_render_frame_no_longer_has_the_photos_shape(api, on_a_site, change):
    """The resolution set for a final render after solving (or a pixel aspect): the photo no longer
    lines up through the camera, and nothing said so."""
    from tests.blender.test_editor import _draw_panel

    cam, *_ = on_a_site
    scene = bpy.context.scene
    bpy.context.view_layer.objects.active = cam
    api.solve(cam)

    def note():
        return " ".join(text for kind, text in _draw_panel() if kind == "label")

    assert "has not the shape" not in note()
    if change == "resolution":
        scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
        assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) > 10.0  # what the note is about
        assert "The render frame (1920 x 1080 px, pixel aspect 1:1) has not the shape" in note()
    else:
        scene.render.pixel_aspect_y = 2.0
        assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) > 10.0
        assert "(800 x 600 px, pixel aspect 1:2) has not the shape of the 800 x 600 px photo" in note()
    assert ("operator", "resect.activate_photo_match") in _draw_panel()
    assert bpy.ops.resect.activate_photo_match(camera=cam.name) == {"FINISHED"}
    assert "has not the shape" not in note()
    scene.render.resolution_percentage = 50  # the frame keeps its shape at any percentage: no note
    assert "has not the shape" not in note()
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP


@pytest.mark.parametrize(
    "size,method,lines_up",
    [
        ((700, 600), "FIT", True),  # narrower than the 4:3 photo: only a margin above and below it
        ((1000, 600), "FIT", False),  # wider: the photo spans the frame's height, the sensor its width
        ((600, 800), "FIT", False),  # portrait: the sensor is fitted to the frame's height
        ((1000, 600), "CROP", True),  # wider, the photo filling it: it spans the width, as the sensor
        ((700, 600), "CROP", False),
        ((700, 600), "STRETCH", False),
    ],
)
def test_the_frame_note_is_shown_when_the_photo_does_not_line_up_and_only_then(
    api, on_a_site, size, method, lines_up
):
    """Every frame of another shape than the photo's used to get the note that the photo does not
    line up: Resolution X 1000 for a 1200 x 800 photo (the real GUI's phase frame_note) lines up
    exactly, with a margin above and below the photo."""
    from tests.blender.test_editor import _draw_panel

    cam, *_ = on_a_site
    scene = bpy.context.scene
    bpy.context.view_layer.objects.active = cam
    api.solve(cam)
    cam.data.background_images[0].frame_method = method
    scene.render.resolution_x, scene.render.resolution_y = size
    error = helpers.max_seen_error_px(scene, cam, api, (800, 600), method)
    note = " ".join(text for kind, text in _draw_panel() if kind == "label")
    button = ("operator", "resect.activate_photo_match") in _draw_panel()
    if lines_up:
        assert error < LINED_UP and "has not the shape" not in note and not button
    else:
        assert error > 10.0 and button
        assert f"The render frame ({size[0]} x {size[1]} px, pixel aspect 1:1) has not the shape" in note


def test_one_undo_restores_the_scale_the_background_and_the_pose(api, on_a_site):
    cam, *_ = on_a_site
    name = cam.name
    cam.scale = (2.0, 2.0, 2.0)
    cam.data.background_images[0].offset = (0.2, 0.1)
    bpy.context.view_layer.objects.active = cam
    bpy.context.view_layer.update()
    before = [list(r) for r in cam.matrix_world]
    bpy.ops.ed.undo_push(message="before solve")
    assert bpy.ops.resect.solve("EXEC_DEFAULT", True) == {"FINISHED"}
    cam = bpy.data.objects[name]
    assert tuple(cam.data.background_images[0].offset) == (0.0, 0.0)
    assert tuple(cam.scale) == pytest.approx((2.0, 2.0, 2.0))
    bpy.ops.ed.undo()
    cam = bpy.data.objects[name]  # undo invalidates Python references
    bpy.context.view_layer.update()
    assert [list(r) for r in cam.matrix_world] == before
    assert tuple(cam.data.background_images[0].offset) == pytest.approx((0.2, 0.1))
    assert not cam.photo_match.has_result


def test_a_lens_shift_set_on_the_camera_is_said_to_be_replaced(api, on_a_site):
    """A shift typed into the camera's properties was dropped by the next solve without a word: the
    solve takes the photo match's principal point (here the true one), and the shift follows it."""
    cam, *_ = on_a_site
    first = _solve_reports(cam)
    assert not any("lens shift" in m for m in first)
    cam.data.shift_x, cam.data.shift_y = 0.1, -0.05
    messages = _solve_reports(cam)
    assert any("The lens shift of 'photo Camera' (0.100, -0.050) was not used" in m for m in messages)
    assert (cam.data.shift_x, cam.data.shift_y) == pytest.approx((0.0, 0.0), abs=1e-7)
    assert helpers.max_seen_error_px(bpy.context.scene, cam, api, (800, 600)) < LINED_UP
    # Solved again, the shift is the solve's own: nothing to say.
    assert not any("lens shift" in m for m in _solve_reports(cam))


def test_solving_while_a_render_camera_is_the_scene_camera_keeps_its_resolution(api, on_a_site):
    """The user's own render camera at 1920 x 1080: a solve of the photo match used to set the render
    to the photo's 800 x 600, changing the user's render."""
    cam, *_ = on_a_site
    scene = bpy.context.scene
    render_cam = bpy.data.objects.new("Render", bpy.data.cameras.new("Render"))
    scene.collection.objects.link(render_cam)
    scene.camera = render_cam
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    messages = _solve_reports(cam)
    assert (scene.render.resolution_x, scene.render.resolution_y) == (1920, 1080)
    assert any(
        "stays 1920 x 1080 px for the scene camera 'Render': activate 'photo Camera'" in m for m in messages
    )
    assert bpy.ops.resect.activate_photo_match(camera=cam.name) == {"FINISHED"}
    assert helpers.max_seen_error_px(scene, cam, api, (800, 600)) < LINED_UP
