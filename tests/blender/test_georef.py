# SPDX-License-Identifier: GPL-3.0-or-later
"""Georeferenced control: float64 coordinates on the Empties, a local origin, results to the mm."""

import importlib
import json

import bpy
import pytest

from core import solve_json
from tests.blender.env import ROOT

CASA = json.loads((ROOT / "examples" / "casa_grande.json").read_text())
PIXEL_MM = 0.1
SIZE = 2300  # the 230 mm frame at 0.1 mm


def _csv(tmp_path, lines):
    path = tmp_path / "control.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


def test_casa_grande_in_blender_matches_the_core_to_the_millimetre(api, tmp_image, tmp_path):
    rows = ["name,X,Y,Z"] + [
        f"{p['name']},{p['world'][0]},{p['world'][1]},{p['world'][2]}" for p in CASA["points"]
    ]
    empties = api.import_control_points(_csv(tmp_path, rows))
    scene = bpy.context.scene
    origin = tuple(scene["photo_resection_origin"])
    assert origin != (0.0, 0.0, 0.0) and len(empties) == 4
    # The Empties sit near the origin, where float32 keeps millimetres; the exact values are kept.
    assert all(e.location.length < 5000 for e in empties)
    cam = api.new_photo_match(tmp_image(SIZE, SIZE, "frame.png"))
    cam.data.sensor_width = 230.0
    cam.data.lens = CASA["focal_length"]
    by_name = {e.name: e for e in empties}
    for p in CASA["points"]:
        x, y = p["image"]
        api.add_image_point(cam, by_name[p["name"]], (x / PIXEL_MM + SIZE / 2, SIZE / 2 - y / PIXEL_MM))
    result = api.solve(cam)
    core = solve_json(CASA)
    assert result["position"] == pytest.approx(core["position"], abs=1e-3)
    # The camera is placed in the local frame; its station in the original frame is the result.
    loc = cam.matrix_world.translation
    assert (loc.x + origin[0], loc.y + origin[1], loc.z + origin[2]) == pytest.approx(
        result["position"], abs=0.05
    )


def test_a_pnezd_survey_file_imports_with_north_first(api, tmp_path):
    path = _csv(tmp_path, ["1,5000123.456,400123.456,101.2,CP1", "2,5000150.0,400180.5,102.0,iron pin"])
    assert bpy.ops.resect.import_control_points(filepath=path, north_first=True) == {"FINISHED"}
    origin = bpy.context.scene["photo_resection_origin"]
    for name, xyz in (("1", (400123.456, 5000123.456, 101.2)), ("2", (400180.5, 5000150.0, 102.0))):
        empty = bpy.data.objects[name]
        assert tuple(empty["photo_resection_world"]) == xyz  # the exact values, east first
        world = empty.matrix_world.translation
        assert tuple(world[k] + origin[k] for k in range(3)) == pytest.approx(xyz, abs=1e-3)


def test_a_pnezd_file_of_numeric_point_codes_imports_with_a_warning(api, tmp_path, capsys):
    """Civil 3D's PNEZD export with numeric codes: the codes are no sigmas, and the report says so."""
    path = _csv(tmp_path, ["1,5000123.456,400123.456,101.2,101", "2,5000150.0,400180.5,102.0,205"])
    assert bpy.ops.resect.import_control_points(filepath=path, north_first=True) == {"FINISHED"}
    assert tuple(bpy.data.objects["1"]["photo_resection_world"]) == (400123.456, 5000123.456, 101.2)
    assert tuple(bpy.data.objects["2"]["photo_resection_world"]) == (400180.5, 5000150.0, 102.0)
    out = capsys.readouterr().out
    assert "Warning: the values after Z (101, 205) are whole numbers: read as point codes" in out, out


def test_sigmas_of_a_survey_file_are_said_to_be_unused(api, tmp_path, capsys):
    """Control points are held fixed in the add-on: a file's sigmas are reported, not dropped unseen."""
    path = _csv(tmp_path, ["A 1.0 2.0 3.0 0.02", "B 4.0 5.0 6.0 0", "C 7.0 8.0 9.0 0.05"])
    assert bpy.ops.resect.import_control_points(filepath=path) == {"FINISHED"}
    out = capsys.readouterr().out
    assert "Warning: the sigmas of 2 point(s) (A, C) are not used: control points are held fixed" in out, out
    path = _csv(tmp_path, ["D 1.0 2.0 3.0", "E 4.0 5.0 6.0 0"])
    assert bpy.ops.resect.import_control_points(filepath=path) == {"FINISHED"}
    assert "sigmas" not in capsys.readouterr().out


