# SPDX-License-Identifier: GPL-3.0-or-later
"""Lines on the photo: the Draw Lines tool, its state in the .blend, the overlay, the panel, and the
camera solved from lines, an origin and a reference distance (issue 11)."""

import importlib
from types import SimpleNamespace

import bpy
import numpy as np
import pytest

from tests.blender import helpers
from tests.blender.env import MODULE, enable
from tests.blender.test_editor import _Recorder


def _module(name):
    return importlib.import_module(f"{MODULE}.addon.{name}")


class _View2D:
    """Region = photo pixels with v flipped (region y up): what the Image Editor does at zoom 1 with
    the photo at the region's corner. Headless, Blender's own view2d answers NaN (never drawn)."""

    def __init__(self, size):
        self.size = size

    def region_to_view(self, x, y):
        return x / self.size[0], y / self.size[1]

    def view_to_region(self, s, t, clip=True):
        return s * self.size[0], t * self.size[1]


class _Context:
    """bpy.context with the region's view2d and the window manager's modal handler stood in for."""

    def __init__(self, size):
        self.region = SimpleNamespace(view2d=_View2D(size), width=size[0], height=size[1], type="WINDOW")
        self.modal = []
        self.status = []
        wm = bpy.context.window_manager
        self.window_manager = SimpleNamespace(modal_handler_add=self.modal.append, windows=wm.windows)
        self.workspace = SimpleNamespace(status_text_set=self.status.append)

    def __getattr__(self, name):
        return getattr(bpy.context, name)


def _event(kind, x=0.0, y=0.0, value="PRESS", shift=False):
    return SimpleNamespace(type=kind, value=value, mouse_region_x=x, mouse_region_y=y, shift=shift)


def _match(api, tmp_image, size=(800, 600)):
    cam = api.new_photo_match(tmp_image(*size))
    bpy.context.view_layer.objects.active = cam
    return cam


def _lines(cam):
    return [
        (ln.name, ln.direction, tuple(ln.endpoint_a), tuple(ln.endpoint_b)) for ln in cam.photo_match.lines
    ]


def _op(cam, undo, op, **kwargs):
    """An operator of the tool in an Image Editor, then the undo step Blender pushes after it.

    (An operator called with undo=True inside a temp_override of an Image Editor crashes bpy 5.0
    headless; the step is pushed outside it, as Blender's window manager pushes it after a click.)"""
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        result = op("EXEC_DEFAULT", **kwargs)
    bpy.ops.ed.undo_push(message=undo)
    return result


TWO_LINES = [("L1", "x", (100.0, 500.0), (400.0, 450.0)), ("L2", "z", (120.0, 100.0), (110.0, 400.0))]


