# SPDX-License-Identifier: GPL-3.0-or-later
"""GUI end-to-end test: the built extension in a real Blender 4.3, driven by real clicks and keys.

tests/gui/run_gui.sh installs the zip (PR_ZIP) in a Debian trixie chroot, opens the sample scene in
Blender under Xvfb with tests/gui/driver.py, and carries out the driver's commands with xdotool and
ImageMagick: click the "Photo Match" sidebar tab, click on the photo to add a point, click Solve,
press Ctrl+Z. Each step leaves build/gui/NN-name.json (what Blender's state was) and NN-name.png (a
screenshot of that state). This module runs it once and checks both. It needs root (chroot, mount).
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
    "01-start",
    "02-tab",
    "03-tool",
    "04-chosen",
    "05-point-added",
    "06-solved",
    "07-undone",
    "08-reverted",
    "09-picked-after-revert",
    "10-lens-unknown",
    "11-solved-unknown-lens",
    "12-dragged",
    "13-drag-undone",
    "14-hover",
    "15-from-pose",
    "16-solve-failed",
    "17-error-undo1",
    "18-error-undo2",
]
SCREEN = (1600, 900)  # run_gui.sh: xvfb-run -s '-screen 0 1600x900x24'
TIMEOUT = 600  # seconds; a run takes about 10-20 s after the chroot is built (1-3 min, once)
MODULE_TOOL = "photo_resection.pick_points"
CATEGORY = "Photo Match"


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
    return {"seconds": seconds, "result": result, "states": states, "output": output}


def _dist(a, b):
    return math.dist(a, b)


def _max_diff(a, b):
    return max(abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb))


def _pair(state, control_point):
    pairs = [p for p in state["pairs"] if p["control_point"] == control_point]
    assert len(pairs) <= 1
    return pairs[0] if pairs else None


def test_session_finishes_in_time(run):
    assert run["seconds"] < 420, run["output"]
    timings = run["result"]["timings"]
    steps = [timings[s] for s in ["started", *STEPS, "end"]]
    assert steps == sorted(steps) and timings["end"] < 300, timings


def test_start_state(run):
    result, start = run["result"], run["states"]["01-start"]
    assert result["blender"].startswith("4.3")
    assert result["enabled_by_install"], "`extension install-file -e` did not enable the extension"
    assert start["active_tool"] == "builtin.sample"  # the user chooses ours by its icon
    assert start["image_shown"] == start["photo"] is not None
    assert start["sidebar_open"] and start["sidebar_category"] != CATEGORY
    assert CATEGORY in start["tabs"]
    assert start["live_solve"] is result["live_solve_in_file"] is True and start["has_result"] is False
    removed, removed2 = start["removed"], start["removed2"]
    assert len(start["pairs"]) == result["pairs_in_file"] - 2 >= 9
    assert _pair(start, removed["control_point"]) is None and _pair(start, removed2["control_point"]) is None
    assert start["active_object"] == start["camera"]
    # Nothing chosen yet: the next click would take the first unpaired point by name.
    assert removed2["control_point"] < removed["control_point"]
    assert start["next_control"] is None
    assert start["next_text"] == f"Next click: {removed2['control_point']} (2 unpaired)"
    # The photo fits the part of the editor that the toolbar and the sidebar leave visible.
    geo = start["geometry"]
    assert geo["window"] == list(SCREEN)
    x0, _, x1, _ = geo["visible"]
    assert geo["image_size"][0] * geo["zoom"][0] <= x1 - x0


def test_tab_click_opens_photo_match(run):
    state = run["states"]["02-tab"]
    assert state["sidebar_category"] == CATEGORY
    assert len(state["tab_rows"]) == len(run["states"]["01-start"]["tabs"])
    x, y = state["tab_click"]
    sx, sy, sw, sh = state["geometry"]["sidebar_region"]
    height = state["geometry"]["window"][1]
    assert sx + sw - 20 <= x < sx + sw and height - sy - sh <= y < height - sy  # on the tab strip


def test_the_tool_is_chosen_by_clicking_its_icon(run):
    state = run["states"]["03-tool"]
    assert state["active_tool"] == MODULE_TOOL
    # Before it, Live was unticked by a click in the panel (so that only Solve solves).
    assert state["live_solve"] is False and state["live_click"] is not None
    tx, ty, tw, th = state["geometry"]["toolbar_region"]
    x, y = state["tool_click"]
    height = state["geometry"]["window"][1]
    assert tx <= x < tx + tw and height - ty - th <= y < height - ty  # in the toolbar
    # The tool's operator is not always kept in the operator list: then the last one is that of the
    # Ctrl+Shift+C probes that found Live (untick_live), or none.
    assert state["last_operator"] in (
        "WM_OT_tool_set_by_id",
        "WM_OT_tool_set_by_index",
        "UI_OT_copy_data_path_button",
        None,
    )


def test_a_click_in_the_list_chooses_the_next_control_point(run):
    start, state = run["states"]["01-start"], run["states"]["04-chosen"]
    wanted = start["removed"]["control_point"]
    assert state["next_control"] == wanted
    assert state["next_text"] == f"Next click: {wanted} (2 unpaired)"
    assert [y for y, copied in state["list_probes"] if copied == wanted] == [state["list_click"][1]]
    sx, sy, sw, sh = state["geometry"]["sidebar_region"]
    x, y = state["list_click"]
    height = state["geometry"]["window"][1]
    assert sx <= x < sx + sw and height - sy - sh <= y < height - sy  # in the sidebar
    assert state["pairs"] == start["pairs"]  # choosing changes no pair


def test_click_adds_the_point(run):
    start, state = run["states"]["01-start"], run["states"]["05-point-added"]
    removed = start["removed"]
    pair = _pair(state, removed["control_point"])
    assert pair is not None, state["pairs"]
    assert len(state["pairs"]) == len(start["pairs"]) + 1
    assert state["last_operator"] == "RESECT_OT_pick_point"
    # Where the removed pair was, to within the rounding of the click to whole screen pixels.
    assert _dist(pair["image"], removed["image"]) <= 2.0, (pair["image"], removed["image"])
    # Exactly the pixel under the click, so screen, region and photo coordinates agree.
    assert _dist(pair["image"], state["expected_pixel"]) < 0.01, (pair["image"], state["expected_pixel"])
    x0, y0, x1, y1 = state["geometry"]["visible"]
    assert x0 < state["click_region"][0] < x1 and y0 < state["click_region"][1] < y1
    assert state["has_result"] is False, "adding the point solved the camera"
    assert state["camera_matrix"] == start["camera_matrix"]
    # The choice moved on to the point still unpaired.
    assert state["next_text"] == f"Next click: {start['removed2']['control_point']} (1 unpaired)"


def _sample_truth():
    path = ROOT / "sample_blend" / "make_sample.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("make_sample", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_solve_button_solves(run):
    before, state = run["states"]["05-point-added"], run["states"]["06-solved"]
    assert state["probes"][-1]["copied"] == "bpy.ops.resect.solve()"
    assert state["solve_click"] == state["probes"][-1]["at"]
    sx, sy, sw, sh = state["geometry"]["sidebar_region"]
    x, y = state["solve_click"]
    height = state["geometry"]["window"][1]
    assert sx <= x < sx + sw and height - sy - sh <= y < height - sy  # in the sidebar
    assert state["last_operator"] == "RESECT_OT_solve"
    assert state["has_result"] is True and state["error"] == ""
    assert state["matrix_before"] == before["camera_matrix"]
    assert _max_diff(state["camera_matrix"], before["camera_matrix"]) > 1e-3
    assert 0.0 < state["rms"] < 1.5
    assert _dist(state["position"], [row[3] for row in state["camera_matrix"][:3]]) < 1e-6
    truth = _sample_truth()
    names = {p["control_point"] for p in state["pairs"]}
    if truth and names == set(truth.CONTROL_POINTS):  # the sample of make_sample.py: the truth is known
        assert _dist(state["position"], truth.TRUE_LOCATION) < 0.05
        true_mw = truth.true_matrix_world()
        assert _max_diff([r[:3] for r in state["camera_matrix"][:3]], [r[:3] for r in true_mw[:3]]) < 0.005


def test_ctrl_z_undoes_the_solve(run):
    added, solved, state = (run["states"][s] for s in ("05-point-added", "06-solved", "07-undone"))
    assert state["has_result"] is False
    assert _max_diff(state["camera_matrix"], added["camera_matrix"]) < 1e-5
    assert _max_diff(state["camera_matrix"], solved["camera_matrix"]) > 1e-3
    assert state["matrix_solved"] == solved["camera_matrix"]
    # Only the solve is undone: the point added by the click stays.
    assert state["pairs"] == added["pairs"]
    assert state["lens"] == pytest.approx(added["lens"])


def test_the_tool_picks_after_save_and_revert(run):
    undone, state, picked = (run["states"][s] for s in ("07-undone", "08-reverted", "09-picked-after-revert"))
    assert state["loads"] >= 1 and state["filepath"].endswith("work.blend")
    assert state["pairs"] == undone["pairs"]  # what was saved
    assert state["active_tool"] == MODULE_TOOL
    removed2 = run["states"]["01-start"]["removed2"]
    pair = _pair(picked, removed2["control_point"])
    assert pair is not None and len(picked["pairs"]) == len(state["pairs"]) + 1
    assert _dist(pair["image"], removed2["image"]) <= 2.0
    assert picked["last_operator"] == "RESECT_OT_pick_point"
    assert picked["next_text"] == "Every control point is paired in this photo"


def test_an_unknown_lens_is_solved(run):
    before, state, solved = (
        run["states"][s] for s in ("09-picked-after-revert", "10-lens-unknown", "11-solved-unknown-lens")
    )
    assert before["focal_unknown"] is False and before["model_text"] == "Focal 28.0 mm: fixed (as set)"
    assert state["focal_unknown"] is True
    assert state["model_text"] == f"Focal {before['lens']:.1f} mm: solved (no EXIF)"
    assert state["last_operator"] != "RESECT_OT_solve" and state["has_result"] is False
    assert "focal_length" in solved["solved"] and solved["last_operator"] == "RESECT_OT_solve"
    assert 0.0 < solved["rms"] < 1.5
    truth = _sample_truth()
    if truth is not None:
        assert solved["lens"] == pytest.approx(truth.TRUE_LENS_MM, rel=0.01)
    assert solved["solve_ms"] > 0.0  # shown in the summary line


def test_a_live_drag_moves_the_camera_and_a_wrong_drop_is_held_out(run):
    solved, state = run["states"]["11-solved-unknown-lens"], run["states"]["12-dragged"]
    assert state["live_solve"] is True
    name = state["dragged_pair"]
    # While the mouse moved, the camera followed the point (solved live at least once).
    during = state["matrices_during_drag"]
    assert len(during) >= 1, "the camera did not move during the drag"
    assert max(_max_diff(m, state["matrix_before_drag"]) for m in during) > 1e-4
    # Dropped 40 px off, the pair is found wrong on release and held out; the camera goes back.
    pair = next(p for p in state["pairs"] if p["name"] == name)
    assert _dist(pair["image"], state["drag_start_pixel"]) > 10.0
    assert state["held_out"] == [name]
    assert _max_diff(state["camera_matrix"], state["matrix_before_drag"]) < 0.01
    assert state["matrix_before_drag"] == solved["camera_matrix"]
    assert state["live_solve"] is True  # never switched off


def test_ctrl_z_undoes_the_drag(run):
    dragged, state = run["states"]["12-dragged"], run["states"]["13-drag-undone"]
    name = dragged["dragged_pair"]
    pair = next(p for p in state["pairs"] if p["name"] == name)
    assert _dist(pair["image"], dragged["drag_start_pixel"]) < 1e-3
    assert state["held_out"] == []
    assert _max_diff(state["camera_matrix"], dragged["matrix_before_drag"]) < 1e-5


def test_hovering_an_image_point_rings_its_empty_in_the_3d_view(run):
    state = run["states"]["14-hover"]
    assert state["hover_pair"] == run["states"]["12-dragged"]["dragged_pair"]
    before = cv2.imread(str(OUT / "13-drag-undone.png"))
    after = cv2.imread(str(OUT / "14-hover.png"))
    x, y = state["empty_screen"]
    ring = np.s_[y - 16 : y + 17, x - 16 : x + 17]  # the ring has a 12 px radius
    assert _changed(before[ring], after[ring]) > 30
    # White: the highlight's colour (overlay.NEXT), absent there before.
    white = (after[ring] > 240).all(axis=-1).sum() - (before[ring] > 240).all(axis=-1).sum()
    assert white > 20, white


def test_three_pairs_solve_from_the_current_pose(run):
    hover, state = run["states"]["14-hover"], run["states"]["15-from-pose"]
    assert state["seed_method"] == "initial" and state["used"] == 3
    assert state["last_operator"] == "RESECT_OT_solve" and state["error"] == ""
    assert state["matrix_before"] == hover["camera_matrix"]
    # From the pose of 26 pairs, three (0.3 px noise) keep the camera within a few centimetres.
    assert _dist(state["position"], [row[3] for row in hover["camera_matrix"][:3]]) < 0.1
    truth = _sample_truth()
    if truth is not None:
        assert _dist(state["position"], truth.TRUE_LOCATION) < 0.1


def test_two_ctrl_z_right_after_a_failed_solve_undo_two_actions(run):
    hover, pose, failed, one, two = (
        run["states"][s]
        for s in ("14-hover", "15-from-pose", "16-solve-failed", "17-error-undo1", "18-error-undo2")
    )
    # The failure is shown in full in the panel; the camera stays where it was.
    assert failed["last_operator"] == "RESECT_OT_solve" and failed["has_result"] is True
    assert failed["panel_error"].startswith("4 enabled points are needed to find the camera, got 2")
    assert failed["panel_error"].endswith("pair 2 more points")
    assert failed["camera_matrix"] == pose["camera_matrix"]
    # The mouse stays where Solve was clicked: the first Ctrl+Z undoes From Current Pose (every pair
    # in use again, the solve of 26 pairs back), the second the Live toggle (no popup holds the keys).
    assert one["live_solve"] is True and one["pairs"] == hover["pairs"]
    assert one["camera_matrix"] == hover["camera_matrix"] and "focal_length" in one["solved"]
    assert two["live_solve"] is False and two["has_result"] is True
    assert two["pairs"] == hover["pairs"]


def _png_size(path):
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def _sidebar(image, state):
    sx, sy, sw, sh = state["geometry"]["sidebar_region"]
    height = state["geometry"]["window"][1]
    return image[height - sy - sh : height - sy, sx : sx + sw]


def _changed(a, b):
    return int((a != b).any(axis=-1).sum())


def test_screenshots(run):
    states = run["states"]
    shots = {}
    for step in STEPS:
        path = OUT / f"{step}.png"
        assert path.is_file(), f"no screenshot {path}"
        assert _png_size(path) == SCREEN
        image = cv2.imread(str(path))
        assert image is not None and image.shape == (SCREEN[1], SCREEN[0], 3)
        assert image.std() > 10, f"{path} is blank"
        shots[step] = image
    for a, b in zip(STEPS, STEPS[1:]):
        if (a, b) == ("07-undone", "08-reverted"):
            continue  # the file was saved as it was shown: the same screen is right
        if (a, b) in (
            ("09-picked-after-revert", "10-lens-unknown"),
            ("16-solve-failed", "17-error-undo1"),
            ("17-error-undo1", "18-error-undo2"),
        ):
            assert _changed(shots[a], shots[b]) > 50  # a toggle and one line of the panel
            continue
        assert _changed(shots[a], shots[b]) > 500, f"{a}.png and {b}.png show the same screen"
    start = states["01-start"]
    # The tab click turned the sidebar to the Photo Match panel.
    assert _changed(_sidebar(shots["01-start"], start), _sidebar(shots["02-tab"], start)) > 5000
    # The click drew the new point's cross (and name) where it clicked.
    x, y = states["05-point-added"]["click"]
    box = np.s_[y - 8 : y + 9, x - 8 : x + 9]
    assert _changed(shots["04-chosen"][box], shots["05-point-added"][box]) > 10
    # The picking tool writes the next point's name at the top of the photo: only with the tool.
    geo = start["geometry"]
    rx, ry, rw, rh = geo["image_region"]
    header = np.s_[geo["window"][1] - ry - rh : geo["window"][1] - ry - rh + 40, rx : rx + rw]
    assert _changed(shots["02-tab"][header], shots["03-tool"][header]) > 200
    assert _changed(shots["03-tool"][header], shots["04-chosen"][header]) > 50  # another name
    # Solve added the result box to the panel; Ctrl+Z took it away: the panel is as before Solve.
    assert _changed(_sidebar(shots["05-point-added"], start), _sidebar(shots["06-solved"], start)) > 5000
    assert _changed(_sidebar(shots["06-solved"], start), _sidebar(shots["07-undone"], start)) > 5000
    assert _changed(_sidebar(shots["05-point-added"], start), _sidebar(shots["07-undone"], start)) == 0
