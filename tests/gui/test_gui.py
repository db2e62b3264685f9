# SPDX-License-Identifier: GPL-3.0-or-later
"""GUI end-to-end test: a new user's first session in a real Blender 4.3, by real clicks and keys.

tests/gui/run_gui.sh installs the zip (PR_ZIP) in a Debian trixie chroot, writes the sample's photo
and control points to disk, starts Blender with no file under Xvfb with tests/gui/driver.py, and
carries out the driver's commands with xdotool and ImageMagick (the walkthrough is listed in the
driver's docstring). Each step leaves build/gui/NN-name.json (Blender's state, read back) and
NN-name.png (a screenshot of that state). This module runs it once and checks both: the state, and
the pixels of the part of the screen where the user must see a change. It needs root (chroot, mount).

The pixel thresholds are a fraction of the smallest value measured over several runs (the numbers
are beside each one), so that the checks fail on what is missing, not on a slow machine.
"""

import importlib.util
import json
import math
import os
import struct
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "build" / "gui"
STEPS = [
    "01-splash",
    "02-empty-scene",
    "03-sidebar",
    "04-file-browser",
    "05-new-photo-match",
    "06-image-tab",
    "07-imported",
    "08-room",
    "09-picked-next",
    "10-chosen-in-list",
    "11-picked-chosen",
    "12-solve-failed",
    "13-error-undo",
    "14-redo",
    "15-three-pairs",
    "16-from-pose",
    "17-tab",
    "18-camera-view",
    "19-solved",
    "20-dragged",
    "21-drag-undone",
    "21a-drag-cancelled",
    "21b-pick-cancelled",
    "22-hover",
    "23-saved",
    "24-reopened",
    "25-picked-after-reopen",
    # Phase "block" (issue 10): the block sample, a new tie point in two photos, Solve Block.
    "26-block-opened",
    "27-block-photo",
    "28-new-tie-point",
    "29-tie-first-photo",
    "30-tie-second-photo",
    "31-block-solved",
    "32-block-undone",
    "33-tie-errors",
    "34-ellipsoids",
    # Phase "mesh_point" (issue 12): a control point placed on the house's mesh.
    "35-place-tool",
    "36-placed-on-mesh",
    # Phase "project_photo" (issue 12): the sample opened and solved, the photo projected on its walls.
    "37-house-selected",
    "38-photo-projected",
    "39-projection-undone",
    # Phase "draw_lines" (issue 11): a new photo match solved from lines, an origin and a distance.
    "40-lines-tool",
    "41-lines-drawn",
    "42-reference",
    "43-lines-solved",
    "44-lines-result",
    # Phase "bake_texture" (runs after project_photo, before draw_lines): Bake Photo Texture.
    "45-bake-dialog",
    "46-texture-baked",
    "47-bake-undone",
    # Phase "lines_reopen": the lines' photo match after Ctrl+S and Ctrl+O, solved again.
    "48-lines-reopened",
    "49-lines-solved-again",
    # Phase "block_again": the block reopened and solved again, its exports, Measure Tie Points.
    "50-block-reopened",
    "51-block-solved-again",
    "51a-left-out-of-block",
    "51b-left-out-reports",
    "52-colmap-exported",
    "53-gcp-browser",
    "54-gcp-refused",
    "55-tie2-second-photo",
    "56-tie-measured",
    "57-measure-undone",
    # Phase "imports": File > New, File > Import of an fSpy project and of a COLMAP model.
    "58-new-file",
    "59-fspy-browser",
    "60-fspy-imported",
    "61-colmap-browser",
    "62-colmap-imported",
    "63-colmap-undone",
    "64-colmap-redone",
    # Phase "project_faceless" (runs after block_again, before imports): a mesh without faces selected.
    "65-circle-added",
    "66-faceless-projected",
    "67-faceless-warning",
    # Phase "crosswise" (after project_faceless): pairs picked crosswise, saved and reopened.
    "68-crosswise-picked",
    "69-crosswise-solved",
    "70-crosswise-reopened",
    "71-crosswise-solved-again",
    # Phase "linked" (after imports): the walkthrough's photo match linked from its file.
    "72-link-browser",
    "73-linked",
    "74-linked-greyed",
    # Phase "colmap_binary": File > Import of a COLMAP binary model (pycolmap's write), saved, reopened.
    "75-colmap-binary-browser",
    "76-colmap-binary-imported",
    "77-colmap-binary-reopened",
    # Phase "north_first": Import Control Points of a PNEZD file, North First ticked; reopened.
    "78-north-first-ticked",
    "79-north-first-imported",
    "80-north-first-reopened",
    # Phase "survey_formats": Import Control Points of a Leica GSI-16 file and a Pix4D GCP file; reopened.
    "81-gsi-listed",
    "82-gsi-imported",
    "83-pix4d-imported",
    "84-survey-reports",
    "85-survey-reopened",
    # Phase "turned_photo": New Photo Match of a JPEG with EXIF Orientation 6; reopened.
    "86-turned-photo",
    "87-turned-panel",
    "88-turned-reports",
    "89-turned-reopened",
    # Phase "turn_upright" (last): Turn Upright clicked, undone, redone; reopened.
    "90-upright",
    "91-upright-undone",
    "92-upright-reopened",
    # Phase "remove_points" (last): image points removed by Ctrl+click, X and Delete, a line by
    # Delete, each undone (99 is the failure's screenshot: no step takes it).
    "93-points-picked",
    "94-ctrl-click-removed",
    "95-ctrl-click-undone",
    "96-x-removed",
    "97-x-undone",
    "98-delete-removed",
    "100-delete-undone",
    "101-line-drawn",
    "102-line-deleted",
    "103-line-undone",
    "103a-line-cancelled",
    # Phase "frame_note": Resolution X typed in the Output properties; Use Photo Resolution; Ctrl+Z.
    "104-frame-solved",
    "105-margin-typed",
    "106-width-typed",
    "107-photo-resolution",
    "108-resolution-undone",
    # Phase "render_camera": a render camera made the scene camera; the photo match selected, solved,
    # activated from the panel.
    "109-render-camera",
    "110-match-selected",
    "111-match-solved",
    "112-stays-report",
    "113-activated",
    # Phase "hidden_moved": a control point moved (G, Z, the distance typed) and hidden (H); Solve.
    "114-point-moved",
    "115-hidden-solved",
]
# The order they are taken in (bake_texture's come between project_photo's and draw_lines';
# project_faceless' and crosswise's between block_again's and imports'; linked's last).
RUN_ORDER = STEPS[:41] + STEPS[46:49] + STEPS[41:46] + STEPS[49:61] + STEPS[68:75] + STEPS[61:68] + STEPS[75:]
SCREEN = (1600, 900)  # run_gui.sh: xvfb-run -s '-screen 0 1600x900x24'
# Seconds, a safety net only: run_gui.sh's own limit on the Blender session (PR_GUI_TIMEOUT, 1800 s by
# default) and time to install and prepare. A run takes 5-8 min after the chroot is built (once),
# longer on a loaded machine.
TIMEOUT = int(os.environ.get("PR_GUI_TIMEOUT") or 1800) + 400
TOOL = "photo_resection.pick_points"
CATEGORY = "Photo Match"
PHOTO = "house_photo.png"