def test_lines_drawn_with_the_operator_are_undone_saved_and_reopened(api, tmp_image, tmp_path):
    cam = _match(api, tmp_image)
    cam.photo_match.live_solve = False
    name = cam.name
    bpy.ops.ed.undo_push(message="start")
    draw, axis = bpy.ops.resect.draw_line, bpy.ops.resect.line_axis
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        assert draw.poll()
    assert _op(cam, "L1", draw, pixel_a=(100, 500), pixel_b=(400, 450)) == {"FINISHED"}
    assert _op(cam, "axis", axis, axis="z") == {"FINISHED"}
    assert _op(cam, "L2", draw, pixel_a=(120, 100), pixel_b=(110, 400)) == {"FINISHED"}
    with (
        pytest.raises(RuntimeError, match="two distinct endpoints"),
        bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)),
    ):
        draw("EXEC_DEFAULT", pixel_a=(5, 5), pixel_b=(5, 5))
    _op(cam, "origin", draw, mode="ORIGIN", pixel_a=(400, 300))
    _op(cam, "reference", draw, mode="REFERENCE", pixel_a=(400, 300), pixel_b=(600, 280))
    cam = bpy.data.objects[name]
    assert _lines(cam) == TWO_LINES
    ref = cam.photo_match.reference
    assert ref.use_origin and tuple(ref.origin) == (400.0, 300.0)
    assert ref.use_distance and (tuple(ref.point_a), tuple(ref.point_b)) == ((400.0, 300.0), (600.0, 280.0))

    bpy.ops.ed.undo()  # the reference distance
    bpy.ops.ed.undo()  # the origin
    cam = bpy.data.objects[name]
    assert not cam.photo_match.reference.use_origin and not cam.photo_match.reference.use_distance
    bpy.ops.ed.undo()  # the second line
    cam = bpy.data.objects[name]
    assert [n for n, *_ in _lines(cam)] == ["L1"]
    bpy.ops.ed.redo()
    cam = bpy.data.objects[name]
    assert _lines(cam) == TWO_LINES

    cam.photo_match.lines[0].sigma = 0.5
    cam.photo_match.priors.use_roll = True
    path = str(tmp_path / "lines.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    enable()
    bpy.ops.wm.open_mainfile(filepath=path)
    cam = bpy.data.objects[name]
    assert _lines(cam) == TWO_LINES
    assert cam.photo_match.lines[0].sigma == pytest.approx(0.5)
    assert cam.photo_match.priors.use_roll


def test_the_modal_drag_draws_moves_rekeys_and_cancels(api, tmp_image):
    line_tool = _module("line_tool")
    cam = _match(api, tmp_image)
    cam.photo_match.live_solve = False
    h = 600
    ctx = _Context((800, 600))
    reports = []
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        # Press, drag, release: a line from the press to the release (region y up, pixels v down).
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 100, 100), "LINE", lambda *a: reports.append(a))
        assert drag.handle(ctx, _event("MOUSEMOVE", 250, 110)) == {"RUNNING_MODAL"}
        assert drag.handle(ctx, _event("TWO", value="PRESS")) == {"RUNNING_MODAL"}  # the axis while drawing
        assert drag.handle(ctx, _event("MOUSEMOVE", 300, 120)) == {"RUNNING_MODAL"}
        assert drag.handle(ctx, _event("LEFTMOUSE", 300, 120, value="RELEASE")) == {"FINISHED"}
        assert _lines(cam) == [("L1", "y", (100.0, h - 100.0), (300.0, h - 120.0))]
        assert any("Line 'L1' along Y" in s for s in ctx.status if s)
        # Shift+Z while drawing the next one; the New Lines axis follows the last key.
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 500, 100), "LINE", print)
        drag.handle(ctx, _event("Z", value="PRESS", shift=True))
        drag.handle(ctx, _event("MOUSEMOVE", 510, 400))
        assert drag.handle(ctx, _event("LEFTMOUSE", 510, 400, value="RELEASE")) == {"FINISHED"}
        assert _lines(cam)[1] == ("L2", "z", (500.0, h - 100.0), (510.0, h - 400.0))
        assert cam.photo_match.new_line_direction == "z"
        # A press within the grab radius of an endpoint drags that endpoint (by the offset moved).
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 303, 118), "LINE", print)
        drag.handle(ctx, _event("MOUSEMOVE", 353, 218))
        drag.handle(ctx, _event("LEFTMOUSE", 353, 218, value="RELEASE"))
        assert _lines(cam)[0][3] == (350.0, h - 220.0) and len(cam.photo_match.lines) == 2
        # Esc puts the endpoint and the axis back.
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 350, 220), "LINE", print)
        drag.handle(ctx, _event("MOUSEMOVE", 600, 50))
        drag.handle(ctx, _event("THREE"))
        assert drag.handle(ctx, _event("ESC")) == {"CANCELLED"}
        assert _lines(cam)[0] == ("L1", "y", (100.0, h - 100.0), (350.0, h - 220.0))
        # A click without a drag draws nothing.
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 700, 500), "LINE", print)
        assert drag.handle(ctx, _event("LEFTMOUSE", 700, 500, value="RELEASE")) == {"CANCELLED"}
        assert len(cam.photo_match.lines) == 2
        # Mode Origin: a click puts the origin; Mode Reference: a drag draws the reference distance.
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 400, 300), "ORIGIN", print)
        assert drag.handle(ctx, _event("LEFTMOUSE", 400, 300, value="RELEASE")) == {"FINISHED"}
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", 400, 250), "REFERENCE", print)
        drag.handle(ctx, _event("MOUSEMOVE", 600, 240))
        drag.handle(ctx, _event("LEFTMOUSE", 600, 240, value="RELEASE"))
        ref = cam.photo_match.reference
        assert ref.use_origin and tuple(ref.origin) == (400.0, h - 300.0)
        assert ref.use_distance and (tuple(ref.point_a), tuple(ref.point_b)) == (
            (400.0, h - 250.0),
            (600.0, h - 240.0),
        )
        # Ctrl-click / X over a segment (not only its ends) deletes it; over the origin removes it.
        delete = _module("line_tool").RESECT_OT_delete_line.invoke
        log = []
        stand_in = SimpleNamespace(report=lambda level, text: log.append(text))
        assert delete(stand_in, ctx, _event("X", 505, 250)) == {"FINISHED"}  # the middle of L2
        assert [n for n, *_ in _lines(cam)] == ["L1"] and log[-1] == "Deleted line 'L2'"
        assert delete(stand_in, ctx, _event("X", 401, 301)) == {"FINISHED"}
        assert not ref.use_origin
        assert delete(stand_in, ctx, _event("X", 780, 20)) == {"CANCELLED"}
        assert log[-1] == "No line under the mouse"
    assert not reports  # live solve off: nothing reported


