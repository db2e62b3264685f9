# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 14's logic: what the next click takes, a mis-pair held out, an unknown lens, live solving."""

import importlib
from types import SimpleNamespace

import bpy
import pytest

from tests.blender import helpers
from tests.blender.env import MODULE


def _module(name):
    return importlib.import_module(f"{MODULE}.addon.{name}")


def _pick(cam, pixel):
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        return bpy.ops.resect.pick_point("EXEC_DEFAULT", pixel=pixel)


def _match_without(api, tmp_image, n, names_removed, seed=0):
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=n, seed=seed)
    pm = cam.photo_match
    for name in names_removed:
        pm.points.remove(pm.points.find(name))
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    bpy.context.view_layer.objects.active = cam
    return truth, cam, {e.name: e for e in empties}


def test_the_next_click_takes_the_point_shown_and_the_list_chooses_it(api, tmp_image):
    control_list = _module("control_list")
    truth, cam, empties = _match_without(api, tmp_image, 8, ["CP02", "CP05", "CP06"])
    pm, ctx, scene = cam.photo_match, bpy.context, bpy.context.scene
    # Nothing chosen: the first unpaired by name, and the text says so.
    assert control_list.next_control_point(ctx, cam).name == "CP02"
    assert control_list.next_text(ctx, cam) == "Next click: CP02 (3 unpaired)"
    # A click in the list (its index into bpy.data.objects) chooses CP06.
    pm.control_index = bpy.data.objects.find("CP06")
    assert pm.next_control.name == "CP06" and pm.control_index == bpy.data.objects.find("CP06")
    assert control_list.next_text(ctx, cam).startswith("Next click: CP06")
    u, v = helpers.pixel_of(scene, truth, empties["CP06"].matrix_world.translation)
    assert _pick(cam, (u, v)) == {"FINISHED"}
    assert pm.points[-1].control_point.name == "CP06"
    # The choice moved on to the next unpaired point by name, wrapping round: CP02.
    assert control_list.next_control_point(ctx, cam).name == "CP02"
    # Tab / Shift+Tab (the step operator) go forwards and backwards through the unpaired points only.
    assert bpy.ops.resect.step_control_point(direction=1) == {"FINISHED"}
    assert control_list.next_control_point(ctx, cam).name == "CP05"
    assert bpy.ops.resect.step_control_point(direction=1) == {"FINISHED"}
    assert control_list.next_control_point(ctx, cam).name == "CP02"
    assert bpy.ops.resect.step_control_point(direction=-1) == {"FINISHED"}
    assert control_list.next_control_point(ctx, cam).name == "CP05"
    # A paired point chosen in the list is not taken again: the next unpaired one is.
    pm.next_control = empties["CP00"]
    assert control_list.next_control_point(ctx, cam).name == "CP02"
    assert control_list.photos_using(scene, empties["CP00"]) == [cam.name]
    assert control_list.photos_using(scene, empties["CP02"]) == []


def test_the_control_point_list_shows_only_control_points_and_filters_by_name(api, tmp_image):
    _, cam, _ = _match_without(api, tmp_image, 6, ["CP01"])
    other = bpy.data.objects.new("Not a control point", None)
    bpy.context.scene.collection.objects.link(other)
    ul = _module("control_list").PR_UL_control_points
    objects = bpy.data.objects

    def shown(filter_name):
        fake = SimpleNamespace(filter_name=filter_name, bitflag_filter_item=1 << 30)  # UILST_FLT_ITEM
        flags, order = ul.filter_items(fake, bpy.context, bpy.data, "objects")
        # order[i] is the row of item i: the shown names, top row first.
        rows = sorted((order[i], o.name) for i, (o, f) in enumerate(zip(objects, flags)) if f)
        return [name for _, name in rows]

    # The unpaired one on top, then the paired ones by name; the other Empty is not listed.
    assert shown("") == ["CP01", "CP00", "CP02", "CP03", "CP04", "CP05"]
    assert shown("*3*") == ["CP03"]