@pytest.fixture(scope="module")
def run():
    if os.geteuid() != 0:
        pytest.fail(
            "the GUI test must run as root: it builds and enters a Debian chroot with Blender 4.3 "
            "(tests/gui/chroot.sh mounts /proc and /dev)"
        )
    zip_path = Path(os.environ.get("PR_ZIP", "dist/photo_resection-0.1.0.zip"))
    zip_path = zip_path if zip_path.is_absolute() else ROOT / zip_path
    if not zip_path.is_file():
        pytest.fail(f"no extension zip at {zip_path}: run `make build` first")
    # No result of an earlier run may stand in for this one.
    for old in [*OUT.glob("*.json"), *OUT.glob("*.png")]:
        old.unlink()
    start = time.monotonic()
    proc = subprocess.Popen(
        [str(ROOT / "tests" / "gui" / "run_gui.sh")],
        cwd=ROOT,
        env={**os.environ, "PR_ZIP": str(zip_path)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        stdout, stderr = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.terminate()  # chroot.sh unmounts on TERM
        try:
            stdout, stderr = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
        pytest.fail(f"run_gui.sh took more than {TIMEOUT} s\n{stderr[-6000:]}")
    seconds = time.monotonic() - start
    output = f"--- stdout\n{stdout[-3000:]}\n--- stderr\n{stderr[-6000:]}"
    result_file = OUT / "result.json"
    assert result_file.is_file(), f"run_gui.sh wrote no result.json (exit {proc.returncode})\n{output}"
    result = json.loads(result_file.read_text())
    assert result["ok"], f"the GUI flow failed: {result['error']}\n{result.get('traceback', '')}\n{output}"
    assert proc.returncode == 0, f"run_gui.sh exited with {proc.returncode}\n{output}"
    states = {step: json.loads((OUT / f"{step}.json").read_text()) for step in STEPS}
    shots = {step: cv2.imread(str(OUT / f"{step}.png")) for step in [*STEPS, "33a-before-select"]}
    return {"seconds": seconds, "result": result, "states": states, "shots": shots, "output": output}


def _max_diff(a, b):
    return max(abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb))


def _pair(state, control_point):
    pairs = [p for p in state["pairs"] if p["control_point"] == control_point]
    assert len(pairs) <= 1
    return pairs[0] if pairs else None


def _truth():
    path = ROOT / "sample_blend" / "make_sample.py"
    spec = importlib.util.spec_from_file_location("make_sample", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --- Pixels: how many differ in the part of the screen where the change must show -------------------


def _crop(image, box):
    left, top, right, bottom = box
    return image[top:bottom, left:right]


def _changed(a, b):
    return int((a != b).any(axis=-1).sum())


def changed_in(run, a, b, box):
    return _changed(_crop(run["shots"][a], box), _crop(run["shots"][b], box))


def header_box(state):
    """The strip at the top of the photo's editor where the picking tool writes "Next click: ..."."""
    left, top, _, _ = state["geometry"]["image_box"]
    x0, _, x1, _ = state["geometry"]["visible"]
    return [left + x0, top + 6, left + x1, top + 40]


def view3d_box(state):
    """The 3D View without its sidebar."""
    left, top, right, bottom = state["view3d"]["box"]
    if state["view3d"]["sidebar_open"]:
        right = min(right, state["view3d"]["sidebar_box"][0])
    return [left, top, right, bottom]


def fits(message):
    """Every line of a panel message is narrower than the room a label has: nothing is cut."""
    return max(message["widths"]) < message["room"]


# --- The walkthrough ---------------------------------------------------------------------------------


def test_every_step_ran_in_order(run):
    timings = run["result"]["timings"]
    steps = [timings[s] for s in ["started", *RUN_ORDER, "end"]]
    assert steps == sorted(steps), timings


def test_screenshots(run):
    for step in STEPS:
        path = OUT / f"{step}.png"
        data = path.read_bytes()[:24]
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", f"{path} is not a PNG"
        assert struct.unpack(">II", data[16:24]) == SCREEN
        image = run["shots"][step]
        assert image is not None and image.shape == (SCREEN[1], SCREEN[0], 3)
        assert image.std() > 10, f"{path} is blank"


def test_blender_starts_with_a_new_scene_and_escape_closes_the_splash(run):
    result, splash, empty = run["result"], run["states"]["01-splash"], run["states"]["02-empty-scene"]
    assert result["blender"].startswith("4.3") and result["enabled_by_install"]
    assert splash["filepath"] == "" and splash["objects"] == ["Camera", "Cube", "Light"]
    assert splash["photo_matches"] == [] and splash["windows"] == 1
    assert empty["objects"] == splash["objects"]  # Escape changed nothing in the scene
    # The splash (about 470 x 480 px in the middle) is gone: measured 159950 px changed.
    w, h = SCREEN
    middle = [w // 2 - 200, h // 2 - 200, w // 2 + 200, h // 2 + 200]
    assert changed_in(run, "01-splash", "02-empty-scene", middle) > 60000


def test_n_opens_the_sidebar_and_a_click_its_photo_match_tab(run):
    empty, state = run["states"]["02-empty-scene"], run["states"]["03-sidebar"]
    assert empty["view3d"]["sidebar_open"] is False and state["view3d"]["sidebar_open"] is True
    assert state["tabs"][-1] == CATEGORY and len(state["tab_rows"]) == len(state["tabs"])
    x, y = state["tab_click"]
    left, top, right, bottom = state["view3d"]["sidebar_box"]
    assert right - 25 <= x < right and top <= y < bottom  # on the tab strip
    # The panel is drawn where the sidebar is: measured 61241 px changed.
    assert changed_in(run, "02-empty-scene", "03-sidebar", state["view3d"]["sidebar_box"]) > 20000


def test_new_photo_match_through_the_file_browser(run):
    browser, state = run["states"]["04-file-browser"], run["states"]["05-new-photo-match"]
    assert browser["windows"] == 2 and browser["photo_matches"] == []  # the path typed, not yet taken
    assert state["windows"] == 1 and state["photo_matches"] == ["house_photo Camera"]
    assert state["camera"] == "house_photo Camera" and state["active_object"] == state["camera"]
    # The photo is shown in an Image Editor made beside the 3D View, with the picking tool.
    assert sorted(state["areas"]) == sorted(
        ["IMAGE_EDITOR", "VIEW_3D", "OUTLINER", "PROPERTIES", "DOPESHEET_EDITOR"]
    )
    assert state["image_shown"] == state["photo"] == PHOTO
    assert state["active_tool"] == TOOL and state["sidebar_open"]
    # No EXIF in the PNG: the lens is unknown, to be solved.
    assert state["focal_unknown"] is True and state["lens"] == 50.0
    assert state["next_text"] == "No control points: import or add them first"
    # The photo fills the new editor: measured 478155 px changed there.
    assert changed_in(run, "03-sidebar", "05-new-photo-match", state["geometry"]["image_box"]) > 100000


def test_the_image_editors_photo_match_tab_shows_the_lens_hint_in_full(run):
    state = run["states"]["06-image-tab"]
    assert state["sidebar_category"] == CATEGORY
    hint = state["hint"]
    assert " ".join(hint["lines"]) == state["focal_hint"] and state["focal_hint"].startswith("No EXIF")
    assert fits(hint), hint  # measured: the widest line 187 px of 218
    # The tab's panels replace the Tool tab's: measured 181602 px changed in the sidebar.
    assert changed_in(run, "05-new-photo-match", "06-image-tab", state["geometry"]["sidebar_box"]) > 40000


def test_import_through_the_file_browser_names_the_next_point_above_the_photo(run):
    before, state = run["states"]["06-image-tab"], run["states"]["07-imported"]
    truth = _truth()
    assert state["control_points"] == sorted(truth.CONTROL_POINTS) and before["control_points"] == []
    first = sorted(truth.CONTROL_POINTS)[0]
    assert state["next_text"] == f"Next click: {first} ({len(truth.CONTROL_POINTS)} unpaired)"
    # The line at the top of the photo changed from "No control points ..." to "Next click: ...":
    # measured 1656-1950 px changed in that strip (6 runs).
    assert changed_in(run, "06-image-tab", "07-imported", header_box(state)) > 300


def test_live_unticked_and_the_photo_given_the_window(run):
    state = run["states"]["08-room"]
    assert state["live_solve"] is False and state["live_click"] is not None
    assert state["areas"] == ["IMAGE_EDITOR"]  # Ctrl+Space
    geo = state["geometry"]
    assert geo["zoom"][0] > 0.9  # Shift+Home: the 1200 px photo at about 1:1
    assert geo["image_size"][1] * geo["zoom"][1] <= geo["image_region"][3]


def _check_pick(state, max_error):
    pair = _pair(state, state["control_point"])
    assert pair is not None and pair["image"] == state["picked_pixel"]
    # Exactly the pixel under the mouse, so screen, region and photo coordinates agree ...
    assert math.dist(state["picked_pixel"], state["expected_pixel"]) < 0.01
    # ... and that is where the point is in the photo, to within the mouse's whole pixels.
    assert math.dist(state["picked_pixel"], state["true_pixel"]) <= max_error
    assert state["last_operator"] == "RESECT_OT_pick_point"


def test_a_click_takes_the_point_the_header_names(run):
    imported, state = run["states"]["07-imported"], run["states"]["09-picked-next"]
    first = state["control_point"]
    assert state["next_before"] == imported["next_text"] == f"Next click: {first} (26 unpaired)"
    _check_pick(state, 1.0)  # zoom 1.02: half a screen pixel each way
    assert len(state["pairs"]) == 1 and state["has_result"] is False
    assert state["next_text"].startswith("Next click: ") and first not in state["next_text"]


def test_a_click_in_the_list_chooses_the_next_point(run):
    before, state, picked = (
        run["states"][s] for s in ("09-picked-next", "10-chosen-in-list", "11-picked-chosen")
    )
    wanted = state["wanted"]
    assert before["next_point"] != wanted
    assert state["next_control"] == state["next_point"] == wanted
    assert state["next_text"] == f"Next click: {wanted} (25 unpaired)"
    left, top, right, bottom = state["geometry"]["sidebar_box"]
    x, y = state["list_click"]
    assert left <= x < right and top <= y < bottom
    assert state["pairs"] == before["pairs"]  # choosing changes no pair
    # The name above the photo changed: measured 1961-1977 px changed in that strip (6 runs).
    assert changed_in(run, "09-picked-next", "10-chosen-in-list", header_box(state)) > 500
    assert picked["control_point"] == wanted
    _check_pick(picked, 1.0)


def test_solve_with_two_pairs_fails_with_the_whole_message_in_the_panel(run):
    before, state = run["states"]["11-picked-chosen"], run["states"]["12-solve-failed"]
    error = state["panel_error"]
    assert (
        error.startswith("4 enabled points are needed to find the camera, got 2") and error == state["error"]
    )
    assert error.endswith("pair 2 more points")
    assert " ".join(state["message"]["lines"]) == error
    assert fits(state["message"]), state["message"]  # measured: the widest line 194 px of 218
    assert state["camera_matrix"] == before["camera_matrix"] and state["has_result"] is False
    # The red box in the sidebar (the panel below moves down): measured 141996 px changed there.
    assert changed_in(run, "11-picked-chosen", "12-solve-failed", state["geometry"]["sidebar_box"]) > 30000


def test_two_ctrl_z_after_the_failed_solve_undo_the_two_clicks_and_redo_brings_them_back(run):
    before, undone, redone = (run["states"][s] for s in ("11-picked-chosen", "13-error-undo", "14-redo"))
    assert undone["pairs"] == [] and undone["panel_error"] == ""
    assert redone["pairs"] == before["pairs"]


def test_three_pairs_solve_from_the_current_pose(run):
    three, state = run["states"]["15-three-pairs"], run["states"]["16-from-pose"]
    assert len(three["pairs"]) == 3 and three["has_result"] is False
    assert state["seed_method"] == "initial" and state["error"] == ""
    assert state["matrix_before"] == three["camera_matrix"]
    assert _max_diff(state["camera_matrix"], three["camera_matrix"]) > 1e-3
    assert state["rms"] < 1e-6  # three pairs, six unknowns: an exact fit


def test_tab_chooses_the_next_unpaired_point(run):
    before, state = run["states"]["16-from-pose"], run["states"]["17-tab"]
    assert state["next_before"] == before["next_text"]
    assert state["next_point"] != before["next_point"]
    assert state["next_text"] == f"Next click: {state['next_point']} (23 unpaired)"
    # Measured 769-1293 px changed in the strip above the photo (6 runs).
    assert changed_in(run, "16-from-pose", "17-tab", header_box(state)) > 250


def test_every_pick_is_where_the_point_is(run):
    picks = run["result"]["picks"]
    assert len(picks) >= 10 and len({(p["photo"], p["name"]) for p in picks}) == len(picks)
    for p in picks:
        assert math.dist(p["picked"], p["true"]) <= 2.0, p


def test_solve_frees_the_unknown_lens_and_moves_the_camera(run):
    view, state = run["states"]["18-camera-view"], run["states"]["19-solved"]
    assert view["view3d"]["perspective"] == "CAMERA" and "VIEW_3D" in view["areas"]
    assert state["last_operator"] == "RESECT_OT_solve" and state["error"] == ""
    assert "focal_length" in state["solved"]
    assert state["model_text"] == f"Focal {state['lens']:.1f} mm: solved (no EXIF)"
    truth = _truth()
    # The sample's lens is shifted and the solve assumes the principal point in the middle: the
    # result is 2 % off (28.6 mm for 28 mm) with an RMS of 2.1 px (measured).
    assert state["lens"] == pytest.approx(truth.TRUE_LENS_MM, rel=0.05)
    assert 0.0 < state["rms"] < 3.0
    assert math.dist(state["position"], truth.TRUE_LOCATION) < 0.5
    assert all(fits(w) for w in state["warning_lines"])
    assert state["matrix_before"] == view["camera_matrix"]
    assert _max_diff(state["camera_matrix"], view["camera_matrix"]) > 0.1
    # Through the camera, the 3D View shows it moved: measured 53930-60046 px changed there.
    assert changed_in(run, "18-camera-view", "19-solved", view3d_box(state)) > 15000


def test_a_live_drag_moves_the_camera_and_a_wrong_drop_is_held_out(run):
    solved, state = run["states"]["19-solved"], run["states"]["20-dragged"]
    assert state["live_solve"] is True and state["matrix_before_drag"] == solved["camera_matrix"]
    name = state["dragged_pair"]
    during = state["matrices_during_drag"]
    assert len(during) >= 1, "the camera did not move during the drag"
    assert max(_max_diff(m, state["matrix_before_drag"]) for m in during) > 1e-4
    # Dropped 40 screen px off, the pair is found wrong on release and held out; the camera goes back.
    pair = next(p for p in state["pairs"] if p["name"] == name)
    assert math.dist(pair["image"], state["drag_start_pixel"]) > 10.0
    assert state["held_out"] == [name]
    # Placed by the nine others, the camera is back near where the ten put it (measured 0.020 of
    # its matrix, 2 cm), much nearer than where the drag had taken it (measured 0.080).
    back = _max_diff(state["camera_matrix"], state["matrix_before_drag"])
    assert back < 0.05 and back < 0.5 * _max_diff(during[-1], state["matrix_before_drag"])


def test_the_next_point_is_named_in_full_above_the_photo_beside_the_3d_view(run):
    for step in ("19-solved", "25-picked-after-reopen"):  # the editor is narrow there
        state = run["states"][step]
        x0, _, x1, _ = state["geometry"]["visible"]
        assert state["next_text_width"] + 12 <= x1 - x0, (step, state["next_text"], x1 - x0)
        # Written there (white on the sky): measured 493-515 white pixels in the strip.
        strip = _crop(run["shots"][step], header_box(state))
        assert (strip > 235).all(axis=-1).sum() > 150, step


def test_ctrl_z_undoes_the_drag(run):
    dragged, state = run["states"]["20-dragged"], run["states"]["21-drag-undone"]
    pair = next(p for p in state["pairs"] if p["name"] == dragged["dragged_pair"])
    assert math.dist(pair["image"], dragged["drag_start_pixel"]) < 1e-3
    assert state["held_out"] == []
    assert _max_diff(state["camera_matrix"], dragged["matrix_before_drag"]) < 1e-5


@pytest.mark.parametrize("step", ["21a-drag-cancelled", "21b-pick-cancelled"])
def test_escape_during_a_drag_puts_the_pairs_and_the_camera_back(run, step):
    undone, state = run["states"]["21-drag-undone"], run["states"][step]
    assert state["live_solve"] is True
    # The press took hold: the pair followed the mouse (48 screen px); a press off every point
    # had paired the header's next point, which the release would have kept.
    assert math.dist(state["held_pixel"], state["pressed_pixel"]) > 10.0
    if step == "21a-drag-cancelled":
        assert state["pairs_during"] == len(undone["pairs"])
        # With Live on the camera followed the point while it moved.
        assert max(_max_diff(m, state["matrix_before"]) for m in state["matrices_during"]) > 1e-4
    else:
        assert state["pairs_during"] == len(undone["pairs"]) + 1
    # Escape, then the release: the pairs, the camera, its result and the next point as before.
    assert state["pairs"] == state["pairs_before"] == undone["pairs"]
    assert _max_diff(state["camera_matrix"], undone["camera_matrix"]) < 1e-5
    assert state["result_kept"] and state["next_point"] == state["next_before"] == undone["next_point"]
    assert state["held_out"] == [] and state["error"] == ""
    # And the screen shows it: the photo, its marks and the header as after Ctrl+Z, the mouse back
    # where Ctrl+Z was pressed.
    left, top, _, bottom = state["geometry"]["image_box"]
    x0, _, x1, _ = state["geometry"]["visible"]
    assert changed_in(run, "21-drag-undone", step, [left + x0, top, left + x1, bottom]) == 0


def test_hovering_an_image_point_rings_its_empty_in_the_3d_view(run):
    state = run["states"]["22-hover"]
    assert state["hover_pair"] == run["states"]["20-dragged"]["dragged_pair"]
    before, after = run["shots"]["21-drag-undone"], run["shots"]["22-hover"]
    x, y = state["empty_screen"]
    ring = np.s_[y - 16 : y + 17, x - 16 : x + 17]  # the ring has a 12 px radius
    # Measured 233 px changed, 96 more white ones (overlay.NEXT, the highlight's colour).
    assert _changed(before[ring], after[ring]) > 80
    white = (after[ring] > 240).all(axis=-1).sum() - (before[ring] > 240).all(axis=-1).sum()
    assert white > 25, white


def test_ctrl_s_saves_under_the_typed_name_and_ctrl_o_reopens_it(run):
    before, saved, reopened = (run["states"][s] for s in ("22-hover", "23-saved", "24-reopened"))
    path = OUT / "saved" / "walkthrough.blend"
    assert saved["filepath"] == str(path) and path.is_file()
    assert before["filepath"] == "" and saved["pairs"] == before["pairs"]
    assert reopened["loads"] >= 1 and reopened["filepath"] == str(path)
    assert reopened["pairs"] == saved["pairs"] and reopened["camera_matrix"] == saved["camera_matrix"]
    assert reopened["active_tool"] == TOOL


def test_the_tool_picks_after_reopening(run):
    reopened, state = run["states"]["24-reopened"], run["states"]["25-picked-after-reopen"]
    assert len(state["pairs"]) == len(reopened["pairs"]) + 1
    assert state["next_before"] == reopened["next_text"]
    _check_pick(state, 2.0)  # zoom 0.55 in the Image Editor beside the 3D View


# --- Phase "block": several photos, a tie point, Solve Block (issue 10) ------------------------------

MESH_TOOL = "photo_resection.place_control_point"
TIE_WORLD = (-1.0, 0.0, 5.2)  # driver.TIE_WORLD: where the clicks in the two photos put the tie point


def _block_truth():
    path = ROOT / "sample_blend" / "make_block.py"
    spec = importlib.util.spec_from_file_location("make_block", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_block_sample_opens_through_the_file_browser(run):
    before, state = run["states"]["25-picked-after-reopen"], run["states"]["26-block-opened"]
    assert (
        state["filepath"] == str(OUT / "input" / "block.blend") and state["loads"]
        if "loads" in state
        else True
    )
    assert state["filepath"] == str(OUT / "input" / "block.blend")
    assert before["filepath"].endswith("walkthrough.blend")
    assert len(state["photo_matches"]) == 7 and state["ties"] == 54 and state["ties_placed"] == 0
    assert set(state["lens_groups"].values()) == {"Sample camera"}  # one lens for the seven photos
    assert state["view3d"]["sidebar_open"] is True


def test_a_click_on_a_photos_row_shows_it_to_pick_on(run):
    state = run["states"]["27-block-photo"]
    # The file has no Image Editor: the row's click made one beside the 3D View, with the tool.
    assert state["camera"] == "Front" and state["image_shown"] == state["photo"] == "front.png"
    assert "IMAGE_EDITOR" in state["areas"] and "VIEW_3D" in state["areas"]
    assert state["active_tool"] == TOOL and state["sidebar_category"] == CATEGORY


def test_new_tie_point_is_picked_in_two_photos(run):
    new, first, second = (
        run["states"][s] for s in ("28-new-tie-point", "29-tie-first-photo", "30-tie-second-photo")
    )
    assert new["tie"]["is_tie"] and not new["tie"]["placed"] and new["tie"]["in_photos"] == []
    assert new["next_text"] == "Next click: tie point Tie" and new["active_object"] == "Tie"
    assert first["camera"] == "Front" and first["control_point"] == "Tie"
    _check_pick(first, 2.0)  # the photo at about 0.6 in the Image Editor beside the 3D View
    # In the second photo the list, filtered by Ctrl+F and the name, chose it.
    assert second["camera"] == "Front left" and second["control_point"] == "Tie"
    assert second["next_before"] == "Next click: tie point Tie"
    _check_pick(second, 2.0)
    assert sorted(second["tie"]["in_photos"]) == ["Front", "Front left"]


def test_solve_block_places_the_tie_point_with_standard_errors(run):
    state = run["states"]["31-block-solved"]
    before = state["before"]
    assert state["last_operator"] == "RESECT_OT_solve_block"
    tie = state["tie"]
    assert tie["placed"] and before["tie"]["location"] == [0.0, 0.0, 0.0]
    # Measured 0.032 m from where the two clicks were aimed, standard errors 0.009-0.020 m.
    assert math.dist(tie["location"], TIE_WORLD) < 0.1
    assert all(0.0 < e < 0.1 for e in tie["std_error"])
    assert state["ties_placed"] == state["ties"] == 55
    truth = _block_truth()
    for name, m in state["cameras"].items():
        assert _max_diff(m, before["cameras"][name]) > 0.01, name  # every camera moved ...
        true = truth.true_cameras()[name]["location"]
        assert math.dist([row[3] for row in m[:3]], true) < 0.2, name  # ... to where it was
    # One lens for the group: measured 23.957 mm for the true 24 (the files start at 26).
    assert all(abs(lens - truth.LENS_MM) < 0.3 for lens in state["lenses"].values())


def test_ctrl_z_undoes_solve_block_and_ctrl_shift_z_redoes_it(run):
    solved, undone, shown = (
        run["states"][s] for s in ("31-block-solved", "32-block-undone", "33-tie-errors")
    )
    assert undone["tie"]["placed"] is False and undone["tie"]["location"] == [0.0, 0.0, 0.0]
    assert undone["cameras"] == solved["before"]["cameras"] and undone["ties_placed"] == 0
    assert undone["lenses"] == solved["before"]["lenses"]
    assert shown["redone"]["cameras"] == solved["cameras"]
    assert shown["redone"]["tie"]["location"] == solved["tie"]["location"]


def test_a_click_on_the_tie_point_shows_its_errors_in_the_panel(run):
    state = run["states"]["33-tie-errors"]
    assert state["active_object"] == "Tie" and state["measures_for"] == "Tie"
    assert state["tie"]["std_error"] is not None
    x, y = state["select_click"]
    assert math.dist([x, y], state["tie"]["screen"]) < 1.5  # the click was on the Empty
    # The tie point's box (position and errors) appears in the sidebar: measured 95259 px changed.
    box = state["geometry"]["sidebar_box"]
    assert changed_in(run, "33a-before-select", "33-tie-errors", box) > 10000


def _orange(image):
    """The ellipsoids' colour (ellipsoids.COLOUR, drawn at 0.9 alpha), in a BGR screenshot."""
    b, g, r = (image[..., k].astype(int) for k in range(3))
    return (r > 180) & (r - b > 100) & (g > 70) & (g < 200)


def test_error_ellipsoids_are_drawn_in_the_3d_view(run):
    state = run["states"]["34-ellipsoids"]
    assert state["show_ellipsoids"] is True and state["exaggeration"] == 20.0
    left, top, right, bottom = state["view3d_region"]
    rings = [(x, y) for x, y in state["rings"] if left + 2 <= x < right - 2 and top + 2 <= y < bottom - 2]
    assert len(rings) > 100

    def near_orange(step):
        mask = _orange(run["shots"][step])
        return sum(bool(mask[y - 2 : y + 3, x - 2 : x + 3].any()) for x, y in rings)

    # Along the new tie point's three rings (read back from its covariance): measured 269 of 270
    # points with the rings' orange within 2 px, 13 before the tick (other points' labels).
    assert near_orange("34-ellipsoids") > 0.8 * len(rings)
    assert near_orange("33-tie-errors") < 0.3 * len(rings)


# --- Phase "mesh_point": Place Control Point on the mesh (issue 12) ----------------------------------


def test_the_place_control_point_tool_is_chosen_from_the_3d_views_toolbar(run):
    state = run["states"]["35-place-tool"]
    assert state["active_tool_3d"] == MESH_TOOL
    x, y = state["tool_click"]
    assert x < state["view3d"]["box"][0] + 60  # on the toolbar at the left of the 3D View


def test_a_click_on_the_mesh_places_a_control_point_on_its_surface(run):
    state = run["states"]["36-placed-on-mesh"]
    placed = state["placed"]
    assert (
        state["new_objects"] == [placed["name"]] and state["last_operator"] == "RESECT_OT_place_control_point"
    )
    # Named and parented after the object hit ("Walls" is the mesh's own name).
    assert placed["name"] == "Walls.001" and placed["parent"] == "Walls" and placed["is_control"]
    # Where the view ray through the clicked pixel meets the wall (cast again in the driver with
    # Blender's view3d_utils and Scene.ray_cast), on the mesh's surface.
    assert state["view_hit_object"] == "Walls"
    assert math.dist(placed["location"], state["view_hit"]) < 1e-4
    assert placed["wall_distance"] < 1e-4
    assert math.dist(placed["screen"], state["place_click"]) < 1.5


# --- Phase "project_photo": the photo projected onto the sample's walls (issue 12) -------------------

PROJECTED = "Photo of house_photo Camera"  # project_photo.project names the material after the camera


def _wall_colour_error(run, step, samples, frame):
    """The median over the sample points on the walls of how far the screenshot's colour is from the
    photo's at the same place of the camera's frame (5 x 5 px means, the largest channel difference):
    looking through the camera, a projected photo shows the photo itself there."""
    photo = cv2.imread(str(OUT / "input" / PHOTO))
    left, top, right, bottom = frame
    small = cv2.resize(photo, (round(right - left), round(bottom - top)), interpolation=cv2.INTER_AREA)
    shot = run["shots"][step].astype(float)
    errors = []
    for x, y, _u, _v in samples:
        sx, sy = x - round(left), y - round(top)
        a = shot[y - 2 : y + 3, x - 2 : x + 3].reshape(-1, 3).mean(axis=0)
        b = small[sy - 2 : sy + 3, sx - 2 : sx + 3].reshape(-1, 3).astype(float).mean(axis=0)
        errors.append(abs(a - b).max())
    return float(np.median(errors))


def test_the_sample_is_solved_and_a_click_selects_its_walls(run):
    state = run["states"]["37-house-selected"]
    assert state["filepath"] == str(OUT / "input" / "sample.blend")
    assert state["has_result"] and state["perspective"] == "CAMERA"
    assert state["selected"] == ["Walls"] and state["active_object"] == "Walls"
    assert state["slots"]["Walls"] == [["DATA", "Brick"]] and state["photo_materials"] == []
    # The solved camera is the true one (26 pairs, 0.3 px noise): measured 0.008 m off.
    assert math.dist([row[3] for row in state["camera_matrix"][:3]], _truth().TRUE_LOCATION) < 0.05
    assert len(state["samples"]) > 100  # points of the walls seen through the camera


def test_project_photo_shows_the_photo_on_the_walls_and_ctrl_z_removes_it(run):
    selected, state, undone = (
        run["states"][s] for s in ("37-house-selected", "38-photo-projected", "39-projection-undone")
    )
    assert state["last_operator"] == "RESECT_OT_project_photo"
    # The material in an object-linked slot (the mesh keeps its own), with the photo as its texture.
    assert state["slots"]["Walls"] == [["OBJECT", PROJECTED]] and state["photo_materials"] == [PROJECTED]
    assert state["material_photo"] == PHOTO
    assert all(slots == selected["slots"][name] for name, slots in state["slots"].items() if name != "Walls")
    assert state["shading"] == "RENDERED" and state["perspective"] == "CAMERA"
    assert state["samples"] == selected["samples"]  # the view did not move
    # Where the walls are, the view shows the photo's colours: measured a median of 4.2-5.9 (of 255)
    # over 206 points, 28.8 in Solid shading before. (The walls' own material rendered after Ctrl+Z
    # measured 8.7-24.3: the photo was rendered from this very scene, and how close it comes
    # depends on how many Cycles samples the machine managed, so it is not a reliable contrast.)
    projected = _wall_colour_error(run, "38-photo-projected", state["samples"], state["frame"])
    solid = _wall_colour_error(run, "37-house-selected", state["samples"], state["frame"])
    assert projected < 10.0 and solid > 15.0, (projected, solid)
    # Ctrl+Z: the material gone, the walls' own slot back.
    assert undone["slots"] == selected["slots"] and undone["photo_materials"] == []
    assert undone["shading"] == "RENDERED"


# --- Phase "draw_lines": a camera from lines, an origin and a reference distance (issue 11) ----------

LINE_TOOL = "photo_resection.draw_lines"
LINES_ORIGIN = (4.0, -3.0, 0.0)  # driver.LINES_ORIGIN: the corner clicked as the world origin


def test_a_new_photo_match_and_the_draw_lines_tool_from_the_toolbar(run):
    state = run["states"]["40-lines-tool"]
    assert state["camera"] == "house_photo Camera.001" and state["pairs"] == [] and state["lines"] == []
    assert state["active_tool"] == LINE_TOOL and state["tool_mode"] == "LINE"
    assert state["focal_unknown"] is True  # no EXIF: the focal length is solved from the lines
    x, _ = state["tool_click"]
    left = state["geometry"]["image_box"][0]
    assert left <= x < left + 60  # on the Image Editor's toolbar


def test_lines_are_drawn_by_drags_along_the_axis_the_keys_chose(run):
    state = run["states"]["41-lines-drawn"]
    drawn = state["drawn"]
    assert [line["direction"] for line in state["lines"]] == ["y", "y", "x", "x", "x", "z", "z", "z"]
    assert [d["name"] for d in drawn] == [t[0] for t in state["truth"] if t[1] == "y"] + [
        t[0] for t in state["truth"] if t[1] == "x"
    ] + [t[0] for t in state["truth"] if t[1] == "z"]
    for d, line in zip(drawn, state["lines"], strict=True):
        # Each end exactly where the mouse was pressed and released, and within a screen pixel of
        # the edge's end in the photo (zoom 1.02).
        assert [line["a"], line["b"]] == d["got"]
        for got, expected, true in zip(d["got"], d["expected"], d["true"], strict=True):
            assert math.dist(got, expected) < 0.01
            assert math.dist(got, true) < 1.0, d
    # Mode Origin: a click put the world origin on the corner.
    origin = state["origin"]
    assert state["reference"]["use_origin"] and state["reference"]["origin"] == origin["got"][0]
    assert math.dist(origin["got"][0], origin["true"][0]) < 1.0


def test_the_reference_distance_is_a_drag_along_x(run):
    state = run["states"]["42-reference"]
    ref, drag = state["reference"], state["reference_drag"]
    assert state["tool_mode"] == "REFERENCE"  # Mode Reference chosen in the Tool tab
    assert ref["use_distance"] and ref["axis"] == "x" and ref["length"] == 1.0  # typed next
    assert [ref["a"], ref["b"]] == drag["got"]
    for got, expected, true in zip(drag["got"], drag["expected"], drag["true"], strict=True):
        assert math.dist(got, expected) < 0.01 and math.dist(got, true) < 1.0


def _rotation_error_deg(a, b):
    r = np.array(a)[:3, :3].T @ np.array(b)[:3, :3]
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))))