def test_the_picking_tools_modal_drag_adds_moves_and_cancels(api, tmp_image):
    """The picking tool's press-drag-release (picking.PointDrag), driven as the Draw Lines tool's above."""
    picking = _module("picking")
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=6)
    cam.photo_match.points.remove(2)  # its control point is the next click's
    next_cp = empties[2].name
    bpy.context.view_layer.objects.active = cam
    cam.photo_match.live_solve = False
    h = 600
    far = max(
        ((x, y) for x in range(40, 800, 40) for y in range(40, 600, 40)),
        key=lambda q: min(
            (q[0] - p.image[0]) ** 2 + (h - q[1] - p.image[1]) ** 2 for p in cam.photo_match.points
        ),
    )
    ctx = _Context((800, 600))
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        # A press away from every pair adds one for the next control point; it follows the drag.
        drag = picking.PointDrag(ctx, _event("LEFTMOUSE", *far), print)
        assert len(cam.photo_match.points) == 6 and cam.photo_match.active_point == 5
        assert (
            ctx.status[-1]
            == f"Pairing '{next_cp}': drag to place the point, release to confirm, Esc to cancel"
        )
        assert drag.handle(ctx, _event("MOUSEMOVE", far[0] + 10, far[1] + 5)) == {"RUNNING_MODAL"}
        assert drag.handle(ctx, _event("TWO")) == {"RUNNING_MODAL"}  # no other key is taken
        assert drag.handle(ctx, _event("LEFTMOUSE", far[0] + 10, far[1] + 5, value="RELEASE")) == {"FINISHED"}
        new = cam.photo_match.points[5]
        assert new.control_point.name == next_cp and tuple(new.image) == (far[0] + 10.0, h - far[1] - 5.0)
        assert ctx.status[-1] is None
        # A press within the grab radius drags that pair by the offset moved; Esc puts it back.
        matrix = cam.matrix_world.copy()
        drag = picking.PointDrag(ctx, _event("LEFTMOUSE", far[0] + 13, far[1] + 7), print)
        assert len(cam.photo_match.points) == 6
        drag.handle(ctx, _event("MOUSEMOVE", far[0] + 63, far[1] + 27))
        assert tuple(new.image) == (far[0] + 60.0, h - far[1] - 25.0)
        assert drag.handle(ctx, _event("ESC")) == {"CANCELLED"}
        assert tuple(new.image) == (far[0] + 10.0, h - far[1] - 5.0)
        assert cam.matrix_world == matrix and ctx.status[-1] is None
        # With every control point paired, a press away from the pairs is refused before any change.
        with pytest.raises(
            importlib.import_module(f"{MODULE}.core").ResectionError, match="Every control point is paired"
        ):
            picking.PointDrag(ctx, _event("LEFTMOUSE", 5, 5), print)
        assert len(cam.photo_match.points) == 6


def _drag_state(cam):
    """What a user sees of a photo match after a drag: its pairs, result, error, camera and lens."""
    pm, data = cam.photo_match, cam.data
    pairs = [(p.name, tuple(p.image), p.has_residual, tuple(p.residual), p.flag) for p in pm.points]
    lens = (data.lens, data.shift_x, data.shift_y, data.sensor_width, data.sensor_height)
    return pairs, pm.result_json, pm.has_result, pm.error, pm.next_control, pm.active_point, lens


