# SPDX-License-Identifier: GPL-3.0-or-later
"""The Blender side of the GUI end-to-end test: runs inside GUI Blender (``--python driver.py``).

It never blocks Blender's UI: the whole flow is one generator, advanced by a ``bpy.app.timers``
callback; each ``yield`` returns control to Blender for that many seconds. The real input comes from
the shell (tests/gui/run_gui.sh), which is a plain executor of commands written here:

    OUT/cmd/NNNN         one line: "shot NAME" | "raw NAME" | "click X Y" | "key X Y KEYS" | "quit"
    OUT/cmd/NNNN.done    written by the shell once the command has been carried out

X and Y are X11 screen coordinates (origin top-left). "shot NAME" saves the screen as OUT/NAME.png,
"raw NAME" converts it to OUT/raw/NAME.rgb (8-bit RGB rows, top first) for the analyses below.
Before each screenshot the driver waits until the editors have drawn again (counted by draw
callbacks), so a screenshot always shows the state recorded next to it in OUT/NAME.json.

The flow (every step is checked here and recorded for tests/gui/test_gui.py):

1. Screen: the timeline is closed and the largest area becomes an Image Editor showing the photo
   of the scene camera's photo match, zoomed to fit the part the sidebar leaves visible, sidebar
   open on another tab than "Photo Match"; the Properties area becomes a 3D View looking through
   the camera. The tool "photo_resection.pick_points" is activated, live solve is turned off (so
   that only Solve solves), one pair is removed and its control point made the active object.
                                                                                  -> 01-start
2. The "Photo Match" tab is found in the screenshot (the tab strip is split into tabs by its
   background colour; their order is the region's category order) and clicked.    -> 02-tab
3. A real click at the removed pair's pixel adds it again (the tool pairs the active Empty).
                                                                                  -> 03-point-added
4. The Solve button: the rows of the panel drawn in the operator-button colour are candidates; the
   mouse hovers each (bottom first) and presses Ctrl+C, which copies a hovered operator button's
   Python command; the one that copies "bpy.ops.resect.solve()" is Solve, and it is clicked.
                                                                                  -> 04-solved
5. Ctrl+Z over the Image Editor undoes the solve.                                -> 05-undone

Later steps (see Flow.run): Live unticked by a click, the tool chosen by its icon, a point chosen in
the list and picked, Solve, Ctrl+Z, Ctrl+S and File > Revert, a pick after it, an unknown lens
solved, a live drag, Ctrl+Z, a hover; From Current Pose with three pairs in use; then a Solve that
fails (two pairs in use) and two Ctrl+Z with the mouse still on Solve, which undo the two actions
before it.                                                                     -> 15- to 18-

OUT/result.json says whether the flow got through ({"ok": true}) or where it failed.
"""

import ast
import contextlib
import json
import math
import os
import shlex
import time
import traceback

import addon_utils
import bpy

MODULE = "bl_ext.user_default.photo_resection"
TOOL = "photo_resection.pick_points"
CATEGORY = "Photo Match"
SOLVE_COMMAND = "bpy.ops.resect.solve()"
OUT = os.path.abspath(
    os.environ.get("PR_GUI_OUT") or os.path.join(os.path.dirname(__file__), "..", "..", "build", "gui")
)
POLL = 0.05  # seconds between two looks at the state
GRAB_RADIUS = 10.0  # picking.GRAB_RADIUS: a click this close to a point drags it instead of adding one


class FlowError(Exception):
    """A check of the flow failed; the message says which and with what values."""


def check(condition, message):
    if not condition:
        raise FlowError(message)


# --- Files ----------------------------------------------------------------------------------


def write_json(name, data):
    path = os.path.join(OUT, name)
    with open(path + ".part", "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
    os.replace(path + ".part", path)


def write_hello():
    """What the shell needs to talk to this X server and to stop this process if it hangs."""
    lines = {
        "DISPLAY": os.environ.get("DISPLAY", ""),
        "XAUTHORITY": os.environ.get("XAUTHORITY", ""),
        "BLENDER_PID": str(os.getpid()),
    }
    with open(os.path.join(OUT, "hello.env.part"), "w") as f:
        f.writelines(f"{k}={shlex.quote(v)}\n" for k, v in lines.items())
    os.replace(os.path.join(OUT, "hello.env.part"), os.path.join(OUT, "hello.env"))


# --- Waiting without blocking -----------------------------------------------------------------


def wait_until(condition, timeout, what):
    """Generator: poll condition() until it is truthy; returns its value or raises Failure."""
    end = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > end:
            raise FlowError(f"timed out after {timeout} s waiting for {what}")
        yield POLL


_commands = {"n": 0}


def command(line, timeout=30.0):
    """Generator: have the shell carry out one command line and wait until it has."""
    _commands["n"] += 1
    path = os.path.join(OUT, "cmd", f"{_commands['n']:04d}")
    with open(path + ".part", "w") as f:
        f.write(line + "\n")
    os.replace(path + ".part", path)
    yield from wait_until(lambda: os.path.exists(path + ".done"), timeout, f"the shell to do '{line}'")


# Draw callbacks count the frames of the regions a screenshot must show up to date.
frames = {}
_draw_handles = []


def _count(key):
    def callback():
        frames[key] = frames.get(key, 0) + 1

    return callback


def add_draw_counters():
    for space, region in (
        (bpy.types.SpaceImageEditor, "WINDOW"),
        (bpy.types.SpaceImageEditor, "UI"),
        (bpy.types.SpaceView3D, "WINDOW"),
    ):
        key = f"{space.__name__}/{region}"
        handle = space.draw_handler_add(_count(key), (), region, "POST_PIXEL")
        _draw_handles.append((space, handle, region))


def redraw(keys, what):
    """Generator: tag every area for redraw and wait until each region in keys has drawn again."""
    before = {k: frames.get(k, 0) for k in keys}
    for area in window().screen.areas:
        area.tag_redraw()
    yield from wait_until(
        lambda: all(frames.get(k, 0) > before[k] for k in keys), 10.0, f"a redraw of {keys} ({what})"
    )
    # The frame is swapped to the screen after all regions are drawn, before timers run again.
    yield 0.1


# --- Blender state ------------------------------------------------------------------------------


def window():
    return bpy.context.window_manager.windows[0]


def find_area(kind):
    areas = [a for a in window().screen.areas if a.type == kind]
    check(len(areas) == 1, f"expected one {kind} area, found {len(areas)}")
    return areas[0]


def find_region(area, kind):
    return next(r for r in area.regions if r.type == kind)


def rect(region):
    return [region.x, region.y, region.width, region.height]


def photo_camera():
    """The scene camera, looked up afresh (undo invalidates every Python reference)."""
    cam = bpy.context.scene.camera
    check(cam is not None and cam.photo_match.is_photo_match, f"the scene camera {cam!r} is no photo match")
    return cam


def matrix(obj):
    return [list(row) for row in obj.matrix_world]


def max_diff(a, b):
    return max(abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb))


