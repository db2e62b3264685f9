# SPDX-License-Identifier: GPL-3.0-or-later
"""Which control point the next click on the photo takes, and the list to choose it from.

One rule, `next_control_point`, decides the control point of the next click; the panel, the
Image Editor's header text and the label beside the cursor all show what it returns, and the
picking tool uses it, so what is shown is what a click takes. In order:

1. the one chosen in the control-point list (or stepped to with Tab / Shift+Tab), if it is still
   unpaired in this photo; the list shows tie points too;
2. the active object, if it is an unpaired control or tie point (chosen in the Outliner or 3D View:
   New Tie Point makes the new one active, so it is the next click's point in every photo);
3. the first unpaired control point by name.

After a click has taken one, the choice moves on to the next unpaired point by name.
The hover state (which image point is under the mouse, for the 3D View's highlight) lives on the
window manager: it is per session and never undone (names only: no ID pointer to go stale).
"""

import bpy
from bpy.app.translations import pgettext_iface as iface_
from bpy.app.translations import pgettext_rpt as rpt_
from bpy.props import IntProperty, PointerProperty, StringProperty

from . import state
from .reporting import Reporting


def _is_unpaired_control(obj, scene, paired):
    # A tie point counts when chosen or active (rules 1 and 2), never by name (rule 3).
    return (
        obj is not None
        and obj.type == "EMPTY"
        and (obj.photo_control.is_control or obj.photo_control.is_tie)
        and scene.objects.get(obj.name) is obj
        and obj.name not in paired
    )


def paired_names(cam):
    return {p.control_point.name for p in cam.photo_match.points if p.control_point is not None}


def unpaired(scene, cam):
    """The control points without a pair in this photo match, by name."""
    paired = paired_names(cam)
    return [cp for cp in state.control_points(scene) if cp.name not in paired]


def next_control_point(context, cam):
    """The control point the next click on this photo pairs with (rules in the module docstring)."""
    scene = context.scene
    paired = paired_names(cam)
    chosen = cam.photo_match.next_control
    if _is_unpaired_control(chosen, scene, paired):
        return chosen
    active = getattr(context, "active_object", None)
    if _is_unpaired_control(active, scene, paired):
        return active
    for cp in state.control_points(scene):
        if cp.name not in paired:
            return cp
    return None


def step(scene, cam, current, direction):
    """The unpaired control point after (direction 1) or before (-1) `current` by name, wrapping."""
    names = [cp.name for cp in state.control_points(scene)]
    free = set(cp.name for cp in unpaired(scene, cam))
    if not free:
        return None
    start = names.index(current.name) if current is not None and current.name in names else -1
    if start < 0 and direction < 0:
        start = 0
    for k in range(1, len(names) + 1):
        name = names[(start + direction * k) % len(names)]
        if name in free:
            return scene.objects[name]
    return None


def advance_after(context, cam, taken):
    """After a click took `taken`: the choice moves on to the next unpaired point by name."""
    cam.photo_match.next_control = step(context.scene, cam, taken, 1)


def photos_using(scene, cp):
    """Names of the photo matches that have a pair with this control point."""
    return [cam.name for cam in state.photo_matches(scene) if cp.name in paired_names(cam)]


def next_text(context, cam):
    """'Next: NAME' (or why there is none): the header line of the Image Editor and the panel."""
    cp = next_control_point(context, cam)
    if cp is not None and cp.photo_control.is_tie:
        return iface_("Next click: tie point {name}").format(name=cp.name)
    if cp is not None:
        left = len(unpaired(context.scene, cam))
        return iface_("Next click: {name} ({left} unpaired)").format(name=cp.name, left=left)
    if not state.control_points(context.scene):
        return iface_("No control points: import or add them first")
    return iface_("Every control point is paired in this photo")


