# SPDX-License-Identifier: GPL-3.0-or-later
"""User mistakes on the installed extension: one clear error, the scene unchanged, undo intact.

Each mistake is made through the operator a user would press (or the scripting API a script would
call). After the error the whole scene is compared with a snapshot taken before it: objects, camera
data, images, movie clips, collections, every matrix_world, lens and shift, the pairs and the stored
results. Undo is intact when one Ctrl+Z after the error undoes the last step that succeeded.
"""

import importlib
import math
import os
import struct

import bpy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.blender import helpers
from tests.blender.test_exif import (
    ASCII,
    FOCAL_35MM,
    FOCAL_LENGTH,
    FOCAL_PLANE_UNIT,
    FOCAL_PLANE_X_RES,
    LONG,
    MAKE,
    MODEL,
    RATIONAL,
    SHORT,
    app1,
    jpeg,  # noqa: F401  (fixture)
)

# The same examples on every run (as tests/core's "ci" profile); HYPOTHESIS_PROFILE=explore for more.
EXPLORE = os.environ.get("HYPOTHESIS_PROFILE") == "explore"
FEW = settings(
    max_examples=400 if EXPLORE else 40,
    deadline=None,
    derandomize=not EXPLORE,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def snapshot():
    """Everything a failed operator must leave as it was."""
    bpy.context.view_layer.update()
    scene = bpy.context.scene

    def names(collection):
        return sorted(i.name for i in collection)

    return {
        "objects": names(bpy.data.objects),
        "cameras": names(bpy.data.cameras),
        "images": names(bpy.data.images),
        "clips": names(bpy.data.movieclips),
        "collections": names(bpy.data.collections),
        "actions": names(bpy.data.actions),
        "matrices": {o.name: [round(v, 6) for row in o.matrix_world for v in row] for o in bpy.data.objects},
        "lenses": {c.name: (c.lens, c.sensor_width, c.shift_x, c.shift_y) for c in bpy.data.cameras},
        "pairs": {
            o.name: [
                (p.name, tuple(p.image), p.control_point.name if p.control_point else None, p.enabled)
                for p in o.photo_match.points
            ]
            for o in bpy.data.objects
            if o.type == "CAMERA"
        },
        "results": {o.name: o.photo_match.result_json for o in bpy.data.objects if o.type == "CAMERA"},
        "scene": (
            scene.camera.name if scene.camera else None,
            scene.render.resolution_x,
            scene.render.resolution_y,
            dict(scene.items()).get("photo_resection_origin") is not None,
        ),
    }


@pytest.fixture
def match(api, tmp_image):
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=8)
    bpy.context.view_layer.objects.active = cam
    return cam, truth


def assert_refused(op, *words, **props):
    """Run an operator as the UI does (with undo); it must fail with words in its one message and
    change nothing, and one undo must then undo the last step that succeeded."""
    before = snapshot()
    with pytest.raises(RuntimeError) as info:
        op("EXEC_DEFAULT", True, **props)
    message = str(info.value)
    for w in words:
        assert w in message, message
    assert sum(line.startswith("Error:") for line in message.splitlines()) == 1, message  # one report
    assert "Traceback" not in message
    assert snapshot() == before
    return message


def undo_intact(step, mistake):
    """step() is an undoable success; mistake() fails. After both, one undo reverts step alone."""
    bpy.ops.ed.undo_push(message="start")
    start = snapshot()
    step()
    done = snapshot()
    assert done != start
    mistake()
    assert snapshot() == done
    bpy.ops.ed.undo()
    assert snapshot() == start
    bpy.ops.ed.redo()
    assert snapshot() == done


def _add_point():
    assert bpy.ops.resect.add_control_point("EXEC_DEFAULT", True, source="CURSOR", name="Extra") == {
        "FINISHED"
    }


# --- New Photo Match ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content,words",
    [
        (None, "does not exist"),
        (b"", "cannot be read"),
        (b"not an image at all", "cannot be read"),
        (b"\x89PNG\r\n\x1a\n" + b"\x00" * 40, "cannot be read"),
        (b"\xff\xd8\xff\xe0\x00\x10JFIF\x00" + b"\x00" * 30, "cannot be read"),
    ],
    ids=["missing", "empty", "text", "truncated-png", "truncated-jpeg"],
)
def test_new_photo_match_with_a_bad_file_creates_nothing(api, tmp_path, content, words):
    path = tmp_path / "photo.jpg"
    if content is not None:
        path.write_bytes(content)
    message = assert_refused(bpy.ops.resect.new_photo_match, filepath=str(path))
    assert "does not exist" in message or "cannot be read" in message or "no pixels" in message
    assert not bpy.data.images  # no orphan Image left behind


