# SPDX-License-Identifier: GPL-3.0-or-later
"""COLMAP binary models (COLMAP's default output): read as their text form, damaged files refused.

tests/data/colmap_binary holds one small model written twice by pycolmap 4.2.1 (COLMAP's own writer,
see make.py there): bin/ and text/. test_block_colmap.py checks fresh pycolmap writes where pycolmap
installs; this file runs everywhere.
"""

import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core import ResectionError
from core.formats import colmap_text

DATA = Path(__file__).resolve().parents[1] / "data" / "colmap_binary"
FILES = ("cameras.bin", "images.bin", "points3D.bin")


@pytest.fixture
def model(tmp_path):
    """A copy of the binary model, to damage."""
    folder = tmp_path / "sparse"
    shutil.copytree(DATA / "bin", folder)
    return folder


def _fails(folder, *words, form=None):
    with pytest.raises(ResectionError) as info:
        colmap_text.read(folder, form)
    for w in words:
        assert w in str(info.value), str(info.value)
    return str(info.value)


def test_the_binary_model_reads_as_its_text_form():
    block, colmap = colmap_text.read(DATA / "bin")
    text_block, text_colmap = colmap_text.read(DATA / "text")
    assert len(block["photos"]) == 4 and len(colmap["points"]) == 48
    assert block == text_block  # every lens, photo, pick, to the bit
    assert colmap == text_colmap  # every pose and point


def test_binary_comes_first_as_colmap_reads_unless_the_text_form_is_asked_for(model):
    for name in ("cameras.txt", "images.txt", "points3D.txt"):
        (model / name).write_text("# a stale export\n1 garbage\n")
    assert colmap_text.read(model) == colmap_text.read(DATA / "bin")
    _fails(model, "cameras.txt", form="txt")
    (model / "images.bin").unlink()
    _fails(model, "images.bin", "missing", form="bin")


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("fraction", [0.0, 0.05, 0.3, 0.5, 0.9, 0.999])
def test_a_file_cut_short_names_the_file(model, name, fraction):
    data = (model / name).read_bytes()
    (model / name).write_bytes(data[: max(int(fraction * len(data)), 1) if fraction else 0])
    _fails(model, name)


@pytest.mark.parametrize("name", FILES)
def test_bytes_after_the_last_record_are_refused(model, name):
    with open(model / name, "ab") as f:
        f.write(b"\0" * 5)
    _fails(model, name, "after its last record")


def test_a_count_beyond_the_file_is_refused_before_reading(model):
    data = (model / "points3D.bin").read_bytes()
    (model / "points3D.bin").write_bytes(struct.pack("<Q", 2**62) + data[8:])
    _fails(model, "points3D.bin", "more than its")


def test_an_unknown_or_unsupported_camera_model_is_named(model):
    data = bytearray((model / "cameras.bin").read_bytes())
    struct.pack_into("<i", data, 12, 99)  # the first camera's MODEL_ID
    (model / "cameras.bin").write_bytes(bytes(data))
    _fails(model, "cameras.bin", "unknown model id 99")
    # RADIAL (3) and RADIAL_FISHEYE (9) have five parameters: the fisheye is refused by name.
    struct.pack_into("<i", data, 12, 9)
    (model / "cameras.bin").write_bytes(bytes(data))
    _fails(model, "RADIAL_FISHEYE", "no exact form here")


def test_an_image_name_that_is_not_utf8_is_refused(model):
    data = (model / "images.bin").read_bytes()
    at = 8 + struct.calcsize("<i7di")  # the first image's NAME
    (model / "images.bin").write_bytes(data[:at] + b"\xff" + data[at + 1 :])
    _fails(model, "images.bin", "not UTF-8")


def test_a_track_naming_a_missing_image_is_refused(model):
    data = bytearray((model / "points3D.bin").read_bytes())
    # The first point: POINT3D_ID, X Y Z, R G B, ERROR, the track length, then its first IMAGE_ID.
    struct.pack_into("<i", data, 8 + struct.calcsize("<Q3d3Bd") + 8, 77)
    (model / "points3D.bin").write_bytes(bytes(data))
    _fails(model, "points3D.bin", "names image 77")


def test_a_binary_file_beyond_the_size_limit_is_refused_with_the_limit(model, monkeypatch):
    size = max((model / name).stat().st_size for name in FILES)
    largest = next(name for name in FILES if (model / name).stat().st_size == size)
    monkeypatch.setattr(colmap_text, "MAX_MODEL_BYTES", size)
    assert colmap_text.read(model) == colmap_text.read(DATA / "bin")  # at the limit: read
    monkeypatch.setattr(colmap_text, "MAX_MODEL_BYTES", size - 1)
    _fails(model, largest, "larger than", "the limit for one file of a COLMAP model")


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    name=st.sampled_from(FILES),
    edits=st.lists(
        st.tuples(st.sampled_from(["set", "insert", "delete", "cut"]), st.floats(0, 1), st.integers(0, 255)),
        min_size=1,
        max_size=4,
    ),
)
def test_damaged_bytes_give_one_resection_error_or_a_sound_model(model, name, edits):
    data = bytearray((DATA / "bin" / name).read_bytes())
    for kind, where, byte in edits:
        at = min(int(where * len(data)), max(len(data) - 1, 0))
        if kind == "set" and data:
            data[at] = byte
        elif kind == "insert":
            data[at:at] = bytes([byte])
        elif kind == "delete" and data:
            del data[at]
        elif kind == "cut":
            del data[at:]
    (model / name).write_bytes(bytes(data))
    try:
        block, colmap = colmap_text.read(model)
    except ResectionError as exc:
        assert str(exc)
        return
    # Read: every number finite and every pick a point of the model, as in any sound model.
    numbers = [
        v for pose in colmap["photos"].values() for v in (*pose["position"], *np.ravel(pose["rotation"]))
    ]
    numbers += [v for xyz in colmap["points"].values() for v in xyz]
    for photo in block["photos"]:
        assert photo["name"] in colmap["photos"]
        for pick in photo["points"]:
            assert pick["name"] in colmap["points"]
            numbers += pick["image"]
    assert np.isfinite(numbers).all()
