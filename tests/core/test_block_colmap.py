# SPDX-License-Identifier: GPL-3.0-or-later
"""COLMAP models: an adjusted block written here is read by pycolmap's own reader (and its
projection lands on our predictions); a model written by pycolmap's writers (text and binary) is
read back here."""

import numpy as np
import pycolmap
import pytest

from core import ResectionError, adjust_json
from core.formats import colmap_text
from synth import block_scenes


@pytest.fixture(scope="module")
def adjusted():
    rng = np.random.default_rng(12)
    blk = block_scenes.building(rng, n_photos=6, n_ties=120)
    blk.k = (-0.05, 0.01, 0.0)
    blk.project()
    data = blk.to_json(rng, noise_px=0.3, solve={"distortion": ["k1", "k2"]})
    return data, adjust_json(data)


def _cam_to_world(image):
    m = image.cam_from_world().matrix()
    r_cv, t = m[:, :3], m[:, 3]
    return r_cv.T @ np.diag([1.0, -1.0, -1.0]), -r_cv.T @ t


def test_pycolmap_reads_the_block_and_projects_onto_our_predictions(adjusted, tmp_path):
    data, out = adjusted
    colmap_text.write(data, out, tmp_path)
    rec = pycolmap.Reconstruction()
    rec.read_text(str(tmp_path))
    assert rec.num_images() == 6 and rec.num_cameras() == 1
    cam = rec.cameras[1]
    lens = out["lenses"][0]
    assert cam.model_name == "RADIAL"
    assert np.allclose(
        cam.params,
        [lens["focal_length"], *lens["principal_point"], lens["distortion"]["k1"], lens["distortion"]["k2"]],
        rtol=1e-15,
    )
    by_name = {p["name"]: p for p in out["photos"]}
    picks = {p["name"]: p["points"] for p in data["photos"]}
    world = {p["name"]: np.array(p["world"]) for p in out["points"] if p["world"] is not None}
    checked = 0
    for image in rec.images.values():
        ours = by_name[image.name]
        rot, pos = _cam_to_world(image)
        assert np.abs(rot - np.array(ours["rotation"])).max() < 1e-12
        assert np.abs(pos - np.array(ours["position"])).max() < 1e-9
        residual = {r["name"]: np.array(r["image"]) for r in ours["residuals"]}
        for k, pt in enumerate(picks[image.name]):
            p2 = image.points2D[k]
            assert np.allclose(p2.xy, pt["image"], atol=1e-12)
            xyz = rec.points3D[p2.point3D_id].xyz
            assert np.allclose(xyz, world[pt["name"]], atol=1e-12)
            projected = cam.img_from_cam(image.cam_from_world() * xyz)
            assert np.allclose(projected, np.array(pt["image"]) - residual[pt["name"]], atol=1e-7)
            checked += 1
    assert checked == sum(len(p) for p in picks.values())
    tracks = {pid: len(p.track.elements) for pid, p in rec.points3D.items()}
    assert min(tracks.values()) >= 1 and max(tracks.values()) >= 3