def test_new_photo_match_with_a_folder_creates_nothing(api, tmp_path):
    # Said as it is (before: "does not exist", of a folder that does).
    assert_refused(
        bpy.ops.resect.new_photo_match, "is a folder: choose a photo in it", filepath=str(tmp_path)
    )


def test_new_photo_match_error_keeps_undo(api, tmp_path):
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"junk")
    undo_intact(_add_point, lambda: assert_refused(bpy.ops.resect.new_photo_match, filepath=str(bad)))


# Odd EXIF: tags of the focal length with every type and value a file can hold.
_TYPES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8, 99: 1}
_entry = st.tuples(
    st.sampled_from([FOCAL_LENGTH, FOCAL_35MM, FOCAL_PLANE_X_RES, FOCAL_PLANE_UNIT, MAKE, MODEL, 0x8769]),
    st.sampled_from(sorted(_TYPES)),
    st.integers(0, 6) | st.sampled_from([2**31 - 1, 2**32 - 1]),
    st.binary(min_size=0, max_size=24),
)
# Plausible ones too, so the interesting edges (zero denominators, huge and negative values) are hit.
_rational = st.tuples(
    st.integers(0, 2**32 - 1), st.sampled_from([0, 1, 10, 2**32 - 1]) | st.integers(0, 2**32 - 1)
)
_typed = st.one_of(
    st.tuples(
        st.just(FOCAL_LENGTH), st.just(RATIONAL), st.just(1), _rational.map(lambda r: struct.pack("<II", *r))
    ),
    st.tuples(
        st.just(FOCAL_LENGTH),
        st.just(10),
        st.just(1),
        _rational.map(lambda r: struct.pack("<iI", -r[0] // 2, r[1])),
    ),
    st.tuples(
        st.just(FOCAL_35MM),
        st.sampled_from([SHORT, LONG, RATIONAL, ASCII]),
        st.integers(1, 3),
        st.binary(min_size=8, max_size=8),
    ),
    st.tuples(
        st.just(FOCAL_PLANE_X_RES),
        st.just(RATIONAL),
        st.just(1),
        _rational.map(lambda r: struct.pack("<II", *r)),
    ),
    st.tuples(
        st.just(FOCAL_PLANE_UNIT),
        st.sampled_from([SHORT, RATIONAL, ASCII]),
        st.just(1),
        st.binary(min_size=8, max_size=8),
    ),
)


def _tiff(entries):
    """A little-endian TIFF whose IFD0 holds `entries` (tag, type, count, raw bytes) as given: values
    of over 4 bytes go after the IFD; the count is what the entry claims, whatever the bytes are."""
    entries = sorted(entries, key=lambda e: e[0])
    head = struct.pack("<H", len(entries))
    data_at = 8 + 2 + 12 * len(entries) + 4
    data = b""
    for tag, typ, count, raw in entries:
        if len(raw) <= 4:
            head += struct.pack("<HHI", tag, typ, count) + raw.ljust(4, b"\x00")
        else:
            head += struct.pack("<HHII", tag, typ, count, data_at + len(data))
            data += raw
    return b"II*\x00" + struct.pack("<I", 8) + head + struct.pack("<I", 0) + data


@FEW
@given(entries=st.lists(_entry | _typed, min_size=1, max_size=6, unique_by=lambda e: e[0]))
def test_new_photo_match_with_odd_exif_makes_a_camera_and_a_note(api, jpeg, entries):  # noqa: F811
    bpy.ops.wm.read_factory_settings(use_empty=True)
    from tests.blender.env import enable

    enable()
    path = jpeg(300, 200, app1(_tiff(entries)), name="odd.jpg")
    assert bpy.ops.resect.new_photo_match("EXEC_DEFAULT", True, filepath=path) == {"FINISHED"}
    cam = bpy.context.scene.camera
    assert len(bpy.data.cameras) == 1 and len(bpy.data.images) == 1
    lens, sensor = cam.data.lens, cam.data.sensor_width
    assert math.isfinite(lens) and math.isfinite(sensor) and lens >= 1.0 and 1.0 <= sensor <= 1000.0
    source, note = cam.photo_match.focal_source, cam.photo_match.exif_note
    # Either the EXIF gave the focal length (and says so), or it did not (a note when a tag was odd).
    assert (source.startswith("EXIF: ") and note == "") or (
        source == "" and note[:14] in ("", "EXIF ignored: ")
    )
    assert source.isprintable() and note.isprintable() and len(source) < 200 and len(note) < 200
    if not source:  # not used: Blender's defaults, untouched
        assert (lens, sensor) == (50.0, 36.0)


@pytest.mark.parametrize(
    "entry,note",
    [
        ((FOCAL_35MM, SHORT, 1, struct.pack("<H", 0)), "EXIF ignored: FocalLengthIn35mmFilm 0"),
        ((FOCAL_LENGTH, RATIONAL, 1, struct.pack("<II", 50, 0)), "EXIF ignored: FocalLength 50/0"),
        ((FOCAL_35MM, RATIONAL, 1, struct.pack("<II", 28, 0)), "EXIF ignored: FocalLengthIn35mmFilm 28/0"),
        (
            (FOCAL_35MM, LONG, 1, struct.pack("<I", 2**32 - 1)),
            "EXIF ignored: FocalLengthIn35mmFilm 4294967295",
        ),
        ((FOCAL_LENGTH, 10, 1, struct.pack("<ii", -50, 1)), "EXIF ignored: FocalLength -50"),
        ((FOCAL_35MM, ASCII, 4, b"abc\x00"), "EXIF ignored: FocalLengthIn35mmFilm abc"),
    ],
    ids=["zero", "zero-denominator", "fraction-for-integer", "huge", "negative", "text"],
)
def test_bad_focal_tag_is_named_in_the_panel(api, jpeg, entry, note):  # noqa: F811
    path = jpeg(300, 200, app1(_tiff([entry])))
    cam = api.new_photo_match(path)
    assert cam.photo_match.exif_note == note and cam.photo_match.focal_source == ""
    assert (cam.data.lens, cam.data.sensor_width) == (50.0, 36.0)


def test_resolution_unit_with_a_zero_denominator_is_ignored(api, jpeg):  # noqa: F811
    """An integer tag written as a fraction 1/0 (it used to crash New Photo Match half-way)."""
    entries = [
        (FOCAL_LENGTH, RATIONAL, 1, struct.pack("<II", 24, 1)),
        (FOCAL_PLANE_X_RES, RATIONAL, 1, struct.pack("<II", 300 * 254, 360)),
        (FOCAL_PLANE_UNIT, RATIONAL, 1, struct.pack("<II", 1, 0)),
    ]
    cam = api.new_photo_match(jpeg(300, 200, app1(_tiff(entries))))
    assert cam.photo_match.exif_note == "EXIF ignored: FocalPlaneResolutionUnit 1/0"
    assert cam.photo_match.focal_source == ""
    assert len(bpy.data.cameras) == 1


# --- Solve -----------------------------------------------------------------------------------------


def test_solve_with_a_track_to_constraint(api, match):
    cam, _ = match
    target = bpy.data.objects.new("Target", None)
    bpy.context.scene.collection.objects.link(target)
    cam.constraints.new("TRACK_TO").target = target
    undo_intact(_add_point, lambda: assert_refused(bpy.ops.resect.solve, "Track To", "mute them"))


def test_solve_with_a_sheared_parent(api, match):
    cam, _ = match
    parent = bpy.data.objects.new("Rig", None)
    bpy.context.scene.collection.objects.link(parent)
    parent.rotation_euler = (0.4, 0.3, 0.2)
    parent.scale = (1.0, 3.0, 0.5)
    cam.parent = parent
    undo_intact(_add_point, lambda: assert_refused(bpy.ops.resect.solve, "scaled unevenly"))


def test_solve_with_too_few_pairs(api, match):
    cam, _ = match
    while len(cam.photo_match.points) > 3:
        cam.photo_match.points.remove(0)
    undo_intact(_add_point, lambda: assert_refused(bpy.ops.resect.solve, "4 enabled points are needed"))


def test_solve_after_the_photo_was_replaced_by_another_shape(api, match, tmp_image):
    cam, _ = match
    image = cam.photo_match.image
    other = tmp_image(600, 600, "square.png")
    os.replace(other, bpy.path.abspath(image.filepath))
    image.reload()
    assert tuple(image.size) == (600, 600)
    message = assert_refused(bpy.ops.resect.solve, "600 x 600", "800 x 600", "was the file replaced")
    assert "pick anew" in message


def test_solve_after_the_photo_was_replaced_by_a_resized_copy(api, match, tmp_image):
    """Same shape, twice the pixels: the picks are scaled and the solve finds the same camera."""
    cam, truth = match
    picks = [tuple(p.image) for p in cam.photo_match.points]
    pp = tuple(cam.photo_match.principal_point)
    image = cam.photo_match.image
    os.replace(tmp_image(1600, 1200, "big.png"), bpy.path.abspath(image.filepath))
    image.reload()
    assert bpy.ops.resect.solve() == {"FINISHED"}
    scaled = [c for p in cam.photo_match.points for c in p.image]
    assert scaled == pytest.approx([c * 2 for uv in picks for c in uv], abs=1e-3)
    assert tuple(cam.photo_match.principal_point) == pytest.approx((pp[0] * 2, pp[1] * 2), abs=1e-3)
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 2e-4)


def test_solve_all_with_one_bad_photo_match_changes_only_the_good_one(api, match, tmp_image):
    cam, truth = match
    bad = api.new_photo_match(tmp_image(800, 600, "bad.png"))
    bpy.context.view_layer.update()
    bad_before = [list(r) for r in bad.matrix_world]
    assert bpy.ops.resect.solve_all() == {"FINISHED"}
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 2e-4)
    assert [list(r) for r in bad.matrix_world] == bad_before
    assert not bad.photo_match.has_result and "4 enabled points" in bad.photo_match.error