def test_esc_cancels_the_press_and_what_the_quick_solves_wrote(api, tmp_image):
    """Esc after a live drag: the camera, its lens, the stored result and every residual as before the
    press, and a pair the press added removed (Blender keeps no undo step of a cancelled operator)."""
    picking = _module("picking")
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=8, noise=0.5)
    pm = cam.photo_match
    pm.points.remove(7)
    bpy.context.view_layer.objects.active = cam
    api.solve(cam)
    pm.live_solve = True
    h = 600
    before, matrix = _drag_state(cam), cam.matrix_world.copy()
    ctx = _Context((800, 600))
    with bpy.context.temp_override(**helpers.image_editor(pm.image)):
        # An existing pair dragged 60 px: each step re-solves; the camera and residuals follow.
        u, v = pm.points[0].image
        drag = picking.PointDrag(ctx, _event("LEFTMOUSE", u, h - v), print)
        drag.handle(ctx, _event("MOUSEMOVE", u + 60.0, h - v + 20.0))
        moved = _drag_state(cam)
        assert moved[1] != before[1] and moved[0] != before[0] and cam.matrix_world != matrix
        assert drag.handle(ctx, _event("ESC")) == {"CANCELLED"}
        assert _drag_state(cam) == before and cam.matrix_world == matrix
        # A press away from the pairs adds one for the next control point; Esc removes it again.
        far = max(
            ((x, y) for x in range(40, 800, 40) for y in range(40, 600, 40)),
            key=lambda q: min((q[0] - p.image[0]) ** 2 + (h - q[1] - p.image[1]) ** 2 for p in pm.points),
        )
        drag = picking.PointDrag(ctx, _event("LEFTMOUSE", *far), print)
        assert len(pm.points) == 8 and pm.points[7].control_point == empties[7]
        drag.handle(ctx, _event("MOUSEMOVE", far[0] + 5.0, far[1] + 5.0))
        assert drag.handle(ctx, _event("RIGHTMOUSE")) == {"CANCELLED"}
        assert len(pm.points) == 7 and _drag_state(cam) == before and cam.matrix_world == matrix


def test_tool_keymap_binds_drawing_deleting_and_axis_keys(api):
    km = [
        k
        for config in bpy.context.window_manager.keyconfigs
        for k in config.keymaps
        if "Draw Lines" in k.name
    ]
    assert km
    items = [(i.idname, i.type, i.shift, i.ctrl) for k in km for i in k.keymap_items]
    assert ("resect.draw_line", "LEFTMOUSE", False, False) in items
    assert ("resect.delete_line", "LEFTMOUSE", False, True) in items
    assert ("resect.delete_line", "X", False, False) in items
    for key, shift in (
        ("ONE", False),
        ("TWO", False),
        ("THREE", False),
        ("X", True),
        ("Y", True),
        ("Z", True),
    ):
        assert ("resect.line_axis", key, shift, False) in items
    # No wheel, middle button or trackpad binding: zoom and pan stay Blender's.
    assert not {t for _, t, _, _ in items} & {"WHEELUPMOUSE", "WHEELDOWNMOUSE", "MIDDLEMOUSE", "TRACKPADPAN"}


def test_overlay_colours_lines_by_axis_and_marks_origin_and_reference(api, tmp_image):
    line_overlay = _module("line_overlay")
    cam = _match(api, tmp_image)
    pm = cam.photo_match
    line_tool = _module("line_tool")
    for direction in ("x", "-y", "z", "POINTS"):
        line_tool.add_line(cam, (10, 10), (100, 20), direction=direction)
    pm.lines[3].enabled = True
    pm.reference.use_origin, pm.reference.origin = True, (50, 60)
    geo = line_overlay.geometry(pm, lambda u, v: (u, v))
    assert (10, 10) in geo["lines"][line_overlay.AXIS_X] and (100, 20) in geo["lines"][line_overlay.AXIS_X]
    assert line_overlay.AXIS_Y in geo["lines"] and line_overlay.AXIS_Z in geo["lines"]
    assert line_overlay.OTHER in geo["lines"]  # the direction between two control points: grey
    assert line_overlay.AXIS_X[:3] == pytest.approx((1.0, 0.2, 0.322))  # red, as Blender's X
    assert any(text == "Origin" for *_, text, _ in geo["labels"])
    pm.lines[0].enabled = False
    assert line_overlay.DIMMED in line_overlay.geometry(pm, lambda u, v: (u, v))["lines"]