def test_solve_from_lines_finds_the_true_camera(run):
    state = run["states"]["43-lines-solved"]
    truth = _truth()
    assert state["reference"]["length"] == 5.0 and state["error"] == ""
    assert state["pairs"] == [] and state["lines_used"] == 8
    assert state["headline"].startswith("RMS ") and "0 pairs, 8 lines" in state["headline"]
    # The new photo match assumes the principal point at the photo's centre, 60 px from the true one
    # (the sample's lens shift): that turns the camera by up to atan(60 / 933) = 3.7 degrees and so
    # moves it by up to 3.7 degrees times its 11.5 m from the origin, 0.74 m. Measured: focal length
    # 929.1 px for 933.3 (0.45 %), rotation 2.9 degrees, position 0.35 m off.
    assert state["focal_px"] == pytest.approx(truth.true_principal_distance_px(), rel=0.03)
    assert state["lens"] == pytest.approx(truth.TRUE_LENS_MM, rel=0.03)
    true_matrix = truth.true_matrix_world()
    assert _rotation_error_deg(state["camera_matrix"], true_matrix) < 4.0
    # The world origin is the corner clicked: the camera relative to it.
    expected = [true_matrix[k][3] - LINES_ORIGIN[k] for k in range(3)]
    assert math.dist([row[3] for row in state["camera_matrix"][:3]], expected) < 0.8
    assert math.dist(state["position"], expected) < 0.8


