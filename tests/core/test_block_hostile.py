# SPDX-License-Identifier: GPL-3.0-or-later
"""Bad block input never crashes: one ResectionError (a ValueError) naming what to change."""

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core import ResectionError, adjust_json
from synth import block_scenes

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def good():
    return block_scenes.building(np.random.default_rng(8), n_ties=60).to_json()


def _edit(data, change):
    data = copy.deepcopy(data)
    change(data)
    return data


def _set(path, value):
    def change(d):
        target = d
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return change


def _delete(path):
    def change(d):
        target = d
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]

    return change


CASES = [
    ("not a dict", lambda d: None, "the input must be an object"),
    (_delete(["photos"]), None, "the input is missing the required field 'photos'"),
    (_delete(["lenses"]), None, "the input is missing the required field 'lenses'"),
    (_set(["photos"], []), None, "photos is empty"),
    (_set(["lenses"], []), None, "lenses is empty"),
    (_set(["photos", 0, "points"], []), None, "photo IMG_0: points is empty"),
    (_set(["photos", 0, "lens"], "tele"), None, "photo IMG_0: unknown lens 'tele'; the lenses are cam"),
    (_delete(["photos", 0, "image_units"]), None, "photo IMG_0 is missing the required field 'image_units'"),
    (_delete(["photos", 0, "image_size"]), None, "photo IMG_0 is missing the required field 'image_size'"),
    (_set(["photos", 0, "image_units"], "inch"), None, "unknown image_units 'inch'"),
    (_set(["photos", 0, "points", 0, "image"], [math.nan, 3.0]), None, "must be a finite number"),
    (_set(["photos", 0, "points", 0, "image"], [1.0]), None, "image must be a list of 2 numbers"),
    (_set(["photos", 0, "points", 0, "weight"], -1.0), None, "weight must be positive"),
    (_set(["photos", 0, "points", 0, "wieght"], 1.0), None, "unknown key(s) 'wieght'"),
    (_set(["control_points", 0, "world"], [0.0, math.inf, 1.0]), None, "must be a finite number"),
    (_set(["control_points", 0, "sigma"], 0.0), None, "sigma must be positive"),
    (_set(["control_points", 1, "name"], "C0"), None, "the control points C0 appear more than once"),
    (_set(["photos", 1, "name"], "IMG_0"), None, "the photos IMG_0 appear more than once"),
    (_set(["lenses", 0, "focal_length"], -5.0), None, "focal_length must be positive"),
    (_delete(["lenses", 0, "focal_length"]), None, "lens cam is missing the required field 'focal_length'"),
    (_set(["lenses", 0, "distortion"], {"k1": 500.0}), None, "distortion beyond any lens"),
    (_set(["lenses", 0, "solve"], {"distortion": ["k4"]}), None, "solve.distortion must be a list of"),
    (_set(["convergence"], {"position": 0.0}), None, "convergence.position must be positive"),
    (_set(["photos", 0, "points", 0, "enabled"], "yes"), None, "enabled must be true or false"),
]


def _duplicate_pick(d):
    d["photos"][0]["points"].append(copy.deepcopy(d["photos"][0]["points"][0]))


def _tie_check(d):
    pts = d["photos"][0]["points"]
    next(p for p in pts if p["name"].startswith("T"))["check"] = True


def _mixed_units(d):
    d["photos"][1]["image_units"] = "mm"
    del d["photos"][1]["image_size"]


CASES += [
    (_duplicate_pick, None, "photo IMG_0: point C0 is picked more than once"),
    (_tie_check, None, "a check point must be a control point"),
    (_mixed_units, None, "differ from the other photos of lens cam"),
]


@pytest.mark.parametrize("change, _, message", CASES, ids=[c[2][:40] for c in CASES])
def test_bad_input_gives_one_clear_message(good, change, _, message):
    data = None if change is CASES[0][0] else _edit(good, change)
    with pytest.raises(ResectionError) as info:
        adjust_json(data)
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


def _adjust(path):
    return subprocess.run(
        [sys.executable, "-m", "core", "adjust", str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_command_line_adjusts_a_block_and_refuses_bad_input(good, tmp_path):
    path = tmp_path / "block.json"
    path.write_text(json.dumps(good))
    proc = _adjust(path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert len(out["photos"]) == len(good["photos"]) and out["converged"]
    bad = _edit(good, _set(["photos", 0, "lens"], "tele"))
    path.write_text(json.dumps(bad))
    proc = _adjust(path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("error: photo IMG_0: unknown lens 'tele'")