def test_lines_are_drawn_in_their_axis_colours_offscreen(api, tmp_image):
    line_overlay = _module("line_overlay")
    w, h = 400, 300
    cam = _match(api, tmp_image, size=(w, h))
    line_tool = _module("line_tool")
    segments = {"x": ((40, 50), (360, 50)), "y": ((40, 150), (360, 150)), "z": ((200, 200), (200, 290))}
    for axis, (a, b) in segments.items():
        line_tool.add_line(cam, a, b, direction=axis)
    scene = bpy.context.scene
    # gpu works in background mode once one render has run (see test_editor's overlay test).
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x = scene.render.resolution_y = 4
    bpy.ops.render.render()
    scene.render.resolution_x, scene.render.resolution_y = w, h
    layer = _module("report_image").overlay_pixels(cam, scene)
    rgb = layer[..., :3] * layer[..., 3:4]
    for axis, ((u0, v0), (u1, v1)) in segments.items():
        # A quarter along the segment, clear of its label at the middle; rows are bottom-up.
        u, v = u0 + (u1 - u0) / 4, v0 + (v1 - v0) / 4
        patch = rgb[int(h - v) - 1 : int(h - v) + 2, int(u) - 1 : int(u) + 2].reshape(-1, 3)
        want = np.array(line_overlay.COLOURS[axis][:3])
        assert np.min(np.linalg.norm(patch - want, axis=1)) < 0.15, (axis, patch)
    assert rgb[:5, :5].max() == 0  # nothing drawn away from the lines


def _draw_panel(panel):
    log = []
    panel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    return log


def test_panels_show_lines_reference_and_priors(api, tmp_image):
    ui = _module("ui")
    assert ("operator", "resect.import_fspy") in _draw_panel(ui.PhotoMatchPanel)  # before any photo match
    cam = _match(api, tmp_image)
    _module("line_tool").add_line(cam, (10, 10), (100, 20))
    log = _draw_panel(ui.PhotoMatchPanel)
    assert ("list", "PR_UL_lines") in log
    assert ("prop", "use_origin") in log and ("prop", "use_distance") in log
    cam.photo_match.reference.use_distance = True
    assert ("prop", "length") in _draw_panel(ui.PhotoMatchPanel)
    log = _draw_panel(ui.PriorsPanel)
    assert {("prop", p) for p in ("use_focal", "use_centre", "use_roll", "use_height")} <= set(log)
    cam.photo_match.priors.use_height = True
    assert ("prop", "height_plane") in _draw_panel(ui.PriorsPanel)


def test_lengths_are_in_the_scenes_length_unit(api, tmp_image):
    pm = _match(api, tmp_image).photo_match
    for group, name in ((pm.reference, "length"), (pm.priors, "height"), (pm.priors, "height_plane")):
        assert group.bl_rna.properties[name].unit == "LENGTH", name


# --- Solved from lines (the core's least squares) ---------------------------------------------

CUBE = 1.0  # half size of the box whose edges are drawn


def _box_edges():
    """The 12 edges of a box on the ground (z 0 .. 2 CUBE), as (axis, a, b), away from the corners."""
    c, lo, hi = CUBE, 0.1, 0.9
    edges = []
    for y in (-c, c):
        for z in (0.0, 2 * c):
            edges.append(("x", (-c + lo, y, z), (-c + 2 * c * hi, y, z)))
    for x in (-c, c):
        for z in (0.0, 2 * c):
            edges.append(("y", (x, -c + lo, z), (x, -c + 2 * c * hi, z)))
    for x in (-c, c):
        for y in (-c, c):
            edges.append(("z", (x, y, 2 * c * lo), (x, y, 2 * c * hi)))
    return edges


def _lines_scene(api, tmp_image, noise=0.0, seed=3):
    """A photo match of helpers.true_camera() with the box's edges as lines, the origin and a 2-unit
    reference distance along X, all projected by Blender itself; the lens is left unknown (50 mm)."""
    truth = helpers.true_camera(lens=35.0)
    cam = _match(api, tmp_image)
    scene = bpy.context.scene
    rng = np.random.default_rng(seed)
    line_tool = _module("line_tool")

    def px(p):
        u, v = helpers.pixel_of(scene, truth, p)
        return (u + rng.normal(0.0, noise), v + rng.normal(0.0, noise)) if noise else (u, v)

    # Lines alone cannot tell a camera from its mirror turned 180 deg about Z: the core takes the
    # first axis's sign as pointing into the scene, as fSpy does. Here -X runs away from the camera.
    for axis, a, b in _box_edges():
        line_tool.add_line(cam, px(a), px(b), direction="-x" if axis == "x" else axis)
    ref = cam.photo_match.reference
    ref.use_origin, ref.origin = True, helpers.pixel_of(scene, truth, (0.0, 0.0, 0.0))
    ref.use_distance, ref.axis, ref.length = True, "x", 2.0
    ref.point_a, ref.point_b = ref.origin, helpers.pixel_of(scene, truth, (2.0, 0.0, 0.0))
    cam.data.sensor_width, cam.data.sensor_height = truth.data.sensor_width, truth.data.sensor_height
    cam.photo_match.solve_focal = True
    return cam, truth


