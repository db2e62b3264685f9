# SPDX-License-Identifier: GPL-3.0-or-later
"""The Blender side of Photo Resection: properties, operators, the picking tool, overlays, panels.

It pulls data out of Blender into plain lists, calls the numeric core (``..core``), and writes the
result back; the core never imports anything from here.
"""

from . import control_list, line_tool, mesh_tool, operators, overlay, picking, properties, ui

_modules = (properties, control_list, operators, picking, line_tool, mesh_tool, ui, overlay)


def register():
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
