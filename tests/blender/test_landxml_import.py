# SPDX-License-Identifier: GPL-3.0-or-later
"""Import Control Points of a LandXML file: the COGO points as Empties, one undo step, a bad file
refused with one message and the scene as it was (files: tests/data/landxml, CC0)."""

import bpy
import pytest

from tests.blender.env import ROOT
from tests.blender.test_mistakes import assert_refused, snapshot

DATA = ROOT / "tests" / "data" / "landxml"
WORLD = "photo_resection_world"  # the exact float64 coordinates on each imported Empty


def _import(path):
    return bpy.ops.resect.import_control_points("EXEC_DEFAULT", True, filepath=str(path))


def test_the_file_browser_lists_xml_files(api):
    glob = bpy.ops.resect.import_control_points.get_rna_type().properties["filter_glob"].default
    assert "*.xml" in glob.split(";") and "*.gsi" in glob.split(";")


def test_a_landxml_file_imports_into_the_control_points_collection(api, capsys):
    assert _import(DATA / "control_1_2_metric.xml") == {"FINISHED"}
    collection = bpy.data.collections["Control Points"]
    assert sorted(o.name for o in collection.objects) == ["7", "GCP1", "GCP2", "GCP2-again", "GCP4"]
    assert "B1" not in bpy.data.objects  # 2D: left out, with a warning
    # Northing easting elevation in the file, X east, Y north, Z up in Blender, exactly.
    assert tuple(bpy.data.objects["GCP1"][WORLD]) == (512301.254, 5402011.512, 412.752)
    assert tuple(bpy.data.objects["GCP2-again"][WORLD]) == (512350.25, 5402080.125, 415.5)
    assert all(o.photo_control.is_control for o in collection.objects)
    out = capsys.readouterr().out
    assert "Imported 5 control point(s), moved 0" in out
    assert "Warning: 'B1' has no elevation (2D): left out" in out


def test_us_survey_feet_are_placed_as_written(api, capsys):
    added = api.import_control_points(str(DATA / "control_1_0_usft.xml"))
    assert [o.name for o in added] == ["101", "102", "103"]
    assert tuple(bpy.data.objects["101"][WORLD]) == (2000000.0, 1000000.0, 500.0)
    assert tuple(bpy.data.objects["103"][WORLD]) == (2000393.7, 1000000.0, 496.063)
    assert _import(DATA / "control_1_0_usft.xml") == {"FINISHED"}
    assert "Warning: the LandXML file's coordinates are in US survey feet" in capsys.readouterr().out


def test_the_import_is_one_undo_step(api):
    bpy.ops.ed.undo_push(message="before the import")
    before = snapshot()
    assert _import(DATA / "control_1_2_metric.xml") == {"FINISHED"}
    after = snapshot()
    assert len(after["objects"]) == len(before["objects"]) + 5
    bpy.ops.ed.undo()
    assert snapshot() == before
    assert "GCP1" not in bpy.data.objects
    bpy.ops.ed.redo()
    assert snapshot() == after


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (
            lambda t: t.replace("</CgPoints>\n</LandXML>", "</LandXML>"),
            ("line 21", "malformed", "mismatched tag"),
        ),
        (
            lambda t: t.replace("5402080.125 512350.250", "5402080,125 512350.250"),
            ("line 13", "'GCP2'", "decimal comma"),
        ),
        (lambda t: t.replace('epsgCode="32632"', 'epsgCode="4326"'), ("line 8", "EPSG:4326", "degrees")),
        (
            lambda t: t.replace("<LandXML ", '<!DOCTYPE LandXML [<!ENTITY x "y">]>\n<LandXML '),
            ("document type",),
        ),
    ],
)
def test_a_bad_landxml_file_is_refused_with_one_message_and_the_scene_untouched(api, tmp_path, change, words):
    # A successful step first: one undo after the refusal must undo it (undo intact).
    assert _import(DATA / "control_1_0_usft.xml") == {"FINISHED"}
    path = tmp_path / "bad.xml"
    path.write_text(change((DATA / "control_1_2_metric.xml").read_text(encoding="utf-8")), encoding="utf-8")
    message = assert_refused(
        bpy.ops.resect.import_control_points, "Nothing imported: ", *words, filepath=str(path)
    )
    assert message.lower().count("nothing") == 1, message
    assert "GCP1" not in bpy.data.objects
