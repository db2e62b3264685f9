# SPDX-License-Identifier: GPL-3.0-or-later
"""Import COLMAP Model on the installed extension, and the block's exports to COLMAP and ODM.

The model is a synthetic building (synth/block_scenes.py) written with its true poses, lens and tie
points by the core's COLMAP writer of this checkout (tests/core/test_block_colmap.py checks that writer
against pycolmap's own reader; pycolmap needs numpy 2, which bpy 5.0 does not have). The operator
reads it with the installed extension; the cameras are checked against the truth of the generator and
against Blender's own projection, and again after Solve Block with the control from a gcp_list.txt.
"""

import importlib
from pathlib import Path

import addon_utils
import bpy
import numpy as np
import pytest

from core.formats import colmap_text, odm_export
from synth import block_scenes
from tests.blender import helpers
from tests.blender.env import MODULE, ROOT, reset
from tests.blender.test_editor import _Recorder
from tests.blender.test_mistakes import assert_refused, snapshot

CRS = "EPSG:32633"


def make_model(
    tmp_path, tmp_image, k=(0.0, 0.0, 0.0), missing=(5,), n_ties=60, offset=(0.0, 0.0, 0.0), n_photos=6
):
    """The building block written as a COLMAP model in tmp/sparse/0 with its photos in tmp/images
    (COLMAP's layout), but for the photos `missing`; `offset` moves the whole block (georeferenced
    coordinates). Returns (block, adjust_json input, model folder)."""
    blk = block_scenes.building(np.random.default_rng(3), n_photos=n_photos, n_ties=n_ties)
    blk.stations = blk.stations + offset
    blk.world = blk.world + offset
    blk.k = k
    blk.project()
    data = blk.to_json()
    images = tmp_path / "images"
    images.mkdir()
    for i, photo in enumerate(data["photos"]):
        photo["name"] = f"IMG_{i}.png"
        if i not in missing:
            Path(tmp_image(*map(int, block_scenes.SIZE), name=photo["name"])).rename(images / photo["name"])
    # The control points are not 3D points of the model: their picks are written with ID -1,
    # as COLMAP writes a feature without a point, and come back through the gcp_list.txt.
    truth = blk.true_result(data, keep=lambda name: name[0] == "T")
    folder = tmp_path / "sparse" / "0"
    colmap_text.write(data, truth, folder)
    return blk, data, folder


def import_model(path, **props):
    assert bpy.ops.resect.import_colmap("EXEC_DEFAULT", True, filepath=str(path), **props) == {"FINISHED"}
    return sorted(
        (o for o in bpy.data.objects if o.type == "CAMERA"),
        key=lambda o: o.get("photo_resection_colmap_name"),
    )


def pose_error(cam, blk, i):
    mw = np.array(cam.matrix_world)
    return np.abs(mw[:3, 3] - blk.stations[i]).max(), np.abs(mw[:3, :3] - blk.rotations[i]).max()


def test_a_binary_model_imports_as_its_text_form(api):
    """COLMAP's default output is binary: pycolmap's binary and text writes of one model
    (tests/data/colmap_binary) give the same photo matches, picks and tie points."""
    data = ROOT / "tests" / "data" / "colmap_binary"
    imported = {}
    for form, path in (("bin", data / "bin"), ("txt", data / "text" / "cameras.txt")):
        reset()
        cams = import_model(path)
        imported[form] = [
            (
                c["photo_resection_colmap_name"],
                tuple(map(tuple, c.matrix_world)),
                [(p.control_point.name, tuple(p.image)) for p in c.photo_match.points],
            )
            for c in cams
        ]
        ties = sorted(o.name for o in bpy.data.objects if o.type == "EMPTY")
        imported[form].append(ties)
    assert len(imported["bin"]) == 5 and len(imported["bin"][-1]) > 40
    assert imported["bin"] == imported["txt"]


