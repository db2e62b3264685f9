# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 14: three pairs solve in the GUI from the camera's current pose (the core's `initial`)."""

import importlib
import math
from types import SimpleNamespace

import bpy
import pytest
from mathutils import Euler, Vector

from tests.blender import helpers
from tests.blender.env import MODULE


def _module(name):
    return importlib.import_module(f"{MODULE}.addon.{name}")


class _Layout:
    """Records the operator buttons a panel draws, with their text and the options set on them."""

    def __init__(self, log):
        self.log = log
        self.alert = False
        self.enabled = True

    def _child(self, *args, **kwargs):
        return _Layout(self.log)

    row = column = box = split = _child

    def operator(self, idname, text=None, **kwargs):
        props = SimpleNamespace()
        self.log.append((idname, text, props))
        return props

    def __getattr__(self, name):  # labels, props, lists, separators: not looked at here
        return lambda *args, **kwargs: None


def _buttons(cam):
    bpy.context.view_layer.objects.active = cam
    log = []
    _module("ui").PhotoMatchPanel.draw(SimpleNamespace(layout=_Layout(log)), bpy.context)
    return [(idname, text, vars(props)) for idname, text, props in log if idname == "resect.solve"]


def _three_pair_match(api, tmp_image):
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=6, seed=11)
    return truth, cam


def test_the_current_pose_is_read_as_the_angles_the_core_reports(api, tmp_image):
    photo_problem = _module("photo_problem")
    _, cam = _three_pair_match(api, tmp_image)
    bpy.ops.resect.solve()
    result = photo_problem.last_result(cam)
    initial = photo_problem.initial_from_pose(cam, bpy.context.scene)
    # The core's own angles and station of the pose it placed (an independent oracle of the reading),
    # to within matrix_world's float32.
    assert initial["omega_phi_kappa"] == pytest.approx(result["omega_phi_kappa"], abs=1e-4)
    assert initial["position"] == pytest.approx(result["position"], abs=1e-5)
    # The object's scale is not part of the rotation.
    cam.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    scaled = photo_problem.initial_from_pose(cam, bpy.context.scene)
    assert scaled["omega_phi_kappa"] == pytest.approx(result["omega_phi_kappa"], abs=1e-4)


def test_three_pairs_solve_from_the_current_pose(api, tmp_image):
    truth, cam = _three_pair_match(api, tmp_image)
    pm = cam.photo_match
    assert [text for _, text, _ in _buttons(cam)] == [None]  # six pairs: Solve only
    for pair in list(pm.points)[3:]:
        pair.enabled = False
    # Three pairs: the panel offers From Current Pose beside Solve, and the error names it.
    assert _buttons(cam) == [
        ("resect.solve", None, {}),
        ("resect.solve", "From Current Pose", {"from_pose": True}),
    ]
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.solve()
    assert "click From Current Pose" in str(info.value) and not pm.has_result
    # The user places the camera roughly (here 0.4 m and 3 degrees off the truth) and clicks it.
    cam.location = truth.location + Vector((0.3, -0.2, 0.15))
    cam.rotation_euler = Euler((truth.rotation_euler.x + math.radians(3.0), 0.0, truth.rotation_euler.z))
    bpy.context.view_layer.update()
    assert bpy.ops.resect.solve(from_pose=True) == {"FINISHED"}
    assert pm.has_result and pm.error == ""
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-4)  # pixels from float32
    result = _module("photo_problem").last_result(cam)
    assert sum(1 for r in result["residuals"] if r.get("enabled", True)) == 3
    # The option is not remembered: the next plain Solve has no start and fails again.
    with pytest.raises(RuntimeError):
        bpy.ops.resect.solve()