def test_lines_origin_and_reference_alone_give_the_true_camera(api, tmp_image):
    cam, truth = _lines_scene(api, tmp_image)
    assert len(cam.photo_match.points) == 0
    result = api.solve(cam)
    assert result["converged"]
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-4)
    assert cam.data.lens == pytest.approx(35.0, rel=1e-5)
    # Noise-free but for Blender's float32 projection (about 1e-5 px at 800 px).
    assert max(abs(r) for line in result["lines"] for r in line["residuals"]) < 1e-4
    # The panel's result box: the constraints in words, each line's residual.
    labels = [text for kind, text in _draw_panel(_module("ui").PhotoMatchPanel) if kind == "label"]
    assert any(t.startswith("line L1: ") for t in labels)
    shown = " ".join(labels)  # long lines are wrapped to the sidebar's width
    assert result["constraints"] and all(words in shown for words in result["constraints"])
    assert any(t.startswith("focal length ") for t in labels)


def test_noisy_lines_flag_the_worst_and_give_standard_errors(api, tmp_image):
    cam, truth = _lines_scene(api, tmp_image, noise=0.5)
    result = api.solve(cam)
    # What the panel shows: a converged solve, without "the refinement stopped" warning.
    assert result["converged"], result["warnings"]
    std = result["std_errors"]
    assert std is not None and std["focal_length"] > 0
    err = [abs(a - b) for a, b in zip(cam.matrix_world.translation, truth.matrix_world.translation)]
    assert all(e < 4 * s + 1e-9 for e, s in zip(err, std["position"])), (err, std["position"])
    worst = max(result["lines"], key=lambda r: r["rms"])["name"]
    assert _module("line_overlay").worst_line(cam.photo_match) == worst
    labels = [text for kind, text in _draw_panel(_module("ui").PhotoMatchPanel) if kind == "label"]
    assert any(t.startswith(f"line {worst}: ") and t.endswith("(worst)") for t in labels)


def test_a_line_on_the_wrong_axis_is_the_one_marked_worst(api, tmp_image):
    line_overlay = _module("line_overlay")
    cam, _ = _lines_scene(api, tmp_image, noise=0.3)
    wrong = cam.photo_match.lines[5]
    assert wrong.direction == "y"
    wrong.direction = "z"  # a Y edge assigned to Z
    result = api.solve(cam)
    by_rms = sorted(result["lines"], key=lambda r: r["rms"])
    assert by_rms[-1]["name"] == wrong.name and by_rms[-1]["rms"] > 5 * by_rms[-2]["rms"]
    assert line_overlay.worst_line(cam.photo_match) == wrong.name
    geo = line_overlay.geometry(cam.photo_match, lambda u, v: (u, v))
    assert [text for *_, text, colour in geo["labels"] if colour == line_overlay.WORST] == [
        f"{wrong.name} {wrong.rms:.1f} px"
    ]


