# SPDX-License-Identifier: GPL-3.0-or-later
"""Picking image points in the Image Editor: a tool whose click adds, drag moves, Ctrl-click deletes.

The tool only binds the left mouse button (and X / Delete), so zooming and panning with the wheel,
the middle button, trackpad and the usual keys keep working while it is active. Positions are kept
in pixels with sub-pixel precision (top-left origin, v down).
"""

import bpy
from bpy.app.handlers import persistent
from bpy.app.translations import pgettext_iface as iface_
from bpy.app.translations import pgettext_rpt as rpt_
from bpy.props import FloatVectorProperty

from ..core import ResectionError
from . import control_list, live, modal_tool, photo_setup, state
from .modal_tool import pixel_to_region, region_to_pixel  # overlay.py uses them from here too
from .reporting import Reporting

TOOL = "photo_resection.pick_points"
LINE_TOOL = "photo_resection.draw_lines"  # the Draw Lines tool beside it (line_tool.py)
TOOLS = (TOOL, LINE_TOOL)

# A click within this many screen pixels of a point grabs or deletes it.
GRAB_RADIUS = 10.0


def nearest_pair(region, cam, size, x, y):
    """Index of the pair drawn nearest to region point (x, y) within GRAB_RADIUS, or -1."""
    best, best_d = -1, GRAB_RADIUS**2
    for i, pair in enumerate(cam.photo_match.points):
        px, py = pixel_to_region(region, size, *pair.image)
        d = (px - x) ** 2 + (py - y) ** 2
        if d <= best_d:
            best, best_d = i, d
    return best


def _editor_photo_match(context):
    space = context.space_data
    if space is None or space.type != "IMAGE_EDITOR":
        return None, None
    cam = state.photo_match_for_image(context, space.image)
    size = state.image_size(space.image) if cam else None
    return (cam, size) if size else (None, None)


def _poll(cls, context):
    cam, _ = _editor_photo_match(context)
    if cam is None:
        cls.poll_message_set("Show the photo of a photo match in this Image Editor")
        return False
    return state.poll_local(cls, cam)


def new_pair(context, cam, pixel):
    """A pair at `pixel` for the "Next click" control point (control_list.py); its index."""
    target = control_list.next_control_point(context, cam)
    if target is None:
        raise ResectionError(control_list.next_text(context, cam))
    photo_setup.add_pair(cam, target, pixel)
    control_list.advance_after(context, cam, target)
    return len(cam.photo_match.points) - 1


def release_pair(context, cam, name, report):
    """The full solve (with the search for wrong pairs); a flagged new pair is held out."""
    outcome = live.release(context, cam, name)
    if outcome is not None:
        report({outcome[0]}, outcome[1])


class PointDrag(modal_tool.HandleDrag):
    """One press-drag-release of the picking tool: a press on a pair drags it, a press elsewhere adds
    a pair for the next control point there and drags that (see modal_tool.HandleDrag)."""

    def __init__(self, context, event, report):
        cam, size = _editor_photo_match(context)
        region = context.region
        x, y = event.mouse_region_x, event.mouse_region_y
        index = nearest_pair(region, cam, size, x, y)
        self.remember(context, cam)
        self.created = index < 0
        if self.created:
            index = new_pair(context, cam, region_to_pixel(region, size, x, y))
        self.index, self.report = index, report
        pair = cam.photo_match.points[index]
        cam.photo_match.active_point = index
        self.start = tuple(pair.image)
        status = iface_(
            "Pairing '{name}': drag to place the point, release to confirm, Esc to cancel"
        ).format(name=pair.control_point.name if pair.control_point else pair.name)
        self.grab(context, cam, size, region_to_pixel(region, size, x, y), tuple(pair.image), status)

    def move(self, cam, pixel):
        cam.photo_match.points[self.index].image = pixel

    def release(self, context, cam):
        if cam.photo_match.live_solve:
            release_pair(context, cam, cam.photo_match.points[self.index].name, self.report)
        return {"FINISHED"}

    def restore(self, cam):
        if self.created:  # Esc cancels the press too: no pair is left where it was pressed
            cam.photo_match.points.remove(self.index)
        else:
            cam.photo_match.points[self.index].image = self.start