def test_a_mis_paired_click_is_held_out_and_does_not_move_the_camera(api, tmp_image):
    truth, cam, empties = _match_without(api, tmp_image, 12, ["CP07", "CP09"], seed=3)
    pm, scene = cam.photo_match, bpy.context.scene
    assert bpy.ops.resect.solve() == {"FINISHED"}
    before = cam.matrix_world.copy()
    assert helpers.matrix_close(before, truth.matrix_world, 1e-4)
    # The click meant for CP07 lands on CP09's place: a wrong pair.
    u, v = helpers.pixel_of(scene, truth, empties["CP09"].matrix_world.translation)
    pm.next_control = empties["CP07"]
    assert _pick(cam, (u, v)) == {"FINISHED"}
    pair = pm.points[-1]
    assert pair.control_point.name == "CP07" and pair.held_out
    assert helpers.matrix_close(cam.matrix_world, before, 1e-4)  # the camera stayed
    assert pm.has_result and pm.error == ""
    # Moved to the right place (the drag's release solve), it is used again.
    live = _module("live")
    pair.image = helpers.pixel_of(scene, truth, empties["CP07"].matrix_world.translation)
    level, message = live.release(bpy.context, cam, pair.name)
    assert not pair.held_out and level == "INFO" and message.startswith("Solved: RMS")
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-4)


def test_a_held_out_pair_is_kept_only_when_the_user_says_so(api, tmp_image):
    truth, cam, empties = _match_without(api, tmp_image, 10, [], seed=4)
    pm = cam.photo_match
    pm.points[3].held_out = True
    pm.active_point = 3
    result = api.solve(cam)
    assert next(r for r in result["residuals"] if r["name"] == pm.points[3].name).get("enabled") is False
    assert bpy.ops.resect.keep_pair() == {"FINISHED"}
    assert not pm.points[3].held_out
    assert not bpy.ops.resect.keep_pair.poll()


def test_an_unknown_lens_is_solved_once_six_pairs_allow_and_the_panel_says_so(api, tmp_image):
    focal_policy = _module("focal_policy")
    truth = helpers.true_camera(lens=28.0)
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=10, seed=5)
    pm = cam.photo_match
    cam.data.lens = 50.0  # what New Photo Match leaves without EXIF
    pm.focal_unknown = True
    for i in range(5, 10):
        pm.points[i].enabled = False
    assert not focal_policy.solve_focal(cam)
    assert "It is solved once 6 pairs" in focal_policy.hint(cam)
    assert focal_policy.model_text(cam) == "Focal unknown: solved from 6 pairs"
    for i in range(5, 10):
        pm.points[i].enabled = True
    assert focal_policy.solve_focal(cam) and focal_policy.hint(cam) == ""
    result = api.solve(cam)
    assert "focal_length" in result["solved"]
    assert cam.data.lens == pytest.approx(28.0, rel=1e-4)
    assert focal_policy.model_text(cam) == "Focal 28.0 mm: solved (no EXIF)"
    assert focal_policy.solve_note(cam, result) == "; focal length solved (no EXIF): 28.0 mm"
    # Once the user says the lens is known, it is held.
    pm.focal_unknown = False
    assert not focal_policy.solve_focal(cam)
    assert focal_policy.model_text(cam) == "Focal 28.0 mm: fixed (as set)"


def test_new_photo_match_without_exif_marks_the_lens_unknown_and_opens_an_image_editor(api, tmp_image):
    path = tmp_image(640, 480)
    screen = bpy.context.window.screen
    for area in screen.areas:
        if area.type == "IMAGE_EDITOR":
            area.type = "VIEW_3D"
    assert bpy.ops.resect.new_photo_match(filepath=path) == {"FINISHED"}
    cam = bpy.context.scene.camera
    assert cam.photo_match.focal_unknown and cam.photo_match.focal_source == ""
    editors = [a for a in bpy.context.window.screen.areas if a.type == "IMAGE_EDITOR"]
    assert len(editors) == 1 and editors[0].spaces.active.image == cam.photo_match.image
    assert any(a.type == "VIEW_3D" for a in bpy.context.window.screen.areas)  # the 3D View stays
    tool = bpy.context.workspace.tools.from_space_image_mode("VIEW", create=False)
    assert tool is not None and tool.idname == "photo_resection.pick_points"


