# SPDX-License-Identifier: GPL-3.0-or-later
"""A drag reads the control points once (photo_problem.DragPoints): the same input as a fresh read at
every step, also when a control point follows the camera the drag moves or the frame changes."""

import importlib
import math

import bpy
import pytest

from tests.blender import helpers
from tests.blender.env import MODULE


def _module(name):
    return importlib.import_module(f"{MODULE}.addon.{name}")


def _solved_match(api, tmp_image, n=12, seed=21):
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=n, seed=seed, noise=0.3)
    api.solve(cam)
    return cam, empties


def _follow_camera(cam, cp, how):
    """Make control point `cp` follow the camera `cam` (it stays where it is for now)."""
    if how == "parent":
        cp.parent = cam
        cp.matrix_parent_inverse = cam.matrix_world.inverted()
    elif how == "grandparent":  # a plain Empty between: the camera is an ancestor
        holder = bpy.data.objects.new("Holder", None)
        bpy.context.scene.collection.objects.link(holder)
        holder.parent = cam
        holder.matrix_parent_inverse = cam.matrix_world.inverted()
        bpy.context.view_layer.update()
        cp.parent = holder
        cp.matrix_parent_inverse = holder.matrix_world.inverted()
    elif how == "child_of":
        constraint = cp.constraints.new("CHILD_OF")
        constraint.target = cam
        constraint.inverse_matrix = cam.matrix_world.inverted()
    elif how == "driver":  # its X is the camera's X plus what lies between them now
        offset = cp.location.x - cam.location.x
        driver = cp.driver_add("location", 0).driver
        driver.type = "SCRIPTED"
        driver.expression = f"cam_x + {offset!r}"  # a simple expression: no Python needed
        var = driver.variables.new()
        var.name, var.type = "cam_x", "TRANSFORMS"
        var.targets[0].id = cam
        var.targets[0].transform_type = "LOC_X"
        var.targets[0].transform_space = "WORLD_SPACE"
    bpy.context.view_layer.update()


@pytest.mark.parametrize("naive", [False, True], ids=["as_shipped", "naive_cache"])
@pytest.mark.parametrize("how", ["parent", "grandparent", "child_of", "driver", "frames"])
def test_a_control_point_that_moves_during_a_drag_is_read_at_every_step(
    api, tmp_image, monkeypatch, how, naive
):
    """Each step's camera is the one a fresh read of the scene gives; the naive variant (every control
    point taken as fixed) shows that the case catches a stale cache."""
    live, georef, photo_problem = _module("live"), _module("georef"), _module("photo_problem")
    cam, empties = _solved_match(api, tmp_image)
    scene, pm, cp = bpy.context.scene, cam.photo_match, empties[3]
    if how == "frames":  # keyed: playback running during the drag moves it at every frame
        start = cp.location.copy()
        for frame, dx in ((1, 0.0), (2, 0.4), (3, 0.8), (4, 1.2)):
            cp.location = (start.x + dx, start.y, start.z)
            cp.keyframe_insert("location", frame=frame)
        scene.frame_set(1)
    else:
        _follow_camera(cam, cp, how)
        before = cp.matrix_world.translation.copy()
        # The camera moved away from its solved pose (by hand, before the drag): the first step brings
        # it back, by more than half a metre, and the control point follows it.
        cam.location.x += 0.6
        cam.location.z -= 0.3
        bpy.context.view_layer.update()
        assert (cp.matrix_world.translation - before).length > 0.5  # it does follow the camera
    if naive:
        monkeypatch.setattr(georef, "may_follow", lambda obj, mover: False)
    drag = live.DragSolver()
    differences = []
    for _ in range(3):
        pm.points[0].image = (pm.points[0].image[0] + 1.5, pm.points[0].image[1] - 0.5)
        # What a drag starting now would solve: every control point read as the scene has it now.
        expected = live.DragSolver()._solve(bpy.context, cam)
        drag.next_at = 0.0  # a loaded machine may have made the last solve slow: its turn is now
        drag.step(bpy.context, cam)
        got = photo_problem.last_result(cam)
        differences.append(max(abs(a - b) for a, b in zip(got["position"], expected["position"])))
        if not naive:
            assert got["position"] == expected["position"] and got["rotation"] == expected["rotation"]
            assert got["rms"] == expected["rms"]
        # Blender evaluates the scene between two mouse moves: the camera's followers move with it.
        if how == "frames":
            scene.frame_set(scene.frame_current + 1)
        else:
            bpy.context.view_layer.update()
    if naive:
        assert max(differences) > 1e-3  # metres: a stale position gives another camera
    else:
        assert max(differences) == 0.0


