# SPDX-License-Identifier: GPL-3.0-or-later
"""The picking tool's solves: quick ones while a point is dragged, a full one with a check on release.

While dragging, only the pose is solved once the photo match has a result: the focal length,
principal point and distortion are held at their last solved values (a pose-only solve of 26 pairs
takes about 2 ms, one that frees the focal length about 1 s). Each step refines from the last pose
(the core's initial approximation: no closed-form seed search), and falls back to the full search
when that refinement does not converge or its RMS jumps. A solve that still takes longer than
the live budget is not repeated at every mouse step: the next one waits until as much time has
passed again as the last one took (so the solver gets at most about half of the time, and the
camera still follows). Live Solve is never switched off here. A drag reads the control points'
positions once, at its first step (photo_problem.DragPoints: at 200 pairs the input takes 0.2 ms a
step instead of 1.2 ms on a quiet machine).

On release (or a plain click) the full solve runs, with the search for wrong pairs. If it flags the
pair just placed, that pair is held out (properties: ``held_out``) and the camera is placed from the
others, so one mis-paired click does not move the camera; the panel says so, and the user decides.
"""

import hashlib
import json
import time

from bpy.app.translations import pgettext_rpt as rpt_
from bpy.app.translations import pgettext_tip as tip_

from ..core import ResectionError, solve_json
from ..core.robustness import lens_check
from . import focal_policy, lens, mesh_points, photo_problem, photo_setup, result_text, state

# A drag solve slower than this (seconds) is run at a lower rate, never at every mouse step.
LIVE_BUDGET = 0.05
MIN_PAIRS = 4


def fingerprint(context, cam):
    """A digest of what the solve reads (pairs, Empties, lens): an error is shown only while it holds."""
    try:
        data = photo_problem.problem_input(cam, context.scene, update=False)
    except ResectionError as exc:
        data = str(exc)
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.blake2b(text.encode(), digest_size=8).hexdigest()


# The core's advice in the words of the panel: its initial approximation is the From Current Pose
# button (shown with exactly three pairs), which starts from the camera's pose.
CORE_ADVICE = ", or give an initial approximation to solve from three"
GUI_ADVICE = ", or place the camera near the photo's pose and click From Current Pose"


def gui_message(exc):
    """The core's message as the panel and reports show it: advice the user can follow there."""
    return str(exc).replace(CORE_ADVICE, tip_(GUI_ADVICE))


def set_error(context, cam, exc):
    """Record why the solve failed, with the input it failed on (see ui.current_error)."""
    pm = cam.photo_match
    pm.error = gui_message(exc)
    pm.error_input = fingerprint(context, cam)


def usable_pairs(cam, include=""):
    """Pairs a single photo's solve can use: enabled, not held out, not a tie point (no position)."""
    return sum(
        1
        for p in cam.photo_match.points
        if p.enabled and (not p.held_out or p.name == include) and not state.is_tie_point(p.control_point)
    )


def has_lines(cam):
    """Whether the photo match has enabled lines: then the core decides if the camera is determined."""
    return any(line.enabled for line in cam.photo_match.lines)


def solvable(cam, drag=None):
    """Worth a live solve: four usable pairs, or lines (with priors and pairs, checked by the core).
    `drag`: the photo_problem.DragPoints of the drag in progress, which knows the tie points."""
    return (drag.usable(cam) if drag is not None else usable_pairs(cam)) >= MIN_PAIRS or has_lines(cam)


def solve(
    context, cam, detect_outliers=True, include="", pose_only=False, update=True, start=None, drag=None
):
    """Solve without touching the scene: the result dict; raises ResectionError.

    `include` names a held-out pair to use all the same (to test it again after it was moved);
    `pose_only` holds the interior orientation at the camera's current values; `update=False`
    reads the Empties' matrix_world as they are (see DragSolver.step). `start`, a result of the
    same photo, is the refinement's start for a pose-only solve without distortion (the core's
    `initial`: no closed-form seeds are searched when it converges). `drag`: a DragPoints (see
    photo_problem.problem_input).
    """
    data = photo_problem.problem_input(
        cam, context.scene, detect_outliers=detect_outliers, update=update, drag=drag
    )
    if pose_only:
        data["solve"] = {"focal_length": False, "principal_point": False, "distortion": []}
        if start is not None and not any(data["distortion"].values()):
            data["initial"] = {"position": start["position"], "omega_phi_kappa": start["omega_phi_kappa"]}
    if any(point["name"] == include for point in data["points"]):  # the pairs read only then
        pairs = {p.name: p for p in cam.photo_match.points}  # tie pairs are not in data (by name)
        for point in data["points"]:
            pair = pairs.get(point["name"])
            if pair is not None and pair.name == include and pair.enabled and not pair.is_check:
                point["enabled"] = True
    t0 = time.perf_counter()
    result = solve_json(data)
    result["image_size"] = data["image_size"]
    result["solve_seconds"] = time.perf_counter() - t0
    if detect_outliers:
        note = lens_check.explain(data, result)
        if note:
            result.setdefault("warnings", []).insert(0, note)
    return result


def lens_note(context, cam, result):
    """After a solve by another path (the Solve button): the lens explanation, added to the stored
    result's warnings so the panel shows it; returns it or None."""
    try:
        data = photo_problem.problem_input(cam, context.scene, update=False)
    except ResectionError:
        return None
    note = lens_check.explain(data, result)
    if note:
        stored = photo_problem.last_result(cam)
        if stored is not None:
            stored.setdefault("warnings", []).insert(0, note)
            cam.photo_match.result_json = json.dumps(stored)
    return note