def test_accuracies_of_pix4d_and_metashape_files_import_and_are_said_to_be_unused(api, tmp_path, capsys):
    """Pix4D's GCP file (horizontal and vertical accuracy) and Metashape's marker export (a header
    written as a comment, estimates beside the reference values): the points at their reference
    coordinates, and the report says the accuracies are not used."""
    path = _csv(tmp_path, ["G0,1.5,2.5,3.5,0.02,0.05", "G1,4.5,5.5,6.5,0.02,0.05", "G2,7.5,8.5,9.25,0,0"])
    assert bpy.ops.resect.import_control_points(filepath=path) == {"FINISHED"}
    assert tuple(bpy.data.objects["G0"]["photo_resection_world"]) == (1.5, 2.5, 3.5)
    out = capsys.readouterr().out
    assert "Warning: the sigmas of 2 point(s) (G0, G1) are not used: control points are held fixed" in out, (
        out
    )
    path = _csv(
        tmp_path,
        [
            "#Label,X/Easting,Y/Northing,Z/Altitude,X_est,Y_est,Z_est",
            "M1,10.25,20.5,30.75,10.3,20.6,30.8",
            "M2,11,21,31,11.1,21.1,31.1",
        ],
    )
    assert bpy.ops.resect.import_control_points(filepath=path) == {"FINISHED"}
    assert tuple(bpy.data.objects["M1"]["photo_resection_world"]) == (10.25, 20.5, 30.75)
    assert tuple(bpy.data.objects["M2"]["photo_resection_world"]) == (11.0, 21.0, 31.0)
    capsys.readouterr()
    # A marker never surveyed (empty reference fields): no Empty for it, and a warning naming it.
    path = _csv(
        tmp_path,
        [
            "#Label,X/Easting,Y/Northing,Z/Altitude,X_est,Y_est,Z_est",
            "M3,12,22,32,12.1,22.1,32.1",
            "M4,,,,13.1,23.1,33.1",
        ],
    )
    assert bpy.ops.resect.import_control_points(filepath=path) == {"FINISHED"}
    assert tuple(bpy.data.objects["M3"]["photo_resection_world"]) == (12.0, 22.0, 32.0)
    assert "M4" not in bpy.data.objects
    assert "Warning: 'M4' has no coordinates (empty X, Y and Z): left out" in capsys.readouterr().out
    # A GNSS rover's export: projected columns read, the others named in a warning.
    path = _csv(
        tmp_path,
        [
            "Name,Easting,Northing,Elevation,Longitude,Latitude,Ellipsoidal height,Easting RMS,PDOP",
            "R1,100.5,200.5,30.5,-122.1,48.7,10.2,0.01,1.2",
            "R2,110.5,210.5,31.5,-122.1,48.7,11.2,0.01,1.3",
        ],
    )
    assert bpy.ops.resect.import_control_points(filepath=path) == {"FINISHED"}
    assert tuple(bpy.data.objects["R2"]["photo_resection_world"]) == (110.5, 210.5, 31.5)
    out = capsys.readouterr().out
    assert "Warning: the columns 'Longitude', 'Latitude', 'Ellipsoidal height' and 'PDOP' are left out" in out


def test_a_leica_gsi_file_imports_its_points(api, tmp_path, capsys):
    """A total station's GSI-16 file: the points at their coordinates, the measurement lines named;
    CR-LF line ends and the Ctrl-Z a DOS transfer program writes after the last line."""
    path = tmp_path / "job.gsi"
    lines = [
        "*110001+0000000000000P10 81..10+0000000512301254 82..10+0000005402011512 83..10+0000000000412752",
        "*110002+0000000000000P11 81..10+0000000512350250 82..10+0000005402080125 83..10+0000000000415500",
        "*110003+0000000000000P12 81..10+0000000512280500 82..10+0000005402100000 83..10+0000000000409250",
        "*110004+000000000000STN1 21.102+0000000019723700 22.102+0000000010000000",
    ]
    path.write_bytes(("\r\n".join(lines) + "\r\n\x1a").encode("ascii"))
    assert bpy.ops.resect.import_control_points(filepath=str(path)) == {"FINISHED"}
    assert tuple(bpy.data.objects["P11"]["photo_resection_world"]) == (512350.25, 5402080.125, 415.5)
    assert "1 line of the GSI file without point coordinates" in capsys.readouterr().out


