# SPDX-License-Identifier: GPL-3.0-or-later
"""The Blender side of the GUI end-to-end test: runs inside GUI Blender (``--python driver.py``).

It never blocks Blender's UI: the whole flow is one generator, advanced by a ``bpy.app.timers``
callback; each ``yield`` returns control to Blender for that many seconds. The real input comes from
the shell (tests/gui/run_gui.sh), which is a plain executor of commands written here:

    OUT/cmd/NNNN         one line: "shot NAME" | "grab NAME" | "raw NAME" | "click X Y"
                         | "ctrlclick X Y" (a click with Ctrl held) | "move X Y"
                         | "key X Y KEYS" | "type TEXT" | "drag X1 Y1 X2 Y2" | "down X Y" | "up X Y"
                         | "wheel X Y N" | "quit"
    OUT/cmd/NNNN.done    written by the shell once the command has been carried out

X and Y are X11 screen coordinates (origin top-left). "shot NAME" saves the screen as OUT/NAME.png;
"grab NAME" saves it as OUT/raw/NAME.rgb only, "raw NAME" converts OUT/NAME.png to OUT/raw/NAME.rgb
(8-bit RGB rows, top first) for the analyses below (where the tabs and the buttons are).
Before each screenshot the driver waits until every editor on the screen has drawn again (counted by
draw callbacks), so a screenshot always shows the state recorded next to it in OUT/NAME.json.

The walkthrough is what a new user does, by real clicks and keys only: Python here only READS
Blender's state (to know where things are and to check them) and writes the command files. It
starts Blender with no file (the factory startup scene) and the user's files on disk
(OUT/input: the sample's photo and its control points, made by run_gui.sh):

 01 the splash, 02 Escape closes it; 03 N opens the 3D View's sidebar, a click its Photo Match tab;
 04 New Photo Match (found by what Ctrl+C copies over it) opens the file browser, Ctrl+L and the
    photo's path typed; 05 Return: the photo in an Image Editor with the picking tool; 06 its
    sidebar's Photo Match tab; 07 Import (control points) through the file browser, path typed;
 08 Live unticked (Solve is what solves), Ctrl+Space and Shift+Home: the photo big;
 09 a click on the photo takes the point the header names; 10 a click on a row of the control-point
    list chooses the next one, 11 a click takes it; 12 Solve with two pairs fails: the whole message
    in the panel; 13 two Ctrl+Z on Solve undo the two clicks, 14 two Ctrl+Shift+Z redo them;
 15 a third point from the list, 16 From Current Pose; 17 Tab chooses the next point; more points by
    the "next" flow, Tab and Shift+Tab; 18 Ctrl+Space back, Numpad 0 looks through the camera;
 19 Solve with the unknown lens: the focal length is freed and solved, the camera moves;
 20 Live ticked, a point dragged (mouse down, move, up): the camera follows; 21 Ctrl+Z;
 22 the mouse on an image point rings its Empty in the 3D View;
 23 Ctrl+S, a file name typed in the file browser; 24 Ctrl+O, the path typed: the file reopened;
 25 a click picks another point with the tool as it was (not chosen again).

Phase "block" (issue 10): 26 Ctrl+S, Ctrl+O and the block sample's path typed, N and the tab in its
3D View; 27 a click on a photo's row (Photo matches) shows it in an Image Editor made beside the 3D
View; 28 New Tie Point; 29 a click on the photo picks it; the second photo's row, Ctrl+F over the
control-point list and the name typed, a click on its row; 30 a click picks it there; 31 Solve Block;
32 Ctrl+Z undoes it (Ctrl+Shift+Z redoes it); 33 a click on the tie point's Empty in the 3D View: its
position and standard errors in the panel; 34 Error Ellipsoids ticked, the exaggeration typed.
Phase "mesh_point" (issue 12): 35 the Place Control Point tool from the 3D View's toolbar; 36 a click
on the house's wall places a control point there.
Phase "project_photo" (issue 12): Ctrl+O and the sample's path typed, N and the tab, Solve; 37 a click
on the house's walls selects them; the sidebar scrolled (mouse wheel) to Project Photo, a click; Z and
a click up the pie: Rendered shading (Cycles); 38 the photo on the walls through the camera; 39 Ctrl+Z.
Phase "draw_lines" (issue 11): the sidebar scrolled up, New Photo Match with the sample's photo,
Ctrl+Space and Shift+Home; 40 the Draw Lines tool from the Image Editor's toolbar; the Tool tab, Mode
Origin (a radio button), a click on the house's corner, Mode Lines; the keys 2, 1, 3 and drags
(press, moves, release) along the house's Y, X and Z edges; 41 the lines; Mode Reference, a drag along
X; 42; the Photo Match tab scrolled to the reference's Length, 5 typed; Solve; 43 solved from the lines;
44 the result box (scrolled down).
Phase "bake_texture" (after project_photo): 45 Bake Texture (beside Project Photo) opens its dialog;
46 Return takes its OK: the baked texture read back where the view sees the walls; 47 Ctrl+Z.
Phase "lines_reopen": Ctrl+S, Ctrl+O and the same path: 48 the lines as drawn; 49 Solve again.
Phase "block_again": Ctrl+S, Ctrl+O and the block's path: 50 the block as saved; 51 Solve Block again;
51a a click on the checkbox of a photo's row unticks In Block, Solve Block leaves it out, 51b the
note in the Info editor (Ctrl+Page Up, A, Ctrl+C), Ctrl+Page Down back and a click ticks it again;
52 Export Block to COLMAP (its button, the folder typed in the file browser, a name typed); 53 GCP List:
the coordinate system typed into the browser's options, the name typed; 54 refused (names with
blanks); a second tie point picked in two photos (55); 56 Measure Tie Points; 57 Ctrl+Z.
Phase "imports": Ctrl+S; a click on File in the top bar, N (New), G (General): 58 a new file; File, M
(Import), Up (the last entry), Return: 59 fSpy's file browser, the path typed; 60 the fSpy photo
match, solved; File, M, Up, Up, Return: 61 COLMAP's, the model's cameras.txt typed; 62 its photo
matches; 63 Ctrl+Z; 64 Ctrl+Shift+Z. Phases are listed in Flow.phases.
Phase "project_faceless" (after block_again, before imports): Ctrl+S, Ctrl+O and the sample's path,
Ctrl+Space if its photo had the window; Shift+A over the 3D View, "circle" typed in the Add menu's
search, Return: a mesh circle (edges, no faces); 65 A selects everything; the sidebar scrolled to
Project Photo, a click: 66 every mesh with faces shows the photo, the status bar the warning that the
circle was left out; Ctrl+Page Up to the Scripting workspace, A and Ctrl+C over its Info editor:
67 the reports copied; Ctrl+Page Down back to Layout.
Phase "crosswise": New Photo Match with the sample's photo, Ctrl+Space, Shift+Home, Live unticked;
six points each clicked where the next one is in the photo (68); Solve: 69 the panel warns that the
residuals are large; Ctrl+S, Ctrl+O and the same path: 70 the warning shown again; 71 Solve again.
Phase "linked" (after imports): a click on File, L (Link): the file browser, the saved walkthrough's
Object folder typed, the camera's name typed (72); Return: linked; a click on its row (73); a click
on its photo and Tab: 74 nothing paired or chosen, the buttons greyed out (their polls read back).
Phase "colmap_binary" (after linked): File, M, Up, Up, Return: 75 COLMAP's file browser, a binary
model's cameras.bin typed (pycolmap's own write, tests/data/colmap_binary); Return: 76 its photo
matches; Ctrl+S, the folder and a name typed in the file browser, Ctrl+O and its path: 77 reopened.
Phase "north_first": the sidebar's Import (control points), a PNEZD file typed, a click on
North First in the file browser's options (78); Return: 79 the points read east first; Ctrl+S,
Ctrl+O and the same path: 80 reopened.
Phase "survey_formats" (files by make_user_files.py): the sidebar's Import (control points), a Leica
GSI-16 file's path typed, A over the file browser's list: 81 the files its filter shows selected, the
path typed again; Return: 82 the points, the note that a measurement line was left out in the status
bar and in Blender's popup of a file browser operator's warnings; Escape; Import again, a Pix4D GCP
file typed, Return: 83 the points, the warning that their accuracies are not used; Escape; Ctrl+C
over the control-point list's rows (their names); Ctrl+Page Up, A and Ctrl+C in the Info editor: 84
the reports copied; Ctrl+Page Down; Ctrl+S, Ctrl+O: 85 reopened.
Phase "turned_photo": New Photo Match, a JPEG with EXIF Orientation 6 typed, Return: 86 the
photo as stored (on its side), the warning in the status bar and the popup; Escape: 87 the note in
the panel; 88 the reports copied in the Info editor; Ctrl+S, Ctrl+O: 89 the note shown again.
Phase "turn_upright": a click on the panel's Turn Upright: 90 the photo replaced by its
upright copy; Ctrl+Z: 91 on its side again; Ctrl+Shift+Z, Ctrl+S, Ctrl+O: 92 upright, reopened.
Phase "remove_points" (last): New Photo Match with the sample's photo, three clicks pick three
points (93); the mouse on the first, Ctrl+click: 94 it is removed, Ctrl+Z: 95 back; X on the second:
96, Ctrl+Z: 97; Delete on the third: 98, Ctrl+Z: 100 (99 is the failure's screenshot); the Draw Lines
tool, a drag draws a line (101); Delete on its middle: 102 removed; Ctrl+Z: 103 back.
Phase "frame_note": Ctrl+O of a fresh copy of the sample (scene_states.blend), Solve (104); Ctrl+Tab
over the Properties editor to its Output tab, a click on Resolution X, 1000 typed, Return: 105 no
note (a margin above and below the photo, still lined up); 1600 typed: 106 the panel's note; a click
on its Use Photo Resolution: 107 the photo's resolution, the note gone (an Image Editor made for the
photo); Ctrl+Z: 108 1600 and the note back.
Phase "render_camera": Shift+A, "camera" typed in the Add menu's search, Return; Ctrl+Numpad 0 makes
it the scene camera, 1920 typed as Resolution X (109); Numpad 3, Home, a click on the photo match
selects it (110); Solve: 111 the resolution kept, the panel's note; 112 the report to activate it
copied in the Info editor; a click on Use Photo Resolution and Numpad 0: 113 lined up through it.
Phase "hidden_moved": a click on the Empty of Eave FL through the camera selects it; G, Z, 0.5 typed,
Return: 114 moved up; H hides it; Solve: 115 the solve used it where it is now.

OUT/result.json says whether the flow got through ({"ok": true}) or where it failed.
"""

import ast
import contextlib
import csv
import json
import math
import os
import shlex
import time
import traceback

import addon_utils
import bpy
from mathutils import Vector

MODULE = "bl_ext.user_default.photo_resection"
TOOL = "photo_resection.pick_points"
CATEGORY = "Photo Match"
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.abspath(os.environ.get("PR_GUI_OUT") or os.path.join(HERE, "..", "..", "build", "gui"))
INPUT = os.path.join(OUT, "input")
PHOTO = os.path.join(INPUT, "house_photo.png")
CONTROL_CSV = os.path.join(INPUT, "control_points.csv")
TRUTH_CSV = os.path.join(HERE, "..", "..", "examples", "house_points.csv")  # name,X,Y,Z,u,v
BLOCK = os.path.join(INPUT, "block.blend")  # sample_blend/block.blend, copied by run_gui.sh
MAKE_BLOCK = os.path.join(HERE, "..", "..", "sample_blend", "make_block.py")  # its true cameras
TIE = "Tie"  # the name New Tie Point gives
# The new tie point: the top of the ridge 1 m left of the middle (no corner of the sample's, so its
# Empty is apart from the others), clicked where the true cameras see it in these two photos.
TIE_WORLD = (-1.0, 0.0, 5.2)
TIE_PHOTOS = ("Front", "Front left")
EXAGGERATION = "20"  # typed into the Error Ellipsoids' Exaggeration field
MESH_TOOL = "photo_resection.place_control_point"
WALL_POINT = (-1.3, -3.0, 0.6)  # on the front wall between the left window and the door: clicked there
SAMPLE = os.path.join(INPUT, "sample.blend")  # sample_blend/sample.blend, copied by run_gui.sh
MAKE_SAMPLE = os.path.join(HERE, "..", "..", "sample_blend", "make_sample.py")  # its true camera
HOUSE_LINES = os.path.join(HERE, "..", "..", "sample_blend", "house_lines.py")  # its edges' true pixels
LINE_TOOL = "photo_resection.draw_lines"
# line_tool.AXIS_KEYS: the key that chooses each axis. Y first: lines have no arrow, and the core
# takes the first line's axis as running into the scene (README); +Y does here, +X runs towards the camera.
AXIS_KEYS = (("y", "2"), ("x", "1"), ("z", "3"))
# The lines phase's world origin and reference distance: the front right corner of the house's base,
# and 5 m along X on the front wall's base (the reference's ends need not be at the origin).
LINES_ORIGIN = (4.0, -3.0, 0.0)
REFERENCE_ENDS = ((2.0, -3.0, 0.0), (-3.0, -3.0, 0.0))
REFERENCE_LENGTH = "5"
# The phase block_again: a second tie point (the ridge 1.5 m left of the first), measured; the block's
# exports, named in the file browser (the GCP list's coordinate system typed in its options).
TIE2_WORLD = (-2.5, 0.0, 5.2)
COLMAP_EXPORT = "block_colmap"
GCP_NAME = "gcp_list.txt"
GCP_CRS = "EPSG:32633"
# The phase imports: the real fSpy project and the COLMAP model run_gui.sh wrote (make_colmap.py).
FSPY = os.path.join(INPUT, "defaults.fspy")
COLMAP_MODEL = os.path.join(INPUT, "colmap", "sparse", "0", "cameras.txt")
# The phase colmap_binary: pycolmap's binary write of a small model (tests/data/colmap_binary/bin,
# copied by run_gui.sh): COLMAP's default output, its cameras.bin chosen.
COLMAP_BINARY = os.path.join(INPUT, "colmap_bin", "cameras.bin")
IMPORTS_NAME = "imports.blend"  # the name the file of the imports is saved under (then reopened)
# The phase north_first: the control points as a surveyor's PNEZD file (name, N, E, Z, code), written
# by run_gui.sh from examples/house_points.csv; Import Control Points with North First ticked.
PNEZD_CSV = os.path.join(INPUT, "control_pnezd.csv")
# The phases survey_formats and turned_photo: a Leica GSI-16 file, a Pix4D GCP file and a JPEG with
# EXIF Orientation 6, written to INPUT by run_gui.sh with this script (which holds their values).
MAKE_USER_FILES = os.path.join(HERE, "make_user_files.py")
# The phase project_faceless: Add > Mesh > Circle (typed in the Add menu's search) is a ring of
# edges with no faces (its Fill Type is Nothing), selected with the rest for Project Photo.
FACELESS = "Circle"
LEFT_OUT = "Left out (no faces to show the photo on): Circle"  # project_photo's warning, in full
# The phase crosswise: six points of a new photo match each clicked where the next one is in the
# photo (the last where the first is). No single pair explains the misfit (core/robustness/
# diagnostics.large_residuals): the camera is not presented as sound.
CROSSWISE = 6
# The phase linked: the walkthrough's photo match linked (File > Link) from the file it was saved to.
LINKED = "house_photo Camera"
# The phase remove_points: three house points whose true pixels are where the three points are picked.
REMOVE_AT = ("Eave FL", "Ridge R", "Path end right")
# The phases frame_note, render_camera and hidden_moved: a fresh copy of the sample (run_gui.sh), the
# widths typed as Resolution X in the Output properties (the frame then has not the photo's shape),
# the user's own render camera (Add > Camera, its default name) and a control point moved (G, Z, the
# distance typed) and hidden (H).
SCENE_STATES = os.path.join(INPUT, "scene_states.blend")
MARGIN_WIDTH = "1000"  # narrower than the 1200 x 800 photo: a margin above and below, lined up
FRAME_WIDTH = "1600"  # wider: the photo no longer lines up
RENDER_WIDTH = "1920"
RENDER_CAMERA = "Camera"
MOVED_POINT = "Eave FL"
MOVE_UP = "0.5"
GREYED = ("pair_remove", "pair_auto", "import_pairs", "step_control_point")  # the sidebar's, state.poll_local
SAVED = os.path.join(OUT, "saved")
SAVE_NAME = "walkthrough.blend"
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