def test_each_image_becomes_a_photo_match_at_colmap_pose_with_its_tie_points(api, tmp_path, tmp_image):
    blk, data, folder = make_model(tmp_path, tmp_image)
    cams = import_model(folder / "cameras.txt")
    scene = bpy.context.scene
    assert [c["photo_resection_colmap_name"] for c in cams] == [p["name"] for p in data["photos"]]
    assert scene.camera == cams[0]
    assert (scene.render.resolution_x, scene.render.resolution_y) == (1200, 800)
    assert {c.photo_match.lens_group for c in cams} == {"COLMAP camera 1"}
    ties = bpy.data.collections["Tie Points"].objects
    seen = {p["name"] for photo in data["photos"] for p in photo["points"] if p["name"][0] == "T"}
    assert len(ties) == len(seen)
    for i, cam in enumerate(cams):
        pm = cam.photo_match
        dx, dr = pose_error(cam, blk, i)
        assert dx < 1e-5 and dr < 1e-6  # float32 in Blender, 22 m from the origin
        assert not pm.solve_focal and not pm.use_image_centre
        # The panel names where the held lens came from (it said "EXIF" before).
        model_text = importlib.import_module(f"{MODULE}.addon.focal_policy").model_text(cam)
        assert model_text == f"Focal {cam.data.lens:.1f} mm: fixed (COLMAP)"
        assert pm.focal_source == "from the COLMAP model"
        assert tuple(pm.principal_point) == pytest.approx(data["lenses"][0]["principal_point"])
        picks = [p for p in data["photos"][i]["points"] if p["name"][0] == "T"]
        assert len(pm.points) == len(picks) > 10
        # Blender's own projection of every tie point's Empty lands on its pick: the frames, the
        # lens and the principal point (the shift) were converted right.
        assert helpers.max_reprojection_px(scene, cam, api) < 1e-3
        size = tuple(pm.image.size)
        assert size == (1200, 800)
        assert (pm.image.source == "GENERATED") == (i == 5)  # the missing photo: a blank of its size
    assert all(o.photo_control.is_tie and o.photo_control.placed for o in ties)


def test_solve_block_after_the_import_finds_the_true_cameras_and_the_exports_read_back(
    api, tmp_path, tmp_image, capsys
):
    k = (-0.05, 0.01, 0.0)
    blk, data, folder = make_model(tmp_path, tmp_image, k=k)
    assert (folder / "cameras.txt").read_text().splitlines()[-1].split()[1] == "RADIAL"
    cams = import_model(folder, refine_lenses=True)
    for cam in cams:
        assert (cam.photo_match.k1, cam.photo_match.k2) == pytest.approx(k[:2], rel=1e-6)
        assert cam.photo_match.solve_k1 and cam.photo_match.solve_k2 and not cam.photo_match.solve_k3
    gcp = tmp_path / "gcp_list.txt"
    gcp.write_text(odm_export.odm_gcp_text(data, CRS))
    assert bpy.ops.resect.import_gcp_list("EXEC_DEFAULT", True, filepath=str(gcp)) == {"FINISHED"}
    for cam in cams:  # moved away from COLMAP's poses: Solve Block must find them again
        cam.location = (0.0, -30.0, 5.0)
    assert bpy.ops.resect.solve_block("EXEC_DEFAULT", True) == {"FINISHED"}
    for i, cam in enumerate(cams):
        dx, dr = pose_error(cam, blk, i)
        assert dx < 1e-5 and dr < 1e-6
        # The lens is solved from picks held in float32 (about 6e-5 px at 1200 px).
        assert cam.photo_match.k1 == pytest.approx(k[0], abs=1e-5)
        assert cam.data.lens / cam.data.sensor_width * 1200 == pytest.approx(blk.focal, rel=1e-6)

    out = tmp_path / "export"
    assert bpy.ops.resect.export_block_colmap("EXEC_DEFAULT", filepath=str(out)) == {"FINISHED"}
    back, colmap = colmap_text.read(out)
    assert sorted(colmap["photos"]) == sorted(p["name"] for p in data["photos"])
    for i, photo in enumerate(data["photos"]):
        pose = colmap["photos"][photo["name"]]
        assert np.abs(np.array(pose["position"]) - blk.stations[i]).max() < 1e-5
        assert np.abs(np.array(pose["rotation"]) - blk.rotations[i]).max() < 1e-6
    assert back["lenses"][0]["distortion"]["k1"] == pytest.approx(k[0], abs=1e-5)
    # Control and tie points are 3D points with their tracks: every pick but none is lost.
    assert sum(len(p["points"]) for p in back["photos"]) == sum(len(p["points"]) for p in data["photos"])

    out_gcp = tmp_path / "again" / "gcp_list.txt"
    out_gcp.parent.mkdir()
    assert bpy.ops.resect.export_gcp_list("EXEC_DEFAULT", filepath=str(out_gcp), crs=CRS) == {"FINISHED"}
    assert out_gcp.read_text().splitlines()[0] == CRS
    wrote, given = _gcp_rows(out_gcp), _gcp_rows(gcp)
    assert wrote.keys() == given.keys()
    for key, (xyz, uv) in given.items():
        assert wrote[key][0] == xyz  # the surveyed position, exactly
        assert np.abs(np.subtract(wrote[key][1], uv)).max() < 1e-4  # picks are float32 in Blender
    # A system in feet without heights: ODM would take these heights for metres, and the export says so.
    capsys.readouterr()
    feet = tmp_path / "feet.txt"
    assert bpy.ops.resect.export_gcp_list("EXEC_DEFAULT", filepath=str(feet), crs="epsg:2263") == {"FINISHED"}
    assert feet.read_text().splitlines()[0] == "EPSG:2263"  # ODM's spelling
    assert "Warning: the heights are in US survey feet (1200/3937 m) as the positions are, but ODM" in (
        capsys.readouterr().out
    )


