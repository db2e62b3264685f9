# SPDX-License-Identifier: GPL-3.0-or-later
"""Control-point names: kept exactly on the Empty, matched by that, whatever Blender shows.

Blender's object names hold 63 bytes up to 4.x and 255 from 5.0, get a ".001" suffix when taken,
and end at a NUL. The name a point was imported with is kept in full on its Empty; re-imports and
exports go by it, so an import never doubles the Empties and a round trip keeps every name.
"""

import csv
import importlib

import bpy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.blender import helpers
from tests.blender.env import MODULE

LIMIT = 255 if bpy.app.version >= (5, 0, 0) else 63


def _setup():
    return importlib.import_module(MODULE + ".addon.photo_setup")


def _import(tmp_path, rows, name="points.csv"):
    path = tmp_path / name
    path.write_text("".join(f"{n},{x!r},{y!r},{z!r}\n" for n, (x, y, z) in rows), encoding="utf-8")
    assert bpy.ops.resect.import_control_points("EXEC_DEFAULT", True, filepath=str(path)) == {"FINISHED"}


def _controls():
    return [o for o in bpy.data.objects if o.type == "EMPTY" and o.photo_control.is_control]


def _by_name():
    return {_setup().control_name(o): o for o in _controls()}


def test_name_taken_by_another_object_is_matched_on_reimport(api, tmp_path):
    mesh = bpy.data.objects.new("A", bpy.data.meshes.new("A"))
    bpy.context.scene.collection.objects.link(mesh)
    _import(tmp_path, [("A", (1.0, 2.0, 3.0)), ("B", (0.0, 0.0, 1.0))])
    assert sorted(o.name for o in _controls()) == ["A.001", "B"]
    for _ in range(3):
        _import(tmp_path, [("A", (4.0, 5.0, 6.0)), ("B", (0.0, 0.0, 1.0))])
    assert sorted(o.name for o in _controls()) == ["A.001", "B"]  # moved, never "A.002"
    assert tuple(_by_name()["A"].location) == pytest.approx((4.0, 5.0, 6.0))
    assert tuple(mesh.location) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("unit", ["x", "é", "水"])
def test_names_longer_than_blenders_limit_are_kept_and_never_doubled(api, tmp_path, unit):
    # Two names equal over Blender's limit, differing after it.
    base = unit * (LIMIT + 5)
    names = [base + "1", base + "2", "short"]
    rows = [(n, (float(i), 1.0, 2.0)) for i, n in enumerate(names)]
    _import(tmp_path, rows)
    _import(tmp_path, [(n, (float(i), 3.0, 4.0)) for i, n in enumerate(names)])
    assert sorted(_by_name()) == sorted(names)
    assert len(_controls()) == 3
    for obj in _controls():
        assert len(obj.name.encode("utf-8")) <= LIMIT
        assert obj.location.y == pytest.approx(3.0)


def test_long_names_survive_a_pairs_round_trip(api, tmp_image, tmp_path):
    truth = helpers.true_camera()
    cam, empties = helpers.make_match(api, tmp_image(800, 600), truth, n=6)
    long = "Station " + "é" * LIMIT
    for k, e in enumerate(empties):  # re-name the points as a survey with long names would
        e[_setup().SOURCE_NAME] = f"{long} {k}"
        e.name = f"{long} {k}"
    for pair, e in zip(cam.photo_match.points, empties):
        pair.name = e.name
    bpy.context.view_layer.objects.active = cam
    out = tmp_path / "pairs.csv"
    assert bpy.ops.resect.export_pairs(filepath=str(out)) == {"FINISHED"}
    with open(out, encoding="utf-8", newline="") as fh:
        written = [row[0] for row in csv.reader(fh)][1:]
    assert sorted(written) == [f"{long} {k}" for k in range(6)]
    other = api.new_photo_match(tmp_image(800, 600, "copy.png"))
    bpy.context.view_layer.objects.active = other
    assert bpy.ops.resect.import_pairs(filepath=str(out)) == {"FINISHED"}
    assert len(_controls()) == 6  # matched, not doubled
    assert sorted(p["control_point"].name for p in api.image_points(other)) == sorted(e.name for e in empties)