def block_truth():
    """sample_blend/make_block.py (no bpy at import): the true cameras and lens of the block sample."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_block", MAKE_BLOCK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def load_script(path):
    """A sample script as a module (they import no bpy at import time)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(os.path.splitext(os.path.basename(path))[0], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sample_pixel(world):
    """(u, v) where the sample's true camera (make_sample.py) sees a world point."""
    return load_script(HOUSE_LINES)._project(load_script(MAKE_SAMPLE), world)


def true_pixel(camera, world):
    """(u, v) where the true camera of the block photo `camera` sees the world point (top-left, v down)."""
    mb = block_truth()
    truth = mb.true_cameras()[camera]
    rot, station = truth["rotation"], truth["location"]  # cam_to_world rows
    d = [world[i] - station[i] for i in range(3)]
    x, y, z = (sum(rot[i][k] * d[i] for i in range(3)) for k in range(3))  # camera frame, looking down -z
    f = mb.principal_distance_px()
    u0, v0 = mb.principal_point()
    return u0 + f * x / -z, v0 - f * y / -z


def read_truth():
    """{name: (u, v)}: the sample's image points (its pairs file), where a user would click."""
    with open(TRUTH_CSV, newline="") as f:
        return {row["name"]: (float(row["u"]), float(row["v"])) for row in csv.DictReader(f)}


# --- Waiting without blocking -----------------------------------------------------------------


SLACK = 3.0  # every wait may take this many times its nominal limit: a loaded machine only waits longer


def wait_until(condition, timeout, what, slack=SLACK):
    """Generator: poll condition() until it is truthy; returns its value or raises FlowError."""
    timeout *= slack
    end = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > end:
            raise FlowError(f"timed out after {timeout} s waiting for {what}")
        yield POLL


_commands = {"n": 0}


def send(line):
    """Write one command for the shell; returns the path whose .done says it was carried out."""
    _commands["n"] += 1
    path = os.path.join(OUT, "cmd", f"{_commands['n']:04d}")
    with open(path + ".part", "w") as f:
        f.write(line + "\n")
    os.replace(path + ".part", path)
    return path


def command(line, timeout=30.0):
    """Generator: have the shell carry out one command line and wait until it has."""
    path = send(line)
    yield from wait_until(lambda: os.path.exists(path + ".done"), timeout, f"the shell to do '{line}'")


# Draw callbacks count the frames of the regions a screenshot must show up to date.
frames = {}
_draw_handles = []
DRAWN = {
    "IMAGE_EDITOR": (bpy.types.SpaceImageEditor, ("WINDOW", "UI")),
    "VIEW_3D": (bpy.types.SpaceView3D, ("WINDOW", "UI")),
    "FILE_BROWSER": (bpy.types.SpaceFileBrowser, ("WINDOW",)),
}


def _count(key):
    def callback():
        frames[key] = frames.get(key, 0) + 1

    return callback


def add_draw_counters():
    for space, regions in DRAWN.values():
        for region in regions:
            key = f"{space.__name__}/{region}"
            handle = space.draw_handler_add(_count(key), (), region, "POST_PIXEL")
            _draw_handles.append((space, handle, region))


def shown_keys():
    """The counters of the editors on screen now (a sidebar only when it is open)."""
    keys = []
    for win in bpy.context.window_manager.windows:
        for area in win.screen.areas:
            if area.type not in DRAWN:
                continue
            space, regions = DRAWN[area.type]
            for r in area.regions:
                if r.type in regions and r.width > 1 and r.height > 1:
                    keys.append(f"{space.__name__}/{r.type}")
    return sorted(set(keys))


def redraw(what, keys=None):
    """Generator: tag every area for redraw and wait until each region shown has drawn twice more
    (the second frame starts after the first was swapped to the screen)."""
    keys = shown_keys() if keys is None else keys
    before = {k: frames.get(k, 0) for k in keys}
    for win in bpy.context.window_manager.windows:
        for area in win.screen.areas:
            area.tag_redraw()
    yield from wait_until(
        lambda: all(frames.get(k, 0) > before[k] for k in keys), 10.0, f"a redraw of {keys} ({what})"
    )
    before = {k: frames.get(k, 0) for k in keys}
    for win in bpy.context.window_manager.windows:
        for area in win.screen.areas:
            area.tag_redraw()
    yield from wait_until(
        lambda: all(frames.get(k, 0) > before[k] for k in keys), 10.0, f"a second redraw ({what})"
    )
    yield 0.1


# --- Blender state ------------------------------------------------------------------------------


def window():
    return bpy.context.window_manager.windows[0]


def screen_height():
    return window().height


def find_area(kind, win=None):
    areas = [a for a in (win or window()).screen.areas if a.type == kind]
    check(len(areas) == 1, f"expected one {kind} area, found {len(areas)}")
    return areas[0]


def find_region(area, kind):
    return next(r for r in area.regions if r.type == kind)


def rect(region):
    return [region.x, region.y, region.width, region.height]


def to_screen(win, region, x, y):
    """Region coordinates (origin bottom-left) -> X11 screen (origin top-left; Blender's y runs up)."""
    return win.x + region.x + x, screen_height() - 1 - (win.y + region.y + y)


def screen_box(win, region):
    """(left, top, right, bottom) of a region on the screen, bottom and right exclusive."""
    left = win.x + region.x
    top = screen_height() - (win.y + region.y + region.height)
    return [left, top, left + region.width, top + region.height]


def photo_matches():
    return [o for o in bpy.context.scene.objects if o.type == "CAMERA" and o.photo_match.is_photo_match]


def match_key(obj):
    """A photo match told apart from one of the same name linked from another file (File > Link)."""
    return obj.name, obj.library.filepath if obj.library else ""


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
    """The sidebar's tab names in the region's order (RNA lists them in a failed assignment, which
    changes nothing)."""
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


def file_browser():
    """(window, area) of the file browser window, or None."""
    for win in bpy.context.window_manager.windows[1:]:
        for area in win.screen.areas:
            if area.type == "FILE_BROWSER":
                return win, area
    return None


def _addon(name):
    """A module of the installed extension, to read state through the add-on's own rules."""
    import importlib

    return importlib.import_module(f"{MODULE}.addon.{name}")


class Geometry:
    """Screen geometry of the Image Editor: region <-> X11 screen <-> photo pixels (sub-pixel)."""

    def __init__(self):
        win = window()
        check((win.x, win.y) == (0, 0), f"the Blender window is at ({win.x}, {win.y}), not (0, 0)")
        self.win = win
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

    def pixel_to_screen(self, u, v):
        return [round(c) for c in to_screen(self.win, self.region, *self.pixel_to_region(u, v))]

    def screen_to_pixel(self, sx, sy):
        x, y = sx - self.region.x, screen_height() - 1 - sy - self.region.y
        return list(self.region_to_pixel(x, y))

    def visible(self):
        """The part of the image region not covered by the toolbar and sidebar, in region coordinates."""
        x0, x1, y1 = 0, self.region.width, self.region.height
        if self.tools.width > 1:
            x0 = max(x0, self.tools.x + self.tools.width - self.region.x)
        if self.ui.width > 1:
            x1 = min(x1, self.ui.x - self.region.x)
        return x0, 0, x1, y1

    def spot(self):
        """A screen point over the photo's editor, off every point: where keys are pressed."""
        x0, y0, _, y1 = self.visible()
        return [round(v) for v in to_screen(self.win, self.region, x0 + 40, y1 - 60)]

    def to_json(self):
        return {
            "window": [self.win.width, self.win.height],
            "image_region": rect(self.region),
            "image_box": screen_box(self.win, self.region),
            "sidebar_box": screen_box(self.win, self.ui),
            "sidebar_region": rect(self.ui),
            "toolbar_region": rect(self.tools),
            "image_size": list(self.size),
            "zoom": list(self.space.zoom),
            "visible": list(self.visible()),
        }


def fitted():
    """The photo fills its editor as Shift+Home fits it (to 3 %): the smaller of the two ratios of
    the region's size to the photo's."""
    geo = Geometry()
    fit = min(geo.region.width / geo.size[0], geo.region.height / geo.size[1])
    return abs(geo.space.zoom[0] - fit) < 0.03 * fit


def view3d_state():
    areas = [a for a in window().screen.areas if a.type == "VIEW_3D"]
    if len(areas) != 1:
        return None
    area = areas[0]
    return {
        "box": screen_box(window(), find_region(area, "WINDOW")),
        "sidebar_box": screen_box(window(), find_region(area, "UI")),
        "perspective": area.spaces.active.region_3d.view_perspective,
        "sidebar_open": area.spaces.active.show_region_ui,
    }


def panel_lines(text, region):
    """The lines the panel shows for a message (ui.wrapped's rule) and how wide each is drawn, against
    the width a label has in the sidebar: what a user sees cut if it does not fit."""
    import blf

    ui = _addon("ui")
    scale = bpy.context.preferences.system.ui_scale
    unit = 20.0 * scale
    blf.size(0, 11.0 * scale)  # the UI font (widget text: 11 points)
    width = int((region.width - 50) / (6.5 * scale))  # ui.wrap_width for this region
    lines = ui._wrap(text, width)
    # Tab strip, panel and box margins, the icon column: what is left for the text of a label.
    room = region.width - 3.5 * unit
    return {"lines": lines, "widths": [blf.dimensions(0, line)[0] for line in lines], "room": room}


class PanelReader:
    """A stand-in for UILayout that keeps what a panel's draw() labels say ([text, icon]): the panel
    read back as it would be drawn now (Blender shows no drawn label to Python)."""

    def __init__(self, log):
        self.log = log

    def label(self, text="", icon="NONE", **_):
        self.log.append([text, icon])

    def __getattr__(self, name):  # row, column, box, operator, prop, template_list, separator ...
        return lambda *_, **__: PanelReader(self.log)


def panel_messages(area_type="IMAGE_EDITOR"):
    """The messages of the Photo Match panel in the sidebar of the editor `area_type`, each as
    [icon, text]: ui.wrapped draws one over several labels, the icon on the first, BLANK1 after."""
    from types import SimpleNamespace

    area = find_area(area_type)
    log = []
    with bpy.context.temp_override(window=window(), area=area, region=find_region(area, "UI")):
        _addon("ui").PhotoMatchPanel.draw(SimpleNamespace(layout=PanelReader(log)), bpy.context)
    messages = []
    for text, icon in log:
        if icon == "BLANK1" and messages:
            messages[-1][1] += " " + text
        else:
            messages.append([icon, text])
    return messages


def status_bar_box():
    """(left, top, right, bottom) on the screen of the status bar: the strip below the screen's areas
    (a global area, not one of them), where the last report is shown."""
    win = window()
    return [0, screen_height() - min(a.y for a in win.screen.areas), win.width, screen_height()]


def theme_rgb(space, name):
    """A theme colour (0..255 RGB) of an editor's theme, e.g. ("info", "info_warning")."""
    return [round(255 * c) for c in getattr(getattr(bpy.context.preferences.themes[0], space), name)[:3]]


def text_width(text, size):
    """How wide blf draws `text` at `size` (the overlay's labels: 13)."""
    import blf

    blf.size(0, size)
    return blf.dimensions(0, text)[0]


def scene_state():
    """Everything the test checks that exists before a photo match does."""
    objects = bpy.context.scene.objects
    return {
        "filepath": bpy.data.filepath,
        "objects": sorted(o.name for o in objects),
        "photo_matches": [o.name for o in photo_matches()],
        "control_points": sorted(o.name for o in objects if o.type == "EMPTY" and o.photo_control.is_control),
        "windows": len(bpy.context.window_manager.windows),
        "areas": [a.type for a in window().screen.areas],
        "view3d": view3d_state(),
        "last_operator": last_operator(),
        "frames": dict(frames),
    }


def editor_state():
    """The photo match and its editor, read afresh from Blender."""
    out = scene_state()
    if not photo_matches() or not [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
        return out
    geo = Geometry()
    cam = photo_camera()
    pm = cam.photo_match
    result = json.loads(pm.result_json) if pm.has_result and pm.result_json else None
    active = bpy.context.view_layer.objects.active
    ui = _addon("ui")
    out.update(
        {
            "geometry": geo.to_json(),
            "camera": cam.name,
            "camera_matrix": matrix(cam),
            "lens": cam.data.lens,
            "has_result": pm.has_result,
            "rms": result["rms"] if result else None,
            "position": result["position"] if result else None,
            "seed_method": result["seed"]["method"] if result else None,
            "error": pm.error,
            "panel_error": ui.current_error(bpy.context, cam),
            "live_solve": pm.live_solve,
            "pairs": [
                {
                    "name": p.name,
                    "control_point": p.control_point.name if p.control_point else None,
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
            "next_point": getattr(_addon("control_list").next_control_point(bpy.context, cam), "name", None),
            "next_text": _addon("control_list").next_text(bpy.context, cam),
            "next_text_width": text_width(_addon("control_list").next_text(bpy.context, cam), 13.0),
            "held_out": [p.name for p in pm.points if p.held_out],
            "focal_unknown": pm.focal_unknown,
            "focal_hint": _addon("focal_policy").hint(cam),
            "model_text": _addon("focal_policy").model_text(cam),
            "solved": result["solved"] if result else None,
            "warnings": result["warnings"] if result else None,
            "solve_ms": 1000.0 * result["solve_seconds"] if result else None,
        }
    )
    return out


def view3d_region():
    view = find_area("VIEW_3D")
    return view, find_region(view, "WINDOW")


def world_to_screen(world):
    """Screen point of a world position in the 3D View, or None when it is behind the view."""
    from bpy_extras import view3d_utils

    view, region = view3d_region()
    p = view3d_utils.location_3d_to_region_2d(region, view.spaces.active.region_3d, world)
    return None if p is None else list(to_screen(window(), region, p.x, p.y))


def tie_state(name=TIE):
    """A tie point (the new one unless named) as Blender holds it, or None."""
    obj = bpy.context.scene.objects.get(name)
    if obj is None:
        return None
    pc = obj.photo_control
    return {
        "is_tie": pc.is_tie,
        "location": list(obj.matrix_world.translation),
        "placed": pc.placed,
        "std_error": list(pc.std_error) if pc.has_std_error else None,
        "covariance": list(pc.covariance) if pc.has_covariance else None,
        "screen": world_to_screen(obj.matrix_world.translation),
        "in_photos": [
            c.name for c in photo_matches() if any(p.control_point == obj for p in c.photo_match.points)
        ],
    }


def block_state():
    """The block's photo matches, tie points and display, read afresh (after the editor's state)."""
    out = editor_state()
    scene = bpy.context.scene
    ties = [o for o in scene.objects if o.type == "EMPTY" and o.photo_control.is_tie]
    active = bpy.context.view_layer.objects.active
    display = scene.photo_block
    out.update(
        {
            "cameras": {c.name: matrix(c) for c in photo_matches()},
            "lenses": {c.name: c.data.lens for c in photo_matches()},
            "lens_groups": {c.name: c.photo_match.lens_group for c in photo_matches()},
            "in_block": {c.name: c.photo_match.in_block for c in photo_matches()},
            "tie": tie_state(),
            "ties_placed": sum(o.photo_control.placed for o in ties),
            "ties": len(ties),
            # The panel's tie-point box (ui.draw_measures) is drawn for the active object.
            "measures_for": active.name if active and active.photo_control.is_tie else None,
            "show_ellipsoids": display.show_ellipsoids,
            "exaggeration": display.exaggeration,
            "confidence": display.confidence,
            "active_tool_3d": active_tool_3d(),
        }
    )
    return out


def active_name():
    active = bpy.context.view_layer.objects.active
    return active.name if active else None


def active_tool_3d():
    tool = bpy.context.workspace.tools.from_space_view3d_mode("OBJECT", create=False)
    return tool.idname if tool else None


def ellipsoid_screen(obj, radius, step=4):
    """Screen points along the three principal rings of `obj`'s ellipsoid (ellipsoids.py draws
    them), from its covariance read back: where the 3D View must show them."""
    import numpy as np

    cov = np.array(obj.photo_control.covariance).reshape(3, 3)
    values, vectors = np.linalg.eigh(cov)
    axes = vectors * (radius * np.sqrt(np.maximum(values, 0.0)))
    centre = np.array(obj.matrix_world.translation)
    points = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        for k in range(0, 360, step):
            t = math.radians(k)
            p = world_to_screen(centre + math.cos(t) * axes[:, a] + math.sin(t) * axes[:, b])
            if p is not None:
                points.append([round(c) for c in p])
    return points


def ray_hit(screen_xy):
    """(location, object name) of the first surface under a screen point of the 3D View, cast here
    from the view with Blender's own functions (view3d_utils, Scene.ray_cast)."""
    from bpy_extras import view3d_utils

    view, region = view3d_region()
    rv3d = view.spaces.active.region_3d
    xy = (screen_xy[0] - region.x, screen_height() - 1 - screen_xy[1] - region.y)
    origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, xy)
    direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, xy)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    hit, location, _n, _i, obj, _m = bpy.context.scene.ray_cast(depsgraph, origin, direction)
    return (list(location), obj.name) if hit else (None, None)


def surface_distance(obj, world):
    """Distance from a world point to the nearest point of a mesh object's surface."""
    inverse = obj.matrix_world.inverted()
    ok, local, _n, _i = obj.closest_point_on_mesh(inverse @ Vector(world))
    return (obj.matrix_world @ local - Vector(world)).length if ok else None


def camera_frame_screen(cam):
    """(left, top, right, bottom) on the screen of the camera's frame in the 3D View (the photo's
    edges when looking through it): its view_frame corners projected with Blender's functions."""
    corners = [cam.matrix_world @ v for v in cam.data.view_frame(scene=bpy.context.scene)]
    points = [world_to_screen(c) for c in corners]
    if any(p is None for p in points):
        return None
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return [min(xs), min(ys), max(xs), max(ys)]


def wall_samples(cam, photo_size):
    """Screen points of the 3D View where the first surface is the house's walls (a ray cast from the
    view), with the photo pixel at the same place of the camera's frame: when looking through the
    camera, a projected photo shows that pixel's colour there. [[x, y, u, v], ...]"""
    frame = camera_frame_screen(cam)
    view, region = view3d_region()
    left, top, right, bottom = screen_box(window(), region)
    out = []
    faces = [  # the front wall (y = -3) and the right side wall (x = 4), parameters in [0, 1]
        lambda a, b: (-3.8 + 7.6 * a, -3.0, 0.2 + 2.6 * b),
        lambda a, b: (4.0, -2.8 + 5.6 * a, 0.2 + 2.6 * b),
    ]
    for face in faces:
        for i in range(16):
            for j in range(8):
                p = world_to_screen(face((i + 0.5) / 16, (j + 0.5) / 8))
                if p is None:
                    continue
                x, y = round(p[0]), round(p[1])
                if not (left + 30 < x < right - 30 and top + 30 < y < bottom - 30):
                    continue
                _, hit = ray_hit([x, y])
                if hit != "Walls":
                    continue  # a window frame, the step, the roof in front
                u = (x + 0.5 - frame[0]) / (frame[2] - frame[0]) * photo_size[0]
                v = (y + 0.5 - frame[1]) / (frame[3] - frame[1]) * photo_size[1]
                out.append([x, y, u, v])
    return out


def projection_state():
    """The sample scene: selection, the meshes' material slots, the shading of the 3D View."""
    out = scene_state()
    scene = bpy.context.scene
    cam = scene.camera
    view = find_area("VIEW_3D")
    meshes = [o for o in scene.objects if o.type == "MESH"]
    mats = [m for m in bpy.data.materials if m.name.startswith("Photo of")]
    photo = None
    if mats and mats[0].node_tree and "Photo" in mats[0].node_tree.nodes:
        image = mats[0].node_tree.nodes["Photo"].image
        photo = image.name if image else None
    out.update(
        {
            "camera": cam.name if cam else None,
            "camera_matrix": matrix(cam) if cam else None,
            "lens": cam.data.lens if cam else None,
            "has_result": bool(cam and cam.photo_match.has_result),
            "photo_size": list(cam.photo_match.image.size) if cam and cam.photo_match.image else None,
            "selected": sorted(o.name for o in bpy.context.selected_objects),
            "active_object": active_name(),
            "slots": {
                o.name: [[s.link, s.material.name if s.material else None] for s in o.material_slots]
                for o in meshes
            },
            "photo_materials": [m.name for m in mats],
            "material_photo": photo,
            "shading": view.spaces.active.shading.type,
            "perspective": view.spaces.active.region_3d.view_perspective,
            "frame": camera_frame_screen(cam) if cam else None,
        }
    )
    return out


def baked():
    """Bake Photo Texture's material is on every slot of the walls."""
    slots = bpy.context.scene.objects["Walls"].material_slots
    return bool(slots) and all(s.material and s.material.name == "Baked photo of Walls" for s in slots)


def bake_state():
    """The sample scene as projection_state reads it, with what Bake Photo Texture made."""
    out = projection_state()
    walls = bpy.context.scene.objects["Walls"]
    image = bpy.data.images.get("Walls photo texture")
    mat = bpy.data.materials.get("Baked photo of Walls")
    tex = None
    if mat and mat.node_tree:
        nodes = [n for n in mat.node_tree.nodes if n.type == "TEX_IMAGE"]
        tex = nodes[0].image.name if nodes and nodes[0].image else None
    out.update(
        {
            "baked": baked(),
            "baked_image": None
            if image is None
            else {"size": list(image.size), "packed": image.packed_file is not None},
            "baked_material_image": tex,
            "uv_maps": [uv.name for uv in walls.data.uv_layers],
        }
    )
    return out


BAKE_WINDOW = 5  # pixels each side of the texel and of the photo's pixel: 11 x 11 means


def baked_texels(cam, samples):
    """For the wall samples [x, y, u, v] (wall_samples): [baked colour, photo colour] as means of
    11 x 11 pixels, then the same as means of 3 x 3: the baked texture where the view ray through
    (x, y) meets the walls (its UV from the hit triangle's barycentrics, Blender's mathutils), and the
    photo at (u, v). Colours 0..255."""
    import numpy as np
    from mathutils import geometry

    def pixels(image):
        w, h = image.size
        buf = np.empty(w * h * 4, dtype=np.float32)
        image.pixels.foreach_get(buf)
        return buf.reshape(h, w, 4)[::-1, :, :3]  # rows from the top

    def mean3(img, col, row, r=BAKE_WINDOW):
        h, w = img.shape[:2]
        col, row = min(max(col, r), w - 1 - r), min(max(row, r), h - 1 - r)
        return [
            round(255 * float(c), 1)
            for c in img[row - r : row + r + 1, col - r : col + r + 1].mean(axis=(0, 1))
        ]

    scene = bpy.context.scene
    walls = scene.objects["Walls"]
    mat = bpy.data.materials["Baked photo of Walls"]
    uv_name = next(n.uv_map for n in mat.node_tree.nodes if n.type == "UVMAP")
    texture = pixels(bpy.data.images["Walls photo texture"])
    photo = pixels(cam.photo_match.image)
    th, tw = texture.shape[:2]
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = walls.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    out = []
    try:
        mesh.calc_loop_triangles()
        uv = mesh.uv_layers[uv_name].data
        by_face = {}
        for tri in mesh.loop_triangles:
            by_face.setdefault(tri.polygon_index, []).append(tri)
        inverse = walls.matrix_world.inverted()
        view, region = view3d_region()
        rv3d = view.spaces.active.region_3d
        from bpy_extras import view3d_utils

        for x, y, u, v in samples:
            xy = (x - region.x, screen_height() - 1 - y - region.y)
            origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, xy)
            direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, xy)
            hit, location, _n, face, obj, _m = scene.ray_cast(depsgraph, origin, direction)
            if not hit or obj.name != "Walls":
                continue
            p = inverse @ location
            for tri in by_face.get(face, []):
                a, b, c = (mesh.vertices[i].co for i in tri.vertices)
                if geometry.intersect_point_tri(p, a, b, c) is None:
                    continue
                ua, ub, uc = (uv[k].uv.to_3d() for k in tri.loops)
                s, t, _ = geometry.barycentric_transform(p, a, b, c, ua, ub, uc)
                baked_colour = mean3(texture, int(s * tw), int((1.0 - t) * th))
                out.append(
                    [
                        baked_colour,
                        mean3(photo, int(u), int(v)),
                        mean3(texture, int(s * tw), int((1.0 - t) * th), 1),
                        mean3(photo, int(u), int(v), 1),
                    ]
                )
                break
    finally:
        evaluated.to_mesh_clear()
    return out


def export_state():
    """The block with what its exports must hold: the photos' file names, the control points."""
    out = block_state()
    scene = bpy.context.scene
    out.update(
        {
            "photo_files": {c.name: bpy.path.basename(c.photo_match.image.filepath) for c in photo_matches()},
            "controls": {
                o.name: list(o.matrix_world.translation)
                for o in scene.objects
                if o.type == "EMPTY" and o.photo_control.is_control and not o.photo_control.is_tie
            },
            "tie_locations": {
                o.name: list(o.matrix_world.translation)
                for o in scene.objects
                if o.type == "EMPTY" and o.photo_control.is_tie and o.photo_control.placed
            },
            "files": sorted(
                os.path.relpath(os.path.join(d, f), SAVED) for d, _, fs in os.walk(SAVED) for f in fs
            ),
        }
    )
    return out


def colmap_state():
    """The photo matches an import made: poses, lenses, photos, tie points."""
    out = scene_state()
    scene = bpy.context.scene
    ties = [o for o in scene.objects if o.type == "EMPTY" and o.photo_control.is_tie]
    out.update(
        {
            "cameras": {c.name: matrix(c) for c in photo_matches()},
            "lenses": {c.name: c.data.lens for c in photo_matches()},
            "lens_groups": {c.name: c.photo_match.lens_group for c in photo_matches()},
            "colmap_names": {c.name: c.get("photo_resection_colmap_name") for c in photo_matches()},
            "images": {
                c.name: [c.photo_match.image.source, list(c.photo_match.image.size)] for c in photo_matches()
            },
            "pairs": {c.name: len(c.photo_match.points) for c in photo_matches()},
            "ties": {o.name: list(o.matrix_world.translation) for o in ties},
            "ties_placed": sum(o.photo_control.placed for o in ties),
            "scene_camera": scene.camera.name if scene.camera else None,
        }
    )
    return out


def controls_state():
    """The scene and where each control point is (world)."""
    controls = {
        o.name: list(o.matrix_world.translation)
        for o in bpy.context.scene.objects
        if o.type == "EMPTY" and o.photo_control.is_control
    }
    return scene_state() | {"controls": controls}


def selected_files(win, area):
    """The files selected in a file browser's list (its context's selected_files), by name."""
    with bpy.context.temp_override(window=win, area=area, region=find_region(area, "WINDOW")):
        return sorted(f.relative_path for f in getattr(bpy.context, "selected_files", None) or ())


def upright_state():
    """The active photo match's photo (its name, size, whether packed, the mean colour of 8 x 8
    blocks, rows from the top) and what follows it: the note, the camera's background, the render
    resolution, the principal point."""
    import numpy as np

    cam = photo_camera()
    pm = cam.photo_match
    image = pm.image
    width, height = image.size[:]
    pixels = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    rgb = pixels.reshape(height, width, 4)[::-1, :, :3]
    bh, bw = height // 8, width // 8
    blocks = rgb[: 8 * bh, : 8 * bw].reshape(8, bh, 8, bw, 3).mean(axis=(1, 3))
    render = bpy.context.scene.render
    return {
        "image_name": image.name,
        "image_size": [width, height],
        "packed": image.packed_file is not None,
        "blocks": blocks.round(4).tolist(),
        "orientation_note": pm.orientation_note,
        "background": [bg.image.name for bg in cam.data.background_images if bg.image is not None],
        "render_size": [render.resolution_x, render.resolution_y],
        "principal_point": list(pm.principal_point),
        "messages": panel_messages(),
    }