def _gcp_rows(path):
    """{(image, point): ((x, y, z), (u, v))} of a gcp_list.txt."""
    rows = {}
    for line in path.read_text().splitlines()[1:]:
        *numbers, image, name = line.split()
        values = [float(v) for v in numbers]
        rows[image, name] = (tuple(values[:3]), tuple(values[3:]))
    return rows


def _cameras_line(folder, fields):
    path = folder / "cameras.txt"
    lines = path.read_text().splitlines()
    lines[-1] = " ".join(fields)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "model",
    [
        "SIMPLE_RADIAL {f} {cx} {cy} {k1}",
        "RADIAL {f} {cx} {cy} {k1} 0",
        "OPENCV {f} {f} {cx} {cy} {k1} 0 0 0",
        "FULL_OPENCV {f} {f} {cx} {cy} {k1} 0 0 0 0 0 0 0",
    ],
)
def test_the_radial_camera_models_give_the_same_lens(api, tmp_path, tmp_image, model):
    blk, data, folder = make_model(tmp_path, tmp_image, k=(-0.05, 0.0, 0.0))
    cx, cy = data["lenses"][0]["principal_point"]
    line = model.format(f=blk.focal, cx=cx, cy=cy, k1=-0.05)
    _cameras_line(folder, ["1", line.split()[0], "1200", "800", *line.split()[1:]])
    cams = import_model(folder)
    for cam in cams:
        pm = cam.photo_match
        assert (pm.k1, pm.k2, pm.k3) == pytest.approx((-0.05, 0.0, 0.0), abs=1e-9)
        assert cam.data.lens / cam.data.sensor_width * 1200 == pytest.approx(blk.focal, rel=1e-6)
        assert tuple(pm.principal_point) == pytest.approx((cx, cy))


def test_a_fisheye_camera_no_image_uses_does_not_stop_the_import(api, tmp_path, tmp_image):
    """COLMAP keeps the cameras of images it did not register: a fisheye among them is no reason to
    refuse the photos of the lens it could (before: Nothing imported, camera 2 has the model ...)."""
    blk, data, folder = make_model(tmp_path, tmp_image)
    with open(folder / "cameras.txt", "a") as f:
        f.write("2 OPENCV_FISHEYE 1920 1080 800 800 960 540 0.01 0 0 0\n")
    cams = import_model(folder)
    assert len(cams) == len(data["photos"])
    assert {c.photo_match.lens_group for c in cams} == {"COLMAP camera 1"}
    for i, cam in enumerate(cams):
        dx, dr = pose_error(cam, blk, i)
        assert dx < 1e-5 and dr < 1e-6


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ("OPENCV 1100 1100 612 408 -0.05 0 0.001 0", "tangential"),
        ("PINHOLE 1100 1090 612 408", "fx != fy"),
        ("SIMPLE_PINHOLE 0 612 408", "positive"),
        ("SIMPLE_PINHOLE 1100 612", "expected 5 numbers, got 4"),
    ],
)
def test_a_lens_the_add_on_cannot_hold_is_refused_by_name(api, tmp_path, tmp_image, line, words):
    _, _, folder = make_model(tmp_path, tmp_image)
    _cameras_line(folder, ["1", line.split()[0], "1200", "800", *line.split()[1:]])
    assert_refused(bpy.ops.resect.import_colmap, "Nothing imported", "camera", words, filepath=str(folder))


