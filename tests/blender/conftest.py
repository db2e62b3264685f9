# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures of the Blender tests (the environment is set up by tests/blender/env.py)."""

import os
import sys

import pytest

from tests.blender.env import reset  # first: sets up Blender before bpy is imported


@pytest.fixture
def api():
    return reset()


@pytest.fixture
def solved(api):
    """(api, camera): the sample house opened and its camera solved (Project Photo, Bake)."""
    import importlib

    import bpy

    from tests.blender.env import MODULE, ROOT

    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_blend" / "sample.blend"))
    api = importlib.import_module(MODULE + ".addon.api")
    cam = bpy.context.scene.camera
    api.solve(cam)
    return api, cam


@pytest.fixture
def tmp_image(tmp_path):
    """A factory that writes a PNG of the given size and returns its path."""

    import bpy  # after tests.blender.env has set Blender up

    def make(width, height, name="photo.png"):
        img = bpy.data.images.new(name, width, height)
        path = str(tmp_path / name)
        img.filepath_raw = path
        img.file_format = "PNG"
        img.save()
        bpy.data.images.remove(img)
        return path

    return make


# The bpy 4.2 module segfaults when the interpreter exits once any RNA property has had a Python
# update or poll callback (a PropertyGroup with one FloatVectorProperty(update=f) is enough; bpy 5.x
# and Blender itself exit cleanly). Leave with pytest's own status, after its summary is printed,
# so the crash cannot turn a passing run into a failing one or hide a failing one.
_status = {}


def pytest_sessionfinish(session, exitstatus):
    _status["code"] = int(exitstatus)


def pytest_unconfigure(config):
    import bpy

    if bpy.app.version < (4, 3, 0) and "code" in _status:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_status["code"])