# --- Imports ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text,words",
    [
        ("A,1,2,3\nB,1,2\n", "line 2"),
        ("A,1,2,3\nA\x00B,4,5,6\n", "NUL"),
        ("A,1,2,nan\n", "line 1"),
        ("", ""),
    ],
    ids=["short-line", "nul", "nan", "empty"],
)
def test_import_control_points_refused_changes_nothing(api, match, tmp_path, text, words):
    path = tmp_path / "points.csv"
    path.write_bytes(text.encode("utf-8"))
    undo_intact(
        _add_point,
        lambda: assert_refused(
            bpy.ops.resect.import_control_points, "Nothing imported", words, filepath=str(path)
        ),
    )


def test_import_pairs_naming_unknown_points_changes_nothing(api, match, tmp_path):
    path = tmp_path / "pairs.csv"
    path.write_text("CP00,10,20\nNobody,30,40\n", encoding="utf-8")
    assert_refused(bpy.ops.resect.import_pairs, "Nobody", filepath=str(path))


def test_import_from_a_folder_or_missing_file(api, match, tmp_path):
    assert_refused(bpy.ops.resect.import_control_points, "cannot read", filepath=str(tmp_path))
    assert_refused(bpy.ops.resect.import_gcp_list, "cannot read", filepath=str(tmp_path / "none.txt"))


