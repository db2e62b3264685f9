# SPDX-License-Identifier: GPL-3.0-or-later
"""Exports never overwrite without being told, refuse an empty path, and raise only ResectionError."""

import errno

import pytest

from core import ResectionError, solve_json
from core.formats import exports
from tests.core.test_exports import SIZE, _px_input

FORMATS = ["json", "opencv-yaml", "opencv-json", "colmap"]


@pytest.fixture(scope="module")
def result():
    return solve_json(_px_input([0.0, 0.0, 0.0]))


def _write(result, path, fmt, **kw):
    return exports.write(result, path, fmt, image_size=SIZE, **kw)


def _snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_colmap_into_a_folder_with_a_model_needs_overwrite(result, tmp_path):
    model = tmp_path / "sparse"
    model.mkdir()
    (model / "points3D.txt").write_text("1 0 0 0 255 255 255 0 1 0\n")
    (model / "cameras.txt").write_text("my camera\n")
    before = _snapshot(tmp_path)
    with pytest.raises(ResectionError, match=r"already holds a COLMAP model \(cameras.txt, points3D.txt\)"):
        _write(result, model, "colmap")
    assert _snapshot(tmp_path) == before
    written = _write(result, model, "colmap", overwrite=True)
    assert sorted(p.name for p in written) == ["cameras.txt", "images.txt", "points3D.txt"]
    assert (model / "cameras.txt").read_text() != "my camera\n"


@pytest.mark.parametrize("binary", ["cameras.bin", "images.bin", "points3D.bin"])
def test_a_binary_colmap_model_counts_too(result, tmp_path, binary):
    (tmp_path / binary).write_bytes(b"\0\1")
    with pytest.raises(ResectionError, match="already holds a COLMAP model"):
        _write(result, tmp_path, "colmap")


def test_colmap_into_an_empty_or_unrelated_folder_is_fine(result, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    _write(result, tmp_path, "colmap")
    assert (tmp_path / "notes.txt").read_text() == "mine"
    _write(result, tmp_path / "new" / "0", "colmap")
    assert (tmp_path / "new" / "0" / "images.txt").exists()


@pytest.mark.parametrize("fmt", ["json", "opencv-yaml", "opencv-json"])
def test_an_existing_file_needs_overwrite(result, tmp_path, fmt):
    path = tmp_path / "camera.out"
    path.write_text("keep me")
    with pytest.raises(ResectionError, match="already exists"):
        _write(result, path, fmt)
    assert path.read_text() == "keep me"
    _write(result, path, fmt, overwrite=True)
    assert path.read_text() != "keep me"


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("empty", ["", " ", "\t"])
def test_an_empty_path_is_refused(result, tmp_path, monkeypatch, fmt, empty):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ResectionError, match="the export path is empty"):
        _write(result, empty, fmt)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bad", [None, 3, b"cam.json", ["cam.json"], "a\0b"])
def test_a_path_that_is_no_name_is_refused(result, bad):
    with pytest.raises(ResectionError, match="export path"):
        _write(result, bad, "json")


@pytest.mark.parametrize("fmt", ["json", "opencv-yaml", "opencv-json"])
def test_a_folder_where_a_file_should_be(result, tmp_path, fmt):
    with pytest.raises(ResectionError, match="is a folder: give a file name"):
        _write(result, tmp_path, fmt, overwrite=True)


def test_a_file_where_the_colmap_folder_should_be(result, tmp_path):
    path = tmp_path / "model"
    path.write_text("x")
    with pytest.raises(ResectionError, match="is a file: the COLMAP export writes a folder"):
        _write(result, path, "colmap", overwrite=True)


def test_a_missing_parent_folder(result, tmp_path):
    with pytest.raises(ResectionError, match="does not exist"):
        _write(result, tmp_path / "nowhere" / "cam.json", "json")


def test_a_file_where_the_parent_folder_should_be(result, tmp_path):
    (tmp_path / "notes").write_text("x")
    with pytest.raises(ResectionError, match="notes is a file, not a folder"):
        _write(result, tmp_path / "notes" / "cam.json", "json")
    assert (tmp_path / "notes").read_text() == "x"


def test_a_device_is_not_overwritten(result):
    with pytest.raises(ResectionError, match="not a regular file"):
        _write(result, "/dev/null", "json", overwrite=True)


def test_a_name_too_long_for_the_file_system(result, tmp_path):
    with pytest.raises(ResectionError, match="cannot write"):
        _write(result, tmp_path / ("x" * 5000), "json")


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize(
    "error",
    [
        PermissionError(errno.EACCES, "Permission denied"),
        OSError(errno.ENOSPC, "No space left on device"),
        IsADirectoryError(errno.EISDIR, "Is a directory"),
        OSError(errno.EROFS, "Read-only file system"),
    ],
)
def test_file_system_errors_are_resection_errors_and_change_nothing(
    result, tmp_path, monkeypatch, fmt, error
):
    """The tests run as root, where permissions cannot fail: the error is injected at the write."""
    target = tmp_path / ("model" if fmt == "colmap" else "camera.out")
    if fmt == "colmap":
        target.mkdir()
        (target / "cameras.txt").write_text("old")
    else:
        target.write_text("old")
    before = _snapshot(tmp_path)
    calls = []

    def failing_open(path, *args, **kwargs):
        calls.append(path)
        if len(calls) == (2 if fmt == "colmap" else 1):  # the second COLMAP file: a half-done model
            raise error
        return open(path, *args, **kwargs)

    monkeypatch.setattr(exports, "open", failing_open, raising=False)
    with pytest.raises(ResectionError, match=f"cannot write .*: {error.strerror}"):
        _write(result, target, fmt, overwrite=True)
    assert _snapshot(tmp_path) == before  # no temporary file left, the old ones untouched