def test_dragging_an_endpoint_solves_live_and_undo_restores(api, tmp_image):
    line_tool = _module("line_tool")
    cam, truth = _lines_scene(api, tmp_image)
    name, truth_name = cam.name, truth.name
    api.solve(cam)
    solved = cam.matrix_world.copy()
    bpy.ops.ed.undo_push(message="solved")
    h = 600
    ctx = _Context((800, 600))
    reports = []
    u, v = cam.photo_match.lines[0].endpoint_b
    with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
        drag = line_tool.LineDrag(ctx, _event("LEFTMOUSE", u, h - v), "LINE", lambda *a: reports.append(a))
        drag.handle(ctx, _event("MOUSEMOVE", u + 4.0, h - v - 3.0))
        # The camera follows the drag (the live solve), before the release.
        moved = cam.matrix_world.copy()
        assert not helpers.matrix_close(moved, solved, 1e-6)
        assert drag.handle(ctx, _event("LEFTMOUSE", u + 4.0, h - v - 3.0, value="RELEASE")) == {"FINISHED"}
    assert reports and reports[-1][0] == {"INFO"} and reports[-1][1].startswith("Solved: ")
    assert cam.photo_match.lines[0].has_residual and cam.photo_match.lines[0].rms > 0.1
    bpy.ops.ed.undo_push(message="dragged")
    bpy.ops.ed.undo()
    cam = bpy.data.objects[name]
    assert tuple(cam.photo_match.lines[0].endpoint_b) == pytest.approx((u, v))
    assert helpers.matrix_close(cam.matrix_world, bpy.data.objects[truth_name].matrix_world, 1e-4)


def test_a_line_without_scale_says_what_is_missing_and_leaves_the_camera(api, tmp_image):
    cam, _ = _lines_scene(api, tmp_image)
    cam.photo_match.reference.use_distance = False
    bpy.context.view_layer.update()
    before = cam.matrix_world.copy()
    with pytest.raises(api.ResectionError, match="scale"):
        api.solve(cam)
    assert helpers.matrix_close(cam.matrix_world, before, 0.0)


def test_the_sample_house_solves_from_its_lines_and_two_control_points(api):
    from tests.blender.env import ROOT

    house_lines = helpers.sample_script("house_lines")
    ms = house_lines.load_make_sample()
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    cam = bpy.context.scene.camera
    lines = house_lines.add_to(cam, _module("line_tool").add_line, ms)
    assert sorted({line.direction for line in lines}) == ["x", "y", "z"]
    keep = {"Wall FL base", "Ridge R"}
    for pair in cam.photo_match.points:
        pair.enabled = pair.name in keep
    cam.photo_match.solve_focal = True
    result = api.solve(cam)
    true_mw = ms.true_matrix_world()
    pos_error = float(np.linalg.norm(np.array(result["position"]) - [row[3] for row in true_mw[:3]]))
    focal_error = abs(result["focal_length"] - ms.true_principal_distance_px())
    assert pos_error < 0.1, pos_error
    assert focal_error < 0.01 * ms.true_principal_distance_px(), focal_error


def test_disabling_removes_the_tool_its_key_map_and_the_import_menu(api):
    import addon_utils

    from tests.blender.test_registration import _tool_ids

    def keymaps():
        configs = bpy.context.window_manager.keyconfigs
        return [
            km.name
            for c in (configs.default, configs.addon, configs.user)
            for km in c.keymaps
            if "Draw Lines" in km.name
        ]

    def import_entries():
        return [
            f
            for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
            if getattr(f, "__name__", "") == "menu_import" and f.__module__.endswith(".addon.ui")
        ]

    tools = _tool_ids()
    assert tools.index("photo_resection.draw_lines") == tools.index("photo_resection.pick_points") + 1
    assert keymaps() and len(import_entries()) == 1
    classes = list(_module("line_tool").classes)
    addon_utils.disable(MODULE, default_set=True)
    assert "photo_resection.draw_lines" not in _tool_ids()
    assert keymaps() == [] and import_entries() == []
    assert not any(c.is_registered for c in classes)
    enable()
    assert "photo_resection.draw_lines" in _tool_ids() and len(import_entries()) == 1


def test_solve_block_takes_each_photos_lines(api, tmp_image):
    scene = bpy.context.scene
    truth_a = helpers.true_camera()
    truth_b = helpers.true_camera(location=(-5.0, -8.0, 2.5), rotation=(1.3, 0.0, -0.55))
    cam_a, empties = helpers.make_match(api, tmp_image(800, 600, "a.png"), truth_a, n=6, seed=1)
    cam_b = api.new_photo_match(tmp_image(800, 600, "b.png"))
    cam_b.data.lens, cam_b.data.sensor_width = truth_b.data.lens, truth_b.data.sensor_width
    for empty in empties:
        api.add_image_point(cam_b, empty, helpers.pixel_of(scene, truth_b, empty.matrix_world.translation))
    line_tool = _module("line_tool")
    for axis, a, b in _box_edges():
        pa, pb = helpers.pixel_of(scene, truth_a, a), helpers.pixel_of(scene, truth_a, b)
        line_tool.add_line(cam_a, pa, pb, direction=axis)
    # A line along the direction between two control points names them by their pairs.
    line = line_tool.add_line(
        cam_a,
        helpers.pixel_of(scene, truth_a, empties[0].matrix_world.translation),
        helpers.pixel_of(scene, truth_a, empties[1].matrix_world.translation),
        direction="POINTS",
    )
    line.direction_from, line.direction_to = empties[0], empties[1]
    result = api.solve_block()
    assert result["converged"]
    for cam, truth in ((cam_a, truth_a), (cam_b, truth_b)):
        assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-3), cam.name
    assert all(ln.has_residual for ln in cam_a.photo_match.lines)
    assert max(ln.rms for ln in cam_a.photo_match.lines) < 1e-3


