# SPDX-License-Identifier: GPL-3.0-or-later
"""OpenDroneMap's gcp_list.txt written from a block: read back by core/formats/odm_gcp.py to the same doubles,
and refused (nothing written) where ODM could not take it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core import ResectionError
from core.formats.odm_export import odm_gcp_text, write_odm_gcp
from core.formats.odm_gcp import image_sightings, odm_control_points, read_odm_gcp
from synth import block_scenes

CRS = "EPSG:32633"
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def data():
    rng = np.random.default_rng(7)
    blk = block_scenes.grid(rng, 2, 3, 200)
    # Offset to UTM-sized coordinates, where the shortest exact digits matter.
    blk.world += [431234.567, 5123456.789, 210.0]
    blk.stations += [431234.567, 5123456.789, 210.0]
    data = blk.to_json(rng, noise_px=0.5)
    data["photos"][0]["points"][0]["enabled"] = False
    return data


def _control_picks(data):
    """{(photo, name): image} of the enabled, unchecked picks of control points, from the input."""
    control = {c["name"] for c in data["control_points"]}
    return {
        (photo["name"], p["name"]): p["image"]
        for photo in data["photos"]
        for p in photo["points"]
        if p["name"] in control and p.get("enabled", True) and not p.get("check", False)
    }


def test_written_file_reads_back_identically(data, tmp_path):
    data["photos"][1]["points"][0]["check"] = True
    path = write_odm_gcp(data, CRS, tmp_path)
    assert path == tmp_path / "gcp_list.txt"
    gcps = read_odm_gcp(path.read_text(encoding="utf-8"))
    assert gcps.crs == CRS
    picks = _control_picks(data)
    assert len(picks) > 20
    # Exact equality: the doubles of the input, not approximations.
    world = {c["name"]: tuple(c["world"]) for c in data["control_points"]}
    read_world = odm_control_points(gcps)
    assert read_world == {name: world[name] for name in read_world}
    assert set(read_world) == {name for _, name in picks}
    read_picks = {}
    for photo in data["photos"]:
        for p in image_sightings(gcps, photo["name"]):
            read_picks[(photo["name"], p.name)] = list(p.uv)
    assert read_picks == picks
    # The disabled pick and the check point are left out; tie points too.
    first, second = data["photos"][0]["points"][0], data["photos"][1]["points"][0]
    assert (data["photos"][0]["name"], first["name"]) not in read_picks
    assert (data["photos"][1]["name"], second["name"]) not in read_picks
    assert not any(p.name.startswith("T") for p in gcps.points)


def test_pixels_are_written_as_odm_counts_them(data):
    # OpenSfM (ODM's engine) reads a GCP's pixel (0, 0) as the centre of the top-left pixel
    # (features.normalized_image_coordinates adds 0.5); that centre is (0.5, 0.5) in our pixels.
    photo = data["photos"][0]
    control = {c["name"] for c in data["control_points"]}
    pick, other = [p for p in photo["points"][1:] if p["name"] in control][:2]
    pick["image"] = [0.5, 0.5]
    other["image"] = [1999.75, 1000.0]
    lines = odm_gcp_text(data, CRS).splitlines()
    by_name = {line.split()[6]: line.split()[3:5] for line in lines[1:] if line.split()[5] == photo["name"]}
    assert by_name[pick["name"]] == ["0.0", "0.0"]
    assert by_name[other["name"]] == ["1999.25", "999.5"]


def test_an_existing_file_is_kept_unless_overwrite(data, tmp_path):
    path = tmp_path / "gcp.txt"
    path.write_text("mine\n", encoding="utf-8")
    with pytest.raises(ResectionError, match="already exists"):
        write_odm_gcp(data, CRS, path)
    assert path.read_text(encoding="utf-8") == "mine\n"
    write_odm_gcp(data, CRS, path, overwrite=True)
    assert read_odm_gcp(path.read_text(encoding="utf-8")).crs == CRS
    assert [p.name for p in tmp_path.iterdir()] == ["gcp.txt"]  # no temporary file left


@pytest.mark.parametrize(
    "crs, message",
    [
        ("EPSG:4326", "geographic"),
        ("+proj=longlat +datum=WGS84", "geographic"),
        ("", "one line"),
        ("a\nb", "one line"),
    ],
)
def test_a_coordinate_system_odm_cannot_use_is_refused(data, tmp_path, crs, message):
    with pytest.raises(ResectionError, match=message):
        write_odm_gcp(data, crs, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_photos_in_mm_names_with_blanks_and_no_control_are_refused(data, tmp_path):
    mm = {
        "lenses": [{"name": "cam", "focal_length": 50.0}],
        "control_points": [{"name": "A", "world": [0.0, 0.0, 0.0]}],
        "photos": [
            {"name": "p", "lens": "cam", "image_units": "mm", "points": [{"name": "A", "image": [1, 2]}]}
        ],
    }
    with pytest.raises(ResectionError, match="in mm"):
        odm_gcp_text(mm, CRS)
    data["photos"][2]["name"] = "IMG 2.jpg"
    with pytest.raises(ResectionError, match="without blanks"):
        write_odm_gcp(data, CRS, tmp_path)
    data["control_points"] = []
    data["photos"][2]["name"] = "IMG_2"
    with pytest.raises(ResectionError, match="no photo has an image point of a control point"):
        write_odm_gcp(data, CRS, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_input_the_adjustment_refuses_is_refused_with_its_message(data):
    data["photos"][0]["lens"] = "nobody"
    with pytest.raises(ResectionError, match="nobody"):
        odm_gcp_text(data, CRS)


def test_command_line_prints_the_file_or_one_error_line(data, tmp_path):
    path = tmp_path / "block.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    run = [sys.executable, "-m", "core", "odm-gcp", str(path)]
    proc = subprocess.run([*run, CRS], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == odm_gcp_text(data, CRS)
    proc = subprocess.run([*run, "EPSG:4326"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("error: ") and "geographic" in proc.stderr and proc.stderr.count("\n") == 1