@pytest.mark.parametrize("form", ["txt", "bin"])
def test_a_model_written_by_pycolmap_is_read_back(adjusted, tmp_path, form):
    data, out = adjusted
    colmap_text.write(data, out, tmp_path / "ours")
    rec = pycolmap.Reconstruction()
    rec.read_text(str(tmp_path / "ours"))
    (tmp_path / "theirs").mkdir()
    # pycolmap's own writers (with rigs and frames), text or binary (COLMAP's default output).
    (rec.write_text if form == "txt" else rec.write_binary)(str(tmp_path / "theirs"))
    block, colmap = colmap_text.read(tmp_path / "theirs")
    assert [p["name"] for p in block["photos"]] == sorted(p["name"] for p in data["photos"])
    lens = block["lenses"][0]
    assert lens["focal_length"] == pytest.approx(out["lenses"][0]["focal_length"], rel=1e-15)
    assert lens["distortion"]["k2"] == pytest.approx(out["lenses"][0]["distortion"]["k2"], rel=1e-15)
    for photo in out["photos"]:
        pose = colmap["photos"][photo["name"]]
        assert np.abs(np.array(pose["position"]) - photo["position"]).max() < 1e-9
        assert np.abs(np.array(pose["rotation"]) - photo["rotation"]).max() < 1e-12
    # The imported tie points carry the picks; with the control added back the block adjusts again.
    names = {int(k[1:]): k for k in colmap["points"]}
    ids = {p["name"]: i + 1 for i, p in enumerate(out["points"]) if p["world"] is not None}
    rename = {f"P{ids[n]}": n for n in ids}
    for photo in block["photos"]:
        for pt in photo["points"]:
            pt["name"] = rename[pt["name"]]
    assert names
    block["control_points"] = data["control_points"]
    block["lenses"][0]["name"] = "cam"
    block["lenses"][0]["solve"] = data["lenses"][0]["solve"]
    for photo in block["photos"]:
        photo["lens"] = "cam"
    again = adjust_json(block)
    assert again["sigma0"] == pytest.approx(out["sigma0"], rel=1e-9)
    assert again["redundancy"] == out["redundancy"]
    for photo in again["photos"]:
        assert np.abs(np.array(photo["position"]) - colmap["photos"][photo["name"]]["position"]).max() < 1e-8


def test_an_unsupported_camera_model_is_named(tmp_path):
    (tmp_path / "cameras.txt").write_text("1 OPENCV_FISHEYE 100 100 50 50 50 50 0 0 0 0\n")
    (tmp_path / "images.txt").write_text("")
    (tmp_path / "points3D.txt").write_text("")
    with pytest.raises(ResectionError, match="camera 1 has the model OPENCV_FISHEYE"):
        colmap_text.read(tmp_path)
    (tmp_path / "cameras.txt").unlink()
    with pytest.raises(ResectionError, match="cameras.txt missing"):
        colmap_text.read(tmp_path)


def test_an_existing_model_is_replaced_only_when_asked(adjusted, tmp_path):
    data, out = adjusted
    (tmp_path / "images.txt").write_text("# somebody's model\n", encoding="utf-8")
    with pytest.raises(ResectionError, match="already holds a COLMAP model"):
        colmap_text.write(data, out, tmp_path)
    assert (tmp_path / "images.txt").read_text(encoding="utf-8") == "# somebody's model\n"
    assert not (tmp_path / "cameras.txt").exists()
    colmap_text.write(data, out, tmp_path, overwrite=True)
    rec = pycolmap.Reconstruction()
    rec.read_text(str(tmp_path))
    assert rec.num_images() == 6
    (tmp_path / "file").write_text("x", encoding="utf-8")
    with pytest.raises(ResectionError, match="is a file"):
        colmap_text.write(data, out, tmp_path / "file")