@pytest.mark.parametrize("good", [True, False], ids=["imported", "refused"])
def test_imports_show_progress_and_always_end_it(api, match, tmp_path, monkeypatch, good):
    import contextlib
    import importlib

    state = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".state")
    calls = []
    real = state.busy

    @contextlib.contextmanager
    def recording(context, enabled=True):
        calls.append("begin")
        try:
            with real(context, enabled):
                yield
        finally:
            calls.append("end")

    monkeypatch.setattr(state, "busy", recording)
    path = tmp_path / "points.csv"
    path.write_text("Q1,1,2,3\nQ2,4,5,6\n" if good else "Q1,1,2,3\nQ2,4,5\n", encoding="utf-8")
    if good:
        assert bpy.ops.resect.import_control_points(filepath=str(path)) == {"FINISHED"}
    else:
        assert_refused(bpy.ops.resect.import_control_points, "Nothing imported", filepath=str(path))
    assert calls == ["begin", "end"]


# --- Scripting API ---------------------------------------------------------------------------------

_junk = st.one_of(
    st.none(),
    st.text(max_size=5),
    st.booleans().map(lambda b: (b, b)),
    st.tuples(st.floats(), st.floats()).filter(lambda t: not all(math.isfinite(v) for v in t)),
    st.tuples(st.floats(allow_nan=False), st.floats(allow_nan=False), st.floats(allow_nan=False)),
    st.lists(st.integers(), max_size=1),
    st.tuples(st.text(max_size=3), st.integers()),
    st.just({"u": 1, "v": 2}),
    st.just(object()),
)


