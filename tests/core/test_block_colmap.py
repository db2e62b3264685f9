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
