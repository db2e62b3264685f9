# SPDX-License-Identifier: GPL-3.0-or-later
"""The core runs with numpy alone: bpy, mathutils, scipy and cv2 cannot be imported there."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import core

ROOT = Path(__file__).resolve().parents[2]

BLOCKER = """
import sys, importlib.abc

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {"bpy", "mathutils", "scipy", "cv2", "gpu", "bpy_extras", "sympy"}:
            raise ImportError(f"blocked: {name}")
        return None

sys.meta_path.insert(0, Block())
import importlib
for name in sys.argv[1:]:
    importlib.import_module(name)
from core import solve_json
import json
data = json.load(open("examples/casa_grande.json"))
assert solve_json(data)["converged"]
print("ok")
"""


def test_every_core_module_imports_without_blender_scipy_or_opencv():
    modules = ["core"] + [m.name for m in pkgutil.walk_packages(core.__path__, "core.")]
    assert len(modules) > 40
    proc = subprocess.run(
        [sys.executable, "-c", BLOCKER, *modules],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"


def test_the_root_package_does_not_import_bpy_at_module_level():
    code = (
        "import importlib.util, sys\n"
        "spec = importlib.util.spec_from_file_location('photo_resection', 'init.py'.replace("
        "'init.py', '__init__.py'), submodule_search_locations=['.'])\n"
        "mod = importlib.util.module_from_spec(spec); sys.modules['photo_resection'] = mod\n"
        "spec.loader.exec_module(mod)\n"
        "assert 'bpy' not in sys.modules\n"
        "assert callable(mod.register) and callable(mod.unregister)\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