def test_scripting_api_adds_lines_and_refuses_bad_ones(api, tmp_image):
    cam = _match(api, tmp_image)
    assert api.add_line(cam, (10, 20), (300, 40), "-y") == "L1"
    for args, words in (
        (((10, 20), (10, 20), "x"), "two distinct endpoints"),
        (((10, 20), (30, float("nan")), "x"), "finite"),
        (((10, 20), (30, 40), "w"), "direction must be one of"),
        (((10, 20), "ab", "x"), "must be 2 numbers"),
    ):
        with pytest.raises(api.ResectionError, match=words):
            api.add_line(cam, *args)
    assert _lines(cam) == [("L1", "-y", (10.0, 20.0), (300.0, 40.0))]


def test_a_line_through_two_control_points_and_one_along_two_others(api, tmp_image):
    scene = bpy.context.scene
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=6, seed=4)
    a, b, c, d = (e.matrix_world.translation for e in empties[:4])
    line_tool = _module("line_tool")
    on = line_tool.add_line(
        cam, helpers.pixel_of(scene, truth, a.lerp(b, 0.2)), helpers.pixel_of(scene, truth, a.lerp(b, 0.7))
    )
    on.use_through, on.through_a, on.through_b = True, empties[0], empties[1]
    along = line_tool.add_line(
        cam, helpers.pixel_of(scene, truth, c), helpers.pixel_of(scene, truth, c + (d - c) * 0.5)
    )
    along.direction, along.direction_from, along.direction_to = "POINTS", empties[2], empties[3]
    data = _module("photo_problem").problem_input(cam, scene)
    pair_names = [p.name for p in cam.photo_match.points]
    assert data["lines"][0]["through"] == pair_names[:2] and "direction" not in data["lines"][0]
    assert data["lines"][1]["direction"] == pair_names[2:4]
    result = api.solve(cam)
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-4)
    assert max(abs(r) for line in result["lines"] for r in line["residuals"]) < 1e-3
    # A line naming a control point that is not paired in this photo is refused by name.
    cam.photo_match.points.remove(3)
    with pytest.raises(api.ResectionError, match="not paired in this photo"):
        api.solve(cam)


def test_priors_reach_the_core_in_its_units_and_a_height_gives_the_scale(api, tmp_image):
    cam, truth = _lines_scene(api, tmp_image)
    pm = cam.photo_match
    pr = pm.priors
    pr.use_focal, pr.focal_mm, pr.focal_sigma_mm = True, 35.0, 0.36
    pr.use_centre, pr.centre_sigma_px = True, 5.0
    pr.use_roll, pr.roll_sigma_deg = True, 2.0
    pm.reference.use_distance = False
    pr.use_height, pr.height, pr.height_sigma = True, 3.0, 0.0  # the true camera is 3 above Z = 0
    data = _module("photo_problem").problem_input(cam, bpy.context.scene)
    priors = data["priors"]
    # 35 mm on the 36 mm sensor across 800 px: 777.8 px; its sigma 0.36 mm: 8 px.
    assert priors["focal_length"] == pytest.approx({"value": 35.0 / 36.0 * 800, "sigma": 8.0})
    assert priors["principal_point"] == {"value": [400.0, 300.0], "sigma": 5.0}
    assert priors["roll"] == {"value": 0.0, "sigma": 2.0}
    assert priors["height"] == {"value": 3.0, "sigma": 0.0, "plane": 0.0}
    assert data["solve"]["focal_length"] and data["solve"]["principal_point"]
    assert "reference" not in priors
    result = api.solve(cam)
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-3)
    assert any("height" in words for words in result["constraints"])