def test_live_solve_is_throttled_while_dragging_and_never_switched_off(api, tmp_image, monkeypatch):
    live = _module("live")
    truth, cam, _ = _match_without(api, tmp_image, 10, [], seed=6)
    pm = cam.photo_match
    pm.live_solve = True
    monkeypatch.setattr(live, "LIVE_BUDGET", 0.0)  # every solve counts as too slow
    drag = live.DragSolver()
    drag.step(bpy.context, cam)
    assert pm.has_result and pm.last_solve_ms > 0.0
    first = cam.matrix_world.copy()
    pm.points[0].image = (pm.points[0].image[0] + 3.0, pm.points[0].image[1])
    drag.step(bpy.context, cam)  # straight after a slow solve: skipped, the camera waits
    assert drag.skipped == 1 and helpers.matrix_close(cam.matrix_world, first, 0.0)
    drag.next_at = 0.0  # its turn has come
    drag.step(bpy.context, cam)
    assert not helpers.matrix_close(cam.matrix_world, first, 1e-9)
    assert pm.live_solve  # never switched off


def test_a_drag_solves_only_the_pose_and_the_release_frees_the_unknown_lens(api, tmp_image):
    live = _module("live")
    truth = helpers.true_camera(lens=28.0)
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=10, seed=10)
    pm = cam.photo_match
    pm.focal_unknown = True
    assert "focal_length" in api.solve(cam)["solved"]
    lens = cam.data.lens
    assert lens == pytest.approx(28.0, rel=1e-4)
    pm.points[2].image = (pm.points[2].image[0] + 4.0, pm.points[2].image[1])
    drag = live.DragSolver()
    drag.step(bpy.context, cam)
    result = _module("photo_problem").last_result(cam)
    assert result["solved"] == [] and cam.data.lens == lens  # the pose only, the lens held
    assert pm.points[0].has_residual
    level, _ = live.release(bpy.context, cam, pm.points[2].name)
    assert "focal_length" in _module("photo_problem").last_result(cam)["solved"]
    assert level in ("INFO", "WARNING")


def test_a_drag_step_refines_from_the_last_pose_to_the_camera_of_the_full_search(api, tmp_image):
    """The warm start skips the seed search, not the answer: the camera is the full search's."""
    live = _module("live")
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=12, seed=11, noise=0.5)
    api.solve(cam)
    pm = cam.photo_match
    drag = live.DragSolver()
    for _ in range(3):
        pm.points[0].image = (pm.points[0].image[0] + 2.0, pm.points[0].image[1] - 1.0)
        drag.next_at = 0.0  # a loaded machine may have made the last solve slow: its turn is now
        drag.step(bpy.context, cam)
        warm = _module("photo_problem").last_result(cam)
        full = live.solve(bpy.context, cam, detect_outliers=False, pose_only=True, update=False)
        assert warm["seed"]["method"] == "initial"
        assert max(abs(a - b) for a, b in zip(warm["position"], full["position"])) < 1e-6
        assert warm["rms"] == pytest.approx(full["rms"], rel=1e-9)


def test_a_drag_step_from_a_wrong_pose_falls_back_to_the_full_search(api, tmp_image):
    live = _module("live")
    truth = helpers.true_camera()
    cam, points = helpers.make_match(api, tmp_image(800, 600), truth, n=12, seed=12, noise=0.5)
    api.solve(cam)
    full = live.solve(bpy.context, cam, detect_outliers=False, pose_only=True, update=False)
    drag = live.DragSolver()
    # A start on the far side of the control, looking away from it: every point behind the camera.
    centre = [sum(p.matrix_world.translation[i] for p in points) / len(points) for i in range(3)]
    behind = [2.0 * c - s for c, s in zip(centre, full["position"])]
    drag.last = dict(full, position=behind)
    drag.step(bpy.context, cam)
    got = _module("photo_problem").last_result(cam)
    assert got["seed"]["method"] != "initial"
    assert max(abs(a - b) for a, b in zip(got["position"], full["position"])) < 1e-6
    assert not any("initial approximation" in w for w in got["warnings"])