def test_the_result_box_says_what_fixed_what(run):
    state = run["states"]["44-lines-result"]
    assert state["constraints"] == [
        "principal point: fixed",
        "focal length: from the vanishing points of y and x",
        "rotation: from the vanishing points of y and x and z",
        "position: from the origin; scale: from the reference distance",
    ]
    for words in state["constraints"]:
        assert words in state["details"]
    assert sum(line.startswith("line L") for line in state["details"]) == 8


# --- Phase "bake_texture": Bake Photo Texture on the sample's walls ----------------------------------

BAKED = "Baked photo of Walls"  # bake_texture names the material and the image after the mesh


def test_bake_texture_asks_for_its_settings_then_bakes_the_photo_onto_the_walls(run):
    dialog, state, undone = (
        run["states"][s] for s in ("45-bake-dialog", "46-texture-baked", "47-bake-undone")
    )
    # The button opened a dialog (Size, Photos, OK): nothing baked until its OK (Return).
    assert dialog["baked"] is False and dialog["baked_image"] is None
    assert dialog["slots"]["Walls"] == [["DATA", "Brick"]]
    assert state["last_operator"] == "RESECT_OT_bake_photo_texture" and state["baked"]
    # The image at the dialog's default size, packed into the .blend, shown by the material.
    assert state["baked_image"] == {"size": [2048, 2048], "packed": True}
    assert state["baked_material_image"] == "Walls photo texture"
    assert state["slots"]["Walls"] == [["OBJECT", BAKED]]
    assert all(slots == dialog["slots"][n] for n, slots in state["slots"].items() if n != "Walls")
    # Where the view (through the camera) meets the walls, the texture holds the photo's colour
    # there (the largest channel difference, of 0..255, median over the points): measured 3.8 for
    # 11 x 11 means. At 3 x 3 px (bricks, mortar, frames) the texture follows the photo at the same
    # point much closer than the photo at the other points (measured 16.7 against 27.9).
    texels = state["texels"]
    assert len(texels) > 100

    def median(pairs):
        errors = sorted(max(abs(a - b) for a, b in zip(t, p)) for t, p in pairs)
        return errors[len(errors) // 2]

    assert median((t[0], t[1]) for t in texels) < 6.0
    same = median((t[2], t[3]) for t in texels)
    other = median((a[2], b[3]) for a, b in zip(texels, texels[7:]))
    assert same < 0.8 * other, (same, other)
    # Ctrl+Z: the walls' own material back, the baked material's slot gone.
    assert undone["baked"] is False and undone["slots"]["Walls"] == [["DATA", "Brick"]]


# --- Phase "lines_reopen": the lines' photo match after Ctrl+S and Ctrl+O ----------------------------


def test_the_drawn_lines_survive_reopening_and_solve_gives_the_same_camera(run):
    solved, reopened, again = (
        run["states"][s] for s in ("44-lines-result", "48-lines-reopened", "49-lines-solved-again")
    )
    saved = reopened["saved"]
    assert reopened["filepath"] == str(OUT / "input" / "sample.blend")
    assert saved["camera"] == reopened["camera"] == "house_photo Camera.001"
    # The lines, their axes, the origin and the reference distance, as drawn and typed.
    assert reopened["lines"] == saved["lines"] == solved["lines"] and len(reopened["lines"]) == 8
    assert reopened["reference"] == saved["reference"] and reopened["reference"]["length"] == 5.0
    assert reopened["camera_matrix"] == saved["camera_matrix"]
    assert reopened["active_tool"] == LINE_TOOL
    # Solve again: the same camera (measured 0 difference: the same data, the same solve).
    assert again["last_operator"] == "RESECT_OT_solve" and again["error"] == ""
    assert again["lines_used"] == 8
    assert _max_diff(again["camera_matrix"], saved["camera_matrix"]) < 1e-5
    assert again["focal_px"] == pytest.approx(saved["focal_px"], rel=1e-6)


# --- Phase "block_again": the block reopened, solved again, exported, a tie point measured ------------

TIE2_WORLD = (-2.5, 0.0, 5.2)  # driver.TIE2_WORLD: where the clicks put the second tie point
GCP_CRS = "EPSG:32633"  # driver.GCP_CRS: typed into the file browser's options


def _quaternion_matrix(w, x, y, z):
    """Rotation matrix of a unit quaternion (Hamilton, COLMAP's QW QX QY QZ)."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _read_colmap(folder):
    """COLMAP's text model read here, independently of the add-on: cameras, images (name -> camera
    centre, cam_to_world in Blender's camera axes, 2D points), 3D points (id -> xyz)."""

    def rows(name):
        lines = (folder / name).read_text().splitlines()
        return [line.split() for line in lines if line.strip() and not line.startswith("#")]

    cameras = {
        int(r[0]): (r[1], int(r[2]), int(r[3]), [float(v) for v in r[4:]]) for r in rows("cameras.txt")
    }
    images, image_rows = {}, rows("images.txt")
    for head, points in zip(image_rows[::2], image_rows[1::2]):
        qw, qx, qy, qz, tx, ty, tz = (float(v) for v in head[1:8])
        world_to_cv = _quaternion_matrix(qw, qx, qy, qz)
        centre = -world_to_cv.T @ np.array([tx, ty, tz])
        cam_to_world = world_to_cv.T @ np.diag([1.0, -1.0, -1.0])  # OpenCV's y down, z forward
        xys = [(float(points[k]), float(points[k + 1]), int(points[k + 2])) for k in range(0, len(points), 3)]
        images[head[9]] = {"camera": int(head[8]), "centre": centre, "rotation": cam_to_world, "points": xys}
    points = {int(r[0]): [float(v) for v in r[1:4]] for r in rows("points3D.txt")}
    return cameras, images, points


def test_the_block_reopened_and_solved_again_gives_the_same_cameras(run):
    saved, reopened, again = (
        run["states"][s] for s in ("36-placed-on-mesh", "50-block-reopened", "51-block-solved-again")
    )
    assert reopened["filepath"] == str(OUT / "input" / "block.blend")
    # As saved: the solved cameras, the tie point, the control point placed on the mesh.
    assert reopened["cameras"] == saved["cameras"] and reopened["lenses"] == saved["lenses"]
    assert reopened["tie"]["location"] == saved["tie"]["location"] and reopened["tie"]["placed"]
    assert "Walls.001" in reopened["control_points"]
    assert again["last_operator"] == "RESECT_OT_solve_block"
    # Solve Block from the solved block: the same cameras and tie point (measured: no difference).
    assert sorted(again["cameras"]) == sorted(reopened["cameras"]) and len(again["cameras"]) == 7
    for name, m in again["cameras"].items():
        assert _max_diff(m, reopened["cameras"][name]) < 1e-5, name
    assert again["lenses"] == pytest.approx(reopened["lenses"], abs=1e-4)
    assert math.dist(again["tie"]["location"], reopened["tie"]["location"]) < 1e-4


def test_in_block_unticked_leaves_a_photo_out_of_solve_block_saying_so(run):
    again, off, reports = (
        run["states"][s] for s in ("51-block-solved-again", "51a-left-out-of-block", "51b-left-out-reports")
    )
    name = off["left_out"]
    # The click on the checkbox left of the photo's row unticked it, and only it.
    x, y = off["checkbox_click"]
    left, top, right, bottom = off["sidebar_box"]
    assert left <= x < left + (right - left) // 4 and top <= y < bottom
    assert off["in_block"] == {n: n != name for n in again["in_block"]} and len(off["in_block"]) == 7
    assert off["last_operator"] == "RESECT_OT_solve_block"
    # The photo left out stays where it was; the six others solved again without it: near where the
    # seven put them (measured: 7 mm at most), not bit for bit (one photo's rays fewer).
    assert off["cameras"][name] == off["before"]["cameras"][name]
    moved = [_max_diff(m, again["cameras"][cam]) for cam, m in off["cameras"].items() if cam != name]
    assert len(moved) == 6 and max(moved) < 0.05 and max(moved) > 0.0, moved
    lines = reports["reports"]
    assert any(f"Left out (In Block off): {name}" in line for line in lines), lines
    assert any("Block solved: 6 of 7 photo match(es) placed" in line for line in lines), lines


def test_export_block_to_colmap_writes_the_cameras_and_tie_points(run):
    state = run["states"]["52-colmap-exported"]
    folder = OUT / "saved" / "block_colmap"
    assert sorted(p.name for p in folder.iterdir()) == ["cameras.txt", "images.txt", "points3D.txt"]
    cameras, images, points = _read_colmap(folder)
    truth = _block_truth()
    # One camera: the block's one lens, solved (measured 23.96 mm for the true 24 at 36 mm width).
    assert len(cameras) == 1
    model, width, height, params = cameras[1]
    assert (width, height) == (640, 480) and model in ("SIMPLE_PINHOLE", "SIMPLE_RADIAL", "FULL_OPENCV")
    assert params[0] == pytest.approx(state["lenses"]["Front"] / 36.0 * 640, rel=1e-4)
    # The seven photos by their file names, each where its camera is in the scene.
    assert sorted(images) == sorted(state["photo_files"].values()) and len(images) == 7
    for cam, file_name in state["photo_files"].items():
        m = np.array(state["cameras"][cam])
        image = images[file_name]
        assert np.abs(image["centre"] - m[:3, 3]).max() < 1e-4, cam
        assert np.abs(image["rotation"] - m[:3, :3]).max() < 1e-4, cam
        assert math.dist(image["centre"], truth.true_cameras()[cam]["location"]) < 0.2, cam
    # Every placed tie point and every picked control point (make_block.CONTROL; the one placed on
    # the mesh has no pick, so no track) at its position in the scene; the new tie point among them.
    assert len(points) == len(state["tie_locations"]) + len(truth.CONTROL) and len(points) >= 59
    known = [*state["tie_locations"].values(), *(state["controls"][n] for n in truth.CONTROL)]
    for xyz in points.values():
        assert min(math.dist(xyz, k) for k in known) < 1e-4, xyz
    tie = state["tie"]["location"]
    assert min(math.dist(tie, p) for p in points.values()) < 1e-4
    # The tracks: each photo's 2D points that name a 3D point name one that is written.
    assert all(pid == -1 or pid in points for image in images.values() for _, _, pid in image["points"])


def test_export_gcp_list_takes_the_typed_coordinate_system_and_refuses_blanks_in_names(run):
    colmap, browser, state = (
        run["states"][s] for s in ("52-colmap-exported", "53-gcp-browser", "54-gcp-refused")
    )
    # The coordinate system typed into the file browser's options reached the operator.
    assert browser["operator"] == "RESECT_OT_export_gcp_list" and browser["crs"] == GCP_CRS
    assert browser["windows"] == 2
    # The block sample's control points are named with blanks ("Wall FL base"), which ODM's
    # gcp_list.txt cannot hold: the export refuses (its report names the point) and writes nothing.
    assert any(" " in name for name in state["controls"])
    assert state["windows"] == 1 and state["gcp_written"] is False
    assert state["files"] == colmap["files"] and not (OUT / "saved" / "gcp_list.txt").exists()
    assert state["cameras"] == colmap["cameras"] and state["controls"] == colmap["controls"]


def test_measure_tie_points_places_a_new_tie_point_with_the_cameras_held(run):
    picked, state, undone = (
        run["states"][s] for s in ("55-tie2-second-photo", "56-tie-measured", "57-measure-undone")
    )
    before = state["before"]
    name = picked["control_point"]
    assert name.startswith("Tie.") and picked["tie2"]["is_tie"] and not picked["tie2"]["placed"]
    _check_pick(picked, 2.0)
    assert sorted(picked["tie2"]["in_photos"]) == ["Front", "Front left"]
    assert state["last_operator"] == "RESECT_OT_measure_tie_points"
    tie2 = state["tie2"]
    # Where the two clicks were aimed (measured 0.010 m off), with standard errors (0.008-0.017 m).
    assert tie2["placed"] and math.dist(tie2["location"], TIE2_WORLD) < 0.15
    assert all(0.0 < e < 0.1 for e in tie2["std_error"])
    assert state["cameras"] == before["cameras"] and state["lenses"] == before["lenses"]  # held
    # Ctrl+Z: the tie point unplaced again, where it was.
    assert undone["tie2"]["placed"] is False and undone["tie2"]["location"] == before["tie2"]["location"]
    assert undone["cameras"] == before["cameras"]


# --- Phase "project_faceless": Project Photo with a mesh of edges only among the selection -----------

FACELESS = "Circle"  # driver.FACELESS: Add > Mesh > Circle, its Fill Type Nothing
LEFT_OUT = "Left out (no faces to show the photo on): Circle"  # project_photo's warning, in full


def _warm(image, box):
    """Pixels of a warning's yellow (the status bar's warning icon) in a box of a screenshot; the
    icon of an INFO report is blue, an ERROR's red."""
    b, g, r = (_crop(image, box)[..., k].astype(int) for k in range(3))
    return int(((r - b > 80) & (g - b > 40) & (r > 150)).sum())


def test_add_mesh_circle_from_the_add_menus_search_gives_a_mesh_without_faces(run):
    state = run["states"]["65-circle-added"]
    assert state["new_objects"] == [FACELESS] and state["last_operator"] == "OBJECT_OT_select_all"
    assert state["mesh_counts"][FACELESS] == [32, 32, 0]  # the circle's defaults: a ring of edges
    assert state["slots"][FACELESS] == []
    # A selected everything: the circle and the house's meshes with faces.
    assert set(state["mesh_counts"]) <= set(state["selected"])
    assert sum(1 for *_, faces in state["mesh_counts"].values() if faces) == 8


def test_project_photo_leaves_the_faceless_mesh_out_and_the_user_is_told(run):
    selected, state, info = (
        run["states"][s] for s in ("65-circle-added", "66-faceless-projected", "67-faceless-warning")
    )
    assert state["last_operator"] == "RESECT_OT_project_photo"
    material = f"Photo of {state['camera']}"
    with_faces = [name for name, (*_, faces) in selected["mesh_counts"].items() if faces]
    for name in with_faces:  # every slot of every mesh with faces shows the photo
        assert state["slots"][name] and all(s == ["OBJECT", material] for s in state["slots"][name]), name
    assert state["slots"][FACELESS] == [] and material in state["photo_materials"]
    # The status bar shows the last report: the warning, with its yellow icon (measured 301 px), not
    # the INFO on what was projected (a blue icon, seen there while the warning came first).
    box = state["status_bar"]
    assert _warm(run["shots"]["66-faceless-projected"], box) > 100
    assert _warm(run["shots"]["65-circle-added"], box) < 20
    # The Info editor (Scripting workspace, A and Ctrl+C) lists both reports, the warning last.
    assert info["workspace"] == "Scripting"
    assert info["reports"][-1] == LEFT_OUT
    assert info["reports"][-2] == (
        f"'{material}' shows the photo on {len(with_faces)} object(s); their own materials are kept in "
        "their meshes"
    )


# --- Phase "crosswise": pairs picked crosswise, the large-residual warning, saved and reopened -------

LARGE = "the residuals are large (RMS "  # core/robustness/diagnostics.large_residuals, a pixel photo


def _house_pixels():
    """{name: (u, v)}: where each control point is in the sample's photo (its pairs file)."""
    import csv

    with open(ROOT / "examples" / "house_points.csv", newline="") as f:
        return {row["name"]: (float(row["u"]), float(row["v"])) for row in csv.DictReader(f)}


def _large(state):
    warnings = [w for w in state["warnings"] if w.startswith(LARGE)]
    assert len(warnings) == 1, state["warnings"]
    return warnings[0]


def test_pairs_picked_crosswise_give_the_large_residual_warning_in_the_panel(run):
    picked, state = run["states"]["68-crosswise-picked"], run["states"]["69-crosswise-solved"]
    names, pixels = picked["crosswise"], _house_pixels()
    assert len(names) == len(picked["pairs"]) == 6 and not picked["has_result"]
    assert picked["live_solve"] is False  # only Solve solves
    for i, name in enumerate(names):  # each clicked where the next point is (the last: the first)
        assert math.dist(_pair(picked, name)["image"], pixels[names[(i + 1) % len(names)]]) <= 2.0, name
    assert state["last_operator"] == "RESECT_OT_solve" and state["error"] == ""
    # No single pair explains the misfit: none is held out, and the camera is not presented as sound
    # (measured RMS 115.7 px, the focal length solved to 1 mm).
    assert state["held_out"] == [] and all(p["enabled"] for p in state["pairs"])
    warning = _large(state)
    assert f"RMS {state['rms']:.3g} px" in warning and state["rms"] > 20.0
    assert warning.rsplit("(", 1)[1].rstrip(")") in names  # the worst pair named
    # The panel (its draw() read back) shows it in full under the headline, both with the error icon.
    assert ["ERROR", warning] in state["messages"]
    headline = state["messages"][state["messages"].index(["ERROR", warning]) - 1]
    assert headline[0] == "ERROR" and headline[1].startswith("RMS ") and "6 pairs" in headline[1]
    assert not any(text.startswith(LARGE) for _, text in picked["messages"])
    assert all(fits(w) for w in state["warning_lines"]), state["warning_lines"]
    # The box appears in the sidebar: measured 102738 px changed there.
    box = state["geometry"]["sidebar_box"]
    assert changed_in(run, "68-crosswise-picked", "69-crosswise-solved", box) > 30000


def test_the_large_residual_warning_is_shown_after_reopening_and_again_after_solving(run):
    solved, reopened, again = (
        run["states"][s]
        for s in ("69-crosswise-solved", "70-crosswise-reopened", "71-crosswise-solved-again")
    )
    assert reopened["filepath"] == str(OUT / "input" / "sample.blend")
    assert reopened["saved"]["filepath"] == reopened["filepath"]
    assert reopened["camera"] == solved["camera"] and reopened["pairs"] == solved["pairs"]
    # As saved: the result and its warning, shown by the panel as before.
    warning = _large(solved)
    assert reopened["warnings"] == solved["warnings"] and reopened["rms"] == solved["rms"]
    assert ["ERROR", warning] in reopened["messages"]
    # Solve again: the same misfit and the same warning (measured the same RMS to 1e-14).
    assert again["last_operator"] == "RESECT_OT_solve" and again["error"] == ""
    assert again["rms"] == pytest.approx(solved["rms"], rel=1e-6)
    assert _large(again) == warning and ["ERROR", warning] in again["messages"]
    assert again["held_out"] == []


# --- Phase "imports": File > New, File > Import of an fSpy project and of a COLMAP model --------------


def _fspy_file(path):
    """(state JSON, image size) of an .fspy file, read here: "fspy", u32 version, JSON size, image
    size, the JSON, then the image (a PNG: its IHDR gives the size)."""
    data = path.read_bytes()
    assert data[:4] == b"fspy"
    _, json_size, _ = struct.unpack("<III", data[4:16])
    image = data[16 + json_size :]
    assert image[:8] == b"\x89PNG\r\n\x1a\n"
    return json.loads(data[16 : 16 + json_size]), struct.unpack(">II", image[16:24])


def test_file_new_general_gives_a_new_scene(run):
    state = run["states"]["58-new-file"]
    assert state["menu"]["keys"] == ["n", "g"]
    x0, x1 = state["menu"]["words"][1]
    assert x0 <= state["menu"]["file_click"][0] <= x1  # the click was on File
    assert state["filepath"] == "" and state["objects"] == ["Camera", "Cube", "Light"]
    assert state["photo_matches"] == [] and state["windows"] == 1


def test_file_import_fspy_gives_a_photo_match_on_fspys_lines_solved(run):
    browser, state = run["states"]["59-fspy-browser"], run["states"]["60-fspy-imported"]
    assert browser["operator"] == "RESECT_OT_import_fspy" and browser["photo_matches"] == []
    fspy, size = _fspy_file(OUT / "input" / "defaults.fspy")
    assert state["photo_matches"] == ["defaults Camera"] and state["camera"] == "defaults Camera"
    assert state["image_shown"] == state["photo"] and state["geometry"]["image_size"] == list(size)
    assert state["has_result"] and state["error"] == ""
    # fSpy's two segments per vanishing point, in pixels (fSpy keeps them relative to the image).
    vps = (
        fspy["controlPointsStateBase"]["firstVanishingPoint"],
        fspy["controlPointsState2VP"]["secondVanishingPoint"],
    )
    axes = [
        fspy["calibrationSettingsBase"][k][0] for k in ("firstVanishingPointAxis", "secondVanishingPointAxis")
    ]
    expected = [
        (axis, [[p["x"] * size[0], p["y"] * size[1]] for p in segment])
        for axis, vp in zip(axes, vps)
        for segment in vp["lineSegments"]
    ]
    assert [line["direction"] for line in state["lines"]] == [axis for axis, _ in expected]
    for line, (_, ends) in zip(state["lines"], expected, strict=True):
        assert math.dist(line["a"], ends[0]) < 1e-3 and math.dist(line["b"], ends[1]) < 1e-3
    origin = fspy["controlPointsStateBase"]["origin"]
    assert state["reference"]["use_origin"]
    assert math.dist(state["reference"]["origin"], [origin["x"] * size[0], origin["y"] * size[1]]) < 1e-3
    # The solved camera sees each world axis vanish where its two segments meet: each segment points
    # at the vanishing point of its axis (measured: 1.4e-5 degrees off at most).
    rot = np.array(state["camera_matrix"])[:3, :3]  # cam_to_world, Blender's camera looks down -z
    f, (u0, v0) = state["focal_px"], state["principal_point"]
    for line in state["lines"]:
        x, y, z = rot.T @ np.eye(3)["xyz".index(line["direction"])]
        vp = np.array([u0 * -z + f * x, v0 * -z - f * y])  # homogeneous, weight -z
        a, b = np.array(line["a"]), np.array(line["b"])
        towards = vp - (-z) * (a + b) / 2
        cos = abs(np.dot(b - a, towards)) / (np.linalg.norm(b - a) * np.linalg.norm(towards))
        assert math.degrees(math.acos(min(1.0, cos))) < 0.05, line


def _assert_at_colmap_poses(state, new, images, points):
    """Each new photo match (camera -> image name) at its image's COLMAP pose (float32 in Blender),
    paired with each 3D point it sees; a tie point at each 3D point."""
    for cam, file_name in new.items():
        image = images[file_name]
        m = np.array(state["cameras"][cam])
        assert np.abs(m[:3, 3] - image["centre"]).max() < 1e-4, cam
        assert np.abs(m[:3, :3] - image["rotation"]).max() < 1e-5, cam
        assert state["pairs"][cam] == sum(1 for _, _, pid in image["points"] if pid != -1)
    for xyz in points.values():
        assert min(math.dist(xyz, t) for t in state["ties"].values()) < 1e-5


def test_file_import_colmap_model_places_each_image_at_its_pose_and_undo_removes_it(run):
    browser, state, undone, redone = (
        run["states"][s]
        for s in ("61-colmap-browser", "62-colmap-imported", "63-colmap-undone", "64-colmap-redone")
    )
    assert browser["operator"] == "RESECT_OT_import_colmap"
    assert browser["photo_matches"] == ["defaults Camera"]
    cameras, images, points = _read_colmap(OUT / "input" / "colmap" / "sparse" / "0")
    truth = _block_truth()
    new = {c: n for c, n in state["colmap_names"].items() if n is not None}
    assert sorted(new.values()) == sorted(images) and len(new) == 7
    _assert_at_colmap_poses(state, new, images, points)
    for cam, file_name in new.items():
        m = np.array(state["cameras"][cam])
        # ... which is the block's true camera (what make_colmap.py wrote)
        true = next(t for n, t in truth.true_cameras().items() if truth.photo_name(n) == file_name)
        assert math.dist(m[:3, 3], true["location"]) < 1e-4, cam
        assert state["lenses"][cam] == pytest.approx(truth.LENS_MM, abs=1e-3)
        assert state["lens_groups"][cam] == "COLMAP camera 1"
        assert state["images"][cam] == ["FILE", [640, 480]]  # the photo found in images/
    assert len(state["ties"]) == state["ties_placed"] == len(points)
    # Ctrl+Z: only the fSpy photo match left; Ctrl+Shift+Z: the import back.
    assert undone["photo_matches"] == ["defaults Camera"] and undone["ties"] == {}
    assert redone["cameras"] == state["cameras"] and redone["ties"] == state["ties"]


def test_file_import_colmap_binary_model_places_each_image_at_its_pose(run):
    browser, state = run["states"]["75-colmap-binary-browser"], run["states"]["76-colmap-binary-imported"]
    assert browser["operator"] == "RESECT_OT_import_colmap"
    # The same model as pycolmap wrote it in text (tests/data/colmap_binary/make.py), read here.
    cameras, images, points = _read_colmap(ROOT / "tests" / "data" / "colmap_binary" / "text")
    ((_, width, height, _),) = cameras.values()
    new = {c: n for c, n in state["colmap_names"].items() if c not in state["before"]}
    assert sorted(new.values()) == sorted(images) and len(new) == 4
    _assert_at_colmap_poses(state, new, images, points)
    for cam in new:
        assert state["images"][cam][1] == [width, height]  # no photo file: a blank one of its size


def test_the_colmap_binary_import_is_where_it_was_after_saving_and_reopening(run):
    state, reopened = run["states"]["76-colmap-binary-imported"], run["states"]["77-colmap-binary-reopened"]
    # Saved under the typed name (the file had none since File > New) and read back from it.
    assert reopened["filepath"] == str(OUT / "saved" / "imports.blend")
    assert reopened["loads"] > state["loads"]
    assert reopened["photo_matches"] == state["photo_matches"]
    for key in ("cameras", "lenses", "lens_groups", "colmap_names", "images", "pairs", "ties", "ties_placed"):
        assert reopened[key] == state[key], key
    # ... and so still at COLMAP's poses, read here from the model pycolmap wrote.
    _, images, points = _read_colmap(ROOT / "tests" / "data" / "colmap_binary" / "text")
    new = {c: n for c, n in reopened["colmap_names"].items() if c not in state["before"]}
    assert sorted(new.values()) == sorted(images)
    _assert_at_colmap_poses(reopened, new, images, points)


def test_import_control_points_with_north_first_reads_a_pnezd_file_east_first(run):
    ticked, state = run["states"]["78-north-first-ticked"], run["states"]["79-north-first-imported"]
    assert ticked["operator"] == "RESECT_OT_import_control_points" and not ticked["ticked_before"]
    truth = {}
    for line in (ROOT / "examples" / "house_points.csv").read_text().splitlines()[1:]:
        name, x, y, z = line.split(",")[:4]
        truth[name] = (float(x), float(y), float(z))
    new = {n: xyz for n, xyz in state["controls"].items() if n not in state["before"]}
    # Each point once, at its X (east), Y (north), Z: the file's second column was Y.
    assert len(new) == len(truth)
    for name, xyz in new.items():
        base = name.rsplit(".", 1)[0] if name not in truth else name  # Blender's .001 beside an old one
        assert xyz == pytest.approx(truth[base], abs=1e-5), name
    # Ctrl+S and Ctrl+O: every control point where it was, the file read back from disk.
    reopened = run["states"]["80-north-first-reopened"]
    assert reopened["filepath"] == str(OUT / "saved" / "imports.blend")
    assert reopened["loads"] > state["loads"]
    assert reopened["controls"] == state["controls"]


# --- Phase "linked": the walkthrough's photo match linked (File > Link) from its file ---------------


def test_file_link_brings_the_saved_photo_match_in_from_its_file(run):
    browser, state = run["states"]["72-link-browser"], run["states"]["73-linked"]
    assert browser["operator"] == "WM_OT_link" and browser["windows"] == 2
    assert browser["folder"] == str(OUT / "saved" / "walkthrough.blend" / "Object")
    # As the first session saved it (the block phase's Ctrl+S kept its last pick): linked, not copied.
    saved = run["states"]["25-picked-after-reopen"]
    assert state["camera"] == "house_photo Camera" and state["library"] == "walkthrough.blend"
    assert state["pairs"] == saved["pairs"] and state["has_result"]
    assert state["image_shown"] == state["photo"] == PHOTO


def test_a_linked_photo_match_greys_out_what_would_change_it_and_says_why(run):
    shown, state = run["states"]["73-linked"], run["states"]["74-linked-greyed"]
    note = state["linked_note"]
    assert note.startswith("the camera 'house_photo Camera' is linked from the library 'walkthrough.blend'")
    assert "Make Local" in note
    # Solve, the sidebar's Remove, By Name, Import, Previous / Next and the picking tool are greyed out
    # (their polls set that note as the message, state.poll_local).
    greyed = ["solve", "pair_remove", "pair_auto", "import_pairs", "step_control_point", "pick_point"]
    assert all(shown["polls"][name] is False for name in greyed), shown["polls"]
    assert state["polls"] == shown["polls"]
    # The panel says why in one line above Solve, drawn narrower than the room a label has.
    assert ["LIBRARY_DATA_DIRECT", "Linked from a library: read-only"] in shown["messages"]
    assert shown["linked_line"]["lines"] == ["Linked from a library: read-only"] and fits(
        shown["linked_line"]
    )
    # A click on the photo and Tab paired and chose nothing.
    before = state["before"]
    assert state["pairs"] == before["pairs"] == shown["pairs"]
    assert state["next_control"] == before["next_control"]
    assert state["last_operator"] == before["last_operator"] != "RESECT_OT_pick_point"


# --- Phase "survey_formats": a Leica GSI-16 file and a Pix4D GCP file through the sidebar's Import ---

GSI_NOTE = (  # leica_gsi.read_control_points' note on the measurement line, in full
    "1 line of the GSI file without point coordinates (measurements, codes or station set-ups) is left out"
)
UNUSED = (
    "the sigmas of 4 point(s) (GCP1, GCP2, GCP3 ...) are not used: control points are held fixed in the solve"
)


def _user_files():
    """tests/gui/make_user_files.py: the files run_gui.sh wrote with it, and the values they hold."""
    spec = importlib.util.spec_from_file_location(
        "make_user_files", ROOT / "tests" / "gui" / "make_user_files.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _new_controls(state, points):
    """The control points an import added (not in state["before"]), each at the file's X, Y, Z."""
    new = {n: xyz for n, xyz in state["controls"].items() if n not in state["before"]}
    assert sorted(new) == sorted(points)
    for name, xyz in new.items():
        assert xyz == pytest.approx(points[name][:3], abs=1e-5), name  # float32 in Blender


def _reports_after(reports, line):
    """The reports after the first `line` in the Info editor's copy, without the Python lines (a
    typed path, an operator's call) Blender lists among them."""
    assert line in reports, reports
    return [r for r in reports[reports.index(line) + 1 :] if not r.startswith("bpy.")]


def test_the_import_file_browser_lists_the_gsi_file_among_the_survey_files(run):
    state = run["states"]["81-gsi-listed"]
    assert state["operator"] == "RESECT_OT_import_control_points" and state["use_filter"]
    # A over the list selected every file it shows: the input folder's survey files (CSV and GSI),
    # not its photos, .blend or .fspy files.
    survey = sorted(p.name for p in (OUT / "input").iterdir() if p.suffix in (".csv", ".gsi"))
    assert "survey.gsi" in survey and len(survey) == 4
    assert state["listed"] == survey
    assert {".png", ".jpg", ".blend", ".fspy"} <= {Path(f).suffix for f in state["input_files"]}


def test_import_control_points_reads_a_leica_gsi_file_and_says_what_it_left_out(run):
    files = _user_files()
    state, reports = run["states"]["82-gsi-imported"], run["states"]["84-survey-reports"]
    _new_controls(state, files.GSI_POINTS)
    # The measurement line left out, said in the status bar (its warning icon: measured 301 px; 0
    # before the import) and listed in the Info editor right after what was imported.
    assert _warm(run["shots"]["82-gsi-imported"], state["status_bar"]) > 100
    assert _warm(run["shots"]["81-gsi-listed"], state["status_bar"]) < 20
    imported = "Imported 4 control point(s), moved 0"
    assert _reports_after(reports["reports"], imported)[0] == GSI_NOTE
    assert GSI_NOTE.startswith(f"{files.GSI_LEFT_OUT} line ")
    # The control-point list's rows, from the top (Ctrl+C over each copies its name): the GSI points
    # by their point numbers (the list is by name, digits first).
    assert reports["list_rows"][: len(files.GSI_POINTS)] == sorted(files.GSI_POINTS)


def test_import_control_points_reads_a_pix4d_file_and_says_its_accuracies_are_not_used(run):
    files = _user_files()
    state, reports = run["states"]["83-pix4d-imported"], run["states"]["84-survey-reports"]
    gsi = run["states"]["82-gsi-imported"]
    assert set(gsi["controls"]) <= set(state["controls"])
    _new_controls(state | {"before": sorted(gsi["controls"])}, files.PIX4D_POINTS)
    assert _warm(run["shots"]["83-pix4d-imported"], state["status_bar"]) > 100  # measured 301 px
    # In the Info editor (the Scripting workspace): the GSI import's reports, then the Pix4D one's.
    after = _reports_after(reports["reports"], GSI_NOTE)
    assert after == ["Imported 4 control point(s), moved 0", UNUSED]
    assert reports["workspace"] == "Scripting"


def test_the_survey_points_are_where_they_were_after_saving_and_reopening(run):
    state, reopened = run["states"]["83-pix4d-imported"], run["states"]["85-survey-reopened"]
    assert reopened["filepath"] == str(OUT / "saved" / "imports.blend")
    assert reopened["loads"] > run["states"]["80-north-first-reopened"]["loads"]
    assert reopened["controls"] == state["controls"]
    files = _user_files()
    for name, xyz in {**files.GSI_POINTS, **files.PIX4D_POINTS}.items():
        assert reopened["controls"][name] == pytest.approx(xyz[:3], abs=1e-5), name


# --- Phase "turned_photo": New Photo Match of a JPEG whose EXIF Orientation turns it -------------


def _png_size(path):
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return list(struct.unpack(">II", data[16:24]))


def _orientation_note(note):
    assert "EXIF Orientation (6)" in note and "as stored (on its side)" in note, note
    return note


def test_new_photo_match_of_a_turned_jpeg_warns_and_the_panel_says_it(run):
    state, panel, reports = (
        run["states"][s] for s in ("86-turned-photo", "87-turned-panel", "88-turned-reports")
    )
    assert state["camera"] == "turned_photo Camera" and state["camera"] not in state["before"]
    assert state["image_shown"] == state["photo"] == state["image_file"] == "turned_photo.jpg"
    # Shown as stored: the sample's photo turned a quarter (its width and height swapped).
    width, height = _png_size(OUT / "input" / "house_photo.png")
    assert state["image_size"] == state["geometry"]["image_size"] == [height, width]
    # The EXIF focal length still used: 26 mm equivalent on a 3:2 photo is a 26 mm lens on 36 mm.
    assert state["focal_source"] == "EXIF: 35 mm equivalent 26 mm (Apple iPhone 13)"
    assert state["lens"] == pytest.approx(26.0, abs=1e-3) and not state["focal_unknown"]
    note = _orientation_note(state["orientation_note"])
    # The warning in the status bar (its icon: measured 301 px) and, the last of the operator's
    # reports, in the Info editor.
    assert _warm(run["shots"]["86-turned-photo"], state["status_bar"]) > 100
    assert [r for r in reports["reports"] if not r.startswith("bpy.")][-1] == note
    # The panel shows the note in full with the error icon, every line within the sidebar's room.
    assert panel["orientation_note"] == note and ["ERROR", note] in panel["messages"]
    assert fits(panel["note_lines"]) and len(panel["note_lines"]["lines"]) > 1
    assert panel["sidebar_open"] and panel["sidebar_category"] == "Photo Match"


def test_the_orientation_note_is_shown_after_saving_and_reopening(run):
    panel, reopened = run["states"]["87-turned-panel"], run["states"]["89-turned-reopened"]
    assert reopened["filepath"] == str(OUT / "saved" / "imports.blend")
    assert reopened["loads"] > run["states"]["85-survey-reopened"]["loads"]
    assert reopened["camera"] == panel["camera"] and reopened["image_shown"] == "turned_photo.jpg"
    assert reopened["orientation_note"] == panel["orientation_note"]
    assert ["ERROR", reopened["orientation_note"]] in reopened["messages"]
    assert reopened["sidebar_open"] and reopened["sidebar_category"] == "Photo Match"
    # The sidebar drawn as before, the note in it: measured 0 px changed there (of 220 287).
    box = reopened["geometry"]["sidebar_box"]
    assert box == panel["geometry"]["sidebar_box"]
    assert changed_in(run, "87-turned-panel", "89-turned-reopened", box) < 2000


# --- Phase "turn_upright": Turn Upright, undone, redone, reopened -----------------------------------


def _house_blocks():
    """The mean colour of 8 x 8 blocks of the sample's photo (run_gui.sh's 8-bit RGB copy), as the
    driver's upright_state() takes them: the upright photo must show these."""
    width, height = _png_size(OUT / "input" / "house_photo.png")
    rgb = np.fromfile(OUT / "input" / "house_photo.rgb", dtype=np.uint8).reshape(height, width, 3) / 255.0
    bh, bw = height // 8, width // 8
    return rgb[: 8 * bh, : 8 * bw].reshape(8, bh, 8, bw, 3).mean(axis=(1, 3))


def test_turn_upright_shows_the_photo_as_it_displays_and_is_one_undo_step(run):
    turned, upright, undone = (
        run["states"][s] for s in ("89-turned-reopened", "90-upright", "91-upright-undone")
    )
    width, height = _png_size(OUT / "input" / "house_photo.png")
    assert upright["stored"] == turned["image_size"] == [height, width]
    assert upright["image_name"] == upright["image_shown"] == "turned_photo (upright)"
    assert upright["image_size"] == [width, height] and upright["packed"]
    # The pixels: the sample's photo itself (the JPEG's loss: measured 0.0020 at most, a block), far
    # from it turned half a turn or mirrored (measured 0.50 and 0.27), which a wrong turn would give.
    house = _house_blocks()
    blocks = np.array(upright["blocks"])
    assert np.abs(blocks - house).max() < 0.02
    assert np.abs(blocks - house[::-1, ::-1]).max() > 0.05 and np.abs(blocks - house[:, ::-1]).max() > 0.05
    # The camera's background, the render resolution and the principal point follow; the note is gone.
    assert upright["background"] == ["turned_photo (upright)"]
    assert upright["render_size"] == [width, height]
    assert upright["principal_point"] == pytest.approx([width / 2, height / 2])
    assert upright["orientation_note"] == "" and not any(
        "EXIF Orientation" in m for _, m in upright["messages"]
    )
    # Ctrl+Z: the photo as stored, with its note, again.
    assert undone["image_name"] == undone["image_shown"] == "turned_photo.jpg"
    assert undone["image_size"] == [height, width] and undone["render_size"] == [height, width]
    assert undone["orientation_note"] == turned["orientation_note"] != ""


def test_the_upright_photo_is_kept_after_saving_and_reopening(run):
    upright, reopened = run["states"]["90-upright"], run["states"]["92-upright-reopened"]
    assert reopened["loads"] > run["states"]["89-turned-reopened"]["loads"]
    for key in (
        "image_name",
        "image_size",
        "packed",
        "blocks",
        "background",
        "render_size",
        "orientation_note",
    ):
        assert reopened[key] == upright[key], key
    assert reopened["image_shown"] == "turned_photo (upright)"


# --- Phase "remove_points": image points removed by Ctrl+click, X and Delete; a line by Delete ------


def _around(at, r):
    return [at[0] - r, at[1] - r, at[0] + r, at[1] + r]


@pytest.mark.parametrize(
    "key,removed,undone",
    [
        ("ctrl-click", "94-ctrl-click-removed", "95-ctrl-click-undone"),
        ("x", "96-x-removed", "97-x-undone"),
        ("delete", "98-delete-removed", "100-delete-undone"),
    ],
)
def test_the_image_point_under_the_mouse_is_removed_by_the_key_and_ctrl_z_puts_it_back(
    run, key, removed, undone
):
    picked, gone, back = (run["states"][s] for s in ("93-points-picked", removed, undone))
    assert gone["key"] == key and gone["operator"] == "RESECT_OT_delete_point"
    assert gone["active_tool"] == TOOL and len(picked["pairs"]) == 3
    # The point under the mouse, and only it: the others as they were.
    index = ["ctrl-click", "x", "delete"].index(key)
    assert gone["pairs"] == picked["pairs"][:index] + picked["pairs"][index + 1 :]
    assert back["pairs"] == picked["pairs"]  # one Ctrl+Z: the same point at the same pixel
    # Its marker is gone from the photo, and back after the undo: measured 81-89 px changed in the
    # 24 x 24 px around it when removed, 0 after Ctrl+Z (3 runs).
    box = _around(gone["at"], 12)
    assert changed_in(run, "93-points-picked", removed, box) > 40
    assert changed_in(run, "93-points-picked", undone, box) < 10


def test_delete_over_a_line_with_the_draw_lines_tool_removes_it_and_ctrl_z_puts_it_back(run):
    drawn, gone, back = (run["states"][s] for s in ("101-line-drawn", "102-line-deleted", "103-line-undone"))
    assert drawn["active_tool"] == "photo_resection.draw_lines" == gone["active_tool"]
    assert len(drawn["lines"]) == 1 and gone["lines"] == [] and back["lines"] == drawn["lines"]
    assert gone["operator"] == "RESECT_OT_delete_line"
    assert gone["pairs"] == back["pairs"] == drawn["pairs"]  # the image points untouched
    # The line is gone where the mouse was (its middle): measured 121 px changed in the 30 x 30 px
    # around it, 0 after Ctrl+Z (3 runs).
    box = _around(gone["at"], 15)
    assert changed_in(run, "101-line-drawn", "102-line-deleted", box) > 50
    assert changed_in(run, "101-line-drawn", "103-line-undone", box) < 10


def test_escape_while_drawing_a_line_takes_it_back(run):
    back, state = run["states"]["103-line-undone"], run["states"]["103a-line-cancelled"]
    assert state["active_tool"] == "photo_resection.draw_lines"
    # The press started a line whose free end followed the mouse; after Escape and the release the
    # lines, the pairs and the solve are as before the press, and so is the photo's editor.
    assert math.dist(state["held_end"], state["pressed_pixel"]) > 10.0
    assert state["lines"] == state["lines_before"] == back["lines"]
    assert state["pairs"] == back["pairs"] and state["has_result"] == back["has_result"]
    left, top, _, bottom = state["geometry"]["image_box"]
    x0, _, x1, _ = state["geometry"]["visible"]
    assert changed_in(run, "103-line-undone", "103a-line-cancelled", [left + x0, top, left + x1, bottom]) == 0


# --- Phases "frame_note", "render_camera", "hidden_moved": the render frame, a photo match that is ---
# --- not the scene camera, a control point moved and hidden --------------------------------------------

MATCH = "house_photo Camera"  # the sample's photo match


def _frame_note(width):
    """photo_setup.frame_note for a render frame `width` x 800 px and the sample's 1200 x 800 px photo."""
    return (
        f"The render frame ({width} x 800 px, pixel aspect 1:1) has not the shape of the 1200 x 800 px "
        "photo: the photo does not line up through the camera. Use Photo Resolution sets it back"
    )


def _yellow(image, box):
    """Where a screenshot shows the overlay's yellow (overlay.PICKED: the picks and their names)."""
    b, g, r = (_crop(image, box)[..., k].astype(int) for k in range(3))
    return (r > 215) & (abs(g - 217) < 30) & (b < 80)


def _frame_notes(state):
    return [[icon, text] for icon, text in state["messages"] if "has not the shape" in text]


def _off_by(state):
    """How far the photo is off through the camera: for each pair, the distance from its picked pixel
    to where its control point shows (Blender's projection in the scene's render frame, the photo
    fitted in it, read by the driver) against the length of the residual the solve stored; the worst."""
    return max(abs(seen - residual) for seen, residual in state["seen"].values())


def test_resolution_x_typed_gives_the_frame_note_only_when_the_photo_no_longer_lines_up(run):
    solved, margin, typed = (
        run["states"][s] for s in ("104-frame-solved", "105-margin-typed", "106-width-typed")
    )
    assert solved["panel_for"] == solved["scene_camera"] == MATCH and solved["rms"] is not None
    assert solved["render_size"] == solved["photo_size"] == [1200, 800] and _frame_notes(solved) == []
    # Lined up: each point shows where the solve says, to float32 rounding (measured 7e-5 px).
    assert _off_by(solved) < 0.05
    # 1000 typed in the Output properties: a narrower frame, a margin above and below the photo: it
    # still lines up (measured 8e-5 px), and no note says otherwise.
    assert margin["properties_tab"] == "OUTPUT" and margin["render_size"] == [1000, 800]
    assert _off_by(margin) < 0.05 and _frame_notes(margin) == [] and margin["frame_note"] == ""
    # The overlay's marks of the picks sit where the 3D View shows the control points through the
    # camera, in that frame too: drawn on the photo where its background shows it (measured 0.59
    # screen px at most in both; 35.5 px when they were stretched over the taller frame).
    assert solved["marks_off"] < 2.0 and margin["marks_off"] < 2.0
    # So on the screen: the yellow of the marks and their names is where it was before the width was
    # typed (measured 99.9 % of its pixels; 14.7 % when they were stretched).
    box = view3d_box(margin)
    a, b = (_yellow(run["shots"][s], box) for s in ("104-frame-solved", "105-margin-typed"))
    assert (a & b).sum() > 0.8 * a.sum() > 500
    # 1600: wider, the photo is off (measured 199.3 px), and the panel says so in full, with its button.
    assert typed["render_size"] == [1600, 800] and _off_by(typed) > 50
    assert _frame_notes(typed) == [["ERROR", _frame_note(1600)]] and typed["frame_note"] == _frame_note(1600)
    assert typed["marks_off"] > 20  # the marks on the photo, off the scene with it (measured 82.6 px)
    assert typed["camera_matrix"] == solved["camera_matrix"]  # typing changed the frame only
    # The note's box in the panel: the sidebar drawn anew below the summary (measured 117771 px
    # changed, one run); for the width that keeps the photo lined up only the Solve button's highlight
    # and the camera frame seen through the sidebar (measured 5002 px).
    box = typed["sidebar_box"]
    assert changed_in(run, "105-margin-typed", "106-width-typed", box) > 30000
    assert changed_in(run, "104-frame-solved", "105-margin-typed", box) < 20000


def test_use_photo_resolution_sets_the_photos_and_ctrl_z_brings_the_typed_width_back(run):
    typed, fixed, undone = (
        run["states"][s] for s in ("106-width-typed", "107-photo-resolution", "108-resolution-undone")
    )
    assert fixed["last_operator"] == "RESECT_OT_activate_photo_match" and fixed["scene_camera"] == MATCH
    assert fixed["render_size"] == [1200, 800] and fixed["percentage"] == 100
    assert fixed["pixel_aspect"] == [1.0, 1.0]
    assert _frame_notes(fixed) == [] and _off_by(fixed) < 0.05
    assert fixed["camera_matrix"] == typed["camera_matrix"]
    # Ctrl+Z: the typed width and its note back.
    assert undone["render_size"] == [1600, 800] and _frame_notes(undone) == [["ERROR", _frame_note(1600)]]
    # The panel (in the Image Editor activating made for the photo): the note's box gone, and back
    # after Ctrl+Z (measured 125129 px changed, one run).
    assert fixed["panel_area"] == undone["panel_area"] == "IMAGE_EDITOR"
    assert changed_in(run, "107-photo-resolution", "108-resolution-undone", undone["sidebar_box"]) > 30000


def test_solving_a_photo_match_that_is_not_the_scene_camera_keeps_the_resolution_and_says_so(run):
    camera, selected, solved, info = (
        run["states"][s]
        for s in ("109-render-camera", "110-match-selected", "111-match-solved", "112-stays-report")
    )
    # The user's render camera (Add > Camera, Ctrl+Numpad 0) at the width typed for it.
    assert camera["new_objects"] == ["Camera"] and camera["scene_camera"] == "Camera"
    assert camera["render_size"] == [1920, 800] and camera["panel_for"] is None
    # A click in the 3D View selected the photo match: the panel is its, the scene camera stays.
    assert selected["last_operator"] == "VIEW3D_OT_select" and selected["selected"] == [MATCH]
    assert selected["panel_for"] == MATCH and selected["scene_camera"] == "Camera"
    # Solve on it: solved anew, the render resolution the render camera's, the panel's note.
    assert solved["last_operator"] == "RESECT_OT_solve" and solved["result_id"] != selected["result_id"]
    assert solved["render_size"] == [1920, 800] and solved["scene_camera"] == "Camera"
    assert _frame_notes(solved) == [["ERROR", _frame_note(1920)]]
    # The report (the Info editor, A and Ctrl+C) says to activate it.
    reports = info["reports"]
    last = len(reports) - 1 - reports[::-1].index("bpy.ops.resect.solve()")
    after = _reports_after(reports[last:], "bpy.ops.resect.solve()")
    assert after[0] == (
        f"The render resolution stays 1920 x 800 px for the scene camera 'Camera': activate '{MATCH}' "
        "(its 1200 x 800 px photo) to look through it"
    )
    assert after[-1].startswith("Solved: RMS")


def test_activating_it_from_the_panel_lines_its_photo_up_through_the_scene_camera(run):
    solved, activated = run["states"]["111-match-solved"], run["states"]["113-activated"]
    assert activated["last_operator"] == "RESECT_OT_activate_photo_match"
    assert activated["scene_camera"] == MATCH and activated["render_size"] == [1200, 800]
    assert activated["view3d"]["perspective"] == "CAMERA"  # Numpad 0: through the scene camera
    # In the render camera's frame its photo was off (measured 358.8 px); now every control point shows
    # where the solve says (measured 7e-5 px), within 2 px of its picked pixel (the picking noise:
    # measured 1.08 px at most).
    assert _off_by(solved) > 50 and _off_by(activated) < 0.05
    assert max(seen for seen, _ in activated["seen"].values()) < 2.0
    assert activated["camera_matrix"] == solved["camera_matrix"]
    # The note's box gone from the panel (measured 127600 px changed, two runs).
    assert _frame_notes(activated) == []
    assert changed_in(run, "111-match-solved", "113-activated", activated["sidebar_box"]) > 30000


def test_a_control_point_moved_by_g_and_hidden_by_h_is_solved_where_it_is_now(run):
    moved, solved = run["states"]["114-point-moved"], run["states"]["115-hidden-solved"]
    point = solved["moved"]
    assert moved["last_operator"] == "TRANSFORM_OT_translate" and moved["selected"] == [point]
    old = moved["old"]
    assert solved["location"] == pytest.approx([old[0], old[1], old[2] + 0.5], abs=1e-6)  # G, Z, 0.5
    assert solved["hidden"] is True and solved["last_operator"] == "RESECT_OT_solve"
    # The solve used the point where it is now: its residual is the distance from its picked pixel to
    # where its new place shows through the solved camera (measured 25.26 px, to 1e-4 px), not to where
    # its old place shows (measured 3.8 px); so for every other pair.
    seen, residual = solved["seen"][point]
    assert residual > 10 and abs(seen - residual) < 0.05 and _off_by(solved) < 0.05
    assert abs(solved["old_seen"][0] - residual) > 5
    assert _max_diff(solved["camera_matrix"], solved["before"]) > 1e-3  # the camera moved with it
    # The panel says which pair no longer fits.
    assert any(text.startswith(f"the pair {point} looks wrong (") for _, text in solved["messages"])