def test_a_file_that_looks_north_first_is_noted(api, tmp_path):
    import importlib

    photo_setup = importlib.import_module(api.__package__ + ".photo_setup")
    text = b"1,5000123.456,400123.456,101.2\n2,5000150.0,400180.5,102.0\n"
    notes = []
    added, _ = photo_setup.import_control_points(bpy.context, text, False, notes)
    assert len(added) == 2 and len(notes) == 1 and "North First on" in notes[0]


def test_a_bad_line_imports_nothing(api, tmp_path):
    path = _csv(tmp_path, ["A,1.0,2.0,3.0", "B,4.0,five,6.0", "C,7.0,8.0,9.0"])
    before = len(bpy.data.objects)
    with pytest.raises(api.ResectionError, match="line 2"):
        api.import_control_points(path)
    assert len(bpy.data.objects) == before
    with pytest.raises(RuntimeError, match="Nothing imported"):
        bpy.ops.resect.import_control_points(filepath=path)
    assert len(bpy.data.objects) == before


def test_reimport_moves_the_points_of_the_same_name(api, tmp_path):
    api.import_control_points(_csv(tmp_path, ["P1 0 0 0", "P2 10 0 0"]))
    moved = api.import_control_points(_csv(tmp_path, ["P1 1 1 1"]))
    assert [o.name for o in moved] == ["P1"]
    assert tuple(bpy.data.objects["P1"].location) == pytest.approx((1.0, 1.0, 1.0))
    assert "photo_resection_origin" not in bpy.context.scene  # small coordinates need no origin


@pytest.mark.parametrize("value", ["abc", [1.0, 2.0], 5])
def test_a_local_origin_edited_into_no_origin_is_refused_by_name(api, tmp_image, value):
    """The scene's origin custom property edited to a text, two numbers or one. Before: a Python
    traceback in the report of Solve (ValueError, IndexError, TypeError)."""
    cam = api.new_photo_match(tmp_image(640, 480))
    for k, xyz in enumerate([(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 1), (0.5, 0.2, 0.8)]):
        api.add_image_point(cam, api.add_control_point(f"O{k}", xyz), (100.0 + 90 * k, 100.0 + 50 * k))
    bpy.context.scene["photo_resection_origin"] = value
    bpy.context.view_layer.objects.active = cam
    with pytest.raises(RuntimeError) as info:
        bpy.ops.resect.solve("EXEC_DEFAULT", True)
    message = str(info.value)
    assert (
        "custom property 'photo_resection_origin' (its local origin) is not three finite numbers" in message
    )
    assert "Traceback" not in message


def test_an_exact_position_edited_into_no_position_falls_back_to_the_location(api):
    """An Empty's exact-coordinates property edited to a text. Before: ValueError in every read."""
    empty = api.add_control_point("E0", (1.0, 2.0, 3.0))
    empty["photo_resection_world"] = "abc"
    bpy.context.view_layer.update()
    georef = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".georef")
    assert georef.world(empty, bpy.context.scene) == pytest.approx((1.0, 2.0, 3.0))


def test_the_panel_says_an_edited_origin_is_wrong_instead_of_failing_to_draw(api, tmp_image):
    """A placed tie point active and the origin property edited to a text: the panel shows the error
    where the origin is shown. Before: the tie point's position raised on every redraw."""
    from types import SimpleNamespace

    from tests.blender.test_editor import _Recorder

    tie = api.add_tie_point("T0")
    tie.photo_control.placed = True
    bpy.context.view_layer.objects.active = tie
    bpy.context.scene["photo_resection_origin"] = "abc"
    ui = importlib.import_module(api.__name__.rsplit(".", 1)[0] + ".ui")
    log = []
    ui.PhotoMatchPanel.draw(SimpleNamespace(layout=_Recorder(log)), bpy.context)
    labels = " ".join(t for kind, t in log if kind == "label")
    assert "(its local origin) is not three finite numbers" in labels, labels