@FEW
@given(uv=_junk)
def test_add_image_point_refuses_junk_pixels(api, match, uv):
    cam, _ = match
    empty = (
        api.add_control_point("Fresh", (0.0, 0.0, 0.0))
        if "Fresh" not in bpy.data.objects
        else bpy.data.objects["Fresh"]
    )
    before = snapshot()
    with pytest.raises(api.ResectionError, match="the image point"):
        api.add_image_point(cam, empty, uv)
    assert snapshot() == before


@pytest.mark.parametrize(
    "call,words",
    [
        (lambda api, cam: api.add_image_point("camera", None, (1, 2)), "must be a Blender object"),
        (lambda api, cam: api.add_image_point(cam, "CP00", (1, 2)), "must be a Blender object"),
        (lambda api, cam: api.add_image_point(cam, cam, (1, 2)), "is not an Empty"),
        (
            lambda api, cam: api.add_image_point(cam, cam.photo_match.points[0].control_point, (1, 2)),
            "already paired",
        ),
        (lambda api, cam: api.solve(None), "must be a Blender object"),
        (lambda api, cam: api.solve(bpy.data.objects["CP00"]), "not a photo-match camera"),
        (lambda api, cam: api.add_control_point("", (0, 0, 0)), "needs a name"),
        (lambda api, cam: api.add_control_point("X\x00Y", (0, 0, 0)), "NUL"),
        (lambda api, cam: api.add_control_point(7, (0, 0, 0)), "needs a name"),
        (lambda api, cam: api.add_control_point("X", (0, 0)), "must be 3 numbers"),
        (lambda api, cam: api.add_control_point("X", (0, 0, float("inf"))), "finite"),
        (lambda api, cam: api.add_control_point("X", "abc"), "must be 3 numbers"),
        (lambda api, cam: api.new_photo_match(None), "must be a file path"),
        (lambda api, cam: api.new_photo_match(""), "must be a file path"),
        (lambda api, cam: api.export_camera(cam, "", "json"), "non-empty"),
        (lambda api, cam: api.image_points(42), "must be a Blender object"),
        (lambda api, cam: api.import_control_points(None), "non-empty"),
        (lambda api, cam: api.write_report_image(cam, None), "non-empty"),
    ],
)
def test_api_validates_its_arguments(api, match, call, words):
    cam, _ = match
    before = snapshot()
    with pytest.raises(api.ResectionError) as info:
        call(api, cam)
    assert words in str(info.value)
    assert snapshot() == before


def test_api_on_a_deleted_camera(api, match):
    cam, _ = match
    bpy.data.objects.remove(cam)
    with pytest.raises(api.ResectionError, match="deleted"):
        api.solve(cam)


def test_export_camera_refuses_folders_overwrites_and_bad_formats(api, match, tmp_path):
    cam, _ = match
    api.solve(cam)
    with pytest.raises(api.ResectionError, match="is a folder"):
        api.export_camera(cam, tmp_path, "json")
    target = tmp_path / "camera.json"
    target.write_text("keep me")
    with pytest.raises(api.ResectionError, match="already exists: choose another name"):
        api.export_camera(cam, target, "json")
    assert target.read_text() == "keep me"
    assert api.export_camera(cam, target, "json", overwrite=True) == [str(target)]
    assert target.read_text() != "keep me"
    with pytest.raises(api.ResectionError, match="unknown export format"):
        api.export_camera(cam, tmp_path / "x.txt", "pdf")
    model = tmp_path / "model"
    model.mkdir()
    (model / "points3D.txt").write_text("1 0 0 0 0 0 0 0\n")
    with pytest.raises(api.ResectionError, match="already holds a COLMAP model"):
        api.export_camera(cam, model, "colmap")
    assert (model / "points3D.txt").read_text() == "1 0 0 0 0 0 0 0\n"
    with pytest.raises(api.ResectionError, match="is a file"):
        api.export_camera(cam, target, "colmap", overwrite=True)
    # An OSError (here: a file where a folder should be) is the project's error, not a traceback.
    with pytest.raises(api.ResectionError, match="cannot write"):
        api.export_camera(cam, target / "inner.json", "json")