def test_the_drag_input_is_the_fresh_input_for_every_kind_of_pair(api, tmp_image):
    """Hidden, parented, georeferenced and tie control points, pairs switched off, held out, checks and
    weights: the drag's input (read once) equals a fresh read at each step, also after a pair is gone."""
    live, georef, photo_problem = _module("live"), _module("georef"), _module("photo_problem")
    cam, empties = _solved_match(api, tmp_image, n=14, seed=22)
    scene, pm = bpy.context.scene, cam.photo_match
    empties[0].hide_set(True)  # hidden: composed where Blender will show it (georef.world_matrix)
    holder = bpy.data.objects.new("Holder", None)
    scene.collection.objects.link(holder)
    holder.location = (0.5, -0.25, 0.125)
    bpy.context.view_layer.update()
    empties[1].parent = holder
    empties[1].matrix_parent_inverse = holder.matrix_world.inverted()
    empties[2][georef.EXACT] = [float(v) + 1e-4 for v in empties[2].location]  # exact, within MOVED
    tie = bpy.data.objects.new("Tie", None)
    scene.collection.objects.link(tie)
    tie.photo_control.is_tie = True
    _module("photo_setup").add_pair(cam, tie, (400.0, 300.0))
    pm.points[3].enabled = False
    pm.points[4].held_out = True
    pm.points[5].is_check = True
    pm.points[6].weight = 2.5
    bpy.context.view_layer.update()
    drag = photo_problem.DragPoints()

    def inputs():
        fresh = photo_problem.problem_input(cam, scene, detect_outliers=False, update=False)
        cached = photo_problem.problem_input(cam, scene, detect_outliers=False, update=False, drag=drag)
        return fresh, cached

    for k in range(3):
        pm.points[k].image = (pm.points[k].image[0] + 0.75, pm.points[k].image[1] + 0.25)
        fresh, cached = inputs()
        assert cached == fresh
        assert drag.usable(cam) == live.usable_pairs(cam) == 14 - 2  # one off, one held out
        assert "Tie" not in [p["name"] for p in fresh["points"]]
        assert math.isclose(fresh["points"][6]["weight"], 2.5)
    pm.points.remove(7)  # the pairs changed: everything is read again
    fresh, cached = inputs()
    assert cached == fresh and len(fresh["points"]) == 13


def test_a_drag_writes_the_residuals_of_the_pairs_solved_and_keeps_the_others(api, tmp_image):
    live, photo_problem = _module("live"), _module("photo_problem")
    cam, empties = _solved_match(api, tmp_image, n=10, seed=23)
    pm = cam.photo_match
    tie = bpy.data.objects.new("Tie", None)
    bpy.context.scene.collection.objects.link(tie)
    tie.photo_control.is_tie = True
    _module("photo_setup").add_pair(cam, tie, (400.0, 300.0))
    pm.points[-1].residual = (7.0, -3.0)  # not solved in a single photo: left as it was
    pm.points[0].image = (pm.points[0].image[0] + 2.0, pm.points[0].image[1])
    live.DragSolver().step(bpy.context, cam)
    result = photo_problem.last_result(cam)
    by_name = {r["name"]: r for r in result["residuals"]}
    for pair in list(pm.points)[:-1]:
        assert pair.has_residual
        assert tuple(pair.residual) == pytest.approx(by_name[pair.name]["image"], abs=1e-6)
    assert not pm.points[-1].has_residual and tuple(pm.points[-1].residual) == (7.0, -3.0)
    assert pm.points[0].residual[0] == pytest.approx(by_name[pm.points[0].name]["image"][0], abs=1e-6)


def test_the_overlay_draws_a_tie_point_as_a_diamond_and_projects_it_once_placed(api, tmp_image):
    """The overlay reads each pair's control point once a drawing, for its mark and its reprojection."""
    overlay = _module("overlay")
    cam, empties = _solved_match(api, tmp_image, n=8, seed=24)
    scene = bpy.context.scene
    tie = bpy.data.objects.new("Tie", None)
    scene.collection.objects.link(tie)
    tie.location = empties[0].location  # where CP00 is: seen by the camera
    tie.photo_control.is_tie = True
    _module("photo_setup").add_pair(cam, tie, (321.0, 234.0))
    bpy.context.view_layer.update()

    def drawn():
        geo = overlay.geometry(cam, scene, lambda u, v: (u, 600 - v))
        marks = geo["lines"][overlay.PICKED]
        tie_mark = [(321.0, 366.0 + overlay.MARK), (321.0 + overlay.MARK, 366.0)]
        return geo, all(p in marks for p in tie_mark), overlay.reprojections(cam, scene, (800, 600))

    geo, diamond, reproj = drawn()
    assert diamond and len(geo["lines"][overlay.PICKED]) == 8 * 4 + 8  # eight crosses and one diamond
    assert reproj[-1] is None and all(r is not None for r in reproj[:-1])  # not placed: nothing to project
    tie.photo_control.placed = True
    geo, diamond, reproj = drawn()
    assert diamond and reproj[-1] == pytest.approx(reproj[0], abs=1e-6)  # placed: projected like CP00