def _varied_reconstruction():
    """A model built with pycolmap's API, as COLMAP leaves one: four camera models with ids not 1..n,
    image names with folders, blanks and non-ASCII letters, an image without points, an image id of
    2**31 - 1, a point id of 2**40, tracks from one image to all, a POINT2D without a 3D point."""
    rng = np.random.default_rng(3)
    rec = pycolmap.Reconstruction()
    cameras = [
        (7, "SIMPLE_RADIAL", [800.0, 320.0, 240.0, -0.02]),
        (42, "PINHOLE", [900.0, 900.0, 400.0, 300.0]),
        (1000, "OPENCV", [700.0, 700.0, 300.0, 200.0, 0.01, -0.003, 0.0, 0.0]),
        (3, "SIMPLE_PINHOLE", [500.0, 250.0, 250.0]),
    ]
    for cam_id, model, params in cameras:
        camera = pycolmap.Camera(camera_id=cam_id, model=model, width=640, height=480, params=params)
        rec.add_camera_with_trivial_rig(camera)
    names = ["sub/IMG 1.jpg", "a b/c d e.JPG", "plain.jpg", "ünï/фото.jpg", "none.jpg", "x" * 300]
    ids = [5, 17, 2**31 - 1, 99, 100, 101]
    for k, (image_id, name) in enumerate(zip(ids, names)):
        keypoints = rng.uniform(0, 480, size=(0 if name == "none.jpg" else 60, 2))
        image = pycolmap.Image(name=name, keypoints=keypoints, camera_id=cameras[k % 4][0], image_id=image_id)
        q = rng.normal(size=4)
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(q / np.linalg.norm(q)), rng.normal(size=3) * 10)
        rec.add_image_with_trivial_frame(image, pose)
    seen = [i for i in ids if rec.images[i].num_points2D()]
    for j in range(59):  # keypoint 59 of each image stays without a 3D point
        track = pycolmap.Track()
        for image_id in seen:
            if j == 0 or rng.random() < 0.5:
                track.add_element(image_id, j)
        if j == 3:
            point = pycolmap.Point3D()
            point.xyz, point.track = rng.normal(size=3), track
            rec.add_point3D_with_id(2**40, point)
        elif track.length():
            rec.add_point3D(rng.normal(size=3) * 5, track)
    return rec


@pytest.mark.parametrize("form", ["bin", "txt"])
def test_every_pose_point_and_pick_of_a_varied_model_is_pycolmaps(tmp_path, form):
    rec = _varied_reconstruction()
    (rec.write_binary if form == "bin" else rec.write_text)(str(tmp_path))
    block, colmap = colmap_text.read(tmp_path)
    assert len(colmap["photos"]) == 6 and f"P{2**40}" in colmap["points"]
    for image in rec.images.values():  # rec itself: pycolmap's text reader cuts names at a blank
        rot, pos = _cam_to_world(image)
        pose = colmap["photos"][image.name]
        assert np.abs(np.array(pose["rotation"]) - rot).max() < 1e-14
        assert np.abs(np.array(pose["position"]) - pos).max() < 1e-13
    assert colmap["points"] == {f"P{i}": list(p.xyz) for i, p in rec.points3D.items()}
    picks = {}
    for image in rec.images.values():
        first = {}
        for p2 in image.points2D:
            if p2.has_point3D():
                first.setdefault(f"P{p2.point3D_id}", list(p2.xy))
        if first:
            picks[image.name] = first
    assert {p["name"]: {q["name"]: q["image"] for q in p["points"]} for p in block["photos"]} == picks
    lenses = {lens["name"]: lens for lens in block["lenses"]}
    assert sorted(lenses) == ["camera 1000", "camera 3", "camera 42", "camera 7"]
    assert lenses["camera 1000"]["distortion"] == {"k1": 0.01, "k2": -0.003, "k3": 0.0}
    assert lenses["camera 42"]["focal_length"] == 900.0 and lenses["camera 42"]["principal_point"] == [
        400.0,
        300.0,
    ]


@pytest.mark.parametrize("form", ["bin", "txt"])
def test_a_track_that_leaves_out_an_image_seeing_its_point_is_refused_in_both_forms(tmp_path, form):
    # The image keeps the point on its POINTS2D; the point's track no longer names the image.
    rec = _varied_reconstruction()
    pid = next(i for i, p in rec.points3D.items() if p.track.length() >= 2)
    track = rec.points3D[pid].track
    image = rec.images[track.elements[-1].image_id]
    track.delete_element(track.length() - 1)
    (rec.write_binary if form == "bin" else rec.write_text)(str(tmp_path))
    with pytest.raises(ResectionError) as info:
        colmap_text.read(tmp_path)
    assert str(info.value) == (
        f"{tmp_path / f'images.{form}'}: image {image.name} sees the point {pid}, whose track in "
        f"points3D.{form} leaves the image out (are the files from one model?)"
    )