def apply(context, cam, result, recast=True):
    """Place the camera from a result; returns the messages for the report. `recast` casts the
    derived control points again (mesh_points.py): after a full solve, not at every drag step."""
    messages = []
    changed = photo_setup.solved_resolution(context.scene, cam)
    if changed:
        messages.append(changed)
    photo_problem.apply_result(cam, result)
    cam.photo_match.last_solve_ms = 1000.0 * result["solve_seconds"]
    note = lens.show_undistorted(cam, result)
    if note:
        messages.append(note)
    note = mesh_points.reproject_derived(context, cam) if recast else None
    if note:
        messages.append(note)
    return messages


class DragSolver:
    """Solves during one drag, at a rate the solve time allows."""

    def __init__(self):
        self.next_at = 0.0
        self.skipped = 0
        self.last = None  # this drag's last result: the start of the next step's refinement
        self.points = photo_problem.DragPoints()  # the control points as this drag's first step read them

    def _solve(self, context, cam):
        # The last solve's interior orientation is on the camera: hold it while dragging.
        # A drag moves only a picked pixel and the camera: the Empties are as the last update
        # left them, so the scene update (2-3 ms for 200 pairs) is left to Blender's redraw, and
        # their positions are read at the first step only (self.points), except those that can
        # follow the camera or the frame (georef.may_follow).
        # Lines fix the focal length and the principal point through their vanishing points: a
        # drag of a line must move them too (a lines-only solve is small: milliseconds).
        pose_only = cam.photo_match.has_result and not has_lines(cam)
        start = (self.last or photo_problem.last_result(cam)) if pose_only else None
        if start is not None and not {"position", "omega_phi_kappa", "rms"} <= start.keys():
            start = None
        quick = {"detect_outliers": False, "pose_only": pose_only, "update": False, "drag": self.points}
        result = solve(context, cam, start=start, **quick)
        if start is not None and not _continues(start, result):
            # The refinement from the last pose did not settle where a small move leads: the full
            # search of the closed-form seeds decides.
            result = solve(context, cam, **quick)
        return result

    def step(self, context, cam):
        """A quick solve (no search for wrong pairs) if its turn has come; on failure the camera stays."""
        now = time.perf_counter()
        if now < self.next_at or not solvable(cam, self.points):
            self.skipped += now < self.next_at
            return
        try:
            result = self._solve(context, cam)
        except ResectionError as exc:
            self.last = None
            set_error(context, cam, exc)
            return
        self.last = result
        apply(context, cam, result, recast=False)
        took = result["solve_seconds"]
        # Fast solves run at every step; a slow one waits as long again before the next.
        self.next_at = time.perf_counter() + (took if took > LIVE_BUDGET else 0.0)


# A drag step's RMS above this many times the last one's (plus a pixel) is a jump, not a small move.
JUMP = 2.0


def _continues(start, result):
    """True if a result refined from `start` is one a small move of a pair leads to: the refinement
    converged from that start and the RMS did not jump."""
    if result.get("seed", {}).get("method") != "initial" or not result.get("converged"):
        return False
    return result["rms"] <= JUMP * start["rms"] + 1.0


def release(context, cam, pair_name):
    """The full solve after a click or drag of pair `pair_name`: (level, message) for the report, or None.

    A pair that the search for wrong pairs flags is held out and the camera placed without it.
    """
    pm = cam.photo_match
    pair = next((p for p in pm.points if p.name == pair_name), None)
    if pair is None or usable_pairs(cam, include=pair_name) < MIN_PAIRS:
        need = MIN_PAIRS - usable_pairs(cam, include=pair_name)
        return ("INFO", rpt_("{n} more pair(s) to solve").format(n=max(need, 1))) if pair else None
    try:
        result = solve(context, cam, detect_outliers=True, include=pair_name)
    except ResectionError as exc:
        set_error(context, cam, exc)
        return ("WARNING", rpt_("Not solved: {error}").format(error=gui_message(exc)))
    flag = next((r.get("flag") for r in result["residuals"] if r["name"] == pair_name), None)
    if flag == "outlier" and usable_pairs(cam, include="") - (0 if pair.held_out else 1) >= MIN_PAIRS:
        res = next(r for r in result["residuals"] if r["name"] == pair_name)
        size = (res["image"][0] ** 2 + res["image"][1] ** 2) ** 0.5 if res.get("image") else None
        pair.held_out = True
        try:
            result = solve(context, cam, detect_outliers=True)
        except ResectionError as exc:
            set_error(context, cam, exc)
            return ("WARNING", rpt_("Not solved: {error}").format(error=gui_message(exc)))
        apply(context, cam, result)
        off = rpt_(" ({px:.0f} px off)").format(px=size) if size is not None else ""
        return (
            "WARNING",
            rpt_(
                "Pair '{name}' looks wrong{off}: held out of the solve. Drag it to the right place, "
                "delete it, or keep it with 'Use It Anyway'"
            ).format(name=pair_name, off=off),
        )
    pair.held_out = False
    apply(context, cam, result)
    note = focal_policy.solve_note(cam, result)
    return ("INFO", result_text.solved(result, rpt_) + note)


def release_lines(context, cam):
    """The full solve after a line, the origin or the reference distance was drawn or moved:
    (level, message) for the report, or None when there is nothing to solve from yet."""
    if not solvable(cam):
        return None
    try:
        result = solve(context, cam, detect_outliers=True)
    except ResectionError as exc:
        set_error(context, cam, exc)
        return ("WARNING", rpt_("Not solved: {error}").format(error=gui_message(exc)))
    apply(context, cam, result)
    return ("INFO", result_text.solved(result, rpt_) + focal_policy.solve_note(cam, result))
