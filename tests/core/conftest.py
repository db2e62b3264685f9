# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures of the core tests (the published Casa Grande example, small scenes) and hypothesis profiles."""

import copy
import json
import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI runs the same 300 examples every time (derandomize), so a pass means a pass; set
# HYPOTHESIS_PROFILE=explore to search far more inputs, with fresh random ones each run.
settings.register_profile("ci", max_examples=300, deadline=None, derandomize=True)
settings.register_profile("explore", max_examples=5000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "casa_grande.json"

# pycolmap, COLMAP's own model reader and writer (the oracle of test_block_colmap.py), needs numpy 2:
# it is in .venv (make test-core runs the file there) but not in the numpy 1.x environments (np124,
# bpy 4.2 and 5.0) nor bpy 5.3's; there the file is left out rather than skipped.
try:
    import pycolmap  # noqa: F401
except ImportError:
    collect_ignore = ["test_block_colmap.py"]


@pytest.fixture
def casa():
    """A fresh copy of the Casa Grande input (4 points, mm)."""
    return copy.deepcopy(json.loads(EXAMPLE.read_text()))


@pytest.fixture
def six_points():
    """A valid 6-point pixel problem from a synthetic camera."""
    import numpy as np

    from core.geometry.interior import photo_to_pixel
    from synth import scenes

    scene = scenes.epnp_scene(np.random.default_rng(11), 6)
    px = photo_to_pixel(scene.photo, (640, 480))
    return {
        "image_units": "px",
        "image_size": [640, 480],
        "focal_length": 800.0,
        "points": [
            {"name": f"P{i}", "world": list(map(float, w)), "image": list(map(float, p))}
            for i, (w, p) in enumerate(zip(scene.world, px))
        ],
    }
