# SPDX-License-Identifier: GPL-3.0-or-later
"""Drawing lines on the photo in the Image Editor: the Draw Lines tool, beside the picking tool.

Drag to draw a segment along the axis shown in the tool's header (keys 1, 2, 3 or Shift+X, Y, Z
choose X, Y or Z, also while drawing; X alone deletes, as in the picking tool); drag an endpoint to
move it; Ctrl-click, X or Delete over a segment deletes it. The tool's Mode sets the world origin's pixel
(a click) or the reference distance (a drag along an axis from the origin) instead, with no control
points needed. As with picking (picking.py), only the left mouse button and a few keys are bound, so
zooming and panning work as usual, and the solve and the overlay follow while a handle is dragged
(live.py). Positions are photo pixels (top-left origin, v down), kept on the photo match
(properties.py: PR_Line, PR_Reference).
"""

import bpy
from bpy.app.translations import pgettext_iface as iface_
from bpy.app.translations import pgettext_rpt as rpt_
from bpy.props import EnumProperty, FloatVectorProperty

from ..core import ResectionError
from . import live, modal_tool, photo_setup, picking, state
from .modal_tool import pixel_to_region, region_to_pixel
from .picking import GRAB_RADIUS

TOOL = picking.LINE_TOOL
MODES = (
    ("LINE", "Lines", "Drag to draw a line along the chosen axis; drag an endpoint to move it"),
    ("ORIGIN", "Origin", "Click where the world origin is on the photo"),
    (
        "REFERENCE",
        "Reference",
        "Drag along an axis from the origin over a known length (set it in the panel)",
    ),
)
AXIS_KEYS = {"ONE": "x", "TWO": "y", "THREE": "z"}
SHIFT_AXIS_KEYS = {"X": "x", "Y": "y", "Z": "z"}
# A press released within this many photo pixels of where it started draws no line.
MIN_LENGTH_PX = 2.0


def new_line_name(pm):
    """The first free name L1, L2, ... of the photo match's lines."""
    names = {line.name for line in pm.lines}
    k = len(pm.lines) + 1
    while f"L{k}" in names:
        k += 1
    return f"L{k}"


def add_line(cam, a, b, direction=None):
    """A new line from pixel `a` to pixel `b` along `direction` (default: the New Lines axis)."""
    pm = cam.photo_match
    name = new_line_name(pm)
    line = pm.lines.add()
    line.name = name
    line.endpoint_a, line.endpoint_b = a, b
    line.direction = direction or pm.new_line_direction
    pm.active_line = len(pm.lines) - 1
    return line


def handles(cam):
    """Every draggable handle: [(key, pixel)]; key ("line", i, 0 | 1), ("origin",) or ("reference", 0 | 1)."""
    pm = cam.photo_match
    out = []
    for i, line in enumerate(pm.lines):
        out += [(("line", i, 0), tuple(line.endpoint_a)), (("line", i, 1), tuple(line.endpoint_b))]
    ref = pm.reference
    if ref.use_origin:
        out.append((("origin",), tuple(ref.origin)))
    if ref.use_distance:
        out += [(("reference", 0), tuple(ref.point_a)), (("reference", 1), tuple(ref.point_b))]
    return out


def nearest_handle(cam, to_region, x, y):
    """The handle drawn nearest to region point (x, y) within GRAB_RADIUS, or None."""
    best, best_d = None, GRAB_RADIUS**2
    for key, pixel in handles(cam):
        px, py = to_region(*pixel)
        d = (px - x) ** 2 + (py - y) ** 2
        if d <= best_d:
            best, best_d = key, d
    return best


def _segment_distance2(p, a, b):
    ax, ay = b[0] - a[0], b[1] - a[1]
    n2 = ax * ax + ay * ay
    t = 0.0 if n2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / n2))
    dx, dy = p[0] - a[0] - t * ax, p[1] - a[1] - t * ay
    return dx * dx + dy * dy


def line_under(cam, to_region, x, y):
    """Index of the line whose drawn segment passes within GRAB_RADIUS of (x, y), or -1."""
    best, best_d = -1, GRAB_RADIUS**2
    for i, line in enumerate(cam.photo_match.lines):
        d = _segment_distance2((x, y), to_region(*line.endpoint_a), to_region(*line.endpoint_b))
        if d <= best_d:
            best, best_d = i, d
    return best


