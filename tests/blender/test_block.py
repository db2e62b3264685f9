# SPDX-License-Identifier: GPL-3.0-or-later
"""Solve Block on the installed extension: tie points, lens groups, undo, save and reopen.

A synthetic scene in float64: three cameras around the origin (the truth), control points and tie
points seen by all of them, pixels projected here with a plain pinhole (not the add-on's projection).
"""

import importlib
import re

import bpy
import numpy as np
import pytest
from mathutils import Vector

from tests.blender import helpers
from tests.blender.env import reset
from tests.blender.test_editor import _Recorder
from tests.blender.test_exif import app1, camera_tags, jpeg, tiff_bytes  # noqa: F401  (jpeg: fixture)
from tests.blender.test_mistakes import snapshot

SIZE = (800, 600)
LENS_MM, SENSOR_MM = 30.0, 36.0
STATIONS = [(6.0, -8.0, 3.0), (-2.0, -9.5, 2.5), (-8.0, -5.0, 3.5)]
CONTROL = [(-1.0, -1.0, 0.0), (1.2, -0.8, 0.3), (0.9, 1.1, -0.2), (-1.1, 0.9, 0.8), (0.1, 0.2, 1.4)]
TIES = [tuple(p) for p in np.random.default_rng(1).uniform(-1.0, 1.0, (16, 3)).round(3)]


def module(api, name):
    return importlib.import_module(api.__name__.rsplit(".", 1)[0] + "." + name)