def test_the_text_and_binary_forms_of_one_model_read_alike(tmp_path):
    rec = _varied_reconstruction()
    (tmp_path / "txt").mkdir()
    (tmp_path / "bin").mkdir()
    rec.write_text(str(tmp_path / "txt"))
    rec.write_binary(str(tmp_path / "bin"))
    assert colmap_text.read(tmp_path / "txt") == colmap_text.read(tmp_path / "bin")


@pytest.mark.parametrize("model", [m for m in dir(pycolmap.CameraModelId) if m.isupper() and m != "INVALID"])
def test_every_camera_model_of_a_binary_model_is_read_or_refused_by_name(tmp_path, model):
    rec = pycolmap.Reconstruction()
    camera = pycolmap.Camera.create_from_model_name(1, model, 500.0, 640, 480)
    rec.add_camera_with_trivial_rig(camera)
    rec.add_image_with_trivial_frame(
        pycolmap.Image(name="a.jpg", camera_id=1, image_id=1), pycolmap.Rigid3d()
    )
    rec.write_binary(str(tmp_path))
    if model in colmap_text.MODELS:
        assert colmap_text.read(tmp_path)[1]["photos"]["a.jpg"]["position"] == [0.0, 0.0, 0.0]
    else:
        with pytest.raises(ResectionError, match=f"the model {model}, which has no exact form here"):
            colmap_text.read(tmp_path)


def test_a_rig_of_two_cameras_gives_each_image_its_own_pose(tmp_path):
    """COLMAP 4's rigs: a frame's pose is the rig's, each camera's sits at its offset in the rig; the
    binary model writes each image's own pose (cam_from_world), as the model of COLMAP 3 did."""
    rng = np.random.default_rng(0)
    rec = pycolmap.Reconstruction()
    for cam_id, f in ((1, 500.0), (2, 600.0)):
        rec.add_camera(
            pycolmap.Camera(
                camera_id=cam_id, model="SIMPLE_PINHOLE", width=640, height=480, params=[f, 320, 240]
            )
        )
    rig = pycolmap.Rig(rig_id=1)
    rig.add_ref_sensor(rec.cameras[1].sensor_id)
    rig.add_sensor(
        rec.cameras[2].sensor_id, pycolmap.Rigid3d(pycolmap.Rotation3d([0.1, 0.2, 0.3]), [0.5, 0, 0])
    )
    rec.add_rig(rig)
    track = pycolmap.Track()
    for f in range(3):
        frame = pycolmap.Frame(frame_id=f + 1, rig_id=1)
        q = rng.normal(size=4)
        frame.rig_from_world = pycolmap.Rigid3d(
            pycolmap.Rotation3d(q / np.linalg.norm(q)), rng.normal(size=3)
        )
        for c in (1, 2):
            frame.add_data_id(pycolmap.data_t(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, c), 10 * f + c))
        rec.add_frame(frame)
        for c in (1, 2):
            image = pycolmap.Image(
                name=f"cam{c}/f{f}.jpg", keypoints=[[100.0, 200.0]], camera_id=c, image_id=10 * f + c
            )
            image.frame_id = f + 1
            rec.add_image(image)
            track.add_element(10 * f + c, 0)
        rec.register_frame(f + 1)
    rec.add_point3D([0.0, 0.0, 5.0], track)
    rec.write_binary(str(tmp_path))
    _, colmap = colmap_text.read(tmp_path)
    assert len(colmap["photos"]) == 6
    for image in rec.images.values():
        rot, pos = _cam_to_world(image)
        assert np.abs(np.array(colmap["photos"][image.name]["rotation"]) - rot).max() < 1e-14
        assert np.abs(np.array(colmap["photos"][image.name]["position"]) - pos).max() < 1e-14
    # COLMAP 3's model had no rigs.bin and frames.bin: the same model without them reads alike.
    (tmp_path / "rigs.bin").unlink()
    (tmp_path / "frames.bin").unlink()
    assert colmap_text.read(tmp_path)[1] == colmap