def categories(region):
    """The sidebar's tab names in the region's order (RNA lists them in a failed assignment)."""
    try:
        region.active_panel_category = "\x01 not a category"
    except TypeError as exc:
        text = str(exc)
        return list(ast.literal_eval(text[text.index("not found in ") + len("not found in ") :]))
    raise FlowError("setting an unknown sidebar category did not fail")


def active_tool_id():
    tool = bpy.context.workspace.tools.from_space_image_mode("VIEW", create=False)
    return tool.idname if tool else None


def last_operator():
    ops = bpy.context.window_manager.operators
    return ops[-1].bl_idname if len(ops) else None


class Geometry:
    """Screen geometry of the Image Editor: region <-> X11 screen <-> photo pixels (sub-pixel)."""

    def __init__(self):
        win = window()
        check(
            (win.x, win.y) == (0, 0),
            f"the Blender window is at ({win.x}, {win.y}), not (0, 0): screen coordinates would be off",
        )
        self.win_w, self.win_h = win.width, win.height
        self.area = find_area("IMAGE_EDITOR")
        self.space = self.area.spaces.active
        self.region = find_region(self.area, "WINDOW")
        self.ui = find_region(self.area, "UI")
        self.tools = find_region(self.area, "TOOLS")
        self.size = tuple(self.space.image.size)
        # region_to_view is affine; sample it far apart for the exact scale and offset.
        v2d = self.region.view2d
        x0, y0 = v2d.region_to_view(0, 0)
        x1, y1 = v2d.region_to_view(1000, 1000)
        self.view_origin = (x0, y0)
        self.view_scale = ((x1 - x0) / 1000.0, (y1 - y0) / 1000.0)

    # Region coordinates (Blender: origin bottom-left of the region) <-> photo pixels (top-left, v down).
    def region_to_pixel(self, x, y):
        s, t = self.region.view2d.region_to_view(x, y)  # what the tool does with the click
        return s * self.size[0], (1.0 - t) * self.size[1]

    def pixel_to_region(self, u, v):
        s, t = u / self.size[0], 1.0 - v / self.size[1]
        return (
            (s - self.view_origin[0]) / self.view_scale[0],
            (t - self.view_origin[1]) / self.view_scale[1],
        )

    # Region coordinates <-> X11 screen (origin top-left; Blender's window y runs upwards).
    def to_screen(self, region, x, y):
        return region.x + x, self.win_h - 1 - (region.y + y)

    def from_screen(self, region, sx, sy):
        return sx - region.x, self.win_h - 1 - sy - region.y

    def visible(self):
        """The part of the image region not covered by the toolbar and sidebar, in region coordinates."""
        x0, x1, y1 = 0, self.region.width, self.region.height
        if self.tools.width > 1:
            x0 = max(x0, self.tools.x + self.tools.width - self.region.x)
        if self.ui.width > 1:
            x1 = min(x1, self.ui.x - self.region.x)
        return x0, 0, x1, y1

    def to_json(self):
        return {
            "window": [self.win_w, self.win_h],
            "image_region": rect(self.region),
            "sidebar_region": rect(self.ui),
            "toolbar_region": rect(self.tools),
            "image_size": list(self.size),
            "zoom": list(self.space.zoom),
            "visible": list(self.visible()),
        }


def editor_state():
    """Everything the test checks, read afresh from Blender."""
    geo = Geometry()
    cam = photo_camera()
    pm = cam.photo_match
    result = json.loads(pm.result_json) if pm.has_result and pm.result_json else None
    active = bpy.context.view_layer.objects.active
    return {
        "geometry": geo.to_json(),
        "camera": cam.name,
        "camera_matrix": matrix(cam),
        "lens": cam.data.lens,
        "has_result": pm.has_result,
        "rms": result["rms"] if result else None,
        "position": result["position"] if result else None,
        "error": pm.error,
        "live_solve": pm.live_solve,
        "pairs": [
            {
                "name": p.name,
                "control_point": p.control_point.name if p.control_point else None,
                "world": list(p.control_point.matrix_world.translation) if p.control_point else None,
                "image": list(p.image),
                "enabled": p.enabled,
            }
            for p in pm.points
        ],
        "image_shown": geo.space.image.name if geo.space.image else None,
        "photo": pm.image.name if pm.image else None,
        "sidebar_open": geo.space.show_region_ui,
        "sidebar_category": geo.ui.active_panel_category,
        "active_tool": active_tool_id(),
        "active_object": active.name if active else None,
        "next_control": pm.next_control.name if pm.next_control else None,
        "next_text": _addon("control_list").next_text(bpy.context, cam),
        "held_out": [p.name for p in pm.points if p.held_out],
        "focal_unknown": pm.focal_unknown,
        "model_text": _addon("focal_policy").model_text(cam),
        "solved": result["solved"] if result else None,
        "warnings": result["warnings"] if result else None,
        "solve_ms": 1000.0 * result["solve_seconds"] if result else None,
        "filepath": bpy.data.filepath,
        "last_operator": last_operator(),
        "frames": dict(frames),
    }