def test_georeferenced_coordinates_keep_their_precision_through_a_local_origin(api, tmp_path, tmp_image):
    offset = np.array([512345.0, 5412345.0, 240.0])
    blk, _, folder = make_model(tmp_path, tmp_image, offset=offset)
    cams = import_model(folder)
    scene = bpy.context.scene
    origin = np.array(scene["photo_resection_origin"])
    assert np.abs(origin - offset).max() < 100.0
    for i, cam in enumerate(cams):
        mw = np.array(cam.matrix_world)
        assert np.abs(mw[:3, 3] + origin - blk.stations[i]).max() < 1e-5
        assert np.abs(mw[:3, :3] - blk.rotations[i]).max() < 1e-6
        assert helpers.max_reprojection_px(scene, cam, api) < 1e-3


def test_a_second_import_keeps_its_own_tie_points_and_lens_group(api, tmp_path, tmp_image):
    _, _, folder = make_model(tmp_path, tmp_image)
    first = import_model(folder)
    photos = tmp_path / "elsewhere"
    (tmp_path / "images").rename(photos)
    assert bpy.ops.resect.import_colmap(
        "EXEC_DEFAULT", True, filepath=str(folder), image_folder=str(photos)
    ) == {"FINISHED"}
    second = [o for o in bpy.data.objects if o.type == "CAMERA" and o not in first]
    assert len(second) == 6
    assert {c.photo_match.lens_group for c in second} == {"COLMAP camera 1 (2)"}
    assert sum(c.photo_match.image.source == "GENERATED" for c in second) == 1  # found in image_folder
    for new, old in zip(sorted(second, key=lambda c: c.name), first):
        assert [p.name for p in new.photo_match.points] == [p.name for p in old.photo_match.points]
        assert not {p.control_point for p in new.photo_match.points} & {
            p.control_point for p in old.photo_match.points
        }


def test_an_unreadable_or_resized_photo_is_imported_with_a_warning(api, tmp_path, tmp_image, capsys):
    _, _, folder = make_model(tmp_path, tmp_image)
    (tmp_path / "images" / "IMG_1.png").write_bytes(b"not a PNG")
    Path(tmp_image(600, 400, name="half.png")).replace(tmp_path / "images" / "IMG_2.png")
    cams = import_model(folder)
    out = capsys.readouterr().out
    assert "IMG_1.png" in out and ("cannot be read" in out or "no pixels" in out)
    assert "another size than cameras.txt says (IMG_2.png)" in out
    blank = cams[1].photo_match.image
    assert blank.source == "GENERATED" and tuple(blank.size) == (1200, 800)
    assert len(bpy.data.images) == 6  # the unreadable file left no Image behind
    # The half-size photo: its picks (in cameras.txt's pixels) are scaled to it at the first solve.
    photo_size = importlib.import_module(f"{MODULE}.addon.photo_size")
    assert photo_size.picked_size(cams[2]) == (1200, 800) and tuple(cams[2].photo_match.image.size) == (
        600,
        400,
    )


