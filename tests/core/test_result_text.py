# SPDX-License-Identifier: GPL-3.0-or-later
"""addon/result_text.py: one wording of a solve result for the panel, the report image's caption and
the status bar, without Blender (the module is loaded from its file: the add-on's package needs bpy)."""

import copy
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from core import solve_json

ROOT = Path(__file__).resolve().parents[2]
PATH = ROOT / "addon" / "result_text.py"


def _load():
    spec = importlib.util.spec_from_file_location("result_text", PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


text = _load()


@pytest.fixture(scope="module")
def result():
    """A solved pixel photo with the focal length free, a check point and a disabled pair."""
    import numpy as np

    from core.geometry.interior import photo_to_pixel
    from synth import scenes

    scene = scenes.epnp_scene(np.random.default_rng(4), 12)
    px = photo_to_pixel(scene.noisy(np.random.default_rng(5), 0.5), (640, 480))
    points = [
        {"name": f"P{i}", "world": [float(v) for v in w], "image": [float(v) for v in p]}
        for i, (w, p) in enumerate(zip(scene.world, px))
    ]
    points[10]["check"] = True
    points[11]["enabled"] = False
    data = {
        "image_units": "px",
        "image_size": [640, 480],
        "focal_length": 760.0,
        "points": points,
        "solve": {"focal_length": True},
    }
    out = solve_json(data)
    out["solve_seconds"] = 0.0123
    return out


def test_the_module_needs_no_blender():
    code = (
        "import sys, importlib.abc, importlib.util\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in {'bpy', 'mathutils', 'gpu', 'bpy_extras', 'numpy'}:\n"
        "            raise ImportError(name)\n"
        "sys.meta_path.insert(0, Block())\n"
        f"spec = importlib.util.spec_from_file_location('result_text', {str(PATH)!r})\n"
        "spec.loader.exec_module(importlib.util.module_from_spec(spec))\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_the_panel_box_says_each_quantity_once_with_its_standard_error(result):
    lines = text.details(result)
    shown = [line for line, _ in lines]
    std = result["std_errors"]
    assert shown[0] == f"RMS {result['rms']:.3f} px, sigma0 {result['sigma0']:.3f} px"
    assert shown[1] == f"check points RMS {result['check_rms']:.3f} px"
    # One quantity a line, so that each fits the sidebar at Blender's default width (about 38
    # characters); only the last line holds the core's name of the seed, whatever its length.
    assert max(len(line) for line in shown[:-1]) <= 38
    for axis, value, err in zip("XYZ", result["position"], std["position"]):
        assert f"{axis}0 {value:.4f} +- {err:.4f}" in shown
    for name, value, err in zip(("omega", "phi", "kappa"), result["omega_phi_kappa"], std["omega_phi_kappa"]):
        assert f"{name} {value:.4f} deg +- {err:.4f}" in shown
    assert f"focal length {result['focal_length']:.2f} px +- {std['focal_length']:.2f}" in shown
    assert shown[-1] == f"{result['iterations']} iterations, seed: {result['seed']['method']}"
    assert not any(alert for _, alert in lines)  # nothing flagged


def test_the_three_places_share_the_wording(result):
    """The caption and the status line are made of the panel's pieces, not their own wording."""
    fit = text.fit(result)
    caption = text.caption(result, "photo Camera", 20.0)
    status = text.status(result)
    assert len(caption) == 4
    # 12 points, one of them a check point and one disabled.
    assert caption[0] == f"photo Camera: 10 pairs, {fit}, {text.check(result)}"
    assert caption[1] == ", ".join(text.position(result))
    assert caption[2] == ", ".join(text.attitude(result))
    assert caption[3].startswith(text.interior(result)[0]) and caption[3].endswith("residual vectors x20")
    assert status.startswith(
        f"Solved: {fit}, {text.check(result)}, 10 pairs; X0 {result['position'][0]:.4f}, "
    )
    assert "+-" not in status  # the standard errors are in the panel
    assert status.endswith(text.run(result))
    assert text.headline(result) == f"RMS {result['rms']:.2f} px, 10 pairs, 12 ms"
    assert text.solved(result) == "Solved: " + text.headline(result)


def test_what_is_missing_is_said_not_guessed(result):
    bare = copy.deepcopy(result)
    bare["sigma0"] = None
    bare["std_errors"] = None
    bare["check_rms"] = None
    bare["solved"] = []
    bare["outliers"] = ["P3", "P7"]
    lines = text.details(bare)
    assert lines[0][0] == f"RMS {bare['rms']:.3f} px, sigma0 - (no redundancy)"
    assert not any("+-" in line for line, _ in lines)
    assert ("flagged: P3, P7", True) in lines
    gimbal = copy.deepcopy(result)
    gimbal["std_errors"]["omega_phi_kappa"] = [None, 0.01, None]  # phi = +-90 deg: no omega, kappa errors
    assert [("+-" in line) for line in text.attitude(gimbal)] == [False, True, False]


def test_every_template_is_translated_before_it_is_filled(result):
    seen = []

    def translate(template):
        seen.append(template)
        return template.replace("iterations", "Iterationen").replace("pairs", "Paare")

    details = [line for line, _ in text.details(result, translate)]
    caption = text.caption(result, "Kamera", 20.0, translate)
    status = text.status(result, translate)
    assert details[-1] == f"{result['iterations']} Iterationen, seed: {result['seed']['method']}"
    assert caption[0].startswith("Kamera: 10 Paare, RMS ")
    assert ", 10 Paare; " in status
    # What was handed to the translation were the templates, never filled-in text.
    assert seen and all("{" in t for t in seen)
    assert not any(f"{result['rms']:.3f}" in t for t in seen)
