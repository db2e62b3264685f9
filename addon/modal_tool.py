# SPDX-License-Identifier: GPL-3.0-or-later
"""One press-drag-release of a handle on the photo: what the Image Editor's tools share.

The picking tool (picking.py) drags an image point, the Draw Lines tool (line_tool.py) a line's
endpoint, the world origin or an end of the reference distance. For both a press grabs the handle
(the tool's operator has made it, or found it under the mouse); each mouse move puts it where the
mouse went by the offset from the press (so a handle grabbed off its centre does not jump), with a
quick solve when Live Solve is on (live.DragSolver); the release confirms (the tool's full solve);
Esc or the right button puts the handle and the camera (pose and lens, moved by the quick solves)
back. `handle(context, event)` returns the modal operator's result for each event, so tests can
drive a drag with synthetic events as Blender's window manager does.

Here too the conversion between the Image Editor's region coordinates and photo pixels (u right, v
down, from the top-left corner) that the tools and the overlay use.
"""

from . import live, state


def region_to_pixel(region, image_size, x, y):
    """Region coordinates -> photo pixels (u right, v down, from the top-left corner)."""
    s, t = region.view2d.region_to_view(x, y)
    return s * image_size[0], (1.0 - t) * image_size[1]


def pixel_to_region(region, image_size, u, v):
    return region.view2d.view_to_region(u / image_size[0], 1.0 - v / image_size[1], clip=False)


class HandleDrag:
    """The shared part of a tool's drag; a tool's subclass says what the handle is.

    Subclasses call `grab` once the handle exists and define `move(cam, pixel)` (put the handle
    there), `release(context, cam)` (confirm: the operator's result set) and `restore(cam)` (put the
    handle as it was before the press); `on_key(context, cam, event)` may take other keys while dragging.
    """

    def grab(self, context, cam, size, press_pixel, handle_pixel, status):
        """Hold the handle at handle_pixel, pressed at press_pixel (photo pixels), and what Esc restores."""
        self.cam_name, self.size = cam.name, size
        self.grabbed = (press_pixel, handle_pixel)
        self.matrix = cam.matrix_world.copy()
        self.lens = (cam.data.lens, cam.data.shift_x, cam.data.shift_y)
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
            cam.matrix_world = self.matrix
            cam.data.lens, cam.data.shift_x, cam.data.shift_y = self.lens
            context.workspace.status_text_set(None)
            state.tag_redraw(context)
            return {"CANCELLED"}
        return {"RUNNING_MODAL"}