def get_handle(cam, key):
    pm = cam.photo_match
    if key[0] == "line":
        line = pm.lines[key[1]]
        return tuple(line.endpoint_b if key[2] else line.endpoint_a)
    if key[0] == "origin":
        return tuple(pm.reference.origin)
    return tuple(pm.reference.point_b if key[1] else pm.reference.point_a)


def set_handle(cam, key, pixel):
    pm = cam.photo_match
    if key[0] == "line":
        line = pm.lines[key[1]]
        if key[2]:
            line.endpoint_b = pixel
        else:
            line.endpoint_a = pixel
    elif key[0] == "origin":
        pm.reference.origin = pixel
    elif key[1]:
        pm.reference.point_b = pixel
    else:
        pm.reference.point_a = pixel


def describe(cam, key):
    """The status-bar text while a handle is dragged."""
    pm = cam.photo_match
    if key[0] == "line":
        line = pm.lines[key[1]]
        return iface_(
            "Line '{name}' along {axis}: drag to place, 1/2/3 or Shift+X/Y/Z change the axis, release to "
            "confirm, Esc to cancel"
        ).format(name=line.name, axis=line.direction.upper())
    if key[0] == "origin":
        return iface_("World origin: drag to place, release to confirm, Esc to cancel")
    return iface_(
        "Reference distance along {axis}: drag along that axis from the origin, release to confirm, "
        "Esc to cancel"
    ).format(axis=pm.reference.axis.upper())


def _editor(context):
    """(camera, photo size, pixel -> region) of the photo match in this Image Editor, or Nones."""
    cam, size = picking._editor_photo_match(context)
    if cam is None:
        return None, None, None
    region = context.region
    return cam, size, lambda u, v: pixel_to_region(region, size, u, v)


def _poll(cls, context):
    return picking._poll(cls, context)  # the same photo match, shown and local


class LineDrag(modal_tool.HandleDrag):
    """One press-drag-release of the Draw Lines tool: the modal operator's work, event by event.

    A press on a handle (an endpoint, the origin, an end of the reference distance) drags it; a
    press elsewhere starts what the mode says (a new line, the origin, the reference distance) and
    drags its end; an axis key while dragging a line's endpoint sets the line's axis. The rest
    (moves, live solve, release, cancel) is modal_tool.HandleDrag's.
    """

    def __init__(self, context, event, mode, report):
        cam, size, to_region = _editor(context)
        self.mode, self.report = mode, report
        x, y = event.mouse_region_x, event.mouse_region_y
        pixel = region_to_pixel(context.region, size, x, y)
        key = nearest_handle(cam, to_region, x, y)
        self.remember(context, cam)
        self.created = key is None
        self.was = (None if key is None else get_handle(cam, key), self._flags(cam))
        if key is None:
            key = self._start(cam, pixel)
        elif key[0] == "line":
            cam.photo_match.active_line = key[1]
        self.key = key
        self.direction = cam.photo_match.lines[key[1]].direction if key[0] == "line" else None
        self.grab(context, cam, size, pixel, get_handle(cam, key), describe(cam, key))
        state.tag_redraw(context)

    @staticmethod
    def _flags(cam):
        ref = cam.photo_match.reference
        return (
            ref.use_origin,
            ref.use_distance,
            ref.use_anchor,
            tuple(ref.origin),
            tuple(ref.point_a),
            tuple(ref.point_b),
        )

    def _start(self, cam, pixel):
        """What a press away from every handle starts, by the mode; the handle it then drags."""
        pm = cam.photo_match
        if self.mode == "ORIGIN":
            pm.reference.use_origin = True
            pm.reference.origin = pixel
            return ("origin",)
        if self.mode == "REFERENCE":
            pm.reference.use_distance, pm.reference.use_anchor = True, False  # a new one from the origin
            pm.reference.point_a = pm.reference.point_b = pixel
            return ("reference", 1)
        add_line(cam, pixel, pixel)
        return ("line", len(pm.lines) - 1, 1)

    def move(self, cam, pixel):
        set_handle(cam, self.key, pixel)

    def on_key(self, context, cam, event):
        axis = axis_of_key(event)
        if axis is None or self.key[0] != "line":
            return None
        cam.photo_match.lines[self.key[1]].direction = axis
        cam.photo_match.new_line_direction = axis
        context.workspace.status_text_set(describe(cam, self.key))
        state.tag_redraw(context)
        return {"RUNNING_MODAL"}

    def release(self, context, cam):
        if self.created and self.key[0] != "origin" and self._too_short(cam, self.key):
            self.restore(cam)  # a click, not a drag: no line of zero length
            self.before.put_back(context, cam)
            return {"CANCELLED"}
        if cam.photo_match.live_solve:
            outcome = live.release_lines(context, cam)
            if outcome is not None:
                self.report({outcome[0]}, outcome[1])
        return {"FINISHED"}

    @staticmethod
    def _too_short(cam, key):
        if key[0] == "line":
            line = cam.photo_match.lines[key[1]]
            a, b = line.endpoint_a, line.endpoint_b
        else:
            a, b = cam.photo_match.reference.point_a, cam.photo_match.reference.point_b
        return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 < MIN_LENGTH_PX**2

    def restore(self, cam):
        """Undo this drag: a new line removed, a moved handle back, the origin and reference as they were."""
        pm = cam.photo_match
        pixel, (use_origin, use_distance, use_anchor, origin, a, b) = self.was
        if self.created and self.key[0] == "line":
            pm.lines.remove(self.key[1])
            pm.active_line = max(0, min(pm.active_line, len(pm.lines) - 1))
        elif pixel is not None:
            set_handle(cam, self.key, pixel)
            if self.key[0] == "line":
                pm.lines[self.key[1]].direction = self.direction  # an axis key pressed while dragging
        ref = pm.reference
        ref.use_origin, ref.use_distance, ref.use_anchor = use_origin, use_distance, use_anchor
        if self.created:
            ref.origin, ref.point_a, ref.point_b = origin, a, b