def turned_state():
    """The active photo match's EXIF notes and how the panel shows its orientation note."""
    cam = photo_camera()
    pm = cam.photo_match
    ui = Geometry().ui
    return {
        "orientation_note": pm.orientation_note,
        "focal_source": pm.focal_source,
        "exif_note": pm.exif_note,
        "image_size": list(pm.image.size),
        "image_file": bpy.path.basename(pm.image.filepath),
        "messages": panel_messages(),
        "note_lines": panel_lines(pm.orientation_note, ui) if pm.orientation_note else None,
        "status_bar": status_bar_box(),
    }


def seen_px(scene, cam, world, size):
    """Where a world point shows on the photo (size: its pixels, top-left, v down) looking through
    `cam`: Blender's projection into the frame of the scene's render settings (resolution, pixel
    aspect, shift, sensor fit), the photo fitted into that frame as its background image is."""
    from bpy_extras.object_utils import world_to_camera_view

    v = world_to_camera_view(scene, cam, Vector(world))
    r = scene.render
    frame = (r.resolution_x * r.pixel_aspect_x) / (r.resolution_y * r.pixel_aspect_y)
    photo = size[0] / size[1]
    wf, hf = (photo / frame, 1.0) if frame > photo else (1.0, frame / photo)  # the photo's part of the frame
    return ((v.x - 0.5) / wf + 0.5) * size[0], (0.5 - (v.y - 0.5) / hf) * size[1]


def seen_errors(cam, worlds=None):
    """{pair: [distance in px from its picked pixel to where its control point shows through `cam`,
    the length of the residual the solve stored]}; `worlds` puts named points elsewhere."""
    scene = bpy.context.scene
    size = tuple(cam.photo_match.image.size)
    out = {}
    for p in cam.photo_match.points:
        world = (worlds or {}).get(p.name) or p.control_point.matrix_world.translation
        seen = seen_px(scene, cam, world, size)
        out[p.name] = [math.dist(seen, p.image), math.hypot(*p.residual) if p.has_residual else None]
    return out


def marks_off(cam):
    """Screen px between the overlay's mark of each pick in the 3D View's camera view (where
    overlay.camera_frame_mapper draws it) and where Blender shows the pair's control point there;
    the worst, or None when the view does not look through `cam`."""
    view, region = view3d_region()
    rv3d = view.spaces.active.region_3d
    if rv3d.view_perspective != "CAMERA" or bpy.context.scene.camera != cam:
        return None
    mapper = _addon("overlay").camera_frame_mapper(bpy.context.scene, cam, region, rv3d)
    worst = 0.0
    for p in cam.photo_match.points:
        shown = world_to_screen(p.control_point.matrix_world.translation)
        worst = max(worst, math.dist(shown, to_screen(window(), region, *mapper(*p.image))))
    return worst