def test_ids_beyond_two_to_the_31_read_alike_in_both_forms(tmp_path):
    """COLMAP's camera and image ids are unsigned 32-bit: 3e9 is camera 3000000000, not a negative."""
    rec = pycolmap.Reconstruction()
    camera = pycolmap.Camera(
        camera_id=3_000_000_000, model="SIMPLE_PINHOLE", width=640, height=480, params=[500, 320, 240]
    )
    rec.add_camera_with_trivial_rig(camera)
    image = pycolmap.Image(
        name="a.jpg", keypoints=[[1.0, 2.0], [3.0, 4.0]], camera_id=3_000_000_000, image_id=4_000_000_000
    )
    rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d())
    track = pycolmap.Track()
    track.add_element(4_000_000_000, 1)
    rec.add_point3D([0.0, 0.0, 1.0], track)
    read = {}
    for form, write in (("bin", rec.write_binary), ("txt", rec.write_text)):
        (tmp_path / form).mkdir()
        write(str(tmp_path / form))
        read[form] = colmap_text.read(tmp_path / form)
    assert read["bin"] == read["txt"]
    block, _ = read["bin"]
    assert [lens["name"] for lens in block["lenses"]] == ["camera 3000000000"]
    assert block["photos"][0]["points"] == [{"name": "P1", "image": [3.0, 4.0]}]


@pytest.mark.parametrize("form", ["bin", "txt"])
def test_a_fisheye_camera_no_image_uses_leaves_the_model_readable(tmp_path, form):
    """COLMAP keeps every camera of its database in a model, also one whose images were not
    registered (a fisheye beside a drone's lens): it is no reason to refuse the photos of the other."""
    rec = _varied_reconstruction()
    fisheye = pycolmap.Camera.create_from_model_name(555, "OPENCV_FISHEYE", 300.0, 640, 480)
    rec.add_camera_with_trivial_rig(fisheye)
    (rec.write_binary if form == "bin" else rec.write_text)(str(tmp_path))
    block, colmap = colmap_text.read(tmp_path)
    assert sorted(lens["name"] for lens in block["lenses"]) == [
        "camera 1000",
        "camera 3",
        "camera 42",
        "camera 7",
    ]
    assert len(colmap["photos"]) == 6
    # An image that uses it is refused by the camera's name, as before.
    image = pycolmap.Image(name="fish.jpg", keypoints=[[10.0, 20.0]], camera_id=555, image_id=7777)
    rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d())
    (rec.write_binary if form == "bin" else rec.write_text)(str(tmp_path))
    with pytest.raises(ResectionError, match="camera 555 has the model OPENCV_FISHEYE, which has no exact"):
        colmap_text.read(tmp_path)


def test_an_unused_camera_still_counts_for_a_camera_given_twice(tmp_path):
    (tmp_path / "cameras.txt").write_text(
        "1 SIMPLE_PINHOLE 640 480 500 320 240\n2 FOV 640 480 500 500 320 240 0.1\n2 PINHOLE 640 480 5 5 3 2\n"
    )
    (tmp_path / "images.txt").write_text("1 1 0 0 0 0 0 5 1 a.jpg\n100 200 1\n")
    (tmp_path / "points3D.txt").write_text("1 0 0 0 128 128 128 0.5 1 0\n")
    with pytest.raises(ResectionError, match="cameras.txt line 3: camera 2 twice"):
        colmap_text.read(tmp_path)