def test_duplicated_empty_does_not_steal_the_name(api, tmp_path):
    """Shift+D copies the Empty with its stored name: the original (named so) is still the match."""
    _import(tmp_path, [("P", (1.0, 1.0, 1.0))])
    original = bpy.data.objects["P"]
    dup = original.copy()
    bpy.context.scene.collection.objects.link(dup)
    assert dup.name == "P.001" and _setup().control_name(dup) == "P"
    _import(tmp_path, [("P", (7.0, 7.0, 7.0))])
    bpy.context.view_layer.update()
    assert tuple(original.location) == pytest.approx((7.0, 7.0, 7.0))
    assert tuple(dup.location) == pytest.approx((1.0, 1.0, 1.0))


def test_pair_by_name_uses_the_imported_name(api, tmp_image, tmp_path):
    bpy.context.scene.collection.objects.link(bpy.data.objects.new("Q", None))  # takes "Q"
    _import(tmp_path, [("Q", (1.0, 1.0, 1.0))])
    cam = api.new_photo_match(tmp_image(800, 600))
    name = api.add_image_point(cam, None, (10.0, 20.0))
    cam.photo_match.points[0].name = "Q"
    bpy.context.view_layer.objects.active = cam
    assert bpy.ops.resect.pair_auto() == {"FINISHED"}
    assert cam.photo_match.points[0].control_point == _by_name()["Q"]
    del name


def test_import_onto_a_linked_empty_is_refused(api, tmp_path):
    lib = tmp_path / "survey.blend"
    empty = api.add_control_point("L", (1.0, 2.0, 3.0))
    bpy.data.libraries.write(str(lib), {empty})
    bpy.data.objects.remove(empty)
    with bpy.data.libraries.load(str(lib), link=True) as (src, dst):
        dst.objects = ["L"]
    linked = dst.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    assert linked.library is not None and linked.photo_control.is_control
    before = tuple(linked.location)
    path = tmp_path / "points.csv"
    path.write_text("L,9,9,9\nM,0,0,0\n", encoding="utf-8")
    with pytest.raises(RuntimeError, match="linked from the library"):
        bpy.ops.resect.import_control_points(filepath=str(path))
    assert tuple(linked.location) == before
    assert "M" not in bpy.data.objects  # all or nothing


_char = st.characters(
    whitelist_categories=("Lu", "Ll", "Lo", "Nd"), whitelist_characters="-_.()/ ", max_codepoint=0x2FFF
)
_name = st.text(_char, min_size=1, max_size=140).map(str.strip).filter(lambda s: s and s[0] not in "=+-@")


@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(names=st.lists(_name, min_size=1, max_size=6, unique=True), taken=st.booleans())
def test_any_names_survive_export_and_reimport_without_doubling(api, tmp_image, tmp_path, names, taken):
    """Random names (letters of many scripts, up to 140 characters: past 63 bytes for Blender 4.x,
    some past 255): the pairs export writes each exactly, importing it into another photo match pairs
    every point with its own Empty and adds none."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    from tests.blender.env import enable

    enable()
    if taken:  # the first name is taken by a mesh
        bpy.context.scene.collection.objects.link(bpy.data.objects.new(names[0], bpy.data.meshes.new("m")))
    cam = api.new_photo_match(tmp_image(800, 600, "a.png"))
    empties = {n: api.add_control_point(n, (float(i), 2.0, 3.0)) for i, n in enumerate(names)}
    for i, e in enumerate(empties.values()):
        api.add_image_point(cam, e, (10.0 + i, 20.0 + i))
    bpy.context.view_layer.objects.active = cam
    out = tmp_path / "pairs.csv"
    assert bpy.ops.resect.export_pairs(filepath=str(out)) == {"FINISHED"}
    with open(out, encoding="utf-8", newline="") as fh:
        assert sorted(row[0] for row in list(csv.reader(fh))[1:]) == sorted(names)
    other = api.new_photo_match(tmp_image(800, 600, "b.png"))
    bpy.context.view_layer.objects.active = other
    count = len(bpy.data.objects)
    assert bpy.ops.resect.import_pairs(filepath=str(out)) == {"FINISHED"}
    assert len(bpy.data.objects) == count
    paired = {p["control_point"] for p in api.image_points(other)}
    assert paired == set(empties.values())
    assert {_setup().control_name(e) for e in empties.values()} == set(names)