def test_an_error_is_shown_only_while_the_input_is_unchanged(api, tmp_image):
    ui, live = _module("ui"), _module("live")
    _, cam, _ = _match_without(api, tmp_image, 6, [], seed=7)
    pm = cam.photo_match
    for p in list(pm.points)[3:]:
        p.enabled = False
    with pytest.raises(RuntimeError):
        bpy.ops.resect.solve()
    assert "4 enabled points are needed" in pm.error
    # The core's advice to give an initial approximation names the panel's button that gives one.
    assert pm.error.endswith(
        "pair 1 more point, or place the camera near the photo's pose and click From Current Pose"
    )
    assert "initial approximation" not in pm.error
    assert ui.current_error(bpy.context, cam).startswith("4 enabled points are needed")
    pm.points[3].enabled = True  # as after undoing the change that broke it
    assert pm.error and ui.current_error(bpy.context, cam) == ""
    assert live.fingerprint(bpy.context, cam) != pm.error_input


@pytest.mark.parametrize(
    ("path", "fmt", "expected"),
    [
        ("/tmp/cam.json", "opencv-yaml", "/tmp/cam.yaml"),
        ("/tmp/cam.yaml", "json", "/tmp/cam.json"),
        ("/tmp/cam.json", "colmap", "/tmp/cam"),
        ("/tmp/cam", "opencv-json", "/tmp/cam.json"),
        ("/tmp/my.scan.json", "opencv-yaml", "/tmp/my.scan.yaml"),
        ("/tmp/dir/", "json", "/tmp/dir/"),
    ],
)
def test_the_export_file_name_follows_the_format(api, path, fmt, expected):
    assert _module("operators").export_path(path, fmt) == expected


def test_a_hovered_image_point_highlights_its_empty_in_the_3d_view(api, tmp_image):
    overlay, control_list = _module("overlay"), _module("control_list")
    _, cam, _ = _match_without(api, tmp_image, 5, [], seed=8)
    hover = control_list.hover(bpy.context)
    assert overlay.hovered_empty(bpy.context) is None
    hover.camera, hover.pair = cam.name, cam.photo_match.points[2].name
    assert overlay.hovered_empty(bpy.context) == cam.photo_match.points[2].control_point
    hover.pair = ""
    assert overlay.hovered_empty(bpy.context) is None


def test_solve_names_a_wrong_fixed_focal_length_instead_of_a_pair(api, tmp_image):
    truth = helpers.true_camera(lens=35.0)
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=12, seed=9, noise=0.4)
    cam.data.lens = 50.0  # held fixed at a wrong value (as if typed in, or a wrong EXIF)
    bpy.context.view_layer.objects.active = cam
    assert bpy.ops.resect.solve() == {"FINISHED"}
    result = _module("photo_problem").last_result(cam)
    assert "focal_length" not in result["solved"]
    assert result["warnings"][0].startswith("the residuals follow a wrong focal length, not one wrong pair")
    ui = _module("ui")
    assert "RMS" in result["warnings"][0] and ui.px_words(result["warnings"][0]) == result["warnings"][0]


def test_the_solve_button_says_when_it_freed_an_unknown_focal_length(api, tmp_image, capfd):
    truth = helpers.true_camera(lens=28.0)
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=10, seed=5)
    cam.data.lens = 50.0  # what New Photo Match leaves without EXIF
    cam.photo_match.focal_unknown = True
    bpy.context.view_layer.objects.active = cam
    capfd.readouterr()
    assert bpy.ops.resect.solve() == {"FINISHED"}
    assert cam.data.lens == pytest.approx(28.0, rel=1e-4)
    assert "focal length solved (no EXIF): 28.0 mm" in capfd.readouterr().out