def test_export_operator_overwrites_after_the_file_browser_asked(api, match, tmp_path):
    cam, _ = match
    api.solve(cam)
    target = tmp_path / "camera.json"
    target.write_text("old")
    assert bpy.ops.resect.export_camera(filepath=str(target), format="json") == {"FINISHED"}
    assert target.read_text() != "old"


def test_add_control_point_without_a_name(api, match):
    assert_refused(bpy.ops.resect.add_control_point, "needs a name", source="CURSOR", name="  ")


def test_mark_a_linked_empty_is_refused(api, tmp_path):
    lib = tmp_path / "lib.blend"
    empty = bpy.data.objects.new("Linked", None)
    bpy.data.libraries.write(str(lib), {empty})
    bpy.data.objects.remove(empty)
    with bpy.data.libraries.load(str(lib), link=True) as (src, dst):
        dst.objects = ["Linked"]
    linked = dst.objects[0]
    local = bpy.data.objects.new("Local", None)
    for obj in (linked, local):
        bpy.context.scene.collection.objects.link(obj)
        obj.select_set(True)
    # Greyed out, saying why; the same refusal when a script marks them anyway: all or none.
    assert not bpy.ops.resect.mark_control_points.poll()
    before = snapshot()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.mark_control_points("EXEC_DEFAULT", True)
    assert str(info.value).strip() == (
        "Operator bpy.ops.resect.mark_control_points.poll() Linked linked from a library: make them "
        "local (Object > Relations > Make Local) to use them as control points"
    )
    photo_setup = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".photo_setup")
    with pytest.raises(Exception, match="Linked linked from a library: make them local"):
        photo_setup.mark_control_points(bpy.context, [linked, local])
    assert snapshot() == before
    assert not local.photo_control.is_control


def test_picking_on_a_resized_photo_scales_the_old_picks_first(api, match, tmp_image):
    cam, truth = match
    first = tuple(cam.photo_match.points[0].image)
    image = cam.photo_match.image
    os.replace(tmp_image(1600, 1200, "big.png"), bpy.path.abspath(image.filepath))
    image.reload()
    extra = api.add_control_point("Extra", (0.5, 0.5, 0.5))
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 1600, 1200
    u, v = helpers.pixel_of(bpy.context.scene, truth, (0.5, 0.5, 0.5))  # picked on the new photo
    api.add_image_point(cam, extra, (u, v))
    assert tuple(cam.photo_match.points[0].image) == pytest.approx((first[0] * 2, first[1] * 2), abs=1e-3)
    api.solve(cam)
    assert helpers.matrix_close(cam.matrix_world, truth.matrix_world, 2e-4)


class _Progress:
    """Stands in for the window manager: records the progress calls."""

    def __init__(self):
        self.calls = []

    def progress_begin(self, low, high):
        self.calls.append("begin")

    def progress_update(self, value):
        self.calls.append("update")

    def progress_end(self):
        self.calls.append("end")


def test_solve_shows_progress_and_always_ends_it(api, match):
    import importlib
    import types

    cam, _ = match
    solving = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".solving")
    wm = _Progress()
    context = types.SimpleNamespace(scene=bpy.context.scene, window_manager=wm)
    solving.solve_camera(context, cam, progress=True)
    assert wm.calls[0] == "begin" and wm.calls[-1] == "end"
    for pair in list(cam.photo_match.points)[:5]:
        pair.enabled = False
    wm.calls.clear()
    with pytest.raises(api.ResectionError):
        solving.solve_camera(context, cam, progress=True)
    assert wm.calls.count("begin") == wm.calls.count("end")


def test_a_solver_bug_is_one_message_and_changes_nothing(api, match, monkeypatch):
    import importlib

    solving = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".solving")

    def broken(data):
        raise TypeError("'NoneType' object is not subscriptable")

    monkeypatch.setattr(solving, "solve_json", broken)
    assert_refused(bpy.ops.resect.solve, "failed unexpectedly", "TypeError", "camera is unchanged")


def test_the_exif_note_is_drawn_in_the_panel(api, jpeg):  # noqa: F811
    from tests.blender.test_editor import _draw_panel

    cam = api.new_photo_match(
        jpeg(300, 200, app1(_tiff([(FOCAL_LENGTH, RATIONAL, 1, struct.pack("<II", 50, 0))])))
    )
    bpy.context.view_layer.objects.active = cam
    assert ("label", "EXIF ignored: FocalLength 50/0") in _draw_panel()