def _addon(name):
    """A module of the installed extension, to read state through the add-on's own rules."""
    import importlib

    return importlib.import_module(f"{MODULE}.addon.{name}")


def read_raw(name, geo):
    import numpy as np

    path = os.path.join(OUT, "raw", name + ".rgb")
    data = np.fromfile(path, dtype=np.uint8)
    check(
        data.size == geo.win_w * geo.win_h * 3,
        f"{path}: {data.size} bytes, not a {geo.win_w} x {geo.win_h} RGB screenshot",
    )
    return data.reshape(geo.win_h, geo.win_w, 3).astype(int)


def runs(mask, min_len):
    """(start, stop) of the runs of True in a 1-D boolean sequence at least min_len long."""
    out, start = [], None
    for i, m in enumerate(list(mask) + [False]):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if i - start >= min_len:
                out.append((start, i))
            start = None
    return out


def find_tabs(shot, geo, unit):
    """Screen rows of the sidebar's tabs: runs of rows of the tab strip that are not its background."""
    ui = geo.ui
    right = ui.x + ui.width
    top, bottom = geo.win_h - ui.y - ui.height, geo.win_h - 1 - ui.y
    columns = [right - round(unit * f) for f in (0.3, 0.5, 0.7)]
    strip = shot[top : bottom + 1, columns]  # rows x 3 columns x RGB
    # The background of each column: its most common colour (the strip below the last tab).
    is_tab = None
    for j in range(len(columns)):
        colours, counts = _unique_rows(strip[:, j])
        bg = colours[counts.argmax()]
        differs = abs(strip[:, j] - bg).max(axis=1) > 2
        is_tab = differs if is_tab is None else is_tab | differs
    return [(top + a, top + b - 1) for a, b in runs(is_tab, min_len=round(unit * 0.5))], columns[1]


def _unique_rows(pixels):
    import numpy as np

    return np.unique(pixels, axis=0, return_counts=True)