def test_the_exports_refuse_what_colmap_or_odm_cannot_take(api, tmp_path, tmp_image):
    _, _, folder = make_model(tmp_path, tmp_image)
    import_model(folder)
    target = tmp_path / "gcp_list.txt"
    assert_refused(bpy.ops.resect.export_gcp_list, "coordinate system", filepath=str(target), crs="")
    assert_refused(
        bpy.ops.resect.export_gcp_list,
        "no photo has an image point of a control point",
        filepath=str(target),
        crs=CRS,
    )
    assert not target.exists()
    api = reset()
    for i in range(2):  # two photo matches never solved: their cameras stand nowhere yet
        cam = api.new_photo_match(tmp_image(400, 300, name=f"p{i}.png"))
        api.add_image_point(cam, api.add_tie_point(f"t{i}"), (10.0, 20.0))
    assert_refused(bpy.ops.resect.export_block_colmap, "Solve Block first", filepath=str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


def test_undo_gives_back_the_empty_scene_and_redo_the_import(api, tmp_path, tmp_image):
    _, _, folder = make_model(tmp_path, tmp_image)
    bpy.ops.ed.undo_push(message="before the import")
    before = snapshot()
    import_model(folder)
    after = snapshot()
    assert len(after["objects"]) > 60
    bpy.ops.ed.undo()
    assert snapshot() == before
    assert not [o for o in bpy.data.objects if o.type in {"CAMERA", "EMPTY"}]
    bpy.ops.ed.redo()
    assert snapshot() == after


def _edit(path, change):
    path.write_text(change(path.read_text()))


def _truncate(text):
    return text[: len(text) // 2]


def _last_images_cut(text):
    """images.txt cut at a line end, its last two images lost: only the tracks can tell."""
    lines = text.splitlines()
    return "\n".join(lines[:-4]) + "\n"


def _one_point_lost(text):
    lines = text.splitlines()
    return "\n".join(lines[:-1]) + "\n"


def _track_to_a_missing_image(text):
    lines = text.splitlines()
    lines[-1] += " 99 0"
    return "\n".join(lines) + "\n"


def _track_without_its_last_image(text):
    lines = text.splitlines()
    i = next(k for k in range(len(lines) - 1, -1, -1) if len(lines[k].split()) >= 12)
    lines[i] = " ".join(lines[i].split()[:-2])
    return "\n".join(lines) + "\n"


def _nan_point(text):
    lines = text.splitlines()
    fields = lines[-1].split()
    fields[2] = "nan"
    lines[-1] = " ".join(fields)
    return "\n".join(lines) + "\n"


def _first_image(text, change):
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    lines[i] = change(lines[i].split())
    return "\n".join(lines) + "\n"


def _zero_quaternion(text):
    return _first_image(text, lambda f: " ".join([f[0], "0", "0", "0", "0", *f[5:]]))


def _nan_quaternion(text):
    return _first_image(text, lambda f: " ".join([f[0], "NaN", *f[2:]]))


def _image_twice(text):
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    return "\n".join(lines + lines[i : i + 2]) + "\n"


HOSTILE = {
    "zero quaternion": ("images.txt", _zero_quaternion, ("zero quaternion",)),
    "an image twice": ("images.txt", _image_twice, ("IMG_0.png) twice",)),
    "truncated images.txt": ("images.txt", _truncate, ("images.txt",)),
    "images.txt cut at a line end": ("images.txt", _last_images_cut, ("which images.txt lacks",)),
    "a point lost from points3D.txt": ("points3D.txt", _one_point_lost, ("which points3D.txt lacks",)),
    "unknown camera model": ("cameras.txt", lambda t: t.replace("SIMPLE_PINHOLE", "FOV"), ("model FOV",)),
    "fx != fy": (
        "cameras.txt",
        lambda t: t.replace("SIMPLE_PINHOLE 1200 800 1100.0", "PINHOLE 1200 800 1100.0 1101.0"),
        ("fx != fy",),
    ),
    "track naming a missing image": ("points3D.txt", _track_to_a_missing_image, ("names image 99",)),
    "a track short of an image": ("points3D.txt", _track_without_its_last_image, ("leaves the image out",)),
    "NaN in points3D.txt": ("points3D.txt", _nan_point, ("points3D.txt line", "finite")),
    "NaN in a quaternion": ("images.txt", _nan_quaternion, ("images.txt line", "finite")),
    "no points3D.txt": ("points3D.txt", None, ("points3D.txt missing",)),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_bad_model_is_refused_with_one_message_and_the_scene_untouched(api, tmp_path, tmp_image, case):
    name, change, words = HOSTILE[case]
    _, _, folder = make_model(tmp_path, tmp_image)
    if change is None:
        (folder / name).unlink()
    else:
        _edit(folder / name, change)
    assert_refused(bpy.ops.resect.import_colmap, "Nothing imported", *words, filepath=str(folder))


def test_a_path_that_does_not_exist_is_refused(api, tmp_path, tmp_image):
    assert_refused(bpy.ops.resect.import_colmap, "does not exist", filepath=str(tmp_path / "nowhere" / "x"))
    _, _, folder = make_model(tmp_path, tmp_image)
    assert_refused(
        bpy.ops.resect.import_colmap,
        "photo folder",
        filepath=str(folder),
        image_folder=str(tmp_path / "nope"),
    )


def test_the_panel_and_the_file_menus_offer_the_import_and_the_exports(api, tmp_path, tmp_image):
    from types import SimpleNamespace

    ui = importlib.import_module(f"{MODULE}.addon.ui")
    log = []
    ui.PhotoMatchPanel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    assert ("operator", "resect.import_colmap") in log
    assert ("operator", "resect.export_block_colmap") not in log  # no block yet
    _, _, folder = make_model(tmp_path, tmp_image)
    import_model(folder)
    log = []
    ui.PhotoMatchPanel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    assert ("operator", "resect.export_block_colmap") in log and ("operator", "resect.export_gcp_list") in log
    assert sum(entry == ("operator", "resect.activate_photo_match") for entry in log) == 6
    assert ("operator", "resect.find_photo_match") not in log
    menus = (bpy.types.TOPBAR_MT_file_import, bpy.types.TOPBAR_MT_file_export)
    for menu, fn in zip(menus, (ui.menu_import, ui.menu_export)):
        assert fn in menu._dyn_ui_initialize()
    addon_utils.disable(MODULE, default_set=True)
    for menu, fn in zip(menus, (ui.menu_import, ui.menu_export)):
        assert fn not in menu._dyn_ui_initialize()


def test_many_photo_matches_are_found_by_name_instead_of_listed(api, tmp_path, tmp_image):
    from types import SimpleNamespace

    _, _, folder = make_model(tmp_path, tmp_image, n_photos=16, missing=range(16))
    cams = import_model(folder)
    ui = importlib.import_module(f"{MODULE}.addon.ui")
    log = []
    ui.PhotoMatchPanel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    assert ("operator", "resect.find_photo_match") in log
    assert sum(entry == ("operator", "resect.activate_photo_match") for entry in log) == 1  # the active one
    assert ("label", "Photo matches: 16") in log
    target = cams[7]
    assert bpy.ops.resect.find_photo_match("EXEC_DEFAULT", True, camera=target.name) == {"FINISHED"}
    assert bpy.context.scene.camera == target and bpy.context.view_layer.objects.active == target


def test_the_scripting_api_imports_and_exports_without_replacing_by_surprise(api, tmp_path, tmp_image):
    blk, data, folder = make_model(tmp_path, tmp_image)
    with pytest.raises(api.ResectionError, match="does not exist"):
        api.import_colmap(tmp_path / "nowhere")
    out = api.import_colmap(folder, image_folder=tmp_path / "images")
    assert len(out["cameras"]) == 6 and len(out["tie_points"]) == len(
        bpy.data.collections["Tie Points"].objects
    )
    assert any("IMG_5.png" in w for w in out["warnings"])  # the photo file that is missing
    gcp = tmp_path / "gcp_list.txt"
    gcp.write_text(odm_export.odm_gcp_text(data, CRS))
    assert bpy.ops.resect.import_gcp_list("EXEC_DEFAULT", filepath=str(gcp)) == {"FINISHED"}
    with pytest.raises(api.ResectionError, match="already exists"):
        api.export_gcp_list(gcp, CRS)
    assert api.export_gcp_list(tmp_path / "new.txt", CRS).endswith("new.txt")
    written = api.export_block_colmap(tmp_path / "model")  # the imported cameras stand at COLMAP's poses
    assert len(written) == 3
    with pytest.raises(api.ResectionError, match="already holds a COLMAP model"):
        api.export_block_colmap(tmp_path / "model")
    _, colmap = colmap_text.read(tmp_path / "model")
    for i, photo in enumerate(data["photos"]):
        assert np.abs(np.array(colmap["photos"][photo["name"]]["position"]) - blk.stations[i]).max() < 1e-5
    assert len(api.export_block_colmap(tmp_path / "model", overwrite=True)) == 3


def test_colmaps_sparse_folder_or_a_rig_file_stands_for_its_model(api, tmp_path, tmp_image):
    """COLMAP writes its models to sparse/0, sparse/1, ...: choosing "sparse" takes its one model and
    names them when there are several; rigs and frames files (newer COLMAP) stand for their folder."""
    blk, _, folder = make_model(tmp_path, tmp_image)
    cams = import_model(tmp_path / "sparse")
    assert len(cams) == len(blk.stations)
    assert (
        max(pose_error(c, blk, int(c["photo_resection_colmap_name"][4:-4]))[0] for c in cams) < 1e-5
    )  # float32 in Blender
    reset()
    (folder.parent / "1").mkdir()
    (folder.parent / "1" / "cameras.bin").write_bytes(b"")
    assert_refused(
        bpy.ops.resect.import_colmap,
        "holds no COLMAP model",
        "0, 1",
        "choose one",
        filepath=str(folder.parent),
    )
    reset()
    data = ROOT / "tests" / "data" / "colmap_binary"
    assert len(import_model(data / "bin" / "frames.bin")) == 4
