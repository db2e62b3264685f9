# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey data in: OpenDroneMap gcp_list.txt and pair files, all or nothing; pairs out and back."""

import bpy
import pytest

from tests.blender import helpers


def test_odm_gcp_list_gives_control_points_and_the_photo_matchs_pairs(api, tmp_image, tmp_path):
    path = tmp_image(800, 600, "drone_0001.png")
    scene = bpy.context.scene
    truth = helpers.true_camera()
    cam = api.new_photo_match(path)
    cam.data.lens = truth.data.lens
    import numpy as np

    points = helpers.visible_points(scene, truth, 8, np.random.default_rng(3))
    lines = ["EPSG:32617"]
    for i, p in enumerate(points):
        u, v = helpers.pixel_of(scene, truth, p)
        # ODM's pixels count from the centre of the top-left pixel (OpenSfM), ours from its corner.
        u, v = u - 0.5, v - 0.5
        lines.append(f"{p[0]!r} {p[1]!r} {p[2]!r} {u!r} {v!r} images/drone_0001.png gcp{i}")
        lines.append(f"{p[0]!r} {p[1]!r} {p[2]!r} 10.0 20.0 drone_0002.png gcp{i}")
    gcp = tmp_path / "gcp_list.txt"
    gcp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert bpy.ops.resect.import_gcp_list(filepath=str(gcp)) == {"FINISHED"}
    names = sorted(p["name"] for p in api.image_points(cam))
    assert names == [f"gcp{i}" for i in range(8)]
    api.solve(cam)
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 1e-4)


def test_a_gcp_list_in_us_feet_is_kept_in_feet_and_both_changes_are_reported(
    api, tmp_image, tmp_path, capsys
):
    """EPSG:2263 is New York Long Island in US survey feet: the numbers are placed as written, with a
    warning saying so, and the local origin the large coordinates need is reported (before: neither)."""
    cam = api.new_photo_match(tmp_image(800, 600, "drone_0001.png"))
    gcp = tmp_path / "gcp_list.txt"
    rows = [(987000.5, 201000.25, 30.0), (987100.0, 201000.0, 33.5), (987000.0, 201100.0, 31.0)]
    lines = ["EPSG:2263"] + [
        f"{x} {y} {z} {100 + 50 * i} 200 drone_0001.png F{i}" for i, (x, y, z) in enumerate(rows)
    ]
    gcp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert bpy.ops.resect.import_gcp_list(filepath=str(gcp)) == {"FINISHED"}
    assert tuple(bpy.data.objects["F0"]["photo_resection_world"]) == rows[0]
    assert len(cam.photo_match.points) == 3
    out = capsys.readouterr().out
    assert "Info: The scene is placed at a local origin" in out
    said = "Warning: the GCP file's coordinate system 'EPSG:2263' is in US survey feet (1200/3937 m)"
    assert f"{said}: kept in that unit" in out


def test_pairs_export_and_import_round_trip(api, tmp_image, tmp_path):
    truth = helpers.true_camera()
    cam, _ = helpers.make_match(api, tmp_image(800, 600), truth, n=7, noise=0.2)
    bpy.context.view_layer.objects.active = cam
    out = tmp_path / "pairs.csv"
    assert bpy.ops.resect.export_pairs(filepath=str(out)) == {"FINISHED"}
    other = api.new_photo_match(tmp_image(800, 600, "copy.png"))
    bpy.context.view_layer.objects.active = other
    assert bpy.ops.resect.import_pairs(filepath=str(out)) == {"FINISHED"}
    a = sorted((p["name"], p["image"]) for p in api.image_points(cam))
    b = sorted((p["name"], p["image"]) for p in api.image_points(other))
    assert [n for n, _ in a] == [n for n, _ in b]
    assert all(ia == pytest.approx(ib, abs=1e-4) for (_, ia), (_, ib) in zip(a, b))


def test_a_bad_pair_file_changes_nothing(api, tmp_image, tmp_path):
    cam = api.new_photo_match(tmp_image(800, 600))
    bpy.context.view_layer.objects.active = cam
    bad = tmp_path / "bad.csv"
    bad.write_text("name,X,Y,Z,u,v\nA,1,2,3,10,20\nB,1,2,3,x,20\n", encoding="utf-8")
    objects = len(bpy.data.objects)
    with pytest.raises(RuntimeError, match="line 3"):
        bpy.ops.resect.import_pairs(filepath=str(bad))
    assert len(bpy.data.objects) == objects and len(cam.photo_match.points) == 0


def test_a_french_export_in_utf16_without_byte_order_mark_imports_its_points(api, tmp_path):
    """A point-number column headed N° and a file of UTF-16 without its byte-order mark (before: the
    header refused; the UTF-16 read as lines of one value each)."""
    text = "N°\tX\tY\tZ\r\nB1\t512301.254\t5402011.512\t231.402\r\nB2\t512330.1\t5402030.2\t231.8\r\n"
    path = tmp_path / "points.txt"
    path.write_bytes(text.encode("utf-16-le"))
    assert bpy.ops.resect.import_control_points(filepath=str(path)) == {"FINISHED"}
    points = {o.name: o for o in bpy.data.objects if o.name in ("B1", "B2")}
    assert sorted(points) == ["B1", "B2"]
    # The exact world coordinates each Empty keeps beside its float32 location (georef.world).
    assert list(points["B1"]["photo_resection_world"]) == [512301.254, 5402011.512, 231.402]
    assert list(points["B2"]["photo_resection_world"]) == [512330.1, 5402030.2, 231.8]