class PR_UL_control_points(bpy.types.UIList):
    """The scene's control and tie points, unpaired first: paired (tick) or not in this photo, and how many
    photos use each"""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        cam = state.active_photo_match(context)
        paired = cam is not None and item.name in paired_names(cam)
        is_next = cam is not None and next_control_point(context, cam) == item
        split = layout.split(factor=0.8, align=True)
        dot = "MESH_CUBE" if item.photo_control.is_tie else "DOT"  # tie points: as in the 3D View
        icon = "CHECKMARK" if paired else "FORWARD" if is_next else dot
        # The name as a flat field: a click makes the row active (the next click's point).
        split.prop(item, "name", text="", emboss=False, icon=icon)
        n = len(photos_using(context.scene, item))
        split.label(text=str(n) if n else "-", translate=False)

    def filter_items(self, context, data, propname):
        objects = getattr(data, propname)
        helper = bpy.types.UI_UL_list
        if self.filter_name:
            flags = helper.filter_items_by_name(self.filter_name, self.bitflag_filter_item, objects, "name")
        else:
            flags = [self.bitflag_filter_item] * len(objects)
        scene = context.scene
        for i, obj in enumerate(objects):
            is_control = obj.type == "EMPTY" and (obj.photo_control.is_control or obj.photo_control.is_tie)
            if not is_control or scene.objects.get(obj.name) is not obj:
                flags[i] = 0
        # Unpaired points first (by name), then the paired ones: what is left to click is on top.
        cam = state.active_photo_match(context)
        paired = paired_names(cam) if cam is not None else set()
        keys = sorted(range(len(objects)), key=lambda i: (objects[i].name in paired, objects[i].name))
        order = [0] * len(objects)
        for position, i in enumerate(keys):
            order[i] = position
        return flags, order


class RESECT_OT_step_control_point(Reporting, bpy.types.Operator):
    """Choose the next (or previous) unpaired control point for the next click on the photo"""

    bl_idname = "resect.step_control_point"
    bl_label = "Next Unpaired Control Point"
    bl_options = {"REGISTER", "UNDO"}

    direction: IntProperty(name="Direction", default=1, min=-1, max=1)

    @classmethod
    def poll(cls, context):
        cam = state.active_photo_match(context)
        if cam is None:
            cls.poll_message_set("Select a photo-match camera (or start one with New Photo Match)")
            return False
        return state.poll_local(cls, cam)

    def run(self, context):
        cam = state.active_photo_match(context)
        current = next_control_point(context, cam)
        target = step(context.scene, cam, current, -1 if self.direction < 0 else 1)
        if target is None:
            self.report({"INFO"}, next_text(context, cam))
            return {"CANCELLED"}
        cam.photo_match.next_control = target
        context.workspace.status_text_set(None)
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_keep_pair(Reporting, bpy.types.Operator):
    """Use this held-out pair in the solve after all (it looked wrong when it was picked)"""

    bl_idname = "resect.keep_pair"
    bl_label = "Use It Anyway"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        cam = state.active_photo_match(context)
        pm = cam.photo_match if cam is not None else None
        active = (
            pm.points[pm.active_point] if pm is not None and 0 <= pm.active_point < len(pm.points) else None
        )
        if active is None or not active.held_out:
            cls.poll_message_set("The active pair is not held out")
            return False
        return state.poll_local(cls, cam)

    def run(self, context):
        pm = state.active_photo_match(context).photo_match
        pair = pm.points[pm.active_point]
        pair.held_out = False
        self.report(
            {"INFO"}, rpt_("Pair '{name}' is used again: solve to see its effect").format(name=pair.name)
        )
        state.tag_redraw(context)
        return {"FINISHED"}


class PR_Hover(bpy.types.PropertyGroup):
    """Per session: the image point under the mouse in the Image Editor and the mouse position."""

    camera: StringProperty(default="")
    pair: StringProperty(default="")
    # Window coordinates of the mouse over a photo, and the area it was over (as_pointer).
    x: IntProperty(default=-1)
    y: IntProperty(default=-1)
    area: StringProperty(default="")


def hover(context):
    return context.window_manager.photo_match_hover


classes = (PR_UL_control_points, RESECT_OT_step_control_point, RESECT_OT_keep_pair, PR_Hover)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.WindowManager.photo_match_hover = PointerProperty(type=PR_Hover)


def unregister():
    del bpy.types.WindowManager.photo_match_hover
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