def axis_of_key(event):
    """The axis a key press chooses (1, 2, 3 or Shift+X, Y, Z), or None."""
    if event.value != "PRESS":
        return None
    if event.shift:
        return SHIFT_AXIS_KEYS.get(event.type)
    return AXIS_KEYS.get(event.type)


class RESECT_OT_draw_line(bpy.types.Operator):
    """Drag to draw a line along the chosen axis, drag an endpoint to move it (or set the origin and
    the reference distance, by the tool's mode)"""

    bl_idname = "resect.draw_line"
    bl_label = "Draw Line"
    bl_options = {"REGISTER", "UNDO"}

    mode: EnumProperty(name="Mode", items=MODES, default="LINE")
    # Set when run non-interactively (tests, scripts): the line (or reference) from pixel_a to
    # pixel_b, or the origin at pixel_a; then a solve as on release.
    pixel_a: FloatVectorProperty(size=2, options={"SKIP_SAVE"})
    pixel_b: FloatVectorProperty(size=2, options={"SKIP_SAVE"})

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def invoke(self, context, event):
        self._drag = LineDrag(context, event, self.mode, self.report)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        return self._drag.handle(context, event)

    def execute(self, context):
        """Non-interactive form: draw from pixel_a to pixel_b (by the mode), then solve."""
        cam, _, _ = _editor(context)
        try:  # a script's pixels (a mouse gives finite ones)
            a = photo_setup.finite_vector(tuple(self.pixel_a), 2, rpt_("the pixel (u, v)"))
            b = photo_setup.finite_vector(tuple(self.pixel_b), 2, rpt_("the pixel (u, v)"))
        except ResectionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        pm = cam.photo_match
        if self.mode == "ORIGIN":
            pm.reference.use_origin, pm.reference.origin = True, a
        elif self.mode == "REFERENCE":
            pm.reference.use_distance, pm.reference.use_anchor = True, False  # a new one from the origin
            pm.reference.point_a, pm.reference.point_b = a, b
        else:
            if (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 < MIN_LENGTH_PX**2:
                self.report({"ERROR"}, rpt_("A line needs two distinct endpoints"))
                return {"CANCELLED"}
            add_line(cam, a, b)
        if pm.live_solve:
            outcome = live.release_lines(context, cam)
            if outcome is not None:
                self.report({outcome[0]}, outcome[1])
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_delete_line(bpy.types.Operator):
    """Delete the line under the mouse (or the origin or reference distance handle under it)"""

    bl_idname = "resect.delete_line"
    bl_label = "Delete Line"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def invoke(self, context, event):
        cam, _, to_region = _editor(context)
        x, y = event.mouse_region_x, event.mouse_region_y
        pm = cam.photo_match
        key = nearest_handle(cam, to_region, x, y)
        index = key[1] if key is not None and key[0] == "line" else line_under(cam, to_region, x, y)
        if key is not None and key[0] == "origin":
            pm.reference.use_origin = False
            self.report({"INFO"}, rpt_("Removed the world origin"))
        elif key is not None and key[0] == "reference":
            pm.reference.use_distance = False
            self.report({"INFO"}, rpt_("Removed the reference distance"))
        elif index >= 0:
            name = pm.lines[index].name
            pm.lines.remove(index)
            pm.active_line = max(0, min(pm.active_line, len(pm.lines) - 1))
            self.report({"INFO"}, rpt_("Deleted line '{name}'").format(name=name))
        else:
            self.report({"INFO"}, rpt_("No line under the mouse"))
            return {"CANCELLED"}
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_line_axis(bpy.types.Operator):
    """Choose the axis of new lines (and of the line under the mouse)"""

    bl_idname = "resect.line_axis"
    bl_label = "Line Axis"
    bl_options = {"REGISTER", "UNDO"}

    axis: EnumProperty(name="Axis", items=[(k, k.upper(), "") for k in ("x", "y", "z")])

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def invoke(self, context, event):
        cam, _, to_region = _editor(context)
        index = line_under(cam, to_region, event.mouse_region_x, event.mouse_region_y)
        return self._set(context, cam, index)

    def execute(self, context):
        cam = _editor(context)[0]
        return self._set(context, cam, -1)

    def _set(self, context, cam, index):
        pm = cam.photo_match
        pm.new_line_direction = self.axis
        if index >= 0:
            pm.lines[index].direction = self.axis
            self.report(
                {"INFO"},
                rpt_("Line '{name}' along {axis}").format(name=pm.lines[index].name, axis=self.axis.upper()),
            )
        else:
            self.report({"INFO"}, rpt_("New lines along {axis}").format(axis=self.axis.upper()))
        state.tag_redraw(context)
        return {"FINISHED"}


def _axis_keys():
    keys = [({"type": k, "value": "PRESS"}, a) for k, a in AXIS_KEYS.items()]
    keys += [({"type": k, "value": "PRESS", "shift": True}, a) for k, a in SHIFT_AXIS_KEYS.items()]
    return tuple(("resect.line_axis", key, {"properties": [("axis", a)]}) for key, a in keys)


def _draw_settings(context, layout, tool):
    props = tool.operator_properties("resect.draw_line")
    layout.prop(props, "mode", expand=True)
    cam = _editor(context)[0] if context.space_data is not None else None
    if cam is not None:
        layout.prop(cam.photo_match, "new_line_direction", expand=True)


class PR_TL_draw_lines(bpy.types.WorkSpaceTool):
    bl_space_type = "IMAGE_EDITOR"
    bl_context_mode = "VIEW"
    bl_idname = TOOL
    bl_label = "Draw Lines"
    bl_description = (
        "Drag to draw a line along the axis shown in the header (1, 2, 3 or Shift+X, Y, Z: X, Y, Z, also "
        "while drawing), drag an endpoint to move it, Ctrl-click, X or Delete to delete a line. Mode Origin: "
        "click the world origin; Mode Reference: drag a known length along an axis from the origin"
    )
    bl_icon = "ops.gpencil.primitive_line"
    bl_widget = None
    bl_keymap = (
        ("resect.draw_line", {"type": "LEFTMOUSE", "value": "PRESS"}, None),
        ("resect.delete_line", {"type": "LEFTMOUSE", "value": "PRESS", "ctrl": True}, None),
        ("resect.delete_line", {"type": "X", "value": "PRESS"}, None),
        ("resect.delete_line", {"type": "DEL", "value": "PRESS"}, None),
        *_axis_keys(),
    )
    draw_settings = _draw_settings


classes = (RESECT_OT_draw_line, RESECT_OT_delete_line, RESECT_OT_line_axis)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.utils.register_tool(PR_TL_draw_lines, after={picking.TOOL})


def unregister():
    bpy.utils.unregister_tool(PR_TL_draw_lines)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