def frame_state():
    """The render frame, the scene camera, the photo match the panel is for and what it says."""
    scene = bpy.context.scene
    render = scene.render
    active = bpy.context.view_layer.objects.active
    is_match = _addon("state").is_photo_match  # the panel's photo match: state.active_photo_match's rule
    cam = active if is_match(active) else scene.camera if is_match(scene.camera) else None
    kind = "IMAGE_EDITOR" if [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"] else "VIEW_3D"
    ui = find_region(find_area(kind), "UI")
    out = scene_state()
    out.update(
        render_size=[render.resolution_x, render.resolution_y],
        percentage=render.resolution_percentage,
        pixel_aspect=[render.pixel_aspect_x, render.pixel_aspect_y],
        scene_camera=scene.camera.name if scene.camera else None,
        active_object=active.name if active else None,
        selected=sorted(o.name for o in bpy.context.selected_objects),
        panel_for=cam.name if cam else None,
        panel_area=kind,
        panel_category=ui.active_panel_category,
        sidebar_box=screen_box(window(), ui),
        messages=panel_messages(kind),
        properties_tab=find_area("PROPERTIES").spaces.active.context,
    )
    if cam is not None:
        pm = cam.photo_match
        result = json.loads(pm.result_json) if pm.has_result and pm.result_json else None
        out.update(
            photo_size=list(pm.image.size),
            frame_note=_addon("photo_setup").frame_note(scene, cam),
            camera_matrix=matrix(cam),
            rms=result["rms"] if result else None,
            result_id=pm.result_json[-200:] if pm.has_result else None,
            seen=seen_errors(cam),
            marks_off=marks_off(cam),
        )
    return out


def line_tool_mode():
    """The Draw Lines tool's Mode (its operator's properties, as the tool settings show them)."""
    tool = bpy.context.workspace.tools.from_space_image_mode("VIEW", create=False)
    if tool is None or tool.idname != LINE_TOOL:
        return None
    return tool.operator_properties("resect.draw_line").mode


def lines_state():
    """The photo match's lines, origin and reference, and the solve's words, read afresh."""
    out = editor_state()
    if "camera" not in out:
        return out
    cam = photo_camera()
    pm = cam.photo_match
    ref = pm.reference
    rt = _addon("result_text")
    result = json.loads(pm.result_json) if pm.has_result and pm.result_json else None
    out.update(
        {
            "lines": [
                {
                    "name": line.name,
                    "direction": line.direction,
                    "a": list(line.endpoint_a),
                    "b": list(line.endpoint_b),
                    "rms": line.rms if line.has_residual else None,
                }
                for line in pm.lines
            ],
            "new_line_direction": pm.new_line_direction,
            "tool_mode": line_tool_mode(),
            "reference": {
                "use_origin": ref.use_origin,
                "origin": list(ref.origin),
                "use_distance": ref.use_distance,
                "a": list(ref.point_a),
                "b": list(ref.point_b),
                "axis": ref.axis,
                "length": ref.length,
            },
            "rotation": result["rotation"] if result else None,
            "focal_px": result["focal_length"] if result else None,
            "principal_point": result["principal_point"] if result else None,
            "headline": rt.headline(result) if result else None,
            "lines_used": rt.lines_used(result) if result else 0,
            "constraints": rt.constraints(result) if result else [],
            "details": [line for line, _ in rt.details(result)] if result else [],
        }
    )
    return out


# --- Reading screenshots ------------------------------------------------------------------------


def read_raw(name):
    import numpy as np

    win = window()
    path = os.path.join(OUT, "raw", name + ".rgb")
    data = np.fromfile(path, dtype=np.uint8)
    check(
        data.size == win.width * win.height * 3,
        f"{path}: {data.size} bytes, not a {win.width} x {win.height} RGB screenshot",
    )
    return data.reshape(win.height, win.width, 3).astype(int)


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


def _unique_rows(pixels):
    import numpy as np

    return np.unique(pixels, axis=0, return_counts=True)


def header_words(shot, box):
    """(x0, x1) of the words (and icons) drawn on a header in a screenshot, left to right: columns
    that differ from the header's background, gaps under 5 px joined (the letters of a word)."""
    left, top, right, bottom = box
    strip = shot[top + 3 : bottom - 3, left:right]
    colours, counts = _unique_rows(strip.reshape(-1, 3))
    bg = colours[counts.argmax()]
    drawn = (abs(strip - bg).max(axis=2) > 60).any(axis=0)
    words = []
    for a, b in runs(drawn, 1):
        if words and a - words[-1][1] < 5:
            words[-1] = (words[-1][0], b)
        else:
            words.append((a, b))
    return [(left + a, left + b) for a, b in words]


def find_tabs(shot, box, unit):
    """Screen rows of a sidebar's tabs: runs of rows of the tab strip that are not its background."""
    left, top, right, bottom = box
    columns = [right - round(unit * f) for f in (0.3, 0.5, 0.7)]
    strip = shot[top:bottom, columns]  # rows x 3 columns x RGB
    is_tab = None
    for j in range(len(columns)):
        colours, counts = _unique_rows(strip[:, j])
        bg = colours[counts.argmax()]  # the strip below the last tab
        differs = abs(strip[:, j] - bg).max(axis=1) > 2
        is_tab = differs if is_tab is None else is_tab | differs
    return [(top + a, top + b - 1) for a, b in runs(is_tab, min_len=round(unit * 0.5))], columns[1]


def button_rows(shot, box, unit, colour, split=False):
    """Probe points (screen x, y) of the rows drawn in the operator-button colour, top row first.
    split=True: a block taller than a row is taken as rows of buttons aligned in a column (one
    unit high each), not left out as a list box."""
    import numpy as np

    left, top, right, bottom = box
    left, right = left + round(unit * 0.4), right - round(unit * 1.4)  # the panel, not the tabs
    area = shot[top:bottom, left:right]
    count = (abs(area - np.array(colour)).max(axis=2) <= 1).sum(axis=1)
    is_button = count >= unit
    points = []
    for a, b in runs(is_button, min_len=round(unit * 0.6)):
        if b - a <= unit * 1.6:
            bands = [(a, b)]
        elif split:
            bands = [(r, min(r + round(unit), b)) for r in range(a, b - round(unit / 2), round(unit))]
        else:
            continue  # a list box or a field block, not one row of buttons
        for r0, r1 in bands:
            y = (r0 + r1 - 1) // 2
            # The buttons' extent from the line of the band least covered by their text.
            line = max(range(r0 + 2, max(r0 + 3, r1 - 2)), key=lambda i: count[i])
            row = abs(area[line] - np.array(colour)).max(axis=1) <= 1
            for x0, x1 in runs(row, round(unit)):  # every button of the row
                points.append((left + (x0 + x1 - 1) // 2, top + y))
    return points


def probe_order(points, side):
    """Buttons at the `side` ("left" or "right") end of their rows first (top row first), then the
    others: the button looked for is usually there, and every probe costs a frame."""
    rows = {}
    for x, y in points:
        rows.setdefault(y, []).append((x, y))
    ends = [(min if side == "left" else max)(row) for _, row in sorted(rows.items())]
    return ends + [p for p in points if p not in ends]


# --- The flow ---------------------------------------------------------------------------------------


class Flow:
    """The steps of the walkthrough, as generators: `yield` hands control back to Blender for that long."""

    def __init__(self):
        self.t0 = time.monotonic()
        self.result = {"ok": False, "error": None, "timings": {}, "notes": [], "probes": 0}
        self.unit = 20.0 * bpy.context.preferences.system.ui_scale  # U.widget_unit: one button row
        self.truth = read_truth()
        self.buttons = {}  # (command, sidebar box) -> screen point, checked again before each use

    def mark(self, step):
        self.result["timings"][step] = round(time.monotonic() - self.t0, 3)

    def phases(self):
        """The walkthrough's phases, in order: each goes on from the screen and scene the one before
        left. A new phase is a generator method appended here (its screenshots numbered on).

        PR_GUI_PHASES=block,mesh_point (names, comma-separated) runs only those, from the empty
        scene with the splash closed: for working on a phase, never for the test."""
        phases = [
            self.single_photo,
            self.block,
            self.mesh_point,
            self.project_photo,
            self.bake_texture,
            self.draw_lines,
            self.lines_reopen,
            self.block_again,
            self.project_faceless,
            self.crosswise,
            self.imports,
            self.linked,
            self.colmap_binary,
            self.north_first,
            self.survey_formats,
            self.turned_photo,
            self.turn_upright,
            self.remove_points,
            self.frame_note,
            self.render_camera,
            self.hidden_moved,
        ]
        only = [n for n in os.environ.get("PR_GUI_PHASES", "").split(",") if n]
        if not only:
            return phases
        self.result["notes"].append(f"only the phases {only}")
        return [self.dismiss_splash] + [p for p in phases if p.__name__ in only]

    def run(self):
        try:
            yield from self.start()
            for phase in self.phases():
                yield from phase()
                self.mark(f"phase {phase.__name__}")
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

    def single_photo(self):
        """A new user's first photo match, from the empty scene to a file saved and reopened."""
        yield from self.dismiss_splash()
        yield from self.open_sidebar()
        yield from self.new_photo_match()
        yield from self.image_tab()
        yield from self.import_control_points()
        yield from self.make_room()
        yield from self.pick_next("09-picked-next")
        yield from self.choose_in_list("10-chosen-in-list", 3)
        yield from self.pick_next("11-picked-chosen")
        yield from self.failed_solve()
        yield from self.undo_redo_after_error()
        yield from self.choose_in_list(None, 4)
        yield from self.pick_next("15-three-pairs")
        yield from self.from_pose()
        yield from self.step_with_tab("17-tab", 1)
        yield from self.pick_next(None)
        yield from self.pick_next(None)  # the point after it by name: the "next" flow
        yield from self.step_with_tab(None, 1)
        yield from self.pick_next(None)
        yield from self.step_with_tab(None, 2)
        yield from self.pick_next(None)
        yield from self.step_with_tab(None, -1)  # Shift+Tab: the previous unpaired point
        yield from self.pick_next(None)
        yield from self.step_with_tab(None, 4)
        yield from self.pick_next(None)
        yield from self.pick_next(None)
        yield from self.camera_view()
        yield from self.solve_unknown_lens()
        yield from self.live_drag()
        yield from self.undo_drag()
        yield from self.cancel_drag()
        yield from self.hover_point()
        yield from self.save()
        yield from self.reopen()
        yield from self.pick_after_reopen()

    def screenshot(self, name, what, state=None, **extra):
        """Wait for a redraw, record the state as NAME.json, then have the shell take NAME.png."""
        yield from redraw(what)
        state = (state or editor)()
        state.update(extra)
        write_json(f"{name}.json", state)
        yield from command(f"shot {name}")
        self.mark(name)
        return state

    # --- finding things on the screen by real input -------------------------------------------

    def probe(self, points, wanted, key="ctrl+c", timeout=2.0, confirm=True):
        """Generator: hover each screen point and press `key` (Ctrl+C copies a hovered button's
        command or a field's text, Ctrl+Shift+C a property's data path); returns (point, probes)
        for the first whose copy matches `wanted` (a string, or a test on the text), confirmed by a
        second press there, or (None, probes)."""
        wm = bpy.context.window_manager
        matches = wanted if callable(wanted) else (lambda text: text == wanted)
        probes = []

        def copy_at(x, y, wait):
            self.result["probes"] += 1
            sentinel = f"photo-resection probe {self.result['probes']}"
            wm.clipboard = sentinel
            # The mouse first, then the key once Blender has seen it there: a key pressed with the
            # move can reach Blender before the button under the mouse is highlighted (and copy nothing).
            yield from command(f"move {x} {y}")
            yield 0.15
            yield from command(f"key {x} {y} {key}")
            copied = None
            with contextlib.suppress(FlowError):
                copied = yield from wait_until(
                    lambda: wm.clipboard if wm.clipboard != sentinel else None, wait, key, slack=1.0
                )
            return copied

        for x, y in points:
            copied = yield from copy_at(x, y, timeout)
            probes.append([x, y, copied])
            if copied is not None and matches(copied) and not confirm:
                return [x, y], probes
            if copied is not None and matches(copied):
                # Again after the mouse has left and come back (Blender highlights the button anew):
                # a late answer to an earlier press cannot pass.
                yield from command(f"move {x} {y + round(3 * self.unit)}")
                yield 0.2
                yield from command(f"move {x} {y}")
                yield 0.3
                again = yield from copy_at(x, y, 5.0)
                if again == copied:
                    return [x, y], probes
        return None, probes

    def sidebar(self):
        """(window, UI region) of the Photo Match sidebar in use: the Image Editor's, else the 3D View's."""
        win = window()
        for kind in ("IMAGE_EDITOR", "VIEW_3D"):
            areas = [a for a in win.screen.areas if a.type == kind]
            if areas:
                return win, find_region(areas[0], "UI")
        raise FlowError("no editor with a sidebar")

    def button(self, wanted, shot=None, side="left", split=False, near=None):
        """Generator: screen (x, y) of the sidebar's operator button whose Ctrl+C copies `wanted`
        (rows nearest to the screen row `near` first, or to where it was found last)."""
        win, ui = self.sidebar()
        box = screen_box(win, ui)
        key = (wanted, tuple(box))
        if key in self.buttons:
            at, _ = yield from self.probe([self.buttons[key]], wanted, confirm=False)
            if at is not None:
                return at
            near = self.buttons[key][1] if near is None else near  # moved: look near there first
            # The mouse off the sidebar: the tooltip of the button it rested on would hide rows.
            yield from command(f"move {box[0] - 40} {self.buttons[key][1]}")
            yield 0.3
        shot = shot or f"button-{self.result['probes']}"
        yield from redraw("before finding a button")
        yield from command(f"grab {shot}")
        theme = bpy.context.preferences.themes[0].user_interface
        colour = [round(255 * c) for c in theme.wcol_tool.inner[:3]]  # operator buttons
        rows = probe_order(button_rows(read_raw(shot), box, self.unit, colour, split), side)
        if near is not None:
            rows.sort(key=lambda p: abs(p[1] - near) // self.unit)  # stable: the side's order kept
        at, probes = yield from self.probe(rows, wanted)
        check(at is not None, f"no button of the sidebar copies {wanted!r}: {probes}")
        self.buttons[key] = at
        return at

    def click_solve(self, what, or_error=False):
        """Generator: a click on the sidebar's Solve, then wait for a new result (or, with `or_error`,
        for the error in the panel); returns where it clicked."""
        at = yield from self.button("bpy.ops.resect.solve()")
        stored = photo_camera().photo_match.result_json

        def solved():
            pm = photo_camera().photo_match
            return (pm.has_result and pm.result_json != stored) or (or_error and pm.error)

        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(solved, 20.0, what)
        return at

    def find_prop(self, suffix, x_fraction, near=None, timeout=2.0, region=None):
        """Screen (x, y) of the sidebar button (or the `region`'s) whose data path (Ctrl+Shift+C) ends
        with `suffix`."""
        win, ui = (window(), region) if region is not None else self.sidebar()
        left, top, right, bottom = screen_box(win, ui)
        x = left + round((right - left) * x_fraction)
        ys = list(range(top + round(self.unit / 2), bottom, round(self.unit / 2)))
        if near is not None:
            ys.sort(key=lambda y: abs(y - near))
        at, probes = yield from self.probe(
            [(x, y) for y in ys], lambda t: t.endswith(suffix), key="ctrl+shift+c", timeout=timeout
        )
        check(
            at is not None, f"no button at x {x} in {ui.type} has a data path ending in {suffix!r}: {probes}"
        )
        return at

    def find_list_row(self, wanted):
        """Screen (x, y) of the control-point list's row named `wanted` (Ctrl+C copies a row's name).

        The list is just below the Previous / Next buttons: one probe in the middle of each row from
        there down (a row answers at once, so the wait for an answer can be long)."""
        nxt = yield from self.button("bpy.ops.resect.step_control_point(direction=1)", side="right")
        win, ui = self.sidebar()
        left, top, right, bottom = screen_box(win, ui)
        x = left + round((right - left) * 0.35)
        ys = [nxt[1] + round(self.unit * (1.65 + k)) for k in range(8)]  # the middle of each row
        at, probes = yield from self.probe([(x, y) for y in ys if y < bottom], wanted, timeout=1.5)
        check(at is not None, f"no row of the control-point list copies {wanted!r}: {probes}")
        return at, probes

    def click_tab(self, win, ui, shot, category=CATEGORY):
        """Find a tab ("Photo Match" unless told) of a sidebar in a screenshot and click it."""
        tabs = categories(ui)
        check(category in tabs, f"no '{category}' tab in the sidebar: {tabs}")
        yield from redraw("before finding a tab")
        yield from command(f"grab {shot}")
        found, tab_x = find_tabs(read_raw(shot), screen_box(win, ui), self.unit)
        check(len(found) == len(tabs), f"found {len(found)} tabs at rows {found}, but the sidebar has {tabs}")
        y_top, y_bottom = found[tabs.index(category)]
        at = [tab_x, (y_top + y_bottom) // 2]
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: ui.active_panel_category == category, 5.0, f"the '{category}' tab")
        return at, found, tabs

    def file_browser_open(self, path, what):
        """In the file browser just opened: Ctrl+L, the whole path typed, Return (Blender splits a
        file's path into folder and name). Returns the file browser's (window, area)."""
        fb = yield from wait_until(file_browser, 10.0, f"the file browser ({what})")
        win, area = fb
        yield from redraw(f"the file browser ({what})")
        x, y = [round(v) for v in to_screen(win, find_region(area, "WINDOW"), 200, 200)]
        yield from command(f"key {x} {y} ctrl+l")
        yield 0.3
        yield from command(f"type {path}")
        yield from command(f"key {x} {y} Return")
        params = area.spaces.active.params
        name = os.path.basename(path)
        yield from wait_until(lambda: params.filename == name, 10.0, f"the file browser to take '{path}'")
        return win, area, [x, y]

    def file_browser_accept(self, at, what, done):
        """Return over the file browser (its Accept), then wait for `done()`."""
        yield from command(f"key {at[0]} {at[1]} Return")
        yield from wait_until(lambda: file_browser() is None, 10.0, f"the file browser to close ({what})")
        return (yield from wait_until(done, 20.0, what))

    # --- the steps ------------------------------------------------------------------------------

    def start(self):
        yield from wait_until(lambda: bpy.context.window_manager.windows, 30.0, "Blender's window")
        enabled = bool(addon_utils.check(MODULE)[1])
        check(enabled, f"{MODULE} is not enabled: `extension install-file -e` should have enabled it")
        self.result.update(enabled_by_install=enabled, blender=bpy.app.version_string)
        yield from wait_until(lambda: frames.get("SpaceView3D/WINDOW", 0) >= 2, 30.0, "the first frames")
        self.mark("started")

    def dismiss_splash(self):
        """The splash over the new scene; Escape closes it.                     -> 01-splash, 02-empty"""
        yield 1.0  # the splash opens with the first frames
        yield from self.screenshot("01-splash", "the splash", scene_state)
        view = find_area("VIEW_3D")
        x, y = [round(v) for v in to_screen(window(), view, view.width // 4, view.height // 4)]
        yield from command(f"key {x} {y} Escape")
        yield 0.5
        yield from self.screenshot("02-empty-scene", "the splash closed", scene_state, escape_at=[x, y])

    def open_sidebar(self, shot="03-sidebar"):
        """N over the 3D View opens its sidebar; a click on its Photo Match tab.        -> 03-sidebar"""
        view = find_area("VIEW_3D")
        x, y = [round(v) for v in to_screen(window(), view, view.width // 2, view.height // 2)]
        yield from command(f"key {x} {y} n")
        ui = find_region(view, "UI")
        yield from wait_until(lambda: view.spaces.active.show_region_ui and ui.width > 1, 5.0, "N to open it")
        yield from redraw("the sidebar open")  # its tabs exist once it has been drawn
        at, found, tabs = yield from self.click_tab(window(), ui, "tabs-3d-view")
        if shot:
            yield from self.screenshot(
                shot, "the Photo Match tab", scene_state, tab_click=at, tab_rows=found, tabs=tabs
            )

    def new_photo_match(self):
        """New Photo Match, the photo chosen in the file browser.   -> 04-file-browser, 05-new-photo-match"""
        at = yield from self.button("bpy.ops.resect.new_photo_match()")
        yield from command(f"click {at[0]} {at[1]}")
        win, area, spot = yield from self.file_browser_open(PHOTO, "New Photo Match")
        yield from self.screenshot("04-file-browser", "the photo's path typed", scene_state, button=at)
        yield from self.file_browser_accept(spot, "New Photo Match", lambda: photo_matches())
        # The new editor and its regions exist once the screen has been refreshed.
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"], 10.0, "an Image Editor"
        )
        yield from redraw("the new Image Editor")
        yield from self.screenshot("05-new-photo-match", "New Photo Match")

    def image_tab(self):
        """The Image Editor's sidebar: a click on its Photo Match tab.               -> 06-image-tab"""
        geo = Geometry()
        at, found, tabs = yield from self.click_tab(window(), geo.ui, "tabs-image-editor")
        cam = photo_camera()
        hint = panel_lines(_addon("focal_policy").hint(cam), geo.ui)
        yield from self.screenshot("06-image-tab", "the Photo Match tab", tab_click=at, tabs=tabs, hint=hint)

    def import_control_points(self):
        """Import (control points), the CSV chosen in the file browser.               -> 07-imported"""
        at = yield from self.button("bpy.ops.resect.import_control_points()")
        yield from command(f"click {at[0]} {at[1]}")
        _, _, spot = yield from self.file_browser_open(CONTROL_CSV, "Import Control Points")
        yield from self.file_browser_accept(
            spot, "Import Control Points", lambda: len(scene_state()["control_points"]) >= len(self.truth)
        )
        yield from self.screenshot("07-imported", "imported", button=at)

    def make_room(self):
        """Live unticked (a click must only add the point: Solve solves); Ctrl+Space over the photo
        gives it the whole window, Shift+Home fits it.                               -> 08-room"""
        win, ui = self.sidebar()
        solve = yield from self.button("bpy.ops.resect.solve()")
        self.live_at = yield from self.find_prop("photo_match.live_solve", 0.6, near=solve[1])
        yield from command(f"click {self.live_at[0]} {self.live_at[1]}")
        yield from wait_until(lambda: not photo_camera().photo_match.live_solve, 5.0, "the Live toggle")
        spot = Geometry().spot()
        yield from command(f"key {spot[0]} {spot[1]} ctrl+space")
        yield from wait_until(lambda: len(window().screen.areas) == 1, 5.0, "Ctrl+Space to maximize")
        yield from redraw("maximized")
        spot = Geometry().spot()
        yield from command(f"key {spot[0]} {spot[1]} shift+Home")
        yield from wait_until(lambda: Geometry().space.zoom[0] > 0.5, 5.0, "Shift+Home to fit the photo")
        yield from self.screenshot("08-room", "room to pick", live_click=self.live_at)

    def pick_next(self, shot):
        """A click where the point that the header names is in the photo: it is paired there."""
        name = _addon("control_list").next_control_point(bpy.context, photo_camera()).name
        yield from self.pick(shot, name, self.truth[name])

    def pick(self, shot, name, true_pixel, state=None, record=True):
        """A click at `true_pixel` of the photo, where the point `name` that the header names is
        (record=False: a click put elsewhere on purpose, left out of the picks checked for accuracy)."""
        cam = photo_camera()
        geo = Geometry()
        click = geo.pixel_to_screen(*true_pixel)
        x0, y0, x1, y1 = geo.visible()
        rx, ry = geo.pixel_to_region(*true_pixel)
        check(x0 + 5 < rx < x1 - 5 and y0 + 5 < ry < y1 - 5, f"'{name}' at {true_pixel} is off the editor")
        expected = geo.screen_to_pixel(*click)  # what the tool computes from that mouse position
        count = len(cam.photo_match.points)
        before = editor_state()
        yield from self.seen_at(click)
        yield from command(f"click {click[0]} {click[1]}")

        def added():
            pm = photo_camera().photo_match
            new = [p for p in pm.points if p.control_point and p.control_point.name == name]
            return list(new[0].image) if new and len(pm.points) == count + 1 else None

        picked = yield from wait_until(added, 10.0, f"the click to pair '{name}'")
        check(math.dist(picked, expected) < 0.01, f"'{name}' picked at {picked}, the mouse was at {expected}")
        if record:
            self.result.setdefault("picks", []).append(
                {"name": name, "photo": cam.name, "picked": picked, "true": list(true_pixel)}
            )
        if shot:
            yield from self.screenshot(
                shot,
                f"picked {name}",
                state,
                click=click,
                expected_pixel=expected,
                picked_pixel=picked,
                true_pixel=list(true_pixel),
                control_point=name,
                next_before=before["next_text"],
            )

    def seen_at(self, at):
        """Generator: the mouse moved to screen point `at`, until the picking tool has seen it there
        (its hover operator records each mouse position over the photo): a press sent with the move
        could reach Blender before the move and land where the mouse was."""
        yield from command(f"move {at[0]} {at[1]}")
        hover = bpy.context.window_manager.photo_match_hover
        where = (at[0], screen_height() - 1 - at[1])  # window coordinates, y up
        yield from wait_until(lambda: (hover.x, hover.y) == where, 5.0, f"the mouse to be seen at {at}")

    def choose_in_list(self, shot, row):
        """A click on a row of the control-point list (the row-th from the top, unpaired points first)
        chooses the point the next click takes."""
        cam = photo_camera()
        unpaired = [o.name for o in _addon("control_list").unpaired(bpy.context.scene, cam)]
        wanted = unpaired[row]
        before = editor_state()
        at, probes = yield from self.find_list_row(wanted)
        yield from command(f"click {at[0]} {at[1]}")

        def chosen():
            cp = photo_camera().photo_match.next_control
            return cp is not None and cp.name == wanted

        yield from wait_until(chosen, 5.0, f"the list click to choose '{wanted}'")
        if shot:
            yield from self.screenshot(
                shot, "chosen in the list", list_click=at, wanted=wanted, next_before=before["next_text"]
            )

    def step_with_tab(self, shot, steps):
        """Tab (or Shift+Tab) over the photo: the next (previous) unpaired point is chosen."""
        cam = photo_camera()
        cl = _addon("control_list")
        before = editor_state()
        spot = Geometry().spot()
        key = "Tab" if steps > 0 else "shift+Tab"
        for _ in range(abs(steps)):
            current = cl.next_control_point(bpy.context, cam)
            target = cl.step(bpy.context.scene, cam, current, 1 if steps > 0 else -1).name
            yield from command(f"key {spot[0]} {spot[1]} {key}")
            yield from wait_until(
                lambda t=target: cl.next_control_point(bpy.context, photo_camera()).name == t,
                5.0,
                f"{key} to choose '{target}'",
            )
        if shot:
            yield from self.screenshot(shot, key, key=key, next_before=before["next_text"], tab_at=spot)

    def failed_solve(self):
        """Solve with two pairs fails: the whole message in the panel.             -> 12-solve-failed"""
        at = yield from self.button("bpy.ops.resect.solve()")
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: photo_camera().photo_match.error, 10.0, "Solve to fail")
        self.error_at = at
        _, ui = self.sidebar()
        error = _addon("ui").current_error(bpy.context, photo_camera())
        yield from self.screenshot(
            "12-solve-failed", "failed", solve_click=at, message=panel_lines(error, ui)
        )

    def undo_redo_after_error(self):
        """Ctrl+Z twice, the mouse still on Solve: the two picks are undone; Ctrl+Shift+Z twice redoes
        them.                                                             -> 13-error-undo, 14-redo"""
        x, y = self.error_at
        n = len(photo_camera().photo_match.points)
        for k in (1, 2):
            yield from command(f"key {x} {y} ctrl+z")
            yield from wait_until(
                lambda k=k: len(photo_camera().photo_match.points) == n - k, 5.0, f"Ctrl+Z {k}"
            )
        yield from self.screenshot("13-error-undo", "two Ctrl+Z after the failed solve", keys_at=[x, y])
        for k in (1, 2):
            yield from command(f"key {x} {y} ctrl+shift+z")
            yield from wait_until(
                lambda k=k: len(photo_camera().photo_match.points) == k, 5.0, f"Ctrl+Shift+Z {k}"
            )
        yield from self.screenshot("14-redo", "two Ctrl+Shift+Z", keys_at=[x, y])

    def from_pose(self):
        """Three pairs: From Current Pose solves from the camera's pose.          -> 16-from-pose"""
        before = matrix(photo_camera())
        at = yield from self.button("bpy.ops.resect.solve(from_pose=True)")
        stored = photo_camera().photo_match.result_json
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(
            lambda: photo_camera().photo_match.result_json != stored or photo_camera().photo_match.error,
            10.0,
            "From Current Pose",
        )
        yield from self.screenshot(
            "16-from-pose", "from the current pose", from_pose_click=at, matrix_before=before
        )

    def camera_view(self):
        """Ctrl+Space: the layout back, with the 3D View; Numpad 0 there looks through the camera. -> 18-"""
        spot = Geometry().spot()
        yield from command(f"key {spot[0]} {spot[1]} ctrl+space")
        yield from wait_until(lambda: len(window().screen.areas) > 1, 5.0, "Ctrl+Space to restore")
        yield from redraw("the layout back")
        spot = Geometry().spot()
        zoom = Geometry().space.zoom[0]
        yield from command(f"key {spot[0]} {spot[1]} shift+Home")
        yield from wait_until(lambda: Geometry().space.zoom[0] < zoom, 5.0, "Shift+Home to fit the photo")
        view = find_area("VIEW_3D")
        region = find_region(view, "WINDOW")
        x, y = [round(v) for v in to_screen(window(), region, region.width // 3, region.height // 3)]
        yield from command(f"key {x} {y} KP_0")
        yield from wait_until(
            lambda: view.spaces.active.region_3d.view_perspective == "CAMERA", 5.0, "Numpad 0"
        )
        yield from self.screenshot("18-camera-view", "through the camera", numpad_at=[x, y])

    def solve_unknown_lens(self):
        """Solve: no EXIF, so the focal length is freed and solved with the pose.    -> 19-solved"""
        before = matrix(photo_camera())
        lens_before = photo_camera().data.lens
        at = yield from self.click_solve("Solve")
        _, ui = self.sidebar()
        result = json.loads(photo_camera().photo_match.result_json)
        self.solve_at = at
        yield from self.screenshot(
            "19-solved",
            "solved with an unknown lens",
            solve_click=at,
            matrix_before=before,
            lens_before=lens_before,
            warning_lines=[panel_lines(w, ui) for w in result.get("warnings", [])],
        )

    def live_drag(self):
        """Live ticked, then a point dragged 40 px: the camera follows while the mouse moves. -> 20-dragged"""
        at = yield from self.find_prop("photo_match.live_solve", 0.6, near=self.solve_at[1])
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: photo_camera().photo_match.live_solve, 5.0, "the Live toggle")
        cam = photo_camera()
        before = matrix(cam)
        geo = Geometry()
        # The pair furthest from the others on the screen, so that the press grabs it alone.
        names = [p.name for p in cam.photo_match.points]
        spots = {n: geo.pixel_to_screen(*cam.photo_match.points[n].image) for n in names}
        x0_, y0_, x1_, y1_ = geo.visible()
        inside = [
            n
            for n in names
            if geo.region.x + x0_ + 60 < spots[n][0] < geo.region.x + x1_ - 60
            and screen_height() - geo.region.y - y1_ + 60 < spots[n][1] < screen_height() - geo.region.y - 60
        ]
        name = max(inside, key=lambda n: min(math.dist(spots[n], spots[m]) for m in names if m != n))
        start_px = list(cam.photo_match.points[name].image)
        x0, y0 = spots[name]
        x1, y1 = x0 + 40, y0 - 10
        # Onto the point first, until the tool reports it under the mouse (its hover operator uses
        # the press's own rule): only then is a press there sure to grab it rather than add a point.
        yield from self.seen_at([x0, y0])
        hover = bpy.context.window_manager.photo_match_hover
        check(hover.pair == name, f"the tool sees {hover.pair!r} under the mouse, not {name!r}")
        path = send(f"drag {x0} {y0} {x1} {y1}")
        seen, end = [before], time.monotonic() + 30.0
        while not os.path.exists(path + ".done"):  # the camera's positions while the mouse moves
            check(time.monotonic() < end, "the drag did not finish")
            m = matrix(photo_camera())
            if max_diff(m, seen[-1]) > 1e-6:
                seen.append(m)
            yield POLL
        yield from wait_until(
            lambda: last_operator() == "RESECT_OT_pick_point", 20.0, "the release after the drag"
        )
        yield 0.5
        self.drag = {"name": name, "start": start_px, "before": before}
        yield from self.screenshot(
            "20-dragged",
            "dragged",
            drag=[x0, y0, x1, y1],
            dragged_pair=name,
            drag_start_pixel=start_px,
            matrix_before_drag=before,
            matrices_during_drag=seen[1:],
            live_click=at,
        )

    def undo_drag(self):
        """Ctrl+Z: the point is back where it was.                                   -> 21-drag-undone"""
        spot = Geometry().spot()
        name = self.drag["name"]

        def back():
            p = photo_camera().photo_match.points.get(name)
            return p is not None and math.dist(p.image, self.drag["start"]) < 1e-3

        yield from command(f"key {spot[0]} {spot[1]} ctrl+z")
        yield from wait_until(back, 10.0, "Ctrl+Z to undo the drag")
        yield from self.screenshot("21-drag-undone", "drag undone", undo_at=spot)

    def cancel_drag(self):
        """Escape during a drag, the button still held, then the release: a press on the dragged point
        moved with Live on (the camera follows), and a press off every point where the header's next
        point is (it pairs it there) moved: each time the pairs, the camera and the result are as
        before the press.                                    -> 21a-drag-cancelled, 21b-pick-cancelled"""
        yield from self.cancelled_press("21a-drag-cancelled", self.drag["name"])
        yield from self.cancelled_press("21b-pick-cancelled", None)

    def cancelled_press(self, shot, name):
        """A press on the pair `name` (None: where the next point is, off every pair), six mouse moves
        of 8 px, Escape, the release, the mouse off every point; then the screenshot."""
        cam = photo_camera()
        pm = cam.photo_match
        geo = Geometry()
        before, stored, pairs = matrix(cam), pm.result_json, editor_state()["pairs"]
        next_point = _addon("control_list").next_control_point(bpy.context, cam).name
        start = list(pm.points[name].image) if name else list(self.truth[next_point])
        x0, y0 = geo.pixel_to_screen(*start)
        v0, _, v1, v_top = geo.visible()
        rx, ry = geo.pixel_to_region(*start)
        check(v0 + 5 < rx < v1 - 60 and 20 < ry < v_top - 5, f"the press at {start} is off the editor")
        yield from self.seen_at([x0, y0])
        hover = bpy.context.window_manager.photo_match_hover
        check(hover.pair == (name or ""), f"the tool sees {hover.pair!r} under the mouse, not {name!r}")
        yield from command(f"down {x0} {y0}")
        seen, x, y = [before], x0, y0
        for k in range(1, 7):  # 48 px in six moves, the camera read after each
            x, y = x0 + 8 * k, y0 - 2 * k
            yield from command(f"move {x} {y}")
            yield 0.25
            m = matrix(photo_camera())
            if max_diff(m, seen[-1]) > 1e-6:
                seen.append(m)

        def held():  # the pair the press grabbed or added, once the mouse has taken it 10 px on
            pm = photo_camera().photo_match
            if name:
                at = list(pm.points[name].image)
            else:
                new = [p for p in pm.points if p.control_point and p.control_point.name == next_point]
                at = list(new[0].image) if new and len(pm.points) == len(pairs) + 1 else start
            return at if math.dist(at, start) > 10.0 else None

        during = yield from wait_until(held, 5.0, "the drag")
        count_during = len(photo_camera().photo_match.points)
        yield from command(f"key {x} {y} Escape")
        yield from wait_until(
            lambda: editor_state()["pairs"] == pairs and max_diff(matrix(photo_camera()), before) < 1e-5,
            5.0,
            "Escape to put the pairs and the camera back",
        )
        yield from command(f"up {x} {y}")
        spot = geo.spot()  # the mouse where 21-drag-undone left it: off every point
        yield from command(f"move {spot[0]} {spot[1]}")
        yield 0.5
        yield from self.screenshot(
            shot,
            "a press cancelled by Escape",
            pressed_at=[x0, y0],
            escape_at=[x, y],
            pressed_pixel=start,
            held_pixel=during,
            pairs_before=pairs,
            pairs_during=count_during,
            matrix_before=before,
            matrices_during=seen[1:],
            result_kept=photo_camera().photo_match.result_json == stored,
            next_before=next_point,
        )

    def hover_point(self):
        """The mouse rests on an image point: its Empty is ringed in the 3D View.          -> 22-hover"""
        from bpy_extras import view3d_utils

        cam = photo_camera()
        name = self.drag["name"]
        pair = cam.photo_match.points[name]
        x, y = Geometry().pixel_to_screen(*pair.image)
        yield from command(f"move {x + 2} {y}")
        hover = bpy.context.window_manager.photo_match_hover
        yield from wait_until(lambda: hover.pair == name, 5.0, "the hover to find the point")
        view = find_area("VIEW_3D")
        region = find_region(view, "WINDOW")
        cp = bpy.context.scene.objects[pair.control_point.name]
        p = view3d_utils.location_3d_to_region_2d(
            region, view.spaces.active.region_3d, cp.matrix_world.translation
        )
        check(p is not None, "the hovered point's Empty is not in front of the 3D View")
        empty_screen = [round(v) for v in to_screen(window(), region, p.x, p.y)]
        yield from self.screenshot(
            "22-hover", "hover", hover_at=[x + 2, y], hover_pair=hover.pair, empty_screen=empty_screen
        )

    def save(self):
        """Ctrl+S: the file browser; Ctrl+L, the folder typed; a click on the file name, typed. -> 23-saved"""
        spot = Geometry().spot()
        yield from command(f"key {spot[0]} {spot[1]} ctrl+s")
        fb = yield from wait_until(file_browser, 10.0, "Ctrl+S to open the file browser")
        win, area = fb
        yield from redraw("the save file browser")
        x, y = [round(v) for v in to_screen(win, find_region(area, "WINDOW"), 200, 200)]
        yield from command(f"key {x} {y} ctrl+l")
        yield 0.3
        yield from command(f"type {SAVED}/")
        yield from command(f"key {x} {y} Return")
        params = area.spaces.active.params
        yield from wait_until(
            lambda: os.path.normpath(params.directory.decode()) == os.path.normpath(SAVED), 10.0, "the folder"
        )
        execute = find_region(area, "EXECUTE")
        fx, fy = [round(v) for v in to_screen(win, execute, execute.width * 0.3, execute.height / 2)]
        yield from command(f"click {fx} {fy}")  # a click on a text field edits it
        yield 0.3
        yield from command(f"key {fx} {fy} ctrl+a")
        yield from command(f"type {SAVE_NAME}")
        yield from command(f"key {fx} {fy} Return")
        yield from wait_until(lambda: params.filename == SAVE_NAME, 10.0, "the file name")
        yield from redraw("the file name typed")
        yield from command("shot 23a-save-browser")
        path = os.path.join(SAVED, SAVE_NAME)
        yield from self.file_browser_accept(
            [fx, fy], "Save", lambda: bpy.data.filepath == path and not bpy.data.is_dirty
        )
        self.saved_pairs = len(photo_camera().photo_match.points)
        yield from self.screenshot("23-saved", "saved", name_field=[fx, fy])

    def reopen(self):
        """Ctrl+O, the path typed in the file browser, Return: the file reopened.    -> 24-reopened"""
        spot = Geometry().spot()
        loads = _loads["n"]
        yield from command(f"key {spot[0]} {spot[1]} ctrl+o")
        path = os.path.join(SAVED, SAVE_NAME)
        _, _, at = yield from self.file_browser_open(path, "Open")
        yield from command(f"key {at[0]} {at[1]} Return")
        yield from wait_until(lambda: _loads["n"] > loads, 20.0, "Ctrl+O to open the file")
        yield from wait_until(lambda: file_browser() is None and photo_matches(), 10.0, "the reopened file")
        yield 0.5  # the file's editors are new: the draw counters count them from their first frame
        yield from redraw("reopened")
        yield from self.screenshot("24-reopened", "reopened", loads=_loads["n"], saved_pairs=self.saved_pairs)

    def pick_after_reopen(self):
        """A click on the photo pairs the next point: the tool works (not chosen again). -> 25-..."""
        check(active_tool_id() == TOOL, f"after reopening the tool is {active_tool_id()!r}")
        yield from self.pick_next("25-picked-after-reopen")

    # --- Phase: several photos, a tie point and Solve Block (issue 10) ----------------------------

    def block(self):
        """The block sample opened; a new tie point picked in two photos; Solve Block; its undo; the
        tie point's standard errors and the error ellipsoids."""
        yield from self.open_block()
        yield from self.show_photo(TIE_PHOTOS[0], "27-block-photo")
        yield from self.new_tie_point()
        yield from self.pick(
            "29-tie-first-photo", TIE, true_pixel(TIE_PHOTOS[0], TIE_WORLD), state=block_state
        )
        yield from self.show_photo(TIE_PHOTOS[1], None)
        yield from self.choose_by_filter(TIE)
        yield from self.pick(
            "30-tie-second-photo", TIE, true_pixel(TIE_PHOTOS[1], TIE_WORLD), state=block_state
        )
        yield from self.solve_block()
        yield from self.undo_block()
        yield from self.select_tie()
        yield from self.show_ellipsoids()

    def open_block(self):
        """Ctrl+S keeps the work (the file has a name: no browser, nothing asked); Ctrl+O, the block
        sample's path typed; N and the Photo Match tab in its 3D View.              -> 26-block-opened"""
        if [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
            spot = Geometry().spot()
        else:  # PR_GUI_PHASES: from the empty scene
            view, region = view3d_region()
            spot = [round(v) for v in to_screen(window(), region, region.width // 3, region.height // 2)]
        yield from self.open_file(BLOCK, spot)
        yield from self.open_sidebar(None)
        yield from self.screenshot("26-block-opened", "the block sample", block_state)

    def open_file(self, path, spot):
        """Ctrl+S if the file has a name, Ctrl+O with the mouse at `spot`, the path typed, Return."""
        if bpy.data.filepath:
            yield from command(f"key {spot[0]} {spot[1]} ctrl+s")
            yield from wait_until(lambda: not bpy.data.is_dirty, 10.0, "Ctrl+S to save")
        loads = _loads["n"]
        yield from command(f"key {spot[0]} {spot[1]} ctrl+o")
        _, _, at = yield from self.file_browser_open(path, f"Open {path}")
        yield from command(f"key {at[0]} {at[1]} Return")
        yield from wait_until(lambda: _loads["n"] > loads, 20.0, f"Ctrl+O to open {path}")
        yield from wait_until(
            lambda: file_browser() is None and bpy.data.filepath == path, 10.0, f"{path} open"
        )
        yield 0.5  # the file's own editors: counted from their first frame
        yield from redraw(f"{path} opened")

    def show_photo(self, name, shot):
        """A click on a photo's row in the Photo matches box: its photo is shown in an Image Editor
        (made beside the 3D View when the file has none), Shift+Home fits it."""

        def wanted(text):  # bpy.ops.resect.activate_photo_match(camera="NAME")
            return text.startswith("bpy.ops.resect.activate_photo_match(") and f'"{name}"' in text

        # Near the row clicked last (the rows are the photos by name), else from the top.
        at = yield from self.button(wanted, near=getattr(self, "row_at", [0, None])[1])
        new_editor = not [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]
        yield from command(f"click {at[0]} {at[1]}")

        def shown():
            areas = [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]
            cam = bpy.context.scene.camera
            return (
                cam is not None
                and cam.name == name
                and len(areas) == 1
                and areas[0].spaces.active.image == cam.photo_match.image
            )

        yield from wait_until(shown, 10.0, f"the click on '{name}' to show its photo")
        self.row_at = at
        yield from redraw("the photo shown")
        if new_editor:
            # The Image Editor's sidebar holds the panel from here on: the 3D View's is closed (N).
            yield from self.click_tab(window(), Geometry().ui, "tabs-block-image")
            view, region = view3d_region()
            x, y = [round(v) for v in to_screen(window(), region, region.width // 3, region.height // 2)]
            yield from command(f"key {x} {y} n")
            yield from wait_until(lambda: not view.spaces.active.show_region_ui, 5.0, "N to close")
            yield from redraw("the 3D View's sidebar closed")
            x, y = [round(v) for v in to_screen(window(), region, region.width // 3, region.height // 2)]
            yield from command(f"key {x} {y} Home")  # in the camera view: the camera's frame fitted
            spot = Geometry().spot()
            zoom = Geometry().space.zoom[0]
            yield from command(f"key {spot[0]} {spot[1]} shift+Home")
            yield from wait_until(
                lambda: Geometry().space.zoom[0] != zoom, 5.0, "Shift+Home to fit the photo"
            )
        if shot:
            yield from self.screenshot(shot, f"the photo of '{name}'", block_state, row_click=at)

    def new_tie_point(self):
        """New Tie Point: a tie point, the next click's point in this photo.         -> 28-new-tie-point"""
        # In the column of the control-point buttons (aligned: one block), the right of its row.
        # (Looked for first about 20 rows under the photo's row: where it is at the sidebar's width.)
        at = yield from self.button(
            "bpy.ops.resect.new_tie_point()", side="right", split=True, near=self.row_at[1] + 20 * self.unit
        )
        self.new_tie_at = at
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(tie_state, 10.0, "New Tie Point")
        yield from self.screenshot("28-new-tie-point", "a new tie point", block_state, button=at)

    def choose_by_filter(self, name):
        """Ctrl+F over the control-point list, the name typed: the list shows that point; a click on
        its row chooses it for the next click."""
        win, ui = self.sidebar()
        left, _, right, bottom = screen_box(win, ui)
        near = self.new_tie_at[1] + 5 * self.unit
        for _ in range(5):
            nxt = yield from self.button(
                "bpy.ops.resect.step_control_point(direction=1)", side="right", near=near
            )
            if nxt[1] + 3 * self.unit < bottom:
                break
            # The list under Next is below the sidebar's bottom (a short editor): scrolled up into view.
            near = nxt[1] - 3 * self.unit
            yield from self.scroll_sidebar(3)
        x, y = left + round((right - left) * 0.35), nxt[1] + round(self.unit * 1.65)  # the first row
        check(y + self.unit < bottom, f"the control-point list's first row at {y} is below the sidebar")
        yield from command(f"move {x} {y}")
        yield 0.2
        yield from command(f"key {x} {y} ctrl+f")
        yield 0.3
        yield from command(f"type {name}")
        yield from command(f"key {x} {y} Return")
        yield from redraw("the list filtered")
        at, _ = yield from self.find_list_row(name)
        yield from command(f"click {at[0]} {at[1]}")

        def chosen():
            cp = photo_camera().photo_match.next_control
            return cp is not None and cp.name == name

        yield from wait_until(chosen, 5.0, f"the list click to choose '{name}'")
        self.filter_click = at

    def solve_block(self):
        """Solve Block: every camera and tie point placed, the new one with standard errors."""
        self.before_block = block_state()
        # Beside Solve All, under the photos' rows.
        at = yield from self.button("bpy.ops.resect.solve_block()", side="right", near=self.row_at[1])
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: (tie_state() or {}).get("placed"), 30.0, "Solve Block")
        yield from self.screenshot(
            "31-block-solved",
            "the block solved",
            block_state,
            solve_block_click=at,
            before=self.before_block,
        )
        self.solve_block_at = at

    def undo_block(self):
        """Ctrl+Z: the block as before Solve Block; Ctrl+Shift+Z: solved again.  -> 32-block-undone"""
        x, y = self.solve_block_at
        solved = block_state()
        yield from command(f"key {x} {y} ctrl+z")
        yield from wait_until(lambda: not tie_state()["placed"], 10.0, "Ctrl+Z to undo Solve Block")
        yield from self.screenshot("32-block-undone", "Solve Block undone", block_state, keys_at=[x, y])
        yield from command(f"key {x} {y} ctrl+shift+z")
        yield from wait_until(lambda: tie_state()["placed"], 10.0, "Ctrl+Shift+Z to redo it")
        yield from redraw("redone")  # matrix_world is evaluated again after the undo step is read
        self.redone = {"solved": solved, "redone": block_state()}

    def select_tie(self):
        """A click on the tie point's Empty in the 3D View (through the solved camera) makes it the
        active object: the panel shows its position and standard errors.          -> 33-tie-errors"""
        before = block_state()
        yield from command("shot 33a-before-select")
        tie = tie_state()
        at = [round(c) for c in tie["screen"]]
        view, region = view3d_region()
        left, top, right, bottom = screen_box(window(), region)
        check(left + 20 < at[0] < right - 20 and top + 20 < at[1] < bottom - 20, f"the tie point at {at}")
        for _ in range(3):  # a click again on the same spot cycles through what is under the mouse
            yield from command(f"click {at[0]} {at[1]}")
            with contextlib.suppress(FlowError):
                yield from wait_until(lambda: active_name() == TIE, 2.0, "the click to select the tie point")
            if active_name() == TIE:
                break
        check(active_name() == TIE, f"clicks on the tie point selected {active_name()!r}")
        yield from self.screenshot(
            "33-tie-errors",
            "the tie point's errors",
            block_state,
            select_click=at,
            before=before,
            **self.redone,
        )

    def show_ellipsoids(self):
        """Error Ellipsoids ticked, the exaggeration typed: the rings in the 3D View. -> 34-ellipsoids"""
        # The display options are under the tie point's box, below Project Picks (ui.draw_measures).
        picks = yield from self.button(
            "bpy.ops.resect.project_picks()", split=True, near=self.new_tie_at[1] + self.unit
        )
        at = yield from self.find_prop(
            "photo_block.show_ellipsoids", 0.3, near=picks[1] + 5.5 * self.unit, timeout=1.0
        )
        x, y = at[0], at[1] + 2 * round(self.unit)  # Exaggeration: two rows down (an aligned column)
        found, probes = yield from self.probe(
            [(x, y)], lambda t: t.endswith("photo_block.exaggeration"), key="ctrl+shift+c"
        )
        check(found is not None, f"no Exaggeration field two rows under the tick: {probes}")
        yield from self.click_still(at)
        yield from wait_until(lambda: bpy.context.scene.photo_block.show_ellipsoids, 5.0, "the tick")
        yield from self.click_still([x, y])  # a click (no drag) on a number field edits its text
        yield 0.3
        yield from command(f"key {x} {y} ctrl+a")
        yield from command(f"type {EXAGGERATION}")
        yield from command(f"key {x} {y} Return")
        yield from wait_until(
            lambda: bpy.context.scene.photo_block.exaggeration == float(EXAGGERATION), 5.0, "the exaggeration"
        )
        display = bpy.context.scene.photo_block
        radius = _addon("properties").CONFIDENCE[display.confidence] * display.exaggeration
        rings = ellipsoid_screen(bpy.context.scene.objects[TIE], radius)
        yield from self.screenshot(
            "34-ellipsoids",
            "error ellipsoids",
            block_state,
            tick_click=at,
            exaggeration_click=[x, y],
            rings=rings,
            view3d_region=screen_box(window(), view3d_region()[1]),
        )

    def click_still(self, at):
        """The mouse onto `at`, a moment for Blender to see it there, then a click (a press sent with
        the move can land where the mouse was)."""
        yield from command(f"move {at[0]} {at[1]}")
        yield 0.3
        yield from command(f"click {at[0]} {at[1]}")

    def field(self, suffix, colour_name, required=True):
        """Screen (x, y) of the sidebar field drawn in the theme colour `colour_name` whose data path
        (Ctrl+Shift+C) ends with `suffix` (None when not `required` and not found)."""
        win, ui = self.sidebar()
        box = screen_box(win, ui)
        shot = f"field-{self.result['probes']}"
        yield from redraw("before finding a field")
        yield from command(f"grab {shot}")
        theme = bpy.context.preferences.themes[0].user_interface
        colour = [round(255 * c) for c in getattr(theme, colour_name).inner[:3]]
        rows = probe_order(button_rows(read_raw(shot), box, self.unit, colour), "left")
        at, probes = yield from self.probe(rows, lambda t: t.endswith(suffix), key="ctrl+shift+c")
        check(
            at is not None or not required,
            f"no field of the sidebar has a data path ending in {suffix!r}: {probes}",
        )
        return at

    # --- Phase: a control point placed on the mesh (issue 12) ------------------------------------

    def mesh_point(self):
        """The Place Control Point tool from the 3D View's toolbar; a click on the house's wall."""
        yield from self.choose_3d_tool(MESH_TOOL, "35-place-tool")
        yield from self.place_on_mesh()

    def choose_3d_tool(self, idname, shot):
        """A click on the 3D View's toolbar button that sets the tool `idname`."""
        yield from self.choose_tool(find_area("VIEW_3D"), idname, active_tool_3d)
        yield from self.screenshot(shot, "the tool chosen", block_state, **self.tool_choice)

    def choose_tool(self, view, idname, active):
        """A click on the toolbar button of the area `view` that sets the tool `idname`, found by what
        Ctrl+C copies over it (bpy.ops.wm.tool_set_by_id), from the top; active() reads the tool back."""
        tools = find_region(view, "TOOLS")
        # The toolbar is drawn over the view (no background of its own to find the buttons by):
        # a probe a little less than a button apart, from the top; add-on tools come last.
        left, top, right, bottom = screen_box(window(), tools)
        x, step = (left + right) // 2, round(self.unit * 0.9)
        points = [(x, top + round(self.unit) + k * step) for k in range(40)]
        at, probes = yield from self.probe(
            [p for p in points if p[1] < bottom - self.unit], lambda t: f'"{idname}"' in t, timeout=0.8
        )
        check(at is not None, f"no toolbar button sets {idname!r}: {probes}")
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: active() == idname, 5.0, f"the click to choose {idname}")
        self.tool_choice = {"tool_click": at, "tool_probes": probes}

    def place_on_mesh(self):
        """A click with the tool on the front wall: a control point there, named after the wall.
        The hit is cast again here from the view, with Blender's functions.     -> 36-placed-on-mesh"""
        at = [round(c) for c in world_to_screen(WALL_POINT)]
        expected, hit_object = ray_hit(at)
        check(hit_object == "Walls", f"the view ray at {at} meets {hit_object!r}, not the wall")
        before = set(bpy.context.scene.objects.keys())
        yield from command(f"move {at[0]} {at[1]}")
        yield 0.2
        yield from command(f"click {at[0]} {at[1]}")
        new = yield from wait_until(
            lambda: sorted(set(bpy.context.scene.objects.keys()) - before), 10.0, "the click to place a point"
        )
        yield 0.2
        obj = bpy.context.scene.objects[new[0]]
        walls = bpy.context.scene.objects["Walls"]
        location = list(obj.matrix_world.translation)
        yield from self.screenshot(
            "36-placed-on-mesh",
            "a control point on the mesh",
            block_state,
            place_click=at,
            new_objects=new,
            placed={
                "name": obj.name,
                "is_control": obj.photo_control.is_control,
                "parent": obj.parent.name if obj.parent else None,
                "location": location,
                "screen": world_to_screen(obj.matrix_world.translation),
                "wall_distance": surface_distance(walls, location),
            },
            view_hit=expected,
            view_hit_object=hit_object,
            last_report=last_operator(),
        )

    # --- Phase: the photo projected onto the house (issue 12) -------------------------------------

    def view3d_spot(self, fx=1 / 3, fy=1 / 2):
        _, region = view3d_region()
        return [round(v) for v in to_screen(window(), region, region.width * fx, region.height * fy)]

    def scroll_sidebar(self, notches):
        """The mouse wheel over the sidebar in use: its panels scroll (notches > 0: down). The mouse is
        in the region's left margin, where no list is (a list under the mouse would scroll instead)."""
        win, ui = self.sidebar()
        left, top, right, bottom = screen_box(win, ui)
        yield from command(f"wheel {left + 3} {(top + bottom) // 2} {notches}")
        yield from redraw("the sidebar scrolled")

    def shading(self, kind, direction):
        """Z over the 3D View opens the shading pie; a click `direction` (dx, dy) from the mouse takes
        the item there (Blender's pie: Rendered at the top, Solid at the right)."""
        x, y = self.view3d_spot(0.5, 0.5)
        view = find_area("VIEW_3D")
        yield from command(f"move {x} {y}")
        yield 0.2
        yield from command(f"key {x} {y} z")
        yield 0.5
        yield from command(f"move {x + direction[0] // 2} {y + direction[1] // 2}")
        yield 0.2
        yield from command(f"click {x + direction[0]} {y + direction[1]}")
        yield from wait_until(
            lambda: view.spaces.active.shading.type == kind, 5.0, f"the pie to choose {kind}"
        )

    def project_photo(self):
        """The sample opened, solved; a click on the house's walls selects them; Project Photo; the
        view rendered through the camera; Ctrl+Z.  -> 37-house-selected, 38-photo-projected, 39-..."""
        if [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
            spot = Geometry().spot()
        else:
            spot = self.view3d_spot()
        yield from self.open_file(SAMPLE, spot)
        yield from self.open_sidebar(None)
        view = find_area("VIEW_3D")
        if view.spaces.active.region_3d.view_perspective != "CAMERA":  # the sample looks through it
            x, y = self.view3d_spot()
            yield from command(f"key {x} {y} KP_0")
            yield from wait_until(
                lambda: view.spaces.active.region_3d.view_perspective == "CAMERA", 5.0, "Numpad 0"
            )
        at = yield from self.button("bpy.ops.resect.solve()")
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: bpy.context.scene.camera.photo_match.has_result, 20.0, "Solve")
        yield from redraw("solved")
        click = [round(c) for c in world_to_screen(WALL_POINT)]
        _, hit = ray_hit(click)
        check(hit == "Walls", f"the view ray at {click} meets {hit!r}, not the walls")
        yield from self.click_still(click)
        yield from wait_until(
            lambda: active_name() == "Walls" and bpy.context.scene.objects["Walls"].select_get(),
            5.0,
            "the click to select the walls",
        )
        cam = bpy.context.scene.camera
        size = list(cam.photo_match.image.size)
        samples = wall_samples(cam, size)
        yield from self.screenshot(
            "37-house-selected", "the walls selected", projection_state, select_click=click, samples=samples
        )
        # Project Photo is at the bottom of the panel, under the result: the sidebar scrolled down.
        yield from self.scroll_sidebar(200)
        _, ui = self.sidebar()
        at = yield from self.button("bpy.ops.resect.project_photo()", near=screen_box(window(), ui)[3])
        yield from command(f"click {at[0]} {at[1]}")

        def projected():
            slots = bpy.context.scene.objects["Walls"].material_slots
            return slots and all(s.material and s.material.name.startswith("Photo of") for s in slots)

        yield from wait_until(projected, 60.0, "Project Photo")
        started = time.monotonic()
        yield from self.shading("RENDERED", (0, -150))
        # Cycles refines the view for a few seconds (the walls' emission needs few samples): 6 s gave
        # only 4 samples at a load of 5.6 on 2 cores (colour error 18.6 against the limit 10), so 12.
        yield 12.0
        yield from self.screenshot(
            "38-photo-projected",
            "the photo projected",
            projection_state,
            project_click=at,
            samples=wall_samples(bpy.context.scene.camera, size),
            rendered_seconds=round(time.monotonic() - started, 1),
        )
        x, y = self.view3d_spot()
        yield from command(f"key {x} {y} ctrl+z")
        yield from wait_until(lambda: not projected(), 10.0, "Ctrl+Z to undo Project Photo")
        yield 12.0  # the walls' own material rendered as long: what the photo's colours are compared with
        yield from self.screenshot(
            "39-projection-undone", "Project Photo undone", projection_state, undo_at=[x, y]
        )
        yield from self.shading("SOLID", (150, 0))  # Cycles would slow down everything after

    # --- Phase: a camera from lines, an origin and a reference distance (issue 11) ---------------

    def draw_lines(self):
        """A new photo match on the sample's photo; the Draw Lines tool; segments along X, Y and Z
        (keys 1, 2, 3); the origin and a reference distance (the tool's Mode), its length typed;
        Solve.       -> 40-lines-tool, 41-lines-drawn, 42-reference, 43-lines-solved, 44-lines-result"""
        yield from self.another_photo_match("for lines", "tabs-lines-image")
        geo = Geometry()
        yield from self.choose_tool(geo.area, LINE_TOOL, active_tool_id)
        yield from self.screenshot("40-lines-tool", "the Draw Lines tool", lines_state, **self.tool_choice)
        # Mode Origin first: a click on the corner (a press there later would grab a line's end).
        yield from self.tool_mode("ORIGIN")
        origin = yield from self.stroke("origin", sample_pixel(LINES_ORIGIN), None)
        yield from self.tool_mode("LINE")
        ms = load_script(MAKE_SAMPLE)
        truth = load_script(HOUSE_LINES).house_lines(ms)  # the edges' pixels (0.3 px picking noise)
        drawn = []
        for axis, key in AXIS_KEYS:
            spot = Geometry().spot()
            yield from command(f"key {spot[0]} {spot[1]} {key}")
            yield from wait_until(
                lambda a=axis: photo_camera().photo_match.new_line_direction == a, 5.0, f"the key {key}"
            )
            for name, line_axis, a, b in truth:
                if line_axis == axis:
                    drawn.append((yield from self.stroke("line", a, b, name=name)))
        yield from self.screenshot(
            "41-lines-drawn", "the lines drawn", lines_state, drawn=drawn, truth=truth, origin=origin
        )
        # Mode Reference: a drag along X on the front wall's base.
        yield from self.tool_mode("REFERENCE")
        ends = [sample_pixel(p) for p in REFERENCE_ENDS]
        reference = yield from self.stroke("reference", ends[0], ends[1])
        yield from self.screenshot(
            "42-reference", "the reference distance", lines_state, reference_drag=reference
        )
        # Back in the Photo Match tab: the reference's length typed (the field is under the lines).
        geo = Geometry()
        yield from self.click_tab(window(), geo.ui, "tabs-lines-match")
        # From the bottom (under the result box), up a screenful at a time until the field shows.
        yield from self.scroll_sidebar(200)
        for _ in range(6):
            at = yield from self.field("reference.length", "wcol_num", required=False)
            if at is not None:
                break
            yield from self.scroll_sidebar(-15)
        check(at is not None, "no Length field (reference.length) in the Photo Match tab")
        yield from self.click_still(at)
        yield 0.3
        yield from command(f"key {at[0]} {at[1]} ctrl+a")
        yield from command(f"type {REFERENCE_LENGTH}")
        yield from command(f"key {at[0]} {at[1]} Return")
        yield from wait_until(
            lambda: photo_camera().photo_match.reference.length == float(REFERENCE_LENGTH), 5.0, "the length"
        )
        self.length_at = at
        yield from self.scroll_sidebar(-200)
        solve = yield from self.click_solve("Solve from the lines")
        yield from self.screenshot(
            "43-lines-solved", "solved from lines", lines_state, solve_click=solve, length_click=at
        )
        yield from self.scroll_sidebar(200)
        yield from self.screenshot("44-lines-result", "the result box", lines_state)

    def another_photo_match(self, what, tabs_shot):
        """New Photo Match with the sample's photo (its button, the path typed in the file browser);
        the photo given the window (Ctrl+Space) and fitted (Shift+Home); the Image Editor's Photo
        Match tab. Returns the new photo match."""
        before = {match_key(o) for o in photo_matches()}
        if not [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
            yield from self.scroll_sidebar(-200)  # New Photo Match is at the top of the 3D View's panel
        at = yield from self.button("bpy.ops.resect.new_photo_match()")
        yield from command(f"click {at[0]} {at[1]}")
        _, _, spot = yield from self.file_browser_open(PHOTO, f"New Photo Match {what}")
        yield from self.file_browser_accept(
            spot, "New Photo Match", lambda: {match_key(o) for o in photo_matches()} - before
        )
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"], 10.0, "an Image Editor"
        )
        yield from redraw("the new Image Editor")
        cam = photo_camera()
        fresh = match_key(cam) not in before and not cam.photo_match.points
        check(fresh, f"the new photo match is {cam.name!r}")
        # The photo given the window (Ctrl+Space), fitted (Shift+Home): worked on at about 1:1.
        spot = Geometry().spot()
        yield from command(f"key {spot[0]} {spot[1]} ctrl+space")
        yield from wait_until(lambda: len(window().screen.areas) == 1, 5.0, "Ctrl+Space to maximize")
        yield from redraw("maximized")
        spot = Geometry().spot()
        yield from command(f"key {spot[0]} {spot[1]} shift+Home")
        # The zoom that fits the photo (it may have been that already: the same photo shown before).
        yield from wait_until(fitted, 5.0, "Shift+Home to fit the photo")
        yield from self.click_tab(window(), Geometry().ui, tabs_shot)
        return cam

    def tool_mode(self, mode):
        """The Draw Lines tool's Mode chosen by a click in the Tool tab of the Image Editor's sidebar:
        its radio buttons found by their theme colour, clicked until the tool's mode reads `mode`
        (a click on an axis button only chooses the axis of new lines)."""
        geo = Geometry()
        yield from self.click_tab(window(), geo.ui, f"tabs-tool-{mode}", category="Tool")
        yield from redraw("the Tool tab")
        shot = f"radio-{self.result['probes']}"
        yield from command(f"grab {shot}")
        theme = bpy.context.preferences.themes[0].user_interface
        colour = [round(255 * c) for c in theme.wcol_radio.inner[:3]]
        points = button_rows(read_raw(shot), screen_box(window(), geo.ui), self.unit, colour, split=True)
        clicks = []
        for x, y in points[:8]:
            yield from self.click_still([x, y])
            with contextlib.suppress(FlowError):
                yield from wait_until(lambda: line_tool_mode() == mode, 1.0, f"the Mode {mode}")
            clicks.append([x, y, line_tool_mode()])
            if line_tool_mode() == mode:
                break
        check(line_tool_mode() == mode, f"no radio button of the Tool tab chose Mode {mode}: {clicks}")
        self.result.setdefault("mode_clicks", {})[mode] = clicks

    def stroke(self, kind, a, b, name=None):
        """A drag with the Draw Lines tool from photo pixel `a` to `b` (kind "line" or "reference"), or
        a click at `a` (kind "origin"); checks that it landed where the mouse was. Returns a record."""
        geo = Geometry()
        cam = photo_camera()
        pm = cam.photo_match
        handles = _addon("line_tool").handles(cam)

        def room(p):  # how far a press at screen point p is from the nearest handle
            return min((math.dist(geo.pixel_to_screen(*px), p) for _, px in handles), default=1e9)

        start = geo.pixel_to_screen(*a)
        end = start if b is None else geo.pixel_to_screen(*b)
        if kind == "line" and room(end) > room(start):  # a line is drawn from either end
            start, end, a, b = end, start, b, a
        x0, y0, x1, y1 = geo.visible()
        for p in (start, end):
            rx, ry = p[0] - geo.region.x, screen_height() - 1 - p[1] - geo.region.y
            check(x0 + 5 < rx < x1 - 5 and y0 + 5 < ry < y1 - 5, f"{kind} {name} at {p} is off the editor")
        # A press on (or near) a handle would drag that handle instead.
        near = [k for k, px in handles if math.dist(geo.pixel_to_screen(*px), start) < GRAB_RADIUS + 4]
        check(not near, f"the {kind} {name} would start on the handles {near}")
        expected_a = geo.screen_to_pixel(*start)
        expected_b = geo.screen_to_pixel(*end)
        count = len(pm.lines)
        if kind == "origin":
            yield from self.click_still(start)

            def done():
                ref = photo_camera().photo_match.reference
                return ref.use_origin and math.dist(ref.origin, expected_a) < 0.01
        else:
            # The press, held until the tool has started the line there (moves sent with the press
            # could reach Blender before it and start the line further on), then the mouse moved in
            # five steps and released.
            yield from command(f"down {start[0]} {start[1]}")

            def pressed():
                pm = photo_camera().photo_match
                if kind == "reference":
                    return pm.reference.use_distance and math.dist(pm.reference.point_a, expected_a) < 0.01
                return len(pm.lines) == count + 1 and math.dist(pm.lines[-1].endpoint_a, expected_a) < 0.01

            yield from wait_until(pressed, 10.0, f"the press to start the {kind} {name}")
            for k in range(1, 6):
                x, y = (round(start[i] + (end[i] - start[i]) * k / 5) for i in range(2))
                yield from command(f"move {x} {y}")
                yield 0.03
            yield from command(f"up {end[0]} {end[1]}")

            def done():
                pm = photo_camera().photo_match
                if kind == "reference":
                    ref = pm.reference
                    return ref.use_distance and math.dist(ref.point_b, expected_b) < 0.01
                return len(pm.lines) == count + 1 and math.dist(pm.lines[-1].endpoint_b, expected_b) < 0.01

        yield from wait_until(done, 10.0, f"the {kind} {name} drawn")
        yield 0.3  # the release
        pm = photo_camera().photo_match
        if kind == "line":
            line = pm.lines[-1]
            got = [list(line.endpoint_a), list(line.endpoint_b)]
            check(line.direction == pm.new_line_direction, f"line {line.name} along {line.direction}")
        elif kind == "reference":
            got = [list(pm.reference.point_a), list(pm.reference.point_b)]
        else:
            got = [list(pm.reference.origin)]
        return {
            "kind": kind,
            "name": name,
            "screen": [start, end],
            "expected": [expected_a, expected_b][: len(got)],
            "got": got,
            "true": [list(a)] + ([list(b)] if b is not None else []),
        }

    # --- Phase: Bake Photo Texture on the sample's walls --------------------------------------------

    def bake_texture(self):
        """After Project Photo's undo: Bake Texture (beside Project Photo), its dialog's OK by Return;
        the baked texture read back where the view sees the walls; Ctrl+Z.
        -> 45-bake-dialog, 46-texture-baked, 47-bake-undone"""
        check(active_name() == "Walls", f"the active object is {active_name()!r}, not the walls")
        _, ui = self.sidebar()
        at = yield from self.button(
            "bpy.ops.resect.bake_photo_texture()", side="right", near=screen_box(window(), ui)[3]
        )
        before = bake_state()
        yield from self.click_still(at)
        yield 1.0  # the dialog (Size, Photos, OK) opens under the mouse
        yield from self.screenshot("45-bake-dialog", "the bake dialog", bake_state, bake_click=at)
        yield from command(f"key {at[0]} {at[1]} Return")  # the dialog's default button: OK
        yield from wait_until(baked, 120.0, "Bake Photo Texture")
        cam = bpy.context.scene.camera
        samples = wall_samples(cam, list(cam.photo_match.image.size))
        yield from self.screenshot(
            "46-texture-baked",
            "the texture baked",
            bake_state,
            before=before,
            samples=samples,
            texels=baked_texels(cam, samples),
        )
        x, y = self.view3d_spot()
        yield from command(f"key {x} {y} ctrl+z")
        yield from wait_until(lambda: not baked(), 10.0, "Ctrl+Z to undo the bake")
        yield from self.screenshot("47-bake-undone", "the bake undone", bake_state, undo_at=[x, y])

    # --- Phase: the lines' photo match after Ctrl+S and Ctrl+O ----------------------------------

    def lines_reopen(self):
        """Ctrl+S, Ctrl+O and the same file: the drawn lines, origin and reference are back; Solve
        gives the same camera.                           -> 48-lines-reopened, 49-lines-solved-again"""
        saved = lines_state()
        yield from self.open_file(SAMPLE, Geometry().spot())
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"] and photo_matches(),
            10.0,
            "the photo's editor reopened",
        )
        yield from self.screenshot("48-lines-reopened", "the lines reopened", lines_state, saved=saved)
        yield from self.scroll_sidebar(-200)
        solve = yield from self.click_solve("Solve after reopening", or_error=True)
        yield from self.screenshot(
            "49-lines-solved-again", "solved again", lines_state, solve_click=solve, saved=saved
        )

    # --- Phase: the block reopened, solved again, exported, a tie point measured -----------------

    def left_out_of_block(self):
        """A click on the checkbox left of a photo's row unticks In Block; Solve Block leaves that photo
        out and says so in the reports; a click ticks it again.
        -> 51a-left-out-of-block, 51b-left-out-reports"""
        # Ctrl+Shift+C copies the path from the object: the checkbox nearest the last row's height.
        near = self.solve_block_at[1] - self.unit
        box_at = yield from self.find_prop("photo_match.in_block", 0.095, near=near)
        yield from command(f"click {box_at[0]} {box_at[1]}")
        unticked = lambda: [c.name for c in photo_matches() if not c.photo_match.in_block]  # noqa: E731
        yield from wait_until(lambda: len(unticked()) == 1, 5.0, "In Block unticked")
        name = unticked()[0]  # the photo of the row clicked
        cam = lambda: bpy.context.scene.objects[name]  # noqa: E731 (looked up afresh after an undo push)
        before = block_state()
        other = next(c.name for c in photo_matches() if c.name != name)
        stored = bpy.context.scene.objects[other].photo_match.result_json
        at = yield from self.button("bpy.ops.resect.solve_block()", side="right", near=self.solve_block_at[1])
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(
            lambda: bpy.context.scene.objects[other].photo_match.result_json != stored,
            30.0,
            "Solve Block with a photo left out",
        )
        yield from redraw("solved without it")
        yield from self.screenshot(
            "51a-left-out-of-block",
            "Solve Block with In Block unticked on a photo",
            block_state,
            before=before,
            left_out=name,
            checkbox_click=box_at,
            sidebar_box=screen_box(*self.sidebar()),
            solve_block_click=at,
        )
        wanted = f"Left out (In Block off): {name}"
        yield from self.reports_shot("51b-left-out-reports", "the photo left out, in the Info editor", wanted)
        yield from command(f"click {box_at[0]} {box_at[1]}")
        yield from wait_until(lambda: cam().photo_match.in_block, 5.0, "In Block ticked again")

    def block_again(self):
        """Ctrl+O the block sample saved by the block phase; Solve Block again (the same cameras);
        Export Block to COLMAP and to an ODM GCP list through the file browser; a new tie point
        picked in two photos and Measure Tie Points; Ctrl+Z.
        -> 50-block-reopened, 51-block-solved-again, 52-colmap-exported, 53-gcp-browser,
           54-gcp-refused, 55-tie2-second-photo, 56-tie-measured, 57-measure-undone"""
        if [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
            spot = Geometry().spot()
        else:
            spot = self.view3d_spot()
        yield from self.open_file(BLOCK, spot)
        yield from wait_until(photo_matches, 10.0, "the block reopened")
        yield from self.screenshot("50-block-reopened", "the block reopened", block_state)
        reopened = block_state()
        near = getattr(self, "solve_block_at", [0, None])[1]
        at = yield from self.button("bpy.ops.resect.solve_block()", side="right", near=near)
        self.solve_block_at = at
        last = last_operator()
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(
            lambda: last_operator() == "RESECT_OT_solve_block" and last != last_operator(),
            30.0,
            "Solve Block after reopening",
        )
        yield from redraw("solved again")
        yield from self.screenshot(
            "51-block-solved-again", "Solve Block again", block_state, before=reopened, solve_block_click=at
        )
        yield from self.left_out_of_block()
        # Export Block to COLMAP: the COLMAP button under Measure Tie Points, a folder name typed.
        at = yield from self.button(
            "bpy.ops.resect.export_block_colmap()", near=self.solve_block_at[1] + 2 * self.unit
        )
        yield from command(f"click {at[0]} {at[1]}")
        name_at = yield from self.file_browser_save(SAVED, COLMAP_EXPORT, "Export Block to COLMAP")
        folder = os.path.join(SAVED, COLMAP_EXPORT)
        yield from self.file_browser_accept(
            name_at, "Export Block to COLMAP", lambda: os.path.isfile(os.path.join(folder, "points3D.txt"))
        )
        yield from self.screenshot(
            "52-colmap-exported", "exported to COLMAP", export_state, export_click=at, folder=folder
        )
        # Export GCP List: the coordinate system typed in the browser's options, then the file name.
        at = yield from self.button("bpy.ops.resect.export_gcp_list()", side="right", near=at[1])
        yield from command(f"click {at[0]} {at[1]}")
        win, area = yield from wait_until(file_browser, 10.0, "the GCP List's file browser")
        yield from redraw("the GCP List's file browser")
        props = find_region(area, "TOOL_PROPS")
        check(props.width > 1, "the file browser shows no options region (TOOL_PROPS)")
        shot = f"gcp-options-{self.result['probes']}"
        yield from command(f"grab {shot}")
        theme = bpy.context.preferences.themes[0].user_interface
        colour = [round(255 * c) for c in theme.wcol_text.inner[:3]]
        fields = button_rows(read_raw(shot), screen_box(win, props), self.unit, colour)
        check(fields, f"no text field in the file browser's options {screen_box(win, props)}")
        operator = area.spaces.active.active_operator
        crs_at = list(fields[0])
        yield from self.click_still(crs_at)  # a click on a text field edits it
        yield 0.3
        yield from command(f"type {GCP_CRS}")
        yield from command(f"key {crs_at[0]} {crs_at[1]} Return")
        yield from wait_until(lambda: operator.crs == GCP_CRS, 5.0, "the coordinate system typed")
        name_at = yield from self.file_browser_save(SAVED, GCP_NAME, "Export GCP List", fb=(win, area))
        yield from redraw("the GCP List's name typed")
        yield from self.screenshot(
            "53-gcp-browser",
            "the GCP List's file browser",
            export_state,
            crs_click=crs_at,
            operator=operator.bl_idname,
            crs=operator.crs,
        )
        # The block sample's control points have blanks in their names, which ODM cannot read: the
        # export refuses (one report) and writes nothing.
        yield from self.file_browser_accept(name_at, "Export GCP List", lambda: file_browser() is None)
        yield 1.0  # the report shows under the mouse
        yield from self.screenshot(
            "54-gcp-refused",
            "the GCP List refused",
            export_state,
            export_click=at,
            gcp_written=os.path.exists(os.path.join(SAVED, GCP_NAME)),
        )
        # A new tie point in two photos, then Measure Tie Points with the cameras held.
        yield from self.show_photo(TIE_PHOTOS[0], None)
        names = {o.name for o in bpy.context.scene.objects}
        new_at = yield from self.button(
            "bpy.ops.resect.new_tie_point()",
            side="right",
            split=True,
            near=getattr(self, "new_tie_at", [0, None])[1],
        )
        yield from command(f"click {new_at[0]} {new_at[1]}")
        new = yield from wait_until(
            lambda: sorted({o.name for o in bpy.context.scene.objects} - names), 10.0, "New Tie Point"
        )
        tie2 = new[0]
        self.new_tie_at = new_at
        yield from self.pick(None, tie2, true_pixel(TIE_PHOTOS[0], TIE2_WORLD))
        yield from self.show_photo(TIE_PHOTOS[1], None)
        yield from self.choose_by_filter(tie2)
        yield from self.pick(
            "55-tie2-second-photo",
            tie2,
            true_pixel(TIE_PHOTOS[1], TIE2_WORLD),
            state=lambda: block_state() | {"tie2": tie_state(tie2)},
        )
        before = block_state() | {"tie2": tie_state(tie2)}
        at = yield from self.button(
            "bpy.ops.resect.measure_tie_points()", near=self.solve_block_at[1] + self.unit
        )
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(lambda: tie_state(tie2)["placed"], 20.0, "Measure Tie Points")
        yield from redraw("measured")
        yield from self.screenshot(
            "56-tie-measured",
            "the new tie point measured",
            lambda: block_state() | {"tie2": tie_state(tie2)},
            measure_click=at,
            before=before,
        )
        yield from command(f"key {at[0]} {at[1]} ctrl+z")
        yield from wait_until(lambda: not tie_state(tie2)["placed"], 10.0, "Ctrl+Z to undo Measure")
        yield from redraw("measure undone")
        yield from self.screenshot(
            "57-measure-undone", "Measure undone", lambda: block_state() | {"tie2": tie_state(tie2)}
        )

    def file_browser_save(self, folder, name, what, fb=None):
        """In a file browser to save into: Ctrl+L and the folder typed, then a click on the file name
        field, the name typed. Returns the screen point of the name field."""
        win, area = fb or (yield from wait_until(file_browser, 10.0, f"the file browser ({what})"))
        yield from redraw(f"the file browser ({what})")
        x, y = [round(v) for v in to_screen(win, find_region(area, "WINDOW"), 200, 200)]
        yield from command(f"key {x} {y} ctrl+l")
        yield 0.3
        yield from command(f"type {folder}/")
        yield from command(f"key {x} {y} Return")
        params = area.spaces.active.params
        yield from wait_until(
            lambda: os.path.normpath(params.directory.decode()) == os.path.normpath(folder),
            10.0,
            f"the folder ({what})",
        )
        execute = find_region(area, "EXECUTE")
        fx, fy = [round(v) for v in to_screen(win, execute, execute.width * 0.3, execute.height / 2)]
        yield from command(f"click {fx} {fy}")  # a click on a text field edits it
        yield 0.3
        yield from command(f"key {fx} {fy} ctrl+a")
        yield from command(f"type {name}")
        yield from command(f"key {fx} {fy} Return")
        yield from wait_until(lambda: params.filename == name, 10.0, f"the file name ({what})")
        return [fx, fy]

    # --- Phase: Project Photo on a selection with a mesh that has no faces -----------------------

    def open_sample_with_a_3d_view(self, path=SAMPLE):
        """Ctrl+S, Ctrl+O and the sample's path (or another copy's); the screen as it was saved, given
        back its 3D View (Ctrl+Space over a maximized photo), the Photo Match panel in a sidebar (N
        when none is)."""
        if [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
            spot = Geometry().spot()
        else:
            spot = self.view3d_spot()
        yield from self.open_file(path, spot)
        if len(window().screen.areas) == 1 and window().screen.areas[0].type == "IMAGE_EDITOR":
            spot = Geometry().spot()
            yield from command(f"key {spot[0]} {spot[1]} ctrl+space")
            yield from wait_until(lambda: len(window().screen.areas) > 1, 5.0, "Ctrl+Space to restore")
            yield from redraw("the layout back")
        editors = [a.type for a in window().screen.areas]
        if "IMAGE_EDITOR" not in editors and not find_area("VIEW_3D").spaces.active.show_region_ui:
            yield from self.open_sidebar(None)

    def add_by_search(self, word, name, what, shot=None):
        """Shift+A over the middle of the 3D View, `word` typed in the Add menu's search (the menu
        screenshot as `shot`, if given), Return: it must add the one object `name`. Returns the
        mouse's x, y and the new objects' names."""
        x, y = self.view3d_spot(0.5, 0.5)
        before = set(bpy.context.scene.objects.keys())
        yield from command(f"move {x} {y}")
        yield 0.3
        yield from command(f"key {x} {y} shift+a")
        yield 0.8
        yield from command(f"type {word}")
        yield 0.8
        if shot:
            yield from command(f"shot {shot}")
        yield from command(f"key {x} {y} Return")
        new = yield from wait_until(
            lambda: sorted(set(bpy.context.scene.objects.keys()) - before), 10.0, what
        )
        check(new == [name], f"the Add menu's search for {word!r} added {new}")
        return x, y, new

    def project_faceless(self):
        """The sample reopened; Add > Mesh > Circle (Shift+A over the 3D View, "circle" typed in the
        menu's search, Return): edges only; A selects everything; Project Photo: every mesh with
        faces shows the photo, the circle is left out, and the Info editor (the Scripting workspace,
        reached by Ctrl+Page Up) lists the warning: A and Ctrl+C there copy it.
        -> 65-circle-added, 66-faceless-projected, 67-faceless-warning"""
        yield from self.open_sample_with_a_3d_view()
        if not photo_camera().photo_match.has_result:  # PR_GUI_PHASES: the sample as shipped
            yield from self.click_solve("Solve the sample")
        x, y, new = yield from self.add_by_search(
            "circle", FACELESS, "Add > Mesh > Circle", "65a-add-menu-search"
        )
        yield from command(f"move {x} {y + 20}")
        yield 0.3
        yield from command(f"key {x} {y + 20} a")
        yield from wait_until(
            lambda: all(o.select_get() for o in bpy.context.scene.objects if o.visible_get()),
            5.0,
            "A to select all",
        )
        yield from self.screenshot(
            "65-circle-added",
            "a circle added, all selected",
            projection_state,
            add_at=[x, y],
            new_objects=new,
            mesh_counts={
                o.name: [len(o.data.vertices), len(o.data.edges), len(o.data.polygons)]
                for o in bpy.context.scene.objects
                if o.type == "MESH"
            },
        )
        yield from self.scroll_sidebar(200)  # Project Photo is at the bottom of the panel
        _, ui = self.sidebar()
        at = yield from self.button("bpy.ops.resect.project_photo()", near=screen_box(window(), ui)[3])
        with_faces = [o.name for o in bpy.context.scene.objects if o.type == "MESH" and o.data.polygons]

        def projected():
            objects = bpy.context.scene.objects
            return all(
                objects[n].material_slots
                and all(
                    s.material and s.material.name.startswith("Photo of") for s in objects[n].material_slots
                )
                for n in with_faces
            )

        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(projected, 60.0, "Project Photo with the circle selected")
        yield 1.0  # the reports in the status bar
        yield from self.screenshot(
            "66-faceless-projected",
            "projected, the circle left out",
            projection_state,
            project_click=at,
            status_bar=status_bar_box(),
            report_colours={k: theme_rgb("info", f"info_{k}") for k in ("warning", "info", "error")},
        )
        yield from self.reports_shot("67-faceless-warning", "the warning in the Info editor", LEFT_OUT)

    def copy_reports(self, wanted):
        """The Info editor of the Scripting workspace lists this session's reports: Ctrl+Page Up goes
        from the first workspace tab (Layout) round to the last (Scripting); A over the Info editor
        selects every report, Ctrl+C copies them, until the copy holds `wanted`. Returns (the copied
        lines, where the keys were pressed, the workspace to go back to with back_from_reports)."""
        here = window().workspace.name
        cx, cy = window().width // 2, screen_height() // 2
        yield from command(f"key {cx} {cy} ctrl+Page_Up")
        yield from wait_until(
            lambda: window().workspace.name == "Scripting", 10.0, f"Ctrl+Page Up from {here} to Scripting"
        )
        yield from redraw("the Scripting workspace")
        info = find_area("INFO")
        ix, iy = [round(v) for v in to_screen(window(), find_region(info, "WINDOW"), info.width // 2, 20)]
        yield from command(f"move {ix} {iy}")
        yield 0.3
        yield from command(f"key {ix} {iy} a")  # every report selected
        yield 0.3
        at_info, probes = yield from self.probe([(ix, iy)], lambda t: wanted in t, confirm=False)
        check(at_info is not None, f"Ctrl+C in the Info editor copied no '{wanted}': {probes}")
        copied = bpy.context.window_manager.clipboard
        yield from redraw("the reports selected")
        return copied.splitlines(), [ix, iy], here

    def reports_shot(self, name, what, wanted, last=None, **extra):
        """copy_reports until the copy holds `wanted`, the screenshot NAME of the Info editor with the
        copied lines (only the `last` ones, if given), then back_from_reports."""
        reports, info_at, here = yield from self.copy_reports(wanted)
        yield from self.screenshot(
            name,
            what,
            scene_state,
            reports=reports if last is None else reports[-last:],
            workspace=window().workspace.name,
            info_at=info_at,
            **extra,
        )
        yield from self.back_from_reports(here)

    def back_from_reports(self, here):
        """Ctrl+Page Down from the Scripting workspace back to `here` (copy_reports' first one)."""
        cx, cy = window().width // 2, screen_height() // 2
        yield from command(f"key {cx} {cy} ctrl+Page_Down")
        yield from wait_until(lambda: window().workspace.name == here, 10.0, f"Ctrl+Page Down back to {here}")
        yield from redraw(f"back in {here}")

    # --- Phase: pairs picked crosswise, the large-residual warning, saved and reopened -------------

    def crosswise(self):
        """A new photo match on the sample's photo, Live unticked; six points each clicked where the
        next one is in the photo; Solve: the panel warns that the residuals are large; Ctrl+S and
        Ctrl+O: the warning shown again; Solve again: the same warning.
        -> 68-crosswise-picked, 69-crosswise-solved, 70-crosswise-reopened, 71-crosswise-solved-again"""
        yield from self.scroll_sidebar(-200)  # New Photo Match at the top of the panel
        cam = yield from self.another_photo_match("to pick crosswise", "tabs-crosswise-image")
        solve = yield from self.button("bpy.ops.resect.solve()")
        live = yield from self.find_prop("photo_match.live_solve", 0.6, near=solve[1])
        yield from command(f"click {live[0]} {live[1]}")
        yield from wait_until(lambda: not photo_camera().photo_match.live_solve, 5.0, "the Live toggle")
        names = sorted(self.truth)[:CROSSWISE]  # the tool's "next" order: the unpaired points by name
        for i, name in enumerate(names):
            shown = _addon("control_list").next_control_point(bpy.context, photo_camera()).name
            check(shown == name, f"the header names {shown!r}, not {name!r}")
            yield from self.pick(None, name, self.truth[names[(i + 1) % len(names)]], record=False)
        yield from self.screenshot(
            "68-crosswise-picked", "picked crosswise", crosswise=names, messages=panel_messages()
        )
        self.large_camera = cam.name
        yield from self.click_solve("Solve the crosswise pairs")
        _, ui = self.sidebar()
        result = json.loads(photo_camera().photo_match.result_json)
        yield from self.screenshot(
            "69-crosswise-solved",
            "the large-residual warning",
            solve_click=solve,
            messages=panel_messages(),
            warning_lines=[panel_lines(_addon("ui").px_words(w), ui) for w in result["warnings"]],
        )
        saved = editor_state()
        yield from self.open_file(bpy.data.filepath, Geometry().spot())
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"] and photo_matches(),
            10.0,
            "the photo's editor reopened",
        )
        yield from self.screenshot(
            "70-crosswise-reopened", "reopened", saved=saved, messages=panel_messages(), loads=_loads["n"]
        )
        yield from self.scroll_sidebar(-200)
        again = yield from self.click_solve("Solve the crosswise pairs after reopening")
        yield from self.screenshot(
            "71-crosswise-solved-again", "solved again", solve_click=again, messages=panel_messages()
        )

    # --- Phase: File > New, then File > Import of an fSpy project and of a COLMAP model -----------

    def imports(self):
        """Ctrl+S; File > New > General; File > Import > fSpy Project, the path typed; File > Import >
        COLMAP Model, the path typed; Ctrl+Z and Ctrl+Shift+Z.
        -> 58-new-file, 59-fspy-browser, 60-fspy-imported, 61-colmap-browser, 62-colmap-imported,
           63-colmap-undone, 64-colmap-redone"""
        if bpy.data.filepath:
            x, y = (
                self.view3d_spot()
                if [a for a in window().screen.areas if a.type == "VIEW_3D"]
                else (Geometry().spot())
            )
            yield from command(f"key {x} {y} ctrl+s")
            yield from wait_until(lambda: not bpy.data.is_dirty, 10.0, "Ctrl+S to save")
        loads = _loads["n"]
        menu = yield from self.file_menu(["n", "g"])  # New (its accelerator), then General
        yield from wait_until(lambda: _loads["n"] > loads, 20.0, "File > New > General")
        yield from wait_until(lambda: not bpy.data.filepath and not photo_matches(), 10.0, "a new file")
        yield 0.5
        yield from self.screenshot("58-new-file", "a new file", scene_state, menu=menu)
        # File > Import (its accelerator M: I is Save Incremental's): ours are the submenu's last two
        # entries (the add-on appends them): Up from the bottom, Return; the file browser's operator
        # says which it opened.
        menu = yield from self.file_menu(["m", "Up", "Return"])
        win, area, spot = yield from self.file_browser_open(FSPY, "Import fSpy Project")
        operator = area.spaces.active.active_operator.bl_idname
        yield from self.screenshot(
            "59-fspy-browser", "the fSpy file typed", scene_state, menu=menu, operator=operator
        )
        yield from self.file_browser_accept(spot, "Import fSpy Project", photo_matches)
        yield from wait_until(
            lambda: (
                [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]
                and photo_camera().photo_match.has_result
            ),
            20.0,
            "the fSpy photo shown and solved",
        )
        yield from redraw("fSpy imported")
        self.fspy_camera = photo_camera().name
        yield from self.screenshot("60-fspy-imported", "fSpy imported", lines_state)
        menu = yield from self.file_menu(["m", "Up", "Up", "Return"])
        win, area, spot = yield from self.file_browser_open(COLMAP_MODEL, "Import COLMAP Model")
        operator = area.spaces.active.active_operator.bl_idname
        yield from self.screenshot(
            "61-colmap-browser", "the COLMAP model typed", scene_state, menu=menu, operator=operator
        )
        yield from self.file_browser_accept(spot, "Import COLMAP Model", lambda: len(photo_matches()) > 1)
        yield from redraw("COLMAP imported")
        yield from self.screenshot("62-colmap-imported", "COLMAP imported", colmap_state)
        x, y = self.view3d_spot()
        yield from command(f"key {x} {y} ctrl+z")
        yield from wait_until(lambda: len(photo_matches()) == 1, 10.0, "Ctrl+Z to undo the import")
        yield from self.screenshot("63-colmap-undone", "the import undone", colmap_state, keys_at=[x, y])
        yield from command(f"key {x} {y} ctrl+shift+z")
        yield from wait_until(lambda: len(photo_matches()) > 1, 10.0, "Ctrl+Shift+Z to redo it")
        yield from redraw("redone")
        yield from self.screenshot("64-colmap-redone", "the import redone", colmap_state, keys_at=[x, y])

    # --- Phase: a photo match linked from a library ------------------------------------------------

    def linked(self):
        """File > Link (a click on File, L), the saved walkthrough's Object folder typed in the file
        browser and the camera's name typed, Return: its photo match linked into the new file; a
        click on its row shows its photo; a click on the photo and Tab pair and choose nothing: what
        would change it is greyed out, for the reason its poll gives.
        -> 72-link-browser, 73-linked, 74-linked-greyed"""
        menu = yield from self.file_menu(["l"])
        win, area = yield from wait_until(file_browser, 10.0, "File > Link's file browser")
        operator = area.spaces.active.active_operator.bl_idname
        check(operator == "WM_OT_link", f"File, L opened {operator}, not File > Link")
        folder = os.path.join(SAVED, SAVE_NAME, "Object")
        name_at = yield from self.file_browser_save(folder, LINKED, "File > Link", fb=(win, area))
        yield from redraw("the camera's name typed")
        yield from self.screenshot(
            "72-link-browser", "File > Link", scene_state, menu=menu, operator=operator, folder=folder
        )

        def linked_in():
            obj = bpy.context.scene.objects.get(LINKED)
            return obj is not None and obj.library is not None

        yield from self.file_browser_accept(name_at, "File > Link", linked_in)
        yield from redraw("linked")
        # The Image Editor (empty since the COLMAP import's undo) was at its Tool tab.
        ui = find_region(find_area("IMAGE_EDITOR"), "UI")
        yield from self.click_tab(window(), ui, "tabs-linked-image")
        yield from self.show_photo(LINKED, None)
        cam = photo_camera()
        messages = panel_messages()
        # The panel's line for a linked photo match (the library icon), as wide as it is drawn.
        line = next((text for icon, text in messages if icon == "LIBRARY_DATA_DIRECT"), "")
        yield from self.screenshot(
            "73-linked",
            "the linked photo match shown",
            library=cam.library.name if cam.library else None,
            linked_note=_addon("state").linked_note(cam),
            polls=self.greyed_polls(),
            messages=messages,
            linked_line=panel_lines(line, Geometry().ui),
        )
        # Real input on it: a click on the photo (the picking tool) and Tab (the next point).
        before = editor_state()
        geo = Geometry()
        x0, y0, x1, y1 = geo.visible()
        click = [round(v) for v in to_screen(window(), geo.region, (x0 + x1) / 2, (y0 + y1) / 2)]
        yield from command(f"move {click[0]} {click[1]}")
        yield 0.3
        yield from command(f"click {click[0]} {click[1]}")
        yield from command(f"key {click[0]} {click[1]} Tab")
        yield 1.5  # what would have happened has
        yield from self.screenshot(
            "74-linked-greyed",
            "nothing changed",
            before=before,
            click=click,
            linked_note=_addon("state").linked_note(photo_camera()),
            polls=self.greyed_polls(),
        )

    def greyed_polls(self):
        """The polls of the buttons and the picking tool that would change the active photo match, read
        where they are drawn: the Image Editor's sidebar and its photo."""
        geo = Geometry()
        polls = {}
        with bpy.context.temp_override(window=window(), area=geo.area, region=geo.ui):
            for name in GREYED:
                polls[name] = getattr(bpy.ops.resect, name).poll()
        with bpy.context.temp_override(window=window(), area=geo.area, region=geo.region):
            polls["pick_point"] = bpy.ops.resect.pick_point.poll()
            polls["solve"] = bpy.ops.resect.solve.poll()
        return polls

    # --- Phase: File > Import of a COLMAP binary model --------------------------------------------

    def colmap_binary(self):
        """File, M, Up, Up, Return: Import COLMAP Model; the binary model's cameras.bin typed; Return:
        its images as photo matches beside the ones there; saved under a typed name, reopened.
        -> 75-colmap-binary-browser, 76-colmap-binary-imported, 77-colmap-binary-reopened"""
        before = sorted(c.name for c in photo_matches())
        menu = yield from self.file_menu(["m", "Up", "Up", "Return"])
        win, area, spot = yield from self.file_browser_open(COLMAP_BINARY, "Import COLMAP Model (binary)")
        operator = area.spaces.active.active_operator.bl_idname
        yield from self.screenshot(
            "75-colmap-binary-browser", "the binary model typed", scene_state, menu=menu, operator=operator
        )
        yield from self.file_browser_accept(
            spot, "Import COLMAP Model (binary)", lambda: len(photo_matches()) > len(before)
        )
        yield from redraw("the binary model imported")
        yield from self.screenshot(
            "76-colmap-binary-imported",
            "the binary model imported",
            colmap_state,
            before=before,
            loads=_loads["n"],
        )
        yield from self.save_and_reopen("the binary model's photo matches")
        yield from self.screenshot(
            "77-colmap-binary-reopened", "the binary model reopened", colmap_state, loads=_loads["n"]
        )

    def save_and_reopen(self, what):
        """Ctrl+S: a file without a name (since File > New) gets the file browser, the folder and
        IMPORTS_NAME typed, Return; then Ctrl+S, Ctrl+O and its path typed, Return (open_file): the
        file read back from disk. The mouse over the 3D View (or the photo when it has the window)."""
        views = [a for a in window().screen.areas if a.type == "VIEW_3D"]
        spot = self.view3d_spot() if views else Geometry().spot()
        if not bpy.data.filepath:
            path = os.path.join(SAVED, IMPORTS_NAME)
            yield from command(f"key {spot[0]} {spot[1]} ctrl+s")
            at = yield from self.file_browser_save(SAVED, IMPORTS_NAME, f"Save {what}")
            yield from self.file_browser_accept(
                at, f"Save {what}", lambda: bpy.data.filepath == path and not bpy.data.is_dirty
            )
        loads = _loads["n"]
        yield from self.open_file(bpy.data.filepath, spot)
        check(_loads["n"] > loads, f"{what}: the file was not read again")

    def save_and_reopen_photo(self, what):
        """save_and_reopen, then the wait for the reopened file's Image Editor and photo matches."""
        yield from self.save_and_reopen(what)
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"] and photo_matches(),
            10.0,
            f"{what}: the photo's editor reopened",
        )

    # --- Phase: Import Control Points of a PNEZD file with North First ticked ------------------------

    def north_first(self):
        """The sidebar's Import (control points); a PNEZD file typed; a click on North First in the file
        browser's options; Return: the points read east first; Ctrl+S and Ctrl+O: reopened.
        -> 78-north-first-ticked, 79-north-first-imported, 80-north-first-reopened"""
        yield from self.panel_shown()
        at = yield from self.button("bpy.ops.resect.import_control_points()")
        yield from command(f"click {at[0]} {at[1]}")
        win, area, spot = yield from self.file_browser_open(PNEZD_CSV, "Import Control Points (PNEZD)")
        operator = area.spaces.active.active_operator
        props = find_region(area, "TOOL_PROPS")
        check(props.width > 1, "the file browser shows no options region (TOOL_PROPS)")
        shot = f"north-first-options-{self.result['probes']}"
        yield from command(f"grab {shot}")
        # The options hold one checkbox, North First: the pixels of an unticked checkbox's colour.
        import numpy as np

        left, top, right, bottom = screen_box(win, props)
        box = read_raw(shot)[top:bottom, left:right]
        colour = [
            round(255 * c) for c in bpy.context.preferences.themes[0].user_interface.wcol_option.inner[:3]
        ]
        ys, xs = np.nonzero(abs(box - np.array(colour)).max(axis=2) <= 1)
        check(len(xs) > 20, f"no checkbox in the file browser's options {screen_box(win, props)}")
        tick_at = [left + int(np.median(xs)), top + int(np.median(ys))]
        ticked_before = operator.north_first
        yield from self.click_still(tick_at)
        yield from wait_until(lambda: operator.north_first, 5.0, "a click on North First")
        yield from self.screenshot(
            "78-north-first-ticked",
            "North First ticked",
            scene_state,
            button=at,
            tick_at=tick_at,
            ticked_before=ticked_before,
            operator=operator.bl_idname,
        )
        before = set(scene_state()["control_points"])
        yield from self.file_browser_accept(
            spot, "Import Control Points (PNEZD)", lambda: set(scene_state()["control_points"]) > before
        )
        yield from self.screenshot(
            "79-north-first-imported",
            "the PNEZD file imported",
            controls_state,
            before=sorted(before),
            loads=_loads["n"],
        )
        yield from self.save_and_reopen("the imported control points")  # the name colmap_binary gave
        yield from self.screenshot(
            "80-north-first-reopened", "the control points reopened", controls_state, loads=_loads["n"]
        )

    def panel_shown(self):
        """The Photo Match panel in a sidebar: the Image Editor's, else the 3D View's (N and its tab
        when it is closed: PR_GUI_PHASES, from the empty scene)."""
        if not [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"]:
            view = find_area("VIEW_3D")
            if not view.spaces.active.show_region_ui:
                yield from self.open_sidebar(shot=None)

    def close_reports_popup(self):
        """Blender shows the warnings of an operator run from the file browser in a popup ("Report:
        Warning") as well as in the status bar: Escape closes it (keys go to the popup wherever the
        mouse is)."""
        cx, cy = window().width // 2, screen_height() // 2
        yield from command(f"key {cx} {cy} Escape")
        yield 0.5

    # --- Phase: Import Control Points of a Leica GSI-16 file and of a Pix4D GCP file ---------------

    def survey_formats(self):
        """The sidebar's Import (control points): in the file browser the input folder's files that
        its filter shows (A selects them all), the GSI file's path typed, Return: its points, the
        measurement line left out with a note; Import again, a Pix4D GCP file typed: its points, its
        accuracies not used (a warning); the reports in the Info editor; Ctrl+S and Ctrl+O: reopened.
        -> 81-gsi-listed, 82-gsi-imported, 83-pix4d-imported, 84-survey-reports, 85-survey-reopened"""
        files = load_script(MAKE_USER_FILES)
        yield from self.panel_shown()
        at = yield from self.button("bpy.ops.resect.import_control_points()")
        yield from command(f"click {at[0]} {at[1]}")
        gsi = os.path.join(INPUT, files.GSI_NAME)
        win, area, spot = yield from self.file_browser_open(gsi, "Import Control Points (GSI)")
        params = area.spaces.active.params
        yield from command(f"key {spot[0]} {spot[1]} a")  # every file the list shows selected
        yield from wait_until(
            lambda: len(selected_files(win, area)) > 1, 5.0, "A to select the files the browser lists"
        )
        listed = selected_files(win, area)
        # A made another file the one named: the GSI file's path typed again.
        win, area, spot = yield from self.file_browser_open(gsi, "Import Control Points (GSI), again")
        yield from self.screenshot(
            "81-gsi-listed",
            "the files the filter lets through",
            scene_state,
            button=at,
            listed=listed,
            input_files=sorted(os.listdir(INPUT)),
            filter_glob=params.filter_glob,
            use_filter=params.use_filter,
            operator=area.spaces.active.active_operator.bl_idname,
        )
        before = set(scene_state()["control_points"])
        yield from self.file_browser_accept(
            spot,
            "Import Control Points (GSI)",
            lambda: set(files.GSI_POINTS) <= set(scene_state()["control_points"]),
        )
        yield 1.0  # the reports in the status bar
        yield from self.screenshot(
            "82-gsi-imported",
            "the GSI file imported",
            controls_state,
            before=sorted(before),
            status_bar=status_bar_box(),
        )
        yield from self.close_reports_popup()
        at = yield from self.button("bpy.ops.resect.import_control_points()", near=at[1])
        yield from command(f"click {at[0]} {at[1]}")
        pix4d = os.path.join(INPUT, files.PIX4D_NAME)
        _, _, spot = yield from self.file_browser_open(pix4d, "Import Control Points (Pix4D)")
        yield from self.file_browser_accept(
            spot,
            "Import Control Points (Pix4D)",
            lambda: set(files.PIX4D_POINTS) <= set(scene_state()["control_points"]),
        )
        yield 1.0
        yield from self.screenshot(
            "83-pix4d-imported", "the Pix4D file imported", controls_state, status_bar=status_bar_box()
        )
        yield from self.close_reports_popup()
        if [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"] and photo_matches():
            # The control-point list (a photo match's panel): Ctrl+C over each row from the top copies
            # its name, down to the last GSI point's.
            _, probes = yield from self.find_list_row(max(files.GSI_POINTS))
            self.result["survey_list_rows"] = [copied for _, _, copied in probes]
        yield from self.reports_shot(
            "84-survey-reports",
            "the imports' reports in the Info editor",
            "the sigmas of",
            last=12,
            list_rows=self.result.get("survey_list_rows"),
        )
        yield from self.save_and_reopen("the GSI and Pix4D control points")
        yield from self.screenshot(
            "85-survey-reopened", "the survey points reopened", controls_state, loads=_loads["n"]
        )

    # --- Phase: New Photo Match of a JPEG whose EXIF Orientation turns it -------------------------

    def turned_photo(self):
        """New Photo Match (its button, the path typed in the file browser) of a JPEG stored on its
        side with EXIF Orientation 6: Blender shows it as stored; the warning in the status bar and
        the Info editor, the note in the panel; Ctrl+S and Ctrl+O: the note shown again.
        -> 86-turned-photo, 87-turned-panel, 88-turned-reports, 89-turned-reopened"""
        files = load_script(MAKE_USER_FILES)
        yield from self.panel_shown()
        before = {o.name for o in photo_matches()}
        yield from self.scroll_sidebar(-200)  # New Photo Match is at the top of the panel
        at = yield from self.button("bpy.ops.resect.new_photo_match()")
        yield from command(f"click {at[0]} {at[1]}")
        path = os.path.join(INPUT, files.TURNED_NAME)
        _, _, spot = yield from self.file_browser_open(path, "New Photo Match (turned)")
        yield from self.file_browser_accept(
            spot, "New Photo Match (turned)", lambda: {o.name for o in photo_matches()} - before
        )
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"], 10.0, "an Image Editor"
        )
        yield from redraw("the turned photo's editor")
        cam = photo_camera()
        check(cam.name not in before, f"the scene camera is {cam.name!r}, not a new photo match")
        yield 1.0  # the reports in the status bar (for a few seconds) and in a popup
        yield from self.screenshot(
            "86-turned-photo",
            "the turned photo's match",
            lambda: editor_state() | turned_state(),
            button=at,
            before=sorted(before),
        )
        yield from self.close_reports_popup()
        geo = Geometry()
        if geo.ui.active_panel_category != CATEGORY:  # PR_GUI_PHASES: an Image Editor made for it
            yield from self.click_tab(window(), geo.ui, "tabs-turned-image")
        yield from self.screenshot(
            "87-turned-panel", "the panel's orientation note", lambda: editor_state() | turned_state()
        )
        yield from self.reports_shot(
            "88-turned-reports", "the orientation warning in the Info editor", "EXIF Orientation", last=8
        )
        yield from self.save_and_reopen_photo("the turned photo's match")
        yield from self.screenshot(
            "89-turned-reopened",
            "the turned photo's match reopened",
            lambda: editor_state() | turned_state(),
            loads=_loads["n"],
        )

    # --- Phase: Turn Upright, undone, redone, reopened ----------------------------------------------

    def turn_upright(self):
        """A click on the panel's Turn Upright (beside the orientation note): the photo replaced by
        its upright copy; Ctrl+Z on the button: on its side again; Ctrl+Shift+Z: upright; Ctrl+S and
        Ctrl+O: reopened.                     -> 90-upright, 91-upright-undone, 92-upright-reopened"""
        stored = tuple(photo_camera().photo_match.image.size)
        turned = (stored[1], stored[0])

        def size_is(wanted):
            return lambda: tuple(photo_camera().photo_match.image.size) == wanted

        at = yield from self.button("bpy.ops.resect.turn_upright()")
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(size_is(turned), 60.0, "a click on Turn Upright")
        yield from redraw("the upright photo")
        yield from self.screenshot(
            "90-upright",
            "the photo turned upright",
            lambda: editor_state() | upright_state(),
            button=at,
            stored=list(stored),
        )
        yield from command(f"key {at[0]} {at[1]} ctrl+z")
        yield from wait_until(size_is(stored), 10.0, "Ctrl+Z after Turn Upright")
        yield from redraw("the photo on its side again")
        yield from self.screenshot(
            "91-upright-undone", "Turn Upright undone", lambda: editor_state() | upright_state(), keys_at=at
        )
        yield from command(f"key {at[0]} {at[1]} ctrl+shift+z")
        yield from wait_until(size_is(turned), 10.0, "Ctrl+Shift+Z after the undo")
        yield from self.save_and_reopen_photo("the upright photo")
        yield from redraw("the upright photo reopened")
        yield from self.screenshot(
            "92-upright-reopened",
            "the upright photo reopened",
            lambda: editor_state() | upright_state(),
            loads=_loads["n"],
        )

    # --- Phase: image points removed by Ctrl+click, X and Delete; a line by Delete; each undone -----

    def remove_points(self):
        """A new photo match of the sample's photo, three points picked (three clicks); the mouse
        on one point at a time: Ctrl+click, X, Delete each removes the point under it, Ctrl+Z puts it
        back; then the Draw Lines tool, a line drawn, Delete on its middle removes it, Ctrl+Z.
        -> 93-points-picked, 94/95 Ctrl+click, 96/97 X, 98/100 Delete, 101-103 the line, 103a
        another line's drag cancelled by Escape"""
        yield from self.panel_shown()
        yield from self.another_photo_match("for removing points", "tabs-remove-image")
        if len(scene_state()["control_points"]) < 3:  # PR_GUI_PHASES: the empty scene has none
            at = yield from self.button("bpy.ops.resect.import_control_points()")
            yield from command(f"click {at[0]} {at[1]}")
            _, _, spot = yield from self.file_browser_open(CONTROL_CSV, "Import Control Points (remove)")
            yield from self.file_browser_accept(
                spot, "Import Control Points (remove)", lambda: len(scene_state()["control_points"]) >= 3
            )
        # Three points well apart in the photo (the sample's corners where the truth has them), each
        # for the control point the header names: which one does not matter here.
        spots = [self.truth[n] for n in REMOVE_AT]
        for true_pixel in spots:
            name = _addon("control_list").next_control_point(bpy.context, photo_camera()).name
            yield from self.pick(None, name, true_pixel, record=False)
        picked = yield from self.screenshot("93-points-picked", "three points picked", spots=spots)
        shots = (
            ("ctrl-click", "ctrlclick", "94-ctrl-click-removed", "95-ctrl-click-undone"),
            ("x", "x", "96-x-removed", "97-x-undone"),
            ("delete", "Delete", "98-delete-removed", "100-delete-undone"),
        )
        for (what, key, removed_shot, undone_shot), true_pixel in zip(shots, spots):
            geo = Geometry()
            at = geo.pixel_to_screen(*true_pixel)
            count = len(photo_camera().photo_match.points)
            yield from self.seen_at(at)  # the key goes to the point the mouse is on
            if key == "ctrlclick":
                yield from command(f"ctrlclick {at[0]} {at[1]}")
            else:
                yield from command(f"key {at[0]} {at[1]} {key}")
            yield from wait_until(
                lambda c=count: len(photo_camera().photo_match.points) == c - 1, 10.0, f"{what} to remove"
            )
            yield from self.screenshot(
                removed_shot, f"a point removed by {what}", key=what, at=at, operator=last_operator()
            )
            spot = geo.spot()
            yield from command(f"key {spot[0]} {spot[1]} ctrl+z")
            yield from wait_until(
                lambda c=count: len(photo_camera().photo_match.points) == c, 10.0, f"Ctrl+Z after {what}"
            )
            yield from self.screenshot(undone_shot, f"{what} undone", key=what, undo_at=spot)
        check(editor_state()["pairs"] == picked["pairs"], "the points after the undos are not as picked")
        # The Draw Lines tool: one line along an edge of the house, then Delete on its middle.
        geo = Geometry()
        yield from self.choose_tool(geo.area, LINE_TOOL, active_tool_id)
        if line_tool_mode() != "LINE":  # the mode an earlier phase left
            yield from self.tool_mode("LINE")
        ms = load_script(MAKE_SAMPLE)
        name, _, a, b = load_script(HOUSE_LINES).house_lines(ms)[0]
        drawn = yield from self.stroke("line", a, b, name=name)
        yield from self.screenshot("101-line-drawn", "a line drawn", lines_state, drawn=drawn)
        geo = Geometry()
        middle = geo.pixel_to_screen((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        count = len(photo_camera().photo_match.lines)
        yield from command(f"move {middle[0]} {middle[1]}")
        yield 0.5  # no hover operator to wait for: the key carries the mouse position
        yield from command(f"key {middle[0]} {middle[1]} Delete")
        yield from wait_until(
            lambda: len(photo_camera().photo_match.lines) == count - 1, 10.0, "Delete to remove the line"
        )
        yield from self.screenshot(
            "102-line-deleted", "the line deleted", lines_state, at=middle, operator=last_operator()
        )
        spot = geo.spot()
        yield from command(f"key {spot[0]} {spot[1]} ctrl+z")
        yield from wait_until(lambda: len(photo_camera().photo_match.lines) == count, 10.0, "Ctrl+Z")
        yield from self.screenshot("103-line-undone", "the line's deletion undone", lines_state, undo_at=spot)
        # A second line started and moved along, then Escape with the button held, the release, and
        # the mouse back where Ctrl+Z was pressed: no line added, the first as it was.
        lines = lines_state()["lines"]
        _, _, a, b = load_script(HOUSE_LINES).house_lines(ms)[1]
        a = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2]  # from the middle of an edge: off the corners' handles
        start, end = geo.pixel_to_screen(*a), geo.pixel_to_screen(*b)
        handles = _addon("line_tool").handles(photo_camera())
        near = [k for k, px in handles if math.dist(geo.pixel_to_screen(*px), start) < GRAB_RADIUS + 4]
        check(not near, f"the cancelled line would start on the handles {near}")
        yield from command(f"down {start[0]} {start[1]}")
        yield from wait_until(
            lambda: len(photo_camera().photo_match.lines) == count + 1, 10.0, "the press to start a line"
        )
        for k in range(1, 6):
            x, y = (round(start[i] + (end[i] - start[i]) * k / 5) for i in range(2))
            yield from command(f"move {x} {y}")
            yield 0.03
        pm = photo_camera().photo_match
        held = yield from wait_until(
            lambda: math.dist(pm.lines[-1].endpoint_b, a) > 10.0 and list(pm.lines[-1].endpoint_b),
            5.0,
            "the drag",
        )
        yield from command(f"key {end[0]} {end[1]} Escape")
        yield from wait_until(lambda: lines_state()["lines"] == lines, 5.0, "Escape to take the line back")
        yield from command(f"up {end[0]} {end[1]}")
        yield from command(f"move {spot[0]} {spot[1]}")
        yield 0.5
        yield from self.screenshot(
            "103a-line-cancelled",
            "a line's drag cancelled by Escape",
            lines_state,
            pressed_at=start,
            pressed_pixel=a,
            escape_at=end,
            held_end=held,
            lines_before=lines,
        )

    # --- Phases: the render frame, a photo match that is not the scene camera, a hidden moved point --

    def scene_states_sample(self):
        """The fresh copy of the sample opened (Ctrl+O) unless it is open, with a 3D View and the panel
        in a sidebar; Solve clicked if it has no result (the sample as shipped)."""
        if bpy.data.filepath != SCENE_STATES:
            yield from self.open_sample_with_a_3d_view(SCENE_STATES)
        if not photo_camera().photo_match.has_result:
            yield from self.click_solve("Solve the sample")

    def type_resolution_x(self, width):
        """Ctrl+Tab over the Properties editor until its Output tab shows; a click on Resolution X
        (found by its data path), the width typed, Return. Returns where it clicked."""
        area = find_area("PROPERTIES")
        space, region = area.spaces.active, find_region(area, "WINDOW")
        x, y = [round(v) for v in to_screen(window(), region, region.width // 2, region.height // 2)]
        for _ in range(20):  # the tabs, one Ctrl+Tab each, round to the first
            if space.context == "OUTPUT":
                break
            before = space.context
            yield from command(f"key {x} {y} ctrl+Tab")
            yield from wait_until(lambda b=before: space.context != b, 5.0, "Ctrl+Tab to the next tab")
        check(space.context == "OUTPUT", f"Ctrl+Tab never showed the Output tab (at {space.context})")
        yield from redraw("the Output tab")
        near = getattr(self, "resolution_at", [0, screen_box(window(), region)[1] + 2 * self.unit])[1]
        at = yield from self.find_prop("render.resolution_x", 0.7, near=near, timeout=1.0, region=region)
        self.resolution_at = at
        yield from self.click_still(at)  # a click (no drag) on a number field edits its text
        yield 0.3
        yield from command(f"key {at[0]} {at[1]} ctrl+a")
        yield from command(f"type {width}")
        yield from command(f"key {at[0]} {at[1]} Return")
        render = bpy.context.scene.render
        yield from wait_until(lambda: render.resolution_x == int(width), 5.0, f"Resolution X {width} typed")
        return at

    def use_photo_resolution(self, cam_name):
        """Generator: screen (x, y) of the panel's Use Photo Resolution for the photo match `cam_name`
        (an Activate Photo Match button: Ctrl+C copies its command with the camera's name)."""

        def wanted(text):
            return text.startswith("bpy.ops.resect.activate_photo_match(") and f'"{cam_name}"' in text

        return (yield from self.button(wanted))

    def photo_editor_ready(self):
        """After a photo match was activated from the 3D View's panel: the Image Editor it makes
        when the screen has none, its sidebar on the Photo Match tab (a click on it when not), the
        3D View's sidebar closed (N) to leave the view its room."""
        yield from wait_until(
            lambda: [a for a in window().screen.areas if a.type == "IMAGE_EDITOR"], 10.0, "an Image Editor"
        )
        yield from redraw("the photo's editor")
        geo = Geometry()
        if geo.ui.active_panel_category != CATEGORY:
            yield from self.click_tab(window(), geo.ui, f"tabs-frame-image-{self.result['probes']}")
        view, region = view3d_region()
        if view.spaces.active.show_region_ui:
            x, y = [round(v) for v in to_screen(window(), region, region.width // 3, region.height // 2)]
            yield from command(f"key {x} {y} n")
            yield from wait_until(lambda: not view.spaces.active.show_region_ui, 5.0, "N to close")
        yield from redraw("the photo's editor ready")

    def frame_note(self):
        """The fresh sample, solved; Resolution X typed in the Output properties: a narrower frame
        (a margin above and below the photo) gets no note, a wider one the panel's note that the
        photo does not line up; a click on its Use Photo Resolution: the photo's resolution, the
        note gone; Ctrl+Z: the typed width and the note back.
        -> 104-frame-solved, 105-margin-typed, 106-width-typed, 107-photo-resolution,
           108-resolution-undone"""
        yield from self.panel_shown()
        yield from self.scene_states_sample()
        yield from self.screenshot("104-frame-solved", "the sample solved", frame_state)
        typed = yield from self.type_resolution_x(MARGIN_WIDTH)
        yield from redraw("the narrower width typed")
        yield from self.screenshot("105-margin-typed", "no frame note", frame_state, typed_at=typed)
        typed = yield from self.type_resolution_x(FRAME_WIDTH)
        yield from redraw("the width typed")
        yield from self.screenshot("106-width-typed", "the frame note", frame_state, typed_at=typed)
        cam = photo_camera()
        size = tuple(cam.photo_match.image.size)
        render = bpy.context.scene.render
        at = yield from self.use_photo_resolution(cam.name)
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(
            lambda: (render.resolution_x, render.resolution_y) == size, 10.0, "Use Photo Resolution"
        )
        yield from self.photo_editor_ready()
        yield from self.screenshot("107-photo-resolution", "the photo's resolution", frame_state, button=at)
        yield from command(f"key {at[0]} {at[1]} ctrl+z")
        yield from wait_until(lambda: render.resolution_x == int(FRAME_WIDTH), 10.0, "Ctrl+Z")
        yield from self.screenshot("108-resolution-undone", "Ctrl+Z", frame_state, keys_at=at)

    def render_camera(self):
        """The user's own render camera: Shift+A over the 3D View, "camera" typed in the Add menu's
        search, Return; Ctrl+Numpad 0 makes it the scene camera; its width typed as Resolution X.
        Numpad 3 and Home show the photo match from the side, a click on it selects it; Solve: the
        resolution stays, the panel's note and the report say to activate it; a click on Use Photo
        Resolution activates it; Numpad 0: the photo lines up through it.
        -> 109-render-camera, 110-match-selected, 111-match-solved, 112-stays-report, 113-activated"""
        yield from self.panel_shown()
        yield from self.scene_states_sample()
        match = photo_camera().name
        x, y, new = yield from self.add_by_search("camera", RENDER_CAMERA, "Add > Camera")
        yield from command(f"key {x} {y} ctrl+KP_0")
        yield from wait_until(
            lambda: getattr(bpy.context.scene.camera, "name", None) == RENDER_CAMERA, 5.0, "Ctrl+Numpad 0"
        )
        typed = yield from self.type_resolution_x(RENDER_WIDTH)
        yield from self.screenshot(
            "109-render-camera", "the render camera", frame_state, new_objects=new, typed_at=typed
        )
        # From the side (Numpad 3, looking along -X), everything framed (Home): nothing in front of
        # the photo match, which stands off the house's +X side.
        view = find_area("VIEW_3D")
        yield from command(f"key {x} {y} KP_3")
        yield from wait_until(
            lambda: view.spaces.active.region_3d.view_perspective != "CAMERA", 5.0, "Numpad 3"
        )
        yield from command(f"key {x} {y} Home")
        yield 1.0  # the view glides there
        yield from redraw("the view framed")
        at = [round(c) for c in world_to_screen(bpy.context.scene.objects[match].matrix_world.translation)]
        left, top, right, _ = view3d_state()["box"]
        right = min(right, view3d_state()["sidebar_box"][0])
        check(left + 20 < at[0] < right - 20 and top + 20 < at[1], f"the photo match at {at} is off the view")
        for _ in range(3):  # a click again on the same spot cycles through what is under the mouse
            yield from self.click_still(at)
            with contextlib.suppress(FlowError):
                yield from wait_until(lambda: active_name() == match, 2.0, "the click to select it")
            if active_name() == match:
                break
        check(active_name() == match, f"clicks on the photo match selected {active_name()!r}")
        yield from self.screenshot(
            "110-match-selected", "the photo match selected", frame_state, select_click=at
        )
        solve = yield from self.button("bpy.ops.resect.solve()")
        pm = bpy.context.scene.objects[match].photo_match
        stored = pm.result_json
        yield from command(f"click {solve[0]} {solve[1]}")
        yield from wait_until(lambda: pm.result_json != stored, 20.0, "Solve of the photo match")
        yield 1.0  # the reports in the status bar
        yield from self.screenshot(
            "111-match-solved", "solved, not the scene camera", frame_state, solve_click=solve
        )
        yield from self.reports_shot(
            "112-stays-report", "the reports in the Info editor", "The render resolution stays", last=8
        )
        at = yield from self.use_photo_resolution(match)
        yield from command(f"click {at[0]} {at[1]}")
        yield from wait_until(
            lambda: getattr(bpy.context.scene.camera, "name", None) == match, 10.0, "Use Photo Resolution"
        )
        yield from self.photo_editor_ready()
        x, y = self.view3d_spot(0.5, 0.5)
        yield from command(f"key {x} {y} KP_0")
        yield from wait_until(
            lambda: view.spaces.active.region_3d.view_perspective == "CAMERA", 5.0, "Numpad 0"
        )
        yield from command(f"key {x} {y} Home")  # in the camera view: the camera's frame fitted
        yield 1.0
        yield from self.screenshot("113-activated", "activated, through it", frame_state, button=at)

    def hidden_moved(self):
        """A click on a control point's Empty in the camera view selects it; G, Z, the distance typed,
        Return move it up; H hides it; Solve: the solve used where it is now.
        -> 114-point-moved, 115-hidden-solved"""
        yield from self.panel_shown()
        yield from self.scene_states_sample()
        view = find_area("VIEW_3D")
        if view.spaces.active.region_3d.view_perspective != "CAMERA":
            x, y = self.view3d_spot()
            yield from command(f"key {x} {y} KP_0")
            yield from wait_until(
                lambda: view.spaces.active.region_3d.view_perspective == "CAMERA", 5.0, "Numpad 0"
            )
        yield from redraw("through the camera")
        point = bpy.context.scene.objects[MOVED_POINT]
        old = list(point.matrix_world.translation)
        at = [round(c) for c in world_to_screen(point.matrix_world.translation)]
        for _ in range(4):  # a click again on the same spot cycles through what is under the mouse
            yield from self.click_still(at)
            with contextlib.suppress(FlowError):
                yield from wait_until(lambda: active_name() == MOVED_POINT, 2.0, "the click to select it")
            if active_name() == MOVED_POINT:
                break
        check(active_name() == MOVED_POINT, f"clicks on {MOVED_POINT!r} selected {active_name()!r}")
        selected = sorted(o.name for o in bpy.context.selected_objects)
        check(selected == [MOVED_POINT], f"selected: {selected}")
        x, y = at[0], at[1] - 60  # G moves what is selected wherever the mouse is: off the panel's side
        yield from command(f"move {x} {y}")
        yield 0.3
        yield from command(f"key {x} {y} g")
        yield 0.5
        yield from command(f"key {x} {y} z")
        yield 0.3
        yield from command(f"type {MOVE_UP}")
        yield 0.3
        yield from command(f"key {x} {y} Return")
        yield from wait_until(
            lambda: abs(point.matrix_world.translation.z - old[2] - float(MOVE_UP)) < 1e-4, 5.0, "G, Z, typed"
        )
        yield from self.screenshot(
            "114-point-moved", "the point moved", frame_state, select_click=at, old=old, moved=MOVED_POINT
        )
        yield from command(f"key {x} {y} h")
        yield from wait_until(lambda: point.hide_get(), 5.0, "H to hide it")
        cam = photo_camera()
        before = matrix(cam)
        stored = cam.photo_match.result_json
        solve = yield from self.button("bpy.ops.resect.solve()")
        yield from command(f"click {solve[0]} {solve[1]}")
        yield from wait_until(lambda: photo_camera().photo_match.result_json != stored, 20.0, "Solve")
        yield from self.screenshot(
            "115-hidden-solved",
            "solved with the point hidden",
            frame_state,
            old=old,
            moved=MOVED_POINT,
            before=before,
            hidden=point.hide_get(),
            location=list(point.location),
            old_seen=seen_errors(photo_camera(), {MOVED_POINT: old})[MOVED_POINT],
            solve_click=solve,
        )

    def file_menu(self, keys):
        """A click on File in the top bar (found in a screenshot of the strip above the screen's
        areas: the second word, after Blender's logo), then `keys` pressed one by one in its menus."""
        win = window()
        # The top bar is a global area, not one of the screen's: it is the strip above them.
        box = [0, 0, win.width, screen_height() - max(a.y + a.height for a in win.screen.areas)]
        shot = f"topbar-{self.result['probes']}"
        self.result["probes"] += 1
        yield from redraw("before finding the File menu")
        yield from command(f"grab {shot}")
        words = header_words(read_raw(shot), box)
        check(len(words) >= 3, f"the top bar {box} shows {words}, not the logo and the menus")
        width = text_width("File", 11.0 * bpy.context.preferences.system.ui_scale)
        x0, x1 = words[1]
        check(abs((x1 - x0) - width) < 8, f"the top bar's second word {words[1]} is not File ({width} px)")
        at = [(x0 + x1) // 2, (box[1] + box[3]) // 2]
        yield from self.click_still(at)
        yield 0.6
        for key in keys:
            yield from command(f"key {at[0]} {at[1]} {key}")
            yield 0.6
        return {"file_click": at, "words": words, "keys": keys}


def editor():
    return editor_state()


# --- Start --------------------------------------------------------------------------------------------

_loads = {"n": 0}


@bpy.app.handlers.persistent
def _count_loads(_filepath=None):
    _loads["n"] += 1


bpy.app.handlers.load_post.append(_count_loads)
os.makedirs(os.path.join(OUT, "cmd"), exist_ok=True)
os.makedirs(SAVED, exist_ok=True)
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


bpy.app.timers.register(_tick, first_interval=0.5, persistent=True)  # the flow goes on after Ctrl+O