def look_at(station):
    """cam_to_world rotation (columns: camera x, y, z axes) of a camera at `station` looking at 0."""
    c = np.asarray(station, dtype=float)
    z = c / np.linalg.norm(c)  # the camera looks down -z
    x = np.cross((0.0, 0.0, 1.0), z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def pixel(station, rotation, world):
    """Pinhole projection in pixels (top-left origin, v down), principal point at the centre."""
    c = LENS_MM / SENSOR_MM * SIZE[0]
    q = rotation.T @ (np.asarray(world, dtype=float) - np.asarray(station, dtype=float))
    return (SIZE[0] / 2 + c * q[0] / -q[2], SIZE[1] / 2 - c * q[1] / -q[2])


def make_block(api, tmp_image, n_photos=3, control=CONTROL, group="Camera A"):
    """Photo matches of the truth with every control point paired; returns (cameras, truths)."""
    cams, truths = [], []
    for i, station in enumerate(STATIONS[:n_photos]):
        cam = api.new_photo_match(tmp_image(*SIZE, name=f"photo{i}.png"))
        cam.data.lens, cam.data.sensor_fit, cam.data.sensor_width = LENS_MM, "AUTO", SENSOR_MM
        cam.photo_match.lens_group = group
        cam.photo_match.live_solve = False
        cams.append(cam)
        truths.append((station, look_at(station)))
    for k, xyz in enumerate(control):
        empty = api.add_control_point(f"CP{k}", xyz)
        for cam, (station, rot) in zip(cams, truths):
            api.add_image_point(cam, empty, pixel(station, rot, xyz))
    return cams, truths


def add_ties(api, cams, truths, points=TIES):
    ties = []
    for k, xyz in enumerate(points):
        tie = api.add_tie_point(f"Tie{k}")  # at the 3D cursor (the origin): far from its truth
        for cam, (station, rot) in zip(cams, truths):
            api.add_image_point(cam, tie, pixel(station, rot, xyz))
        ties.append(tie)
    return ties


def pick_tie(api, cams, truths, xyz, name="Picked"):
    """A tie point made with New Tie Point and picked with the picking tool in every photo."""
    assert bpy.ops.resect.new_tie_point("EXEC_DEFAULT", name=name) == {"FINISHED"}
    tie = bpy.context.view_layer.objects.active
    assert tie.photo_control.is_tie and not tie.photo_control.is_control
    for cam, (station, rot) in zip(cams, truths):
        with bpy.context.temp_override(**helpers.image_editor(cam.photo_match.image)):
            assert bpy.ops.resect.pick_point("EXEC_DEFAULT", pixel=pixel(station, rot, xyz)) == {"FINISHED"}
        assert cam.photo_match.points[-1].control_point == tie
    return tie


def world(api, obj):
    return np.array(module(api, "georef").world(obj, bpy.context.scene))


def refused_once():
    """Solve Block as its button runs it, refused: the one error message, the scene as it was."""
    before = snapshot()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.solve_block("EXEC_DEFAULT", True)
    message = str(info.value)
    assert sum(line.startswith("Error:") for line in message.splitlines()) == 1, message
    assert snapshot() == before
    return message


def test_solve_block_places_every_camera_and_tie_point(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    ties = add_ties(api, cams, truths)
    picked_truth = (-0.4, -0.2, 0.6)
    for cam in cams:  # as a user picks: each click solves its photo alone (the tie pair left out)
        cam.photo_match.live_solve = True
    ties.append(pick_tie(api, cams, truths, picked_truth))
    for cam, (station, _) in zip(cams, truths):
        assert cam.photo_match.has_result and not cam.photo_match.error
        assert np.max(np.abs(np.array(cam.matrix_world)[:3, 3] - station)) < 1e-4
    truth_of = dict(zip([t.name for t in ties], [*TIES, picked_truth]))
    assert "Tie Points" in bpy.data.collections
    assert {o.name for o in bpy.data.collections["Tie Points"].objects} == set(truth_of)
    # A single Solve leaves the tie pairs out (their positions are unknown) and still solves.
    single = api.solve(cams[0])
    assert {r["name"] for r in single["residuals"]} == {f"CP{k}" for k in range(len(CONTROL))}

    result = api.solve_block()
    assert result["converged"]
    assert len(result["lenses"]) == 1  # one lens group: one lens
    for cam, (station, rot), entry in zip(cams, truths, result["photos"]):
        assert entry["name"] == cam.name and entry["oriented"]
        assert np.max(np.abs(np.array(entry["position"]) - station)) < 1e-6
        # Picked pixels are float32 in Blender (about 3e-5 px at 800 px): rotations to 1e-7.
        assert np.max(np.abs(np.array(entry["rotation"]) - rot)) < 1e-7
        mw = np.array(cam.matrix_world)
        assert np.max(np.abs(mw[:3, 3] - station)) < 1e-5  # float32 in Blender
        assert np.max(np.abs(mw[:3, :3] - rot)) < 1e-6
        assert cam.photo_match.has_result
        # Every pair has its residual from the block, tie pairs included (noise-free: tiny).
        assert all(p.has_residual for p in cam.photo_match.points)
        assert max(np.hypot(*p.residual) for p in cam.photo_match.points) < 1e-4
        assert helpers.max_reprojection_px(bpy.context.scene, cam, api) < 2e-3  # Blender's projection
    for tie in ties:
        pc = tie.photo_control
        assert pc.placed and pc.has_std_error
        assert np.max(np.abs(world(api, tie) - truth_of[tie.name])) < 1e-6
        assert np.max(np.abs(np.array(tie.matrix_world.translation) - truth_of[tie.name])) < 1e-5
        assert all(e >= 0.0 for e in pc.std_error)


def test_distance_between_two_tie_points_with_its_standard_error(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    rng = np.random.default_rng(4)
    for cam in cams:  # half-pixel noise: standard errors that are not zero
        for p in cam.photo_match.points:
            p.image = (p.image[0] + rng.normal(0, 0.5), p.image[1] + rng.normal(0, 0.5))
    ties = add_ties(api, cams, truths)
    for cam in cams:
        for p in cam.photo_match.points[len(CONTROL) :]:
            p.image = (p.image[0] + rng.normal(0, 0.5), p.image[1] + rng.normal(0, 0.5))
    result = api.solve_block()
    points = {p["name"]: p for p in result["points"]}
    a, b = ties[0], ties[1]
    length, err = module(api, "block").distance(a, b, bpy.context.scene)
    expected = np.linalg.norm(np.array(points[b.name]["world"]) - points[a.name]["world"])
    assert length == pytest.approx(expected, abs=1e-9)
    assert length == pytest.approx(np.linalg.norm(np.subtract(TIES[1], TIES[0])), abs=0.05)
    sa = np.array(a.photo_control.std_error)
    assert sa == pytest.approx(points[a.name]["std_errors"], rel=1e-5)
    ca, cb = (np.array(points[t.name]["covariance"]) for t in (a, b))
    assert a.photo_control.has_covariance
    assert np.array(a.photo_control.covariance).reshape(3, 3) == pytest.approx(ca, rel=1e-5, abs=1e-12)
    g = (world(api, b) - world(api, a)) / length
    # Propagated through the full covariances (the ellipsoids), not only the standard errors.
    assert err == pytest.approx(np.sqrt(g @ ca @ g + g @ cb @ g), rel=1e-5)
    assert 1e-5 < err < 0.05


def test_error_ellipsoids_are_drawn_from_each_tie_points_covariance(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    rng = np.random.default_rng(9)
    ties = add_ties(api, cams, truths)
    for cam in cams:
        for p in cam.photo_match.points:
            p.image = (p.image[0] + rng.normal(0, 0.5), p.image[1] + rng.normal(0, 0.5))
    scene = bpy.context.scene
    ellipsoids = module(api, "ellipsoids")
    assert ellipsoids.scene_lines(scene) == []  # off by default
    api.solve_block()
    assert ellipsoids.scene_lines(scene) == []
    scene.photo_block.show_ellipsoids = True
    scene.photo_block.confidence = "95"
    scene.photo_block.exaggeration = 10.0
    lines = np.array(ellipsoids.scene_lines(scene))
    per_point = 3 * 2 * ellipsoids.SEGMENTS
    assert lines.shape == (per_point * len(ties), 3)
    # Every drawn vertex of a point's rings lies on its 95 % ellipsoid, 10 times enlarged:
    # (x - c)^T C^-1 (x - c) = (2.7955 * 10)^2, C from the block's output.
    for i, tie in enumerate(ties):
        cov = np.array(tie.photo_control.covariance).reshape(3, 3)
        d = lines[i * per_point : (i + 1) * per_point] - np.array(tie.matrix_world.translation)
        m = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)
        assert m == pytest.approx(np.full(len(m), 27.955**2), rel=1e-3)
    # Hidden tie points are not drawn.
    ties[0].hide_set(True)
    assert len(ellipsoids.scene_lines(scene)) == per_point * (len(ties) - 1)


def test_lens_groups_share_a_lens_and_photos_without_one_have_their_own(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    cams[2].photo_match.lens_group = ""
    result = api.solve_block()
    lens_of = {p["name"]: p["lens"] for p in result["photos"]}
    assert lens_of[cams[0].name] == lens_of[cams[1].name] == "Camera A"
    assert lens_of[cams[2].name] != "Camera A"
    assert len(result["lenses"]) == 2


def test_a_solve_ticked_on_any_photo_of_a_lens_group_solves_the_groups_lens(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    cams[0].data.lens = 33.0  # the first photo by name holds a wrong focal length (truth 30 mm)
    cams[2].photo_match.solve_focal = True  # the last one asks for it to be solved
    result = api.solve_block()
    # Before, the first photo's lens was the group's: 33 mm held, every camera 0.7-0.9 m off.
    assert result["lenses"][0]["solved"] == ["focal_length"]
    for cam, (station, _) in zip(cams, truths):
        assert cam.data.lens == pytest.approx(LENS_MM, abs=1e-4)
        assert np.max(np.abs(np.array(cam.matrix_world)[:3, 3] - station)) < 1e-4


def test_two_photos_of_a_lens_group_holding_two_focal_lengths_are_refused(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    cams[1].data.lens = 33.0
    bpy.context.view_layer.update()
    bpy.ops.ed.undo_push(message="before")
    message = refused_once()
    # Before: solved with the first photo's 30 mm, and the second camera's lens set to it unsaid.
    assert (
        f"lens group 'Camera A': {cams[0].name} holds the focal length at 30 mm, {cams[1].name} at 33 mm"
        in message
    ), message


def test_photos_of_two_sizes_in_one_lens_group_are_refused_naming_the_group(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    cams[1].photo_match.image = bpy.data.images.load(tmp_image(400, 300, name="small.png"))
    bpy.context.view_layer.update()
    bpy.ops.ed.undo_push(message="before")
    message = refused_once()
    # Before: the core's "photo ... differ from the other photos of lens Camera A ... give this photo its
    # own lens", in the JSON's words.
    assert (
        f"lens group 'Camera A': {cams[0].name} is 800x600 px and {cams[1].name} 400x300 px" in message
        and f"give {cams[1].name} another lens group" in message
    ), message


def test_solve_block_undo_and_save_reopen(api, tmp_image, tmp_path):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    pick_tie(api, cams, truths, (-0.4, -0.2, 0.6))
    bpy.context.view_layer.update()
    bpy.ops.ed.undo_push(message="before block")
    before = snapshot()
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
    after = snapshot()
    assert after != before
    bpy.ops.ed.undo()
    assert snapshot() == before
    assert not bpy.data.objects["Tie0"].photo_control.placed
    bpy.ops.ed.redo()
    assert snapshot() == after
    path = str(tmp_path / "block.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    std = tuple(bpy.data.objects["Tie0"].photo_control.std_error)
    bpy.ops.wm.open_mainfile(filepath=path)
    assert snapshot() == after
    tie = bpy.data.objects["Tie0"]
    assert tie.photo_control.is_tie and tie.photo_control.placed
    assert tuple(tie.photo_control.std_error) == pytest.approx(std)
    assert bpy.data.objects["Picked"].photo_control.is_tie
    groups = {o.photo_match.lens_group for o in bpy.data.objects if o.type == "CAMERA"}
    assert groups == {"Camera A"}


def test_one_photo_is_refused_with_a_message_and_the_scene_untouched(api, tmp_image):
    cams, truths = make_block(api, tmp_image, n_photos=1)
    add_ties(api, cams, truths)
    before = snapshot()
    with pytest.raises(api.ResectionError, match="two or more photo matches"):
        api.solve_block()
    assert snapshot() == before
    assert not bpy.ops.resect.solve_block.poll()
    with pytest.raises(RuntimeError, match="two or more photo matches"):
        bpy.ops.resect.solve_block("EXEC_DEFAULT", True)
    assert snapshot() == before


def test_no_control_is_refused_with_one_message_and_the_scene_untouched(api, tmp_image):
    cams, truths = make_block(api, tmp_image, control=())
    add_ties(api, cams, truths)
    bpy.context.view_layer.update()
    message = refused_once()
    assert "Cannot solve the block" in message and "control" in message, message
    assert not bpy.data.objects["Tie0"].photo_control.placed


def test_tie_point_api_refuses_bad_input_and_adds_nothing(api):
    before = snapshot()
    for name, location in [("", None), ("a\x00b", None), ("T", (0.0, float("nan"), 0.0)), ("T", (1, 2))]:
        with pytest.raises(api.ResectionError):
            api.add_tie_point(name, location)
    assert snapshot() == before
    tie = api.add_tie_point("T", (1.0, 2.0, 3.0))
    bpy.context.view_layer.update()
    assert tuple(tie.matrix_world.translation) == pytest.approx((1.0, 2.0, 3.0))
    assert tie.users_collection[0].name == "Tie Points"
    assert Vector(tie.location) == Vector((1.0, 2.0, 3.0))


def test_measure_tie_points_with_the_cameras_held(api, tmp_image):
    """Cameras solved photo by photo (Solve); a tie point picked afterwards is measured at once."""
    cams, truths = make_block(api, tmp_image)
    for cam in cams:
        api.solve(cam)
    assert not bpy.ops.resect.measure_tie_points.poll()  # no tie point yet
    exact, noisy = (0.3, -0.4, 0.5), (-0.5, 0.6, -0.2)
    rng = np.random.default_rng(7)
    tie_exact = api.add_tie_point("Exact")
    tie_noisy = api.add_tie_point("Noisy")
    for cam, (station, rot) in zip(cams, truths):
        api.add_image_point(cam, tie_exact, pixel(station, rot, exact))
        u, v = pixel(station, rot, noisy)
        api.add_image_point(cam, tie_noisy, (u + rng.normal(0, 0.5), v + rng.normal(0, 0.5)))
    bpy.context.view_layer.update()
    cameras_before = [cam.matrix_world.copy() for cam in cams]
    assert bpy.ops.resect.measure_tie_points.poll()
    assert bpy.ops.resect.measure_tie_points("EXEC_DEFAULT", True) == {"FINISHED"}
    assert [cam.matrix_world for cam in cams] == cameras_before  # held
    assert np.max(np.abs(world(api, tie_exact) - exact)) < 1e-5
    pc = tie_noisy.photo_control
    assert pc.placed and pc.has_std_error
    std = np.array(pc.std_error)
    err = world(api, tie_noisy) - noisy
    assert np.all(std > 1e-4) and np.all(std < 0.05), std
    assert np.all(np.abs(err) < 4.0 * std), (err, std)
    measured = api.measure_tie_points()
    assert set(measured) == {"Exact", "Noisy"}
    assert measured["Noisy"][2] > 20.0  # intersection angle, degrees


def test_measure_is_refused_without_two_solved_photos(api, tmp_image):
    cams, truths = make_block(api, tmp_image, n_photos=2)
    add_ties(api, cams, truths)
    api.solve(cams[0])
    before = snapshot()
    assert not bpy.ops.resect.measure_tie_points.poll()
    with pytest.raises(api.ResectionError, match="two or more solved photos"):
        api.measure_tie_points()
    assert snapshot() == before


def _linked_block(api, tmp_image, tmp_path, local_cameras):
    """Two solved photos and a tie point picked in both, saved and linked into a new file; with
    `local_cameras` the photo matches are made local again (only the points stay linked)."""
    cams, truths = make_block(api, tmp_image, n_photos=2)
    for cam in cams:
        api.solve(cam)
    add_ties(api, cams, truths, points=TIES[:1])
    library = str(tmp_path / "block_library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=library)
    api = reset()
    with bpy.data.libraries.load(library, link=True) as (source, target):
        target.objects = list(source.objects)
    for obj in target.objects:
        bpy.context.scene.collection.objects.link(obj)
    cams = sorted((o for o in bpy.context.scene.objects if o.type == "CAMERA"), key=lambda o: o.name)
    if local_cameras:
        cams = [cam.make_local() for cam in cams]
        for cam in cams:
            cam.data = cam.data.make_local()
    assert all((cam.library is None) == local_cameras for cam in cams)
    bpy.context.scene.camera = cams[0]
    return cams


@pytest.mark.parametrize("local_cameras", [False, True])
def test_solve_block_and_measure_are_greyed_out_on_a_linked_block_saying_why(
    api, tmp_image, tmp_path, local_cameras
):
    """Linked photo matches cannot be placed, linked tie points not moved: both buttons greyed out
    with the reason (the tooltip), and the operators refuse it the same when run anyway."""
    cams = _linked_block(api, tmp_image, tmp_path, local_cameras)
    if local_cameras:
        block_why = "The tie point 'Tie0' is linked from a library and cannot be moved"
        measure_why = "The tie points Tie0 are linked from a library and cannot be moved"
    else:
        block_why = measure_why = (
            f"The camera '{cams[0].name}' is linked from the library 'block_library.blend' and cannot be "
            "changed: make it local (Object > Relations > Make Local) first"
        )
    before = snapshot()
    for operator, why in (("solve_block", block_why), ("measure_tie_points", measure_why)):
        op = getattr(bpy.ops.resect, operator)
        assert not op.poll(), operator
        with pytest.raises(RuntimeError) as info:
            op("EXEC_DEFAULT", True)
        assert str(info.value).strip() == f"Operator bpy.ops.resect.{operator}.poll() {why}"
    # The click-time guards behind them (a script calling past the buttons).
    with pytest.raises(api.ResectionError, match=re.escape(why[1:])):
        api.measure_tie_points()
    assert snapshot() == before


def test_photos_of_one_exif_camera_and_focal_length_join_one_lens_group(api, jpeg):  # noqa: F811
    tags = camera_tags(focal=(24, 1), make="NIKON CORPORATION", model="NIKON D7000")
    a = api.new_photo_match(jpeg(320, 240, app1(tiff_bytes(*tags)), name="a.jpg"))
    b = api.new_photo_match(jpeg(320, 240, app1(tiff_bytes(*tags)), name="b.jpg"))
    zoomed = camera_tags(focal=(35, 1), make="NIKON CORPORATION", model="NIKON D7000")
    c = api.new_photo_match(jpeg(320, 240, app1(tiff_bytes(*zoomed)), name="c.jpg"))
    canon = api.new_photo_match(jpeg(320, 240, app1(tiff_bytes(*camera_tags(f35=28))), name="d.jpg"))
    bare = api.new_photo_match(jpeg(320, 240, name="e.jpg"))
    assert (
        a.photo_match.lens_group == b.photo_match.lens_group == "NIKON CORPORATION NIKON D7000 24 mm 320x240"
    )
    assert c.photo_match.lens_group == "NIKON CORPORATION NIKON D7000 35 mm 320x240"
    assert canon.photo_match.lens_group == "Canon EOS 5D 28 mm (35 mm equivalent) 320x240"
    assert bare.photo_match.lens_group == ""  # no EXIF: a lens of its own


def _panel_labels(api):
    from types import SimpleNamespace

    ui = module(api, "ui")
    log = []
    ui.PhotoMatchPanel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    return log


def test_panel_shows_the_block_buttons_the_tie_point_and_a_distance(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    ties = add_ties(api, cams, truths)
    bpy.context.view_layer.objects.active = cams[0]
    log = _panel_labels(api)
    for op in ("resect.solve_block", "resect.new_tie_point", "resect.measure_tie_points"):
        assert ("operator", op) in log
    assert ("prop", "lens_group") in log
    bpy.context.view_layer.objects.active = ties[0]
    labels = [t for kind, t in _panel_labels(api) if kind == "label"]
    # Wrapped in full over lines that fit the default sidebar (about 42 characters).
    assert "Not solved yet: pick it in two photos, then Solve Block" in " ".join(labels)
    assert "Not solved yet: pick it in two photos, then Solve Block" not in labels
    rng = np.random.default_rng(2)
    for cam in cams:
        for p in cam.photo_match.points:
            p.image = (p.image[0] + rng.normal(0, 0.3), p.image[1] + rng.normal(0, 0.3))
    api.solve_block()
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in (ties[0], ties[1]))
    bpy.context.view_layer.objects.active = ties[0]
    labels = [t for kind, t in _panel_labels(api) if kind == "label"]
    x, y, z = world(api, ties[0])
    e = ties[0].photo_control.std_error
    assert f"X {x:.4f} \u00b1 {e[0]:.4f}" in labels, labels
    assert f"Z {z:.4f} \u00b1 {e[2]:.4f}" in labels
    length, err = module(api, "block").distance(ties[0], ties[1], bpy.context.scene)
    assert any(
        t.startswith("Distance Tie0 - Tie1: ") and f"{length:.4f} \u00b1 {err:.4f}" in t for t in labels
    )


def test_a_photo_match_without_pairs_is_left_out_and_tie_pairs_are_not_exported(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    empty = api.new_photo_match(tmp_image(*SIZE, name="unused.png"))
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
    empty = bpy.data.objects[empty.name]  # after an undo push, references are looked up again
    assert not empty.photo_match.has_result
    assert all(bpy.data.objects[c].photo_match.has_result for c in ("photo0 Camera", "photo1 Camera"))
    text = module(api, "photo_setup").export_pairs(bpy.context, bpy.data.objects["photo0 Camera"])
    assert "CP0" in text and "Tie" not in text


def test_a_photo_match_with_every_pair_disabled_is_told_to_enable_them(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    off = cams[2]
    for pair in off.photo_match.points:  # unticked in the list, one by one
        pair.enabled = False
    bpy.context.view_layer.update()
    before, names = np.array(off.matrix_world), [c.name for c in cams]
    result = api.solve_block()
    entry = next(p for p in result["photos"] if p["name"] == names[2])
    assert entry["oriented"] is False
    told = [w for w in result["warnings"] if f"photo {names[2]} is not connected" in w]
    assert len(told) == 1 and "none of its points takes part" in told[0] and "enable them" in told[0]
    assert np.array_equal(np.array(bpy.data.objects[names[2]].matrix_world), before)
    assert all(bpy.data.objects[n].photo_match.has_result for n in names[:2])


def test_a_block_with_every_control_pair_disabled_is_refused_saying_to_enable_them(api, tmp_image):
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    for cam in cams:
        for pair in cam.photo_match.points:
            pair.enabled = pair.control_point.photo_control.is_tie
    message = refused_once()
    assert "every control point picked in the photos is disabled" in message
    assert "enable at least 3 of them" in message


def test_a_photo_match_with_in_block_off_is_left_out_of_the_block_saying_so(api, tmp_image, capfd):
    """In Block unticked on one photo: Solve Block places the others and says which it left out; a
    hidden photo match still takes part, and the report says so; with one photo left, it is greyed out."""
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    names = [cam.name for cam in cams]
    log = _panel_labels(api)
    assert log.count(("prop", "in_block")) == 3  # a checkbox on each photo match's row
    cams[2].photo_match.in_block = False
    cams[1].hide_set(True)
    bpy.context.view_layer.update()
    before = np.array(cams[2].matrix_world)
    capfd.readouterr()
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
    out = capfd.readouterr().out
    assert f"Left out (In Block off): {names[2]}" in out, out
    assert f"In the block though hidden in the viewport: {names[1]}" in out, out
    assert "Block solved: 2 of 3 photo match(es) placed" in out, out
    left = bpy.data.objects[names[2]]
    assert not left.photo_match.has_result
    assert np.array_equal(np.array(left.matrix_world), before)
    for name, (station, _) in zip(names[:2], truths[:2]):
        cam = bpy.data.objects[name]
        assert cam.photo_match.has_result
        assert np.max(np.abs(np.array(cam.matrix_world)[:3, 3] - station)) < 1e-5
    bpy.data.objects[names[1]].photo_match.in_block = False
    assert not bpy.ops.resect.solve_block.poll()
    before = snapshot()
    with pytest.raises(RuntimeError, match=r"two or more photo matches with In Block ticked \(1 of 3\)"):
        bpy.ops.resect.solve_block("EXEC_DEFAULT", True)
    assert snapshot() == before


def test_measure_tie_points_leaves_out_a_photo_with_in_block_off(api, tmp_image, capfd):
    """A tie point picked far off in one photo: measured with that photo left out of the block, it is
    where the other two photos put it."""
    cams, truths = make_block(api, tmp_image)
    for cam in cams:
        api.solve(cam)
    xyz = (0.3, -0.4, 0.5)
    tie = api.add_tie_point("Tie")
    for k, (cam, (station, rot)) in enumerate(zip(cams, truths)):
        u, v = pixel(station, rot, xyz)
        api.add_image_point(cam, tie, (u + 40.0, v - 30.0) if k == 2 else (u, v))
    cams[2].photo_match.in_block = False
    bpy.context.view_layer.update()
    capfd.readouterr()
    assert bpy.ops.resect.measure_tie_points("EXEC_DEFAULT", True) == {"FINISHED"}
    assert f"Left out (In Block off): {cams[2].name}" in capfd.readouterr().out
    assert np.max(np.abs(world(api, bpy.data.objects["Tie"]) - xyz)) < 1e-4
    bpy.data.objects[cams[2].name].photo_match.in_block = True
    bpy.context.view_layer.update()
    assert bpy.ops.resect.measure_tie_points("EXEC_DEFAULT", True) == {"FINISHED"}
    assert np.max(np.abs(world(api, bpy.data.objects["Tie"]) - xyz)) > 1e-3  # the far-off pick counts


def test_measure_is_not_broken_by_a_tie_point_taken_out_of_the_scene(api, tmp_image):
    """A tie point's Empty unlinked from its collection (still paired, still in bpy.data). Before: a
    KeyError in Measure Tie Points' poll, on every redraw of the panel."""
    cams, truths = make_block(api, tmp_image)
    ties = add_ties(api, cams, truths)
    for cam in cams:
        api.solve(cam)
    bpy.data.collections["Tie Points"].objects.unlink(ties[0])
    assert ties[0].name not in bpy.context.scene.objects
    assert bpy.ops.resect.measure_tie_points.poll()  # no traceback; the read says what is wrong
    before = snapshot()
    with pytest.raises(RuntimeError, match="not in the scene"):
        bpy.ops.resect.measure_tie_points("EXEC_DEFAULT", True)
    assert snapshot() == before


@pytest.mark.parametrize("kind", ["constraint", "zero-scale parent"])
def test_a_tie_point_that_cannot_stay_where_the_block_puts_it_is_refused(api, tmp_image, kind):
    """Before: "Block solved", the point placed with its standard errors, yet shown at x = -5 by a
    Limit Location constraint or at 0, 0, 0 under a parent scaled to zero (and exported there)."""
    cams, truths = make_block(api, tmp_image)
    ties = add_ties(api, cams, truths)
    tie = ties[0]
    if kind == "constraint":
        limit = tie.constraints.new("LIMIT_LOCATION")
        limit.use_max_x, limit.max_x = True, -5.0
        words = f"the tie point '{tie.name}' has constraints ('{limit.name}' (Limit Location))"
    else:
        parent = bpy.data.objects.new("Holder", None)
        bpy.context.scene.collection.objects.link(parent)
        tie.parent, parent.scale = parent, (0.0, 0.0, 0.0)
        words = f"the tie point '{tie.name}''s parent 'Holder' has a zero scale"
    bpy.context.view_layer.update()
    before = snapshot()
    with pytest.raises(RuntimeError, match=re.escape(words)):
        bpy.ops.resect.solve_block("EXEC_DEFAULT", True)
    assert snapshot() == before


def test_an_animated_tie_point_is_keyframed_where_the_block_puts_it(api, tmp_image):
    """Before: placed, then a frame change took it back to its keyed location (0, 0, 0)."""
    cams, truths = make_block(api, tmp_image)
    ties = add_ties(api, cams, truths)
    ties[0].keyframe_insert("location", frame=1)
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
    scene = bpy.context.scene
    scene.frame_set(2)
    scene.frame_set(1)
    tie = bpy.data.objects[ties[0].name]
    assert np.max(np.abs(np.array(tie.matrix_world.translation) - TIES[0])) < 1e-5


def test_a_duplicated_photo_match_is_refused_by_solve_block_naming_both(api, tmp_image):
    """A photo match duplicated (its photo and pairs twice). Before: solved, every ray counted twice
    (the standard errors too small by sqrt 2), without a word; In Block unticked on the copy solves."""
    cams, truths = make_block(api, tmp_image)
    add_ties(api, cams, truths)
    copy = cams[0].copy()
    bpy.context.scene.collection.objects.link(copy)
    bpy.context.view_layer.update()
    before = snapshot()
    with pytest.raises(
        RuntimeError, match=re.escape(f"'{cams[0].name}' and '{copy.name}' show the same photo")
    ):
        bpy.ops.resect.solve_block("EXEC_DEFAULT", True)
    assert snapshot() == before
    copy.photo_match.in_block = False
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
