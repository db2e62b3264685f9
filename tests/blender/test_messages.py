# SPDX-License-Identifier: GPL-3.0-or-later
"""What the operators say when they refuse: one report, said once, from the one place (reporting.py)."""

import bpy
import pytest

from tests.blender import helpers


@pytest.fixture
def match(api, tmp_image):
    cam, _ = helpers.make_match(api, tmp_image(800, 600), helpers.true_camera(), n=8)
    bpy.context.view_layer.objects.active = cam
    return cam


def _refusal(op, **props):
    with pytest.raises(RuntimeError) as info:
        op("EXEC_DEFAULT", True, **props)
    return str(info.value)


@pytest.mark.parametrize(
    "operator,text",
    [
        ("import_control_points", "A,1,2,3\nB,1,2\n"),
        ("import_pairs", "CP00,10,20\nCP01,30\n"),
        ("import_gcp_list", "EPSG:32617\n1,2,3,4,5,photo.png\n"),
    ],
)
def test_a_refused_import_says_nothing_was_imported_once(match, tmp_path, operator, text):
    path = tmp_path / "input.txt"
    path.write_text(text, encoding="utf-8")
    message = _refusal(getattr(bpy.ops.resect, operator), filepath=str(path))
    assert "Nothing imported: " in message and "line 2" in message, message
    # Said once: not "Nothing imported: ... (nothing was imported)".
    assert message.lower().count("nothing") == 1, message


def test_a_refused_solve_names_the_camera_and_leaves_the_message_for_the_panel(match):
    """(From a button, invoke, the same refusal is a warning: no popup holding the keys. Headless
    Blender has no event to invoke with; the GUI test presses the button.)"""
    cam = match
    while len(cam.photo_match.points) > 3:
        cam.photo_match.points.remove(0)
    before = cam.matrix_world.copy()
    cam.photo_match.error = ""
    message = _refusal(bpy.ops.resect.solve)
    assert message.count(f"Cannot solve '{cam.name}': ") == 1 and "4 enabled points are needed" in message
    assert sum(line.startswith("Error:") for line in message.splitlines()) == 1
    assert cam.photo_match.error in message and "4 enabled points are needed" in cam.photo_match.error
    assert helpers.matrix_close(cam.matrix_world, before, 0.0)


def test_an_operator_without_a_photo_match_camera_is_refused_by_name(api):
    message = _refusal(bpy.ops.resect.activate_photo_match, camera="Nobody")
    assert "'Nobody' is not a photo-match camera" in message
    assert sum(line.startswith("Error:") for line in message.splitlines()) == 1
