# SPDX-License-Identifier: GPL-3.0-or-later
"""What the README promises of three operators, through the installed extension's operators:
the render-resolution report that gives the old value, Export Camera's file extension for each
format it offers, and Prior from Lens (what it sets, its report, one undo step)."""

from importlib import import_module
from types import SimpleNamespace

import bpy
import pytest

from tests.blender import helpers
from tests.blender.env import ROOT
from tests.blender.test_from_pose import _Layout


def _module(api, name):
    return import_module(api.__name__.rsplit(".", 1)[0] + "." + name)


def _resolution():
    r = bpy.context.scene.render
    return (r.resolution_x, r.resolution_y, r.resolution_percentage, r.pixel_aspect_x, r.pixel_aspect_y)


def _set_resolution(x, y, percentage, aspect=(1.0, 1.0)):
    r = bpy.context.scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = x, y, percentage
    r.pixel_aspect_x, r.pixel_aspect_y = aspect


# --- The render resolution: set to the photo's pixel size, the old value said -----------------------


def test_new_photo_match_says_the_render_resolution_it_replaced(api, tmp_image, capfd):
    path = tmp_image(640, 480, "wall.png")
    _set_resolution(1920, 1080, 50)
    capfd.readouterr()
    assert bpy.ops.resect.new_photo_match(filepath=path) == {"FINISHED"}
    out = capfd.readouterr().out
    assert (
        "Render resolution set to 640 x 480 px (100 %, square pixels) to match the photo 'wall.png'; "
        "it was 1920 x 1080 at 50 %"
    ) in out
    assert _resolution() == (640, 480, 100, 1.0, 1.0)


def test_new_photo_match_says_nothing_of_a_resolution_that_already_fits(api, tmp_image, capfd):
    path = tmp_image(640, 480, "wall.png")
    _set_resolution(640, 480, 100)
    capfd.readouterr()
    assert bpy.ops.resect.new_photo_match(filepath=path) == {"FINISHED"}
    assert "Render resolution" not in capfd.readouterr().out


def test_non_square_pixels_alone_are_put_right_and_said(api, tmp_image, capfd):
    path = tmp_image(640, 480, "wall.png")
    _set_resolution(640, 480, 100, aspect=(2.0, 1.0))
    capfd.readouterr()
    assert bpy.ops.resect.new_photo_match(filepath=path) == {"FINISHED"}
    assert "(100 %, square pixels) to match the photo 'wall.png'; it was 640 x 480 at 100 %" in (
        capfd.readouterr().out
    )
    assert _resolution() == (640, 480, 100, 1.0, 1.0)


def test_solve_puts_back_the_photos_resolution_and_says_what_it_was(api, tmp_image, capfd):
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600, "house.png"), truth, n=8)
    bpy.context.view_layer.objects.active = cam
    _set_resolution(1000, 700, 75)  # changed by hand after picking
    capfd.readouterr()
    assert bpy.ops.resect.solve() == {"FINISHED"}
    out = capfd.readouterr().out
    assert "Render resolution set to 800 x 600 px" in out and "it was 1000 x 700 at 75 %" in out
    assert _resolution()[:3] == (800, 600, 100)
    # The camera is the true one: the resolution Blender projects with is the photo's again.
    assert helpers.max_reprojection_px(bpy.context.scene, cam, api) < 2e-3


def test_switching_to_a_photo_match_of_another_size_says_the_old_resolution(api, tmp_image, capfd):
    first = api.new_photo_match(tmp_image(800, 600, "first.png"))
    second = api.new_photo_match(tmp_image(640, 480, "second.png"))
    assert _resolution()[:2] == (640, 480) and second.photo_match.is_photo_match
    capfd.readouterr()
    assert bpy.ops.resect.activate_photo_match(camera=first.name) == {"FINISHED"}
    out = capfd.readouterr().out
    assert "to match the photo 'first.png'; it was 640 x 480 at 100 %" in out
    assert _resolution()[:3] == (800, 600, 100)


# --- Export Camera: the file name's extension follows the format ------------------------------------

# Each format Export Camera offers and what a file named camera.json becomes (COLMAP: a folder).
EXTENSIONS = {
    "json": "camera.json",
    "opencv-yaml": "camera.yaml",
    "opencv-json": "camera.json",
    "colmap": "camera",
}
COLMAP_FILES = ["cameras.txt", "images.txt", "points3D.txt"]


def _solved_sample(api):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    cam = bpy.context.scene.camera
    api.solve(cam)
    bpy.context.view_layer.objects.active = cam
    return cam


def test_export_camera_offers_these_formats(api):
    items = bpy.ops.resect.export_camera.get_rna_type().properties["format"].enum_items
    assert sorted(i.identifier for i in items) == sorted(EXTENSIONS)