class RESECT_OT_pick_point(Reporting, bpy.types.Operator):
    """Click to add an image point for the active (or next unpaired) control point; drag to move one"""

    bl_idname = "resect.pick_point"
    bl_label = "Pick Image Point"
    bl_options = {"REGISTER", "UNDO"}

    # Set when run non-interactively (tests, scripts): add or move a point at this pixel.
    pixel: FloatVectorProperty(size=2, options={"SKIP_SAVE"})

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def invoke(self, context, event):
        return self.attempt(self._grab_or_add, context, event)

    def _grab_or_add(self, context, event):
        self._drag = PointDrag(context, event, self.report)  # a refused new pair raises before any change
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        return self._drag.handle(context, event)

    def run(self, context):
        """Non-interactive form: add a point at `pixel` (the next control point), then solve."""
        cam, _ = _editor_photo_match(context)
        pixel = photo_setup.finite_vector(tuple(self.pixel), 2, rpt_("the pixel (u, v)"))  # from a script
        index = new_pair(context, cam, pixel)
        if cam.photo_match.live_solve:
            release_pair(context, cam, cam.photo_match.points[index].name, self.report)
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_delete_point(bpy.types.Operator):
    """Delete the image point under the mouse"""

    bl_idname = "resect.delete_point"
    bl_label = "Delete Image Point"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def invoke(self, context, event):
        cam, size = _editor_photo_match(context)
        index = nearest_pair(context.region, cam, size, event.mouse_region_x, event.mouse_region_y)
        if index < 0:
            self.report({"INFO"}, rpt_("No image point under the mouse"))
            return {"CANCELLED"}
        name = cam.photo_match.points[index].name
        cam.photo_match.points.remove(index)
        pm = cam.photo_match
        pm.active_point = max(0, min(pm.active_point, len(pm.points) - 1))
        self.report({"INFO"}, rpt_("Deleted image point '{name}'").format(name=name))
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_hover_point(bpy.types.Operator):
    """Track the image point under the mouse (its Empty is highlighted in the 3D View)"""

    bl_idname = "resect.hover_point"
    bl_label = "Hover Image Point"
    bl_options = {"INTERNAL"}

    @classmethod
    def poll(cls, context):
        return _editor_photo_match(context)[0] is not None

    def invoke(self, context, event):
        cam, size = _editor_photo_match(context)
        index = nearest_pair(context.region, cam, size, event.mouse_region_x, event.mouse_region_y)
        hover = control_list.hover(context)
        name = cam.photo_match.points[index].name if index >= 0 else ""
        changed = name != hover.pair or cam.name != hover.camera
        hover.camera, hover.pair = cam.name, name
        hover.x, hover.y, hover.area = event.mouse_x, event.mouse_y, str(context.area.as_pointer())
        if changed:
            state.tag_redraw(context)
        else:
            context.area.tag_redraw()  # the "Next" label follows the cursor
        return {"PASS_THROUGH"}


class PR_TL_pick_points(bpy.types.WorkSpaceTool):
    bl_space_type = "IMAGE_EDITOR"
    bl_context_mode = "VIEW"
    bl_idname = "photo_resection.pick_points"
    bl_label = "Pick Image Points"
    bl_description = (
        'Click to add an image point for the control point shown as "Next click" (Tab / Shift+Tab: '
        "next / previous unpaired), drag a point to move it, Ctrl-click, X or Delete to delete it"
    )
    bl_icon = "ops.gpencil.primitive_circle"
    bl_widget = None
    bl_keymap = (
        ("resect.pick_point", {"type": "LEFTMOUSE", "value": "PRESS"}, None),
        ("resect.delete_point", {"type": "LEFTMOUSE", "value": "PRESS", "ctrl": True}, None),
        ("resect.delete_point", {"type": "X", "value": "PRESS"}, None),
        ("resect.delete_point", {"type": "DEL", "value": "PRESS"}, None),
        ("resect.step_control_point", {"type": "TAB", "value": "PRESS"}, {"properties": [("direction", 1)]}),
        (
            "resect.step_control_point",
            {"type": "TAB", "value": "PRESS", "shift": True},
            {"properties": [("direction", -1)]},
        ),
        ("resect.hover_point", {"type": "MOUSEMOVE", "value": "ANY"}, None),
    )


def reactivate_tool():
    """Choose the picking (or Draw Lines) tool again where the file shows it as active.

    A tool's key map is attached to the workspace when the tool is chosen, and that attachment is
    not stored in the .blend: after opening or reverting a file the toolbar shows our tool active
    but its clicks do nothing until it is chosen again. This chooses it again for the user.
    """
    wm = bpy.context.window_manager
    for window in wm.windows:
        tool = window.workspace.tools.from_space_image_mode("VIEW", create=False)
        if tool is None or tool.idname not in TOOLS:
            continue
        for area in window.screen.areas:
            if area.type == "IMAGE_EDITOR" and area.spaces.active.mode == "VIEW":
                region = next(r for r in area.regions if r.type == "WINDOW")
                with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
                    bpy.ops.wm.tool_set_by_id(name=tool.idname, space_type="IMAGE_EDITOR")
                break
    return None  # a one-shot timer


@persistent
def _on_load(_filepath=None):
    # Operators cannot run inside load_post: once the file's windows exist, on the next tick.
    if not bpy.app.timers.is_registered(reactivate_tool):
        bpy.app.timers.register(reactivate_tool, first_interval=0.0)


classes = (RESECT_OT_pick_point, RESECT_OT_delete_point, RESECT_OT_hover_point)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.utils.register_tool(PR_TL_pick_points, separator=True)
    bpy.app.handlers.load_post.append(_on_load)


def unregister():
    if _on_load in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_on_load)
    if bpy.app.timers.is_registered(reactivate_tool):
        bpy.app.timers.unregister(reactivate_tool)
    bpy.utils.unregister_tool(PR_TL_pick_points)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
