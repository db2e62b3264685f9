# SPDX-License-Identifier: GPL-3.0-or-later
"""One press-drag-release of a handle on the photo: what the Image Editor's tools share.

The picking tool (picking.py) drags an image point, the Draw Lines tool (line_tool.py) a line's
endpoint, the world origin or an end of the reference distance. For both a press grabs the handle
(the tool's operator has made it, or found it under the mouse); each mouse move puts it where the
mouse went by the offset from the press (so a handle grabbed off its centre does not jump), with a
quick solve when Live Solve is on (live.DragSolver); the release confirms (the tool's full solve);
Esc or the right button cancels the whole press: what it made (a pair, a line) is removed, the
handle put back, and what the quick solves wrote (the camera's pose and lens, the result and
residuals on the photo match, its pairs and lines, the render resolution) is as before the press
(Before), so a cancelled drag leaves nothing behind, in the scene or in the undo history.
`handle(context, event)` returns the modal operator's result for each event, so tests can drive a
drag with synthetic events as Blender's window manager does.

Here too the conversion between the Image Editor's region coordinates and photo pixels (u right, v
down, from the top-left corner) that the tools and the overlay use.
"""

import bpy

from . import live, state


def region_to_pixel(region, image_size, x, y):
    """Region coordinates -> photo pixels (u right, v down, from the top-left corner)."""
    s, t = region.view2d.region_to_view(x, y)
    return s * image_size[0], (1.0 - t) * image_size[1]


def pixel_to_region(region, image_size, u, v):
    return region.view2d.view_to_region(u / image_size[0], 1.0 - v / image_size[1], clip=False)


def _settings(group):
    """A PropertyGroup's own values and its pointers to data-blocks (the next control point, the
    undistorted clip), not its nested groups or collections; arrays as tuples."""
    values = {}
    for prop in group.bl_rna.properties:
        if prop.identifier == "rna_type" or prop.is_readonly or prop.type == "COLLECTION":
            continue
        value = getattr(group, prop.identifier)
        if prop.type == "POINTER" and not (value is None or isinstance(value, bpy.types.ID)):
            continue  # a nested PropertyGroup (priors, reference): the tools put back what they change
        values[prop.identifier] = tuple(value) if getattr(prop, "array_length", 0) else value
    return values


def _put_back(group, values):
    """Set the values that differ (each set runs the property's update, a redraw here)."""
    for name, value in values.items():
        current = getattr(group, name)
        if (tuple(current) if isinstance(value, tuple) else current) != value:
            setattr(group, name, value)


class Before:
    """What a press and its drag may change, read before the press changes anything; Esc puts it back.

    The quick solves (live.apply) write the camera's pose, lens, shift and sensor, the result, error
    and residuals on the photo match and on each pair and line, and may set the render resolution;
    the press may add a pair or a line (the tool removes it) and move the next control point on."""

    def __init__(self, context, cam):
        pm, data, render = cam.photo_match, cam.data, context.scene.render
        self.matrix = cam.matrix_world.copy()
        self.lens = (data.lens, data.shift_x, data.shift_y, data.sensor_width, data.sensor_height)
        self.render = {
            name: getattr(render, name)
            for name in (
                "resolution_x",
                "resolution_y",
                "resolution_percentage",
                "pixel_aspect_x",
                "pixel_aspect_y",
            )
        }
        self.match = _settings(pm)
        self.pairs = [_settings(pair) for pair in pm.points]
        self.lines = [_settings(line) for line in pm.lines]

    def put_back(self, context, cam):
        """After the tool removed what the press made: the rest as it was."""
        pm, data, render = cam.photo_match, cam.data, context.scene.render
        for items, saved in ((pm.points, self.pairs), (pm.lines, self.lines)):
            for item, values in zip(items, saved):
                _put_back(item, values)
        _put_back(pm, self.match)
        for name, value in self.render.items():
            if getattr(render, name) != value:
                setattr(render, name, value)
        data.lens, data.shift_x, data.shift_y, data.sensor_width, data.sensor_height = self.lens
        cam.matrix_world = self.matrix


class HandleDrag:
    """The shared part of a tool's drag; a tool's subclass says what the handle is.

    Subclasses call `remember` before the press changes anything, `grab` once the handle exists,
    and define `move(cam, pixel)` (put the handle
    there), `release(context, cam)` (confirm: the operator's result set) and `restore(cam)` (put the
    handle as it was before the press); `on_key(context, cam, event)` may take other keys while dragging.
    """

    def remember(self, context, cam):
        """What Esc puts back (Before): called before the press adds or moves anything."""
        self.before = Before(context, cam)

    def grab(self, context, cam, size, press_pixel, handle_pixel, status):
        """Hold the handle at handle_pixel, pressed at press_pixel (photo pixels)."""
        self.cam_name, self.size = cam.name, size
        self.grabbed = (press_pixel, handle_pixel)
        self.drag = live.DragSolver()
        context.workspace.status_text_set(status)

    def on_key(self, context, cam, event):
        """A key taken while dragging: the modal result, or None for the keys this tool does not take."""
        return None

    def handle(self, context, event):
        # The camera by name: a Python reference to Blender data may not outlive an event.
        cam = context.scene.objects.get(self.cam_name)
        if event.type == "MOUSEMOVE":
            (gu, gv), (hu, hv) = self.grabbed
            u, v = region_to_pixel(context.region, self.size, event.mouse_region_x, event.mouse_region_y)
            self.move(cam, (hu + u - gu, hv + v - gv))
            if cam.photo_match.live_solve:
                self.drag.step(context, cam)
            state.tag_redraw(context)
            return {"RUNNING_MODAL"}
        taken = self.on_key(context, cam, event)
        if taken is not None:
            return taken
        if event.type == "LEFTMOUSE" and event.value == "RELEASE":
            context.workspace.status_text_set(None)
            result = self.release(context, cam)
            state.tag_redraw(context)
            return result
        if event.type in {"ESC", "RIGHTMOUSE"}:
            self.restore(cam)
            self.before.put_back(context, cam)
            context.workspace.status_text_set(None)
            state.tag_redraw(context)
            return {"CANCELLED"}
        return {"RUNNING_MODAL"}