@pytest.mark.parametrize("source", ["write_binary", "write_text"])
def test_a_model_written_over_holds_this_model_alone(adjusted, tmp_path, source):
    """Written into the folder of a binary model (or of pycolmap's text model with rigs and frames),
    the text model is what COLMAP then reads: the old binary, rigs and frames files are removed
    (before: left, and pycolmap and our reader took the old binary model, or the old frames' poses)."""
    data, out = adjusted
    rec = pycolmap.Reconstruction()
    rec.read_text(str(_written(data, out, tmp_path / "first")))
    (tmp_path / "model").mkdir()
    getattr(rec, source)(str(tmp_path / "model"))  # pycolmap's own files, in either form
    moved = dict(out, photos=[dict(p, position=[v + 1.0 for v in p["position"]]) for p in out["photos"]])
    colmap_text.write(data, moved, tmp_path / "model", overwrite=True)
    assert sorted(f.name for f in (tmp_path / "model").iterdir()) == [
        "cameras.txt",
        "images.txt",
        "points3D.txt",
    ]
    again = pycolmap.Reconstruction(str(tmp_path / "model"))
    positions = {image.name: _cam_to_world(image)[1] for image in again.images.values()}
    for photo in moved["photos"]:
        assert np.abs(positions[photo["name"]] - photo["position"]).max() < 1e-9
    _, colmap = colmap_text.read(tmp_path / "model")
    assert (
        np.abs(
            np.array(colmap["photos"][moved["photos"][0]["name"]]["position"])
            - moved["photos"][0]["position"]
        ).max()
        < 1e-9
    )


def _written(data, out, folder):
    colmap_text.write(data, out, folder)
    return folder


def test_names_with_blanks_and_unicode_spaces_read_exactly_in_both_forms(tmp_path):
    """A macOS screenshot's name holds U+202F; a name may hold two blanks. The binary model keeps any
    name exactly, and so does the text one now (before: the text collapsed the blanks and split at
    U+202F, the binary refused such names)."""
    names = ["Screenshot 2024-01-05 at 10.00.00\u202fAM.png", "my  photo.jpg", "a\u00a0b.jpg"]
    rec = _varied_reconstruction()
    for image, name in zip(list(rec.images.values())[:3], names):
        image.name = name
    (tmp_path / "bin").mkdir(), (tmp_path / "txt").mkdir()
    rec.write_binary(str(tmp_path / "bin"))
    rec.write_text(str(tmp_path / "txt"))
    for form in ("bin", "txt"):
        _, colmap = colmap_text.read(tmp_path / form)
        assert set(names) <= set(colmap["photos"]), form


def test_a_point_seen_twice_in_one_image_is_read_once_with_a_note(tmp_path):
    rec = _varied_reconstruction()
    image = rec.images[5]
    pid = next(p.point3D_id for p in image.points2D if p.has_point3D())
    spare = next(k for k, p in enumerate(image.points2D) if not p.has_point3D())
    rec.add_observation(pid, pycolmap.TrackElement(5, spare))
    rec.write_text(str(tmp_path))
    block, colmap = colmap_text.read(tmp_path)
    photo = next(p for p in block["photos"] if p["name"] == image.name)
    assert [q["name"] for q in photo["points"]].count(f"P{pid}") == 1
    said = f"1 image(s) see a 3D point twice ({image.name}): the first observation of each is used"
    assert colmap["notes"] == [said + ", the others left out"]


def test_a_field_with_a_no_break_space_before_a_name_with_blanks_is_one_message(tmp_path):
    """The camera id field holds a U+00A0 (one field, as COLMAP reads it), the name a blank: before,
    an AttributeError."""
    (tmp_path / "cameras.txt").write_text("1 SIMPLE_PINHOLE 640 480 500 320 240\n", encoding="utf-8")
    (tmp_path / "images.txt").write_text("1 1 0 0 0 0 0 5 1\u00a0x a b.jpg\n\n", encoding="utf-8")
    (tmp_path / "points3D.txt").write_text("", encoding="utf-8")
    with pytest.raises(ResectionError, match="names camera 1\u00a0x, which cameras.txt lacks"):
        colmap_text.read(tmp_path)