def button_rows(shot, geo, unit, colour):
    """Probe points (screen x, y) of the rows drawn in the operator-button colour, bottom row first."""
    import numpy as np

    ui = geo.ui
    left, right = ui.x + round(unit * 0.4), ui.x + ui.width - round(unit * 1.4)  # panel, not tabs
    top, bottom = geo.win_h - ui.y - ui.height, geo.win_h - 1 - ui.y
    area = shot[top : bottom + 1, left:right]
    is_button = (abs(area - np.array(colour)).max(axis=2) <= 1).sum(axis=1) >= unit
    points = []
    for a, b in runs(is_button, min_len=round(unit * 0.6)):
        if b - a > unit * 1.6:
            continue  # a list box or a field block, not one row of buttons
        y = (a + b - 1) // 2
        row = abs(area[y] - np.array(colour)).max(axis=1) <= 1
        x0, x1 = max(runs(row, 1), key=lambda r: r[1] - r[0])
        points.append((left + (x0 + x1 - 1) // 2, top + y))
    return sorted(points, key=lambda p: -p[1])


# --- The flow ---------------------------------------------------------------------------------------


class Flow:
    """The steps of the test, as generators: `yield` hands control back to Blender for that long."""

    def __init__(self):
        self.live_click = None
        self.t0 = time.monotonic()
        self.result = {"ok": False, "error": None, "timings": {}, "notes": []}
        self.unit = 20.0 * bpy.context.preferences.system.ui_scale  # U.widget_unit: one button row
        self.keys = ["SpaceImageEditor/WINDOW", "SpaceImageEditor/UI"]  # regions each screenshot shows

    def mark(self, step):
        self.result["timings"][step] = round(time.monotonic() - self.t0, 3)

    def run(self):
        try:
            yield from self.start()
            yield from self.setup_screen()
            yield from self.fit_photo()
            yield from self.remove_pair()
            yield from self.click_tab()
            yield from self.untick_live()
            yield from self.click_tool()
            yield from self.choose_in_list()
            yield from self.click_point()
            yield from self.click_solve()
            yield from self.undo()
            yield from self.save_and_revert()
            yield from self.pick_after_revert()
            yield from self.unknown_lens()
            yield from self.live_drag()
            yield from self.undo_drag()
            yield from self.hover_point()
            yield from self.from_pose()
            yield from self.failed_solve()
            yield from self.undo_after_error()
            self.result["ok"] = True
        except Exception as exc:
            self.result["error"] = f"{type(exc).__name__}: {exc}"
            self.result["traceback"] = traceback.format_exc()
        self.mark("end")
        write_json("result.json", self.result)
        if not self.result["ok"]:
            with contextlib.suppress(FlowError):
                yield from command("shot 99-failure", timeout=10.0)
        with contextlib.suppress(FlowError):
            yield from command("quit", timeout=10.0)
        for space, handle, region in _draw_handles:
            space.draw_handler_remove(handle, region)
        bpy.ops.wm.quit_blender()

    def screenshot(self, name, what, **extra):
        """Wait for a redraw, record the state as NAME.json, then have the shell take NAME.png."""
        yield from redraw(self.keys, what)
        state = editor_state()
        state.update(extra)
        write_json(f"{name}.json", state)
        yield from command(f"shot {name}")
        self.mark(name)
        return state

    def override(self, area, region=None):
        win = window()
        return bpy.context.temp_override(window=win, screen=win.screen, area=area, region=region)

    def start(self):
        yield from wait_until(lambda: bpy.context.window_manager.windows, 30.0, "Blender's window")
        # The extension: installed and enabled by `extension install-file -e` (else enable it here).
        enabled_by_install = bool(addon_utils.check(MODULE)[1])
        if not enabled_by_install:
            addon_utils.enable(MODULE, default_set=True)
            check(addon_utils.check(MODULE)[1], f"{MODULE} cannot be enabled")
        self.result.update(
            enabled_by_install=enabled_by_install, blender=bpy.app.version_string, sample=bpy.data.filepath
        )
        self.mark("started")

    def setup_screen(self):
        """A big Image Editor with the photo, sidebar and our tool; a 3D View through the camera."""
        pm = photo_camera().photo_match
        check(pm.image is not None and pm.image.size[0] > 0, "the photo match has no photo with pixels")
        check(len(pm.points) >= 5, f"the photo match has only {len(pm.points)} pairs")
        if pm.has_result:  # start from an unsolved camera, so that undoing the solve shows
            pm.has_result, pm.result_json = False, ""
            self.result["notes"].append("the sample was solved already: its stored result was cleared")
        self.result["live_solve_in_file"] = pm.live_solve

        screen = window().screen
        main = max(screen.areas, key=lambda a: a.width * a.height)
        # The timeline below it goes: the sidebar gets its height, for the result box after Solve.
        timeline = [a for a in screen.areas if a.type == "DOPESHEET_EDITOR" and a.x == main.x]
        if timeline:
            with self.override(timeline[0]):
                bpy.ops.screen.area_close()
            # The screen changes on its next refresh: only then are its areas safe to touch.
            yield from redraw(["SpaceView3D/WINDOW"], "closing the timeline")
            screen = window().screen
            main = max(screen.areas, key=lambda a: a.width * a.height)
        main.type = "IMAGE_EDITOR"
        space = main.spaces.active
        space.mode = "VIEW"
        space.image = pm.image
        space.show_region_ui = True
        space.show_region_toolbar = True
        view3d = next((a for a in screen.areas if a.type == "PROPERTIES"), None)
        if view3d is not None:
            view3d.type = "VIEW_3D"
            view3d.spaces.active.show_region_ui = False
            view3d.spaces.active.region_3d.view_perspective = "CAMERA"
            self.keys.append("SpaceView3D/WINDOW")
        else:
            self.result["notes"].append("no Properties area to turn into a 3D View")
        # Start from Blender's default tool: the user chooses ours by its icon (click_tool).
        with self.override(main):
            bpy.ops.wm.tool_set_by_id(name="builtin.sample", space_type="IMAGE_EDITOR")
        check(active_tool_id() == "builtin.sample", f"the Image Editor's tool is {active_tool_id()!r}")
        yield from redraw(self.keys, "the new editors")
        if view3d is not None:
            with self.override(view3d, find_region(view3d, "WINDOW")):
                bpy.ops.view3d.view_center_camera()

    def fit_photo(self):
        """Zoom and pan so that the photo fits the part the toolbar and the sidebar leave visible."""
        geo = Geometry()
        with self.override(geo.area, geo.region):
            bpy.ops.image.view_all(fit_view=True)
        yield from redraw(self.keys, "view all")
        geo = Geometry()
        x0, y0, x1, y1 = geo.visible()
        zoom = min((x1 - x0 - 2 * self.unit) / geo.size[0], (y1 - y0 - 2 * self.unit) / geo.size[1])
        with self.override(geo.area, geo.region):
            bpy.ops.image.view_zoom_ratio(ratio=zoom)
        yield from redraw(self.keys, "zoom")
        geo = Geometry()
        cx, cy = geo.pixel_to_region(geo.size[0] / 2, geo.size[1] / 2)
        tx, ty = (x0 + x1) / 2, (y0 + y1) / 2
        with self.override(geo.area, geo.region):  # the offset is in photo pixels
            bpy.ops.image.view_pan(offset=((cx - tx) / zoom, (cy - ty) / zoom))
        yield from redraw(self.keys, "pan")
        geo = Geometry()
        cx, cy = geo.pixel_to_region(geo.size[0] / 2, geo.size[1] / 2)
        check(
            math.hypot(cx - tx, cy - ty) < 2.0,
            f"the photo's centre is at region ({cx:.1f}, {cy:.1f}) after panning, not ({tx:.1f}, {ty:.1f})",
        )

    def remove_pair(self):
        """Remove the two pairs nearest the middle of the view that are clear of the others; the camera
        is the active object, the sidebar goes to another tab.                       -> 01-start

        The one later by name ("removed") is chosen in the list and picked first, the other
        ("removed2", the first unpaired by name, so the default next point) after the revert."""
        geo = Geometry()
        tabs = categories(geo.ui)
        check(CATEGORY in tabs, f"no '{CATEGORY}' tab in the Image Editor's sidebar: {tabs}")
        other = next(c for c in tabs if c != CATEGORY)
        geo.ui.active_panel_category = other
        self.tabs = tabs

        pm = photo_camera().photo_match
        pairs = [(p.name, p.control_point.name, tuple(p.image)) for p in pm.points if p.control_point]
        on_screen = {name: geo.pixel_to_region(*uv) for name, _, uv in pairs}
        x0, y0, x1, y1 = geo.visible()
        u = self.unit

        def clear(name):  # inside the view, off the navigation buttons, no other point in grab range
            x, y = on_screen[name]
            inside = x0 + 3 * u < x < x1 - 4 * u and y0 + 2 * u < y < y1 - 6 * u
            far = all(math.dist((x, y), q) > 3 * GRAB_RADIUS for n, q in on_screen.items() if n != name)
            return inside and far

        candidates = [p for p in pairs if clear(p[0])]
        check(candidates, f"no pair lies clear of the others inside the visible photo: {on_screen}")
        middle = ((x0 + x1) / 2, (y0 + y1) / 2)
        check(len(candidates) >= 2, f"fewer than two pairs lie clear of the others: {candidates}")
        two = sorted(candidates, key=lambda p: math.dist(on_screen[p[0]], middle))[:2]
        first, later = sorted(two, key=lambda p: p[1])
        removed = []
        for name, cp_name, pixel in (later, first):
            index = next(i for i, p in enumerate(pm.points) if p.name == name)
            pm.points.remove(index)
            removed.append({"name": name, "control_point": cp_name, "image": list(pixel), "index": index})
        pm.active_point = max(0, min(pm.active_point, len(pm.points) - 1))
        for obj in bpy.context.view_layer.objects:
            obj.select_set(False)
        cam = photo_camera()
        cam.select_set(True)
        bpy.context.view_layer.objects.active = cam
        self.removed, self.removed2 = removed
        self.result.update(removed=self.removed, removed2=self.removed2, pairs_in_file=len(pairs), tabs=tabs)
        state = yield from self.screenshot(
            "01-start", "start", removed=self.removed, removed2=self.removed2, tabs=tabs
        )
        check(state["sidebar_category"] == other, f"the sidebar shows {state['sidebar_category']!r}")

    def click_tab(self):
        """Find the "Photo Match" tab in the screenshot and click it.                  -> 02-tab"""
        yield from command("raw 01-start")
        geo = Geometry()
        found, tab_x = find_tabs(read_raw("01-start", geo), geo, self.unit)
        check(
            len(found) == len(self.tabs),
            f"found {len(found)} tabs in the sidebar's tab strip at rows {found}, but it has {self.tabs}",
        )
        y_top, y_bottom = found[self.tabs.index(CATEGORY)]
        tab_click = [tab_x, (y_top + y_bottom) // 2]
        yield from command(f"click {tab_click[0]} {tab_click[1]}")
        yield from wait_until(
            lambda: Geometry().ui.active_panel_category == CATEGORY, 5.0, f"the sidebar to show '{CATEGORY}'"
        )
        yield from self.screenshot("02-tab", "tab", tab_rows=found, tab_click=tab_click)

    def untick_live(self):
        """The user unticks Live (a click must only add the point: Solve is what solves)."""
        if not photo_camera().photo_match.live_solve:
            return
        at, _ = yield from self.find_prop("photo_match.live_solve", 0.6)
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: not photo_camera().photo_match.live_solve, 5.0, "the Live toggle")
        self.live_click = at

    def click_tool(self):
        """Choose the picking tool by clicking its icon, the last one of the toolbar.     -> 03-tool"""
        yield from command("raw 02-tab")
        geo = Geometry()
        shot = read_raw("02-tab", geo)
        tools = geo.tools
        top, bottom = geo.win_h - tools.y - tools.height, geo.win_h - 1 - tools.y
        x = tools.x + tools.width // 2
        column = shot[top : bottom + 1, x - 3 : x + 4]
        colours, counts = _unique_rows(column.reshape(-1, 3))
        bg = colours[counts.argmax()]
        differs = (abs(column - bg).max(axis=2) > 8).any(axis=1)
        icons = runs(differs, min_len=round(self.unit * 0.5))
        check(len(icons) >= 2, f"found {len(icons)} tool icons in the toolbar column: {icons}")
        a, b = icons[-1]
        tool_click = [x, top + (a + b) // 2]
        check(active_tool_id() != TOOL, "the picking tool is active before its icon was clicked")
        yield from command(f"click {tool_click[0]} {tool_click[1]}")
        yield from wait_until(
            lambda: active_tool_id() == TOOL, 5.0, "the click on the icon to choose the tool"
        )
        yield from self.screenshot(
            "03-tool", "tool", tool_click=tool_click, tool_icons=icons, live_click=self.live_click
        )

    def find_list_row(self, wanted):
        """Screen (x, y) of the control-point list's row named `wanted`: hover rows, Ctrl+C copies names."""
        geo = Geometry()
        wm = bpy.context.window_manager
        ui = geo.ui
        x = ui.x + round(ui.width * 0.35)
        top, bottom = geo.win_h - ui.y - ui.height, geo.win_h - 1 - ui.y
        probes = []
        y = top + round(self.unit * 0.5)
        step = round(self.unit / 2)
        while y < bottom:
            sentinel = f"photo-resection list probe {y}"
            wm.clipboard = sentinel
            yield from command(f"key {x} {y} ctrl+c")
            copied = None
            with contextlib.suppress(FlowError):
                copied = yield from wait_until(
                    lambda s=sentinel: wm.clipboard if wm.clipboard != s else None, 1.0, "Ctrl+C"
                )
            probes.append([y, copied])
            if copied == wanted:
                return [x, y], probes
            y += step  # half a row: every row gets a probe, whatever the list's offset
        raise FlowError(f"no row of the control-point list copies {wanted!r}: {probes}")

    def choose_in_list(self):
        """Click the removed pair's control point in the list: the next click takes it. -> 04-chosen"""
        wanted = self.removed["control_point"]
        default = self.removed2["control_point"]
        check(photo_camera().photo_match.next_control is None, "a next control point is set already")
        at, probes = yield from self.find_list_row(wanted)
        yield from command(f"click {at[0]} {at[1]}")

        def chosen():
            cp = photo_camera().photo_match.next_control
            return cp is not None and cp.name == wanted

        yield from wait_until(chosen, 5.0, f"the list click to choose '{wanted}'")
        yield from self.screenshot(
            "04-chosen", "chosen in the list", list_click=at, list_probes=probes, default_next=default
        )

    def click_point(self):
        """Click where the removed pair was: the tool pairs the control point chosen. -> 05-point-added"""
        cp_name, pixel = self.removed["control_point"], self.removed["image"]
        geo = Geometry()
        click = [round(v) for v in geo.to_screen(geo.region, *geo.pixel_to_region(*pixel))]
        click_region = geo.from_screen(geo.region, *click)
        expected = geo.region_to_pixel(*click_region)  # what the tool computes from that mouse position
        count = len(photo_camera().photo_match.points)
        yield from command(f"click {click[0]} {click[1]}")

        def added():
            pm = photo_camera().photo_match
            new = [p for p in pm.points if p.control_point and p.control_point.name == cp_name]
            done = last_operator() == "RESECT_OT_pick_point" and len(pm.points) == count + 1
            return list(new[0].image) if new and done else None

        picked = yield from wait_until(added, 10.0, f"the click to pair '{cp_name}' again")
        state = yield from self.screenshot(
            "05-point-added",
            "point added",
            click=click,
            click_region=list(click_region),
            intended_pixel=list(pixel),
            expected_pixel=list(expected),
            picked_pixel=picked,
            control_point=cp_name,
        )
        error = math.dist(picked, pixel)
        check(error <= 2.0, f"the picked pixel {picked} is {error:.2f} px from the intended {pixel}")
        check(not state["has_result"], "the click solved the camera (live solve should be off)")

    def click_solve(self):
        """Find the Solve button by what Ctrl+C copies over it, and click it.         -> 06-solved"""
        before = matrix(photo_camera())
        yield from command("raw 05-point-added")
        geo = Geometry()
        theme = bpy.context.preferences.themes[0].user_interface
        colour = [round(255 * c) for c in theme.wcol_tool.inner[:3]]  # operator buttons
        wm = bpy.context.window_manager
        probes, solve_at = [], None
        for k, (x, y) in enumerate(button_rows(read_raw("05-point-added", geo), geo, self.unit, colour)[:15]):
            sentinel = f"photo-resection gui probe {k}"
            wm.clipboard = sentinel
            yield from command(f"key {x} {y} ctrl+c")
            copied = None
            with contextlib.suppress(FlowError):
                copied = yield from wait_until(
                    lambda s=sentinel: wm.clipboard if wm.clipboard != s else None, 5.0, "Ctrl+C"
                )
            probes.append({"at": [x, y], "copied": copied})
            if copied == SOLVE_COMMAND:
                solve_at = [x, y]
                break
        check(solve_at is not None, f"no button of the sidebar copies {SOLVE_COMMAND!r}: {probes}")
        yield from command(f"click {solve_at[0]} {solve_at[1]}")

        def solved():
            return photo_camera().photo_match.has_result and last_operator() == "RESECT_OT_solve"

        yield from wait_until(solved, 20.0, "the Solve button to solve the camera")
        state = yield from self.screenshot(
            "06-solved",
            "solved",
            matrix_before=before,
            solve_click=solve_at,
            probes=probes,
            button_colour=colour,
        )
        check(max_diff(state["camera_matrix"], before) > 1e-3, "Solve did not move the camera")
        self.before_solve, self.solved = before, state["camera_matrix"]
        self.solve_at = solve_at

    def find_solve(self, shot, wanted=SOLVE_COMMAND):
        """Screen (x, y) of the Solve button: the operator-coloured row whose Ctrl+C copies its command."""
        yield from command(f"raw {shot}")
        geo = Geometry()
        theme = bpy.context.preferences.themes[0].user_interface
        colour = [round(255 * c) for c in theme.wcol_tool.inner[:3]]  # operator buttons
        wm = bpy.context.window_manager
        probes = []
        rows = button_rows(read_raw(shot, geo), geo, self.unit, colour)[:15]
        left = geo.ui.x + round(geo.ui.width * 0.3)  # Solve is the left button of its row
        for k, (x, y) in enumerate(p for row in rows for p in (row, (left, row[1]))):
            sentinel = f"photo-resection gui probe {k}"
            wm.clipboard = sentinel
            yield from command(f"key {x} {y} ctrl+c")
            copied = None
            with contextlib.suppress(FlowError):
                copied = yield from wait_until(
                    lambda s=sentinel: wm.clipboard if wm.clipboard != s else None, 1.0, "Ctrl+C"
                )
            probes.append({"at": [x, y], "copied": copied})
            if copied == wanted:
                return [x, y], probes
        raise FlowError(f"no button of the sidebar copies {wanted!r}: {probes}")

    def from_pose(self):
        """Three pairs in use: From Current Pose solves from the camera's pose.     -> 15-from-pose

        Set-up (Python, until the walkthrough starts from an empty scene where picks give this):
        every pair but three is unticked, without an undo step of its own."""
        pm = photo_camera().photo_match
        for p in list(pm.points)[3:]:
            p.enabled = False
        before = matrix(photo_camera())
        yield from redraw(self.keys, "pairs unticked")
        yield from command("shot 14b-three-pairs")
        at, probes = yield from self.find_solve("14b-three-pairs", "bpy.ops.resect.solve(from_pose=True)")
        yield from command(f"click {at[0]} {at[1]}")

        def solved():
            pm = photo_camera().photo_match
            result = json.loads(pm.result_json) if pm.has_result and pm.result_json else {}
            return result.get("seed", {}).get("method") == "initial"

        yield from wait_until(solved, 10.0, "From Current Pose to solve")
        result = json.loads(photo_camera().photo_match.result_json)
        yield from self.screenshot(
            "15-from-pose",
            "solved from the current pose",
            from_pose_click=at,
            matrix_before=before,
            used=sum(1 for r in result["residuals"] if r.get("enabled", True) and r.get("flag") != "check"),
            seed_method=result["seed"]["method"],
        )

    def failed_solve(self):
        """Solve with two pairs in use fails: the whole message in the panel.       -> 16-solve-failed

        Set-up (Python, as above): one more pair unticked."""
        pm = photo_camera().photo_match
        pm.points[2].enabled = False
        yield from redraw(self.keys, "pairs unticked")
        yield from command("shot 15b-two-pairs")
        at, probes = yield from self.find_solve("15b-two-pairs")
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: photo_camera().photo_match.error, 10.0, "Solve to fail")
        yield 1.0
        self.error_at = at
        yield from self.screenshot(
            "16-solve-failed",
            "failed",
            solve_click=at,
            panel_error=_addon("ui").current_error(bpy.context, photo_camera()),
        )

    def undo_after_error(self):
        """Ctrl+Z twice, the mouse still on Solve: the last two actions are undone.  -> 17-, 18-error-undo"""
        x, y = self.error_at

        def seed():
            pm = photo_camera().photo_match
            return json.loads(pm.result_json)["seed"]["method"] if pm.has_result else None

        yield from command(f"key {x} {y} ctrl+z")
        yield from wait_until(
            lambda: seed() not in (None, "initial"), 5.0, "Ctrl+Z to undo From Current Pose"
        )
        yield from self.screenshot("17-error-undo1", "first Ctrl+Z after the failed solve")
        yield from command(f"key {x} {y} ctrl+z")
        yield from wait_until(lambda: not photo_camera().photo_match.live_solve, 5.0, "Ctrl+Z to undo Live")
        yield from self.screenshot("18-error-undo2", "second Ctrl+Z after the failed solve")

    def undo(self):
        """Ctrl+Z over the Image Editor: the camera is back where it was before Solve. -> 07-undone"""
        geo = Geometry()
        x0, y0, _, _ = geo.visible()
        hover = [round(v) for v in geo.to_screen(geo.region, x0 + 2 * self.unit, y0 + 2 * self.unit)]
        yield from command(f"key {hover[0]} {hover[1]} ctrl+z")
        yield from wait_until(lambda: not photo_camera().photo_match.has_result, 10.0, "Ctrl+Z to undo Solve")
        state = yield from self.screenshot(
            "07-undone",
            "undone",
            matrix_before_solve=self.before_solve,
            matrix_solved=self.solved,
            undo_hover=hover,
        )
        diff = max_diff(state["camera_matrix"], self.before_solve)
        check(diff < 1e-5, f"after Ctrl+Z the camera matrix is {diff:.3g} off its value before the solve")

    def save_and_revert(self):
        """Ctrl+S saves the file; F3, "revert", Return: File > Revert reopens it.       -> 08-reverted"""
        geo = Geometry()
        x0, y0, _, _ = geo.visible()
        hover = [round(v) for v in geo.to_screen(geo.region, x0 + 2 * self.unit, y0 + 2 * self.unit)]
        yield from command(f"key {hover[0]} {hover[1]} ctrl+s")
        yield from wait_until(lambda: not bpy.data.is_dirty, 10.0, "Ctrl+S to save the file")
        saved_pairs = len(photo_camera().photo_match.points)
        loads = _loads["n"]
        yield from command(f"key {hover[0]} {hover[1]} F3")
        yield 0.5
        yield from command("type revert")
        yield 0.5
        yield from command(f"key {hover[0]} {hover[1]} Return")
        confirmed = 0
        end = time.monotonic() + 15.0
        while _loads["n"] == loads:
            check(time.monotonic() < end, "F3 > Revert did not reopen the file")
            if confirmed < 2 and time.monotonic() > end - 13.0 + 2.0 * confirmed:
                yield from command(f"key {hover[0]} {hover[1]} Return")  # the confirmation popup
                confirmed += 1
            yield POLL
        # The file's windows and editors are new: wait until they have drawn.
        yield 1.0
        self.result["notes"].append(f"revert confirmed with {confirmed} extra Return(s)")
        state = yield from self.screenshot(
            "08-reverted", "reverted", saved_pairs=saved_pairs, loads=_loads["n"]
        )
        check(
            len(state["pairs"]) == saved_pairs,
            f"{len(state['pairs'])} pairs after revert, saved {saved_pairs}",
        )

    def pick_after_revert(self):
        """A click on the photo after the revert pairs the next point (no tool chosen again). -> 09-..."""
        check(active_tool_id() == TOOL, f"after revert the tool is {active_tool_id()!r}")
        cp_name, pixel = self.removed2["control_point"], self.removed2["image"]
        geo = Geometry()
        click = [round(v) for v in geo.to_screen(geo.region, *geo.pixel_to_region(*pixel))]
        count = len(photo_camera().photo_match.points)
        yield from command(f"click {click[0]} {click[1]}")

        def added():
            pm = photo_camera().photo_match
            new = [p for p in pm.points if p.control_point and p.control_point.name == cp_name]
            return list(new[0].image) if new and len(pm.points) == count + 1 else None

        picked = yield from wait_until(added, 10.0, f"a click after the revert to pair '{cp_name}'")
        yield from self.screenshot(
            "09-picked-after-revert",
            "picked after revert",
            click=click,
            picked_pixel=picked,
            control_point=cp_name,
        )
        error = math.dist(picked, pixel)
        check(error <= 2.0, f"the picked pixel {picked} is {error:.2f} px from the intended {pixel}")

    def find_prop(self, suffix, x_fraction):
        """Screen (x, y) of the sidebar button whose data path (Ctrl+Shift+C) ends with `suffix`."""
        geo = Geometry()
        wm = bpy.context.window_manager
        ui = geo.ui
        x = ui.x + round(ui.width * x_fraction)
        top, bottom = geo.win_h - ui.y - ui.height, geo.win_h - 1 - ui.y
        probes = []
        for y in range(top + round(self.unit / 2), bottom, round(self.unit / 2)):
            sentinel = f"photo-resection path probe {y}"
            wm.clipboard = sentinel
            yield from command(f"key {x} {y} ctrl+shift+c")
            copied = None
            with contextlib.suppress(FlowError):
                copied = yield from wait_until(
                    lambda s=sentinel: wm.clipboard if wm.clipboard != s else None, 1.0, "Ctrl+Shift+C"
                )
            probes.append([y, copied])
            if copied and copied.endswith(suffix):
                return [x, y], probes
        raise FlowError(f"no sidebar button at x {x} has a data path ending in {suffix!r}: {probes}")

    def unknown_lens(self):
        """Tick "Unknown" (the lens), then Solve: the focal length is solved.   -> 10-, 11-unknown-lens"""
        at, probes = yield from self.find_prop("photo_match.focal_unknown", 0.83)
        lens_before = photo_camera().data.lens
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: photo_camera().photo_match.focal_unknown, 5.0, "the Unknown toggle")
        yield from self.screenshot(
            "10-lens-unknown", "lens unknown", unknown_click=at, lens_before=lens_before
        )
        x, y = self.solve_at
        # Onto the button first: a click straight after the toggle's can land before it is hovered.
        yield from command(f"move {x} {y}")
        yield 0.5
        yield from command(f"click {x} {y}")

        def solved():
            pm = photo_camera().photo_match
            result = json.loads(pm.result_json) if pm.has_result and pm.result_json else {}
            return "focal_length" in result.get("solved", [])

        yield from wait_until(solved, 20.0, "Solve to solve the focal length")
        yield from self.screenshot(
            "11-solved-unknown-lens", "solved with an unknown lens", lens_before=lens_before
        )

    def live_drag(self):
        """Tick Live, then drag a point 40 px off: the camera follows while dragging; on release the
        point is found wrong and held out, and the camera goes back.                    -> 12-dragged"""
        at, probes = yield from self.find_prop("photo_match.live_solve", 0.6)
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: photo_camera().photo_match.live_solve, 5.0, "the Live toggle")
        cam = photo_camera()
        before = matrix(cam)
        name = next(
            p.name for p in cam.photo_match.points if p.control_point.name == self.removed2["control_point"]
        )
        start_px = list(cam.photo_match.points[name].image)
        geo = Geometry()
        x0, y0 = [round(v) for v in geo.to_screen(geo.region, *geo.pixel_to_region(*start_px))]
        x1, y1 = x0 + 40, y0 - 10
        _commands["n"] += 1
        path = os.path.join(OUT, "cmd", f"{_commands['n']:04d}")
        with open(path + ".part", "w") as f:
            f.write(f"drag {x0} {y0} {x1} {y1}\n")
        os.replace(path + ".part", path)
        seen, end = [before], time.monotonic() + 30.0
        while not os.path.exists(path + ".done"):  # the camera's positions while the mouse moves
            check(time.monotonic() < end, "the drag did not finish")
            m = matrix(photo_camera())
            if max_diff(m, seen[-1]) > 1e-6:
                seen.append(m)
            yield POLL
        yield from wait_until(
            lambda: (
                photo_camera().photo_match.points[name].held_out or last_operator() == "RESECT_OT_pick_point"
            ),
            20.0,
            "the release after the drag",
        )
        yield 0.5
        state = yield from self.screenshot(
            "12-dragged",
            "dragged",
            drag=[x0, y0, x1, y1],
            dragged_pair=name,
            drag_start_pixel=start_px,
            matrix_before_drag=before,
            matrices_during_drag=seen[1:],
            live_click=at,
        )
        self.drag = {"name": name, "start": start_px, "before": before, "state": state}

    def undo_drag(self):
        """Ctrl+Z: the point is back where it was, used again.                         -> 13-drag-undone"""
        geo = Geometry()
        x0, y0, _, _ = geo.visible()
        hover = [round(v) for v in geo.to_screen(geo.region, x0 + 2 * self.unit, y0 + 2 * self.unit)]
        name = self.drag["name"]
        yield from command(f"key {hover[0]} {hover[1]} ctrl+z")
        yield from wait_until(
            lambda: not photo_camera().photo_match.points[name].held_out, 10.0, "Ctrl+Z to undo the drag"
        )
        yield from self.screenshot("13-drag-undone", "drag undone", undo_hover=hover)

    def hover_point(self):
        """The mouse rests on an image point: its Empty is ringed in the 3D View.          -> 14-hover"""
        from bpy_extras import view3d_utils

        cam = photo_camera()
        pair = cam.photo_match.points[self.drag["name"]]
        geo = Geometry()
        x, y = [round(v) for v in geo.to_screen(geo.region, *geo.pixel_to_region(*pair.image))]
        yield from command(f"move {x + 2} {y}")
        hover = bpy.context.window_manager.photo_match_hover
        yield from wait_until(lambda: hover.pair == self.drag["name"], 5.0, "the hover to find the point")
        view = find_area("VIEW_3D")
        region = find_region(view, "WINDOW")
        cp = bpy.context.scene.objects[pair.control_point.name]
        p = view3d_utils.location_3d_to_region_2d(
            region, view.spaces.active.region_3d, cp.matrix_world.translation
        )
        check(p is not None, "the hovered point's Empty is not in front of the 3D View")
        empty_screen = [round(region.x + p.x), round(geo.win_h - 1 - (region.y + p.y))]
        yield from self.screenshot(
            "14-hover", "hover", hover_at=[x + 2, y], hover_pair=hover.pair, empty_screen=empty_screen
        )


# --- Start --------------------------------------------------------------------------------------------

_loads = {"n": 0}


@bpy.app.handlers.persistent
def _count_loads(_filepath=None):
    _loads["n"] += 1


bpy.app.handlers.load_post.append(_count_loads)
os.makedirs(os.path.join(OUT, "cmd"), exist_ok=True)
write_hello()
add_draw_counters()
_flow = Flow().run()


def _tick():
    try:
        return next(_flow)
    except StopIteration:
        return None
    except Exception:  # the flow catches its own failures: this is a bug of the driver itself
        traceback.print_exc()
        write_json(
            "result.json", {"ok": False, "error": "driver crashed", "traceback": traceback.format_exc()}
        )
        bpy.ops.wm.quit_blender()
        return None


bpy.app.timers.register(_tick, first_interval=0.5, persistent=True)  # the flow goes on after Revert
