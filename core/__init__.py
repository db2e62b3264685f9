# SPDX-License-Identifier: GPL-3.0-or-later
"""Photo Resection's numeric core: space resection with numpy only (no bpy, scipy or OpenCV).

- :func:`solve_json`: the JSON contract (a dict in, a dict out), used by the command line and Blender;
  :func:`diagnose_json`: its warnings before solving.
- :func:`solve` with :class:`Problem` -> :class:`Solution`: the typed API in the photo frame.
- :func:`adjust_json`: a bundle adjustment over a block of photos (core/block/).
- :class:`ResectionError`: the one exception raised for anything the user can fix.

Layers, from the bottom up: ``geometry``, ``closed_forms``, ``adjustment`` (one photo), ``robustness``,
``block`` (several photos), ``formats``; this package's own modules are the public API on top.
"""

from .block import adjust_json
from .contract import diagnose_json, solve_json
from .errors import ResectionError
from .problem import Problem, Solution
from .solver import solve

__all__ = ["Problem", "ResectionError", "Solution", "adjust_json", "diagnose_json", "solve", "solve_json"]