@pytest.mark.parametrize("fmt", sorted(EXTENSIONS))
def test_export_camera_writes_the_extension_of_the_format(api, tmp_path, capfd, fmt):
    _solved_sample(api)
    folder = tmp_path / fmt
    folder.mkdir()
    capfd.readouterr()
    # The name Blender's file browser starts with: the operator's own .json.
    assert bpy.ops.resect.export_camera(filepath=str(folder / "camera.json"), format=fmt) == {"FINISHED"}
    written = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    name = EXTENSIONS[fmt]
    assert written == ([f"{name}/{f}" for f in COLMAP_FILES] if fmt == "colmap" else [name])
    assert f"Wrote {folder / (name if fmt != 'colmap' else name + '/cameras.txt')}" in capfd.readouterr().out


@pytest.mark.parametrize(
    "typed,fmt,shown",
    [
        ("camera.json", "opencv-yaml", "camera.yaml"),
        ("camera.yaml", "json", "camera.json"),
        ("camera.yaml", "opencv-json", "camera.json"),
        ("camera.json", "colmap", "camera"),
        ("camera.YML", "opencv-yaml", "camera.yaml"),
        ("camera.v2", "json", "camera.v2.json"),  # not an export's extension: kept, one added
    ],
)
def test_the_file_browser_changes_the_name_to_the_formats_extension(api, typed, fmt, shown):
    """Blender's file browser calls the operator's check() after each change of its options."""
    op = _module(api, "operators").RESECT_OT_export_camera
    browser = SimpleNamespace(filepath=f"/exports/{typed}", format=fmt)
    assert op.check(browser, bpy.context) is True  # True: the browser shows the new name
    assert browser.filepath == f"/exports/{shown}"
    assert op.check(browser, bpy.context) is False  # already right: unchanged


# --- Prior from Lens ----------------------------------------------------------------------------------


def test_prior_from_lens_takes_the_cameras_lens_and_says_it_and_is_one_undo_step(api, tmp_image, capfd):
    cam = api.new_photo_match(tmp_image(800, 600))
    name = cam.name
    bpy.context.view_layer.objects.active = cam
    priors = cam.photo_match.priors
    priors.use_focal, priors.focal_mm = False, 20.0
    bpy.ops.ed.undo_push(message="the match")
    cam.data.lens = 42.5  # a step of its own before the prior
    bpy.ops.ed.undo_push(message="the lens")
    capfd.readouterr()
    assert bpy.ops.resect.focal_prior_from_lens("EXEC_DEFAULT", True) == {"FINISHED"}
    assert "Focal length prior 42.50 mm" in capfd.readouterr().out
    priors = bpy.data.objects[name].photo_match.priors
    assert priors.use_focal is True and priors.focal_mm == pytest.approx(42.5)
    bpy.ops.ed.undo()
    cam = bpy.data.objects[name]  # undo invalidates every Python reference
    priors = cam.photo_match.priors
    # One Ctrl+Z: the prior as it was, the lens change before it kept.
    assert priors.use_focal is False and priors.focal_mm == pytest.approx(20.0)
    assert cam.data.lens == pytest.approx(42.5)


# --- The Photo matches rows: a click on a row switches to that row's photo match ---------------------


def _rows(api):
    log = []
    _module(api, "ui").PhotoMatchPanel.draw(SimpleNamespace(layout=_Layout(log)), bpy.context)
    return [vars(props) for idname, _, props in log if idname == "resect.activate_photo_match"]


def test_a_row_switches_to_its_own_photo_match_when_a_linked_one_has_the_same_name(api, tmp_image, tmp_path):
    """File > Link of a photo match, then New Photo Match of the same photo: both are named
    'wall Camera' (Blender lets a linked and a local object share a name)."""
    path = tmp_image(640, 480, "wall.png")
    name = api.new_photo_match(path).name
    library = str(tmp_path / "linked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=library)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    from tests.blender.env import enable

    api = enable()
    with bpy.data.libraries.load(library, link=True) as (_, linked_data):
        linked_data.objects = [name]
    bpy.context.scene.collection.objects.link(linked_data.objects[0])
    local = api.new_photo_match(path)
    cams = {bool(o.library): o for o in bpy.context.scene.objects if o.type == "CAMERA"}
    assert local.name == cams[True].name == name and cams[False] == local
    rows = _rows(api)
    # The panel draws a row for each photo match, in the scene's order: row i is match i's.
    matches = _module(api, "state").photo_matches(bpy.context.scene)
    assert len(rows) == len(matches) == 2 and {m.library is None for m in matches} == {True, False}
    for row, match in zip(rows, matches):
        assert row["camera"] == name
        assert bpy.ops.resect.activate_photo_match(**row) == {"FINISHED"}
        assert bpy.context.scene.camera == match, f"the row of {match.library or 'this file'}"
