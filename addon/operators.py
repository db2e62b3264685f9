# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators that change data: each has {'REGISTER', 'UNDO'} and reports errors once (reporting.py)."""

import os
from pathlib import Path

import bpy
from bpy.app.translations import pgettext_n as n_
from bpy.app.translations import pgettext_rpt as rpt_
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..core import ResectionError
from ..core.formats import exports, odm_export
from . import (
    block,
    block_export,
    colmap_import,
    focal_policy,
    fspy_import,
    georef,
    live,
    measure,
    photo_editor,
    photo_problem,
    photo_setup,
    report_image,
    solving,
    state,
    upright,
)
from .reporting import ImportReporting, Reporting


def _poll_solved(cls, context):
    cam = state.active_photo_match(context)
    if cam is None or not cam.photo_match.has_result:
        cls.poll_message_set("Solve a photo match first")
        return False
    return True


def _poll_photo_match(cls, context):
    if state.active_photo_match(context) is None:
        cls.poll_message_set("Select a photo-match camera (or start one with New Photo Match)")
        return False
    return True


def _poll_local_photo_match(cls, context):
    """A photo match whose pairs and settings the operator changes: it must not be linked."""
    return _poll_photo_match(cls, context) and state.poll_local(cls, state.active_photo_match(context))


class RESECT_OT_new_photo_match(Reporting, bpy.types.Operator, ImportHelper):
    """Start a photo match: a camera for the photo, shown as its background and in the Image Editor"""

    bl_idname = "resect.new_photo_match"
    bl_label = "New Photo Match"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(
        default="*.jpg;*.jpeg;*.png;*.tif;*.tiff;*.bmp;*.exr;*.webp", options={"HIDDEN"}
    )

    def run(self, context):
        image = photo_setup.load_image(self.filepath)
        cam = photo_setup.new_photo_match(context, image)
        # Without an EXIF focal length, 50 mm is a guess: the solve frees it (focal_policy.py).
        cam.photo_match.focal_unknown = not cam.photo_match.focal_source
        if cam.photo_match.focal_unknown:
            self.report({"INFO"}, focal_policy.hint(cam))
        activate(context, cam, self.report)
        photo_editor.show(context, image)  # the photo in an Image Editor, with the picking tool
        if cam.photo_match.orientation_note:  # last, so that the status bar shows it
            self.report({"WARNING"}, cam.photo_match.orientation_note)
        return {"FINISHED"}


def activate(context, cam, report):
    """Make `cam` the active photo match: scene camera, active object, photo in the Image Editors."""
    scene = context.scene
    if scene.camera != cam:
        scene.camera = cam
        report({"INFO"}, rpt_("Scene camera set to '{name}'").format(name=cam.name))
    for obj in context.view_layer.objects:
        obj.select_set(False)
    if cam.name in context.view_layer.objects:
        cam.select_set(True)
        context.view_layer.objects.active = cam
    changed = photo_setup.use_photo_resolution(scene, cam)
    if changed:
        report({"INFO"}, changed)
    screen = context.window.screen if context.window else None
    for area in screen.areas if screen else ():
        if area.type == "IMAGE_EDITOR":
            area.spaces.active.image = cam.photo_match.image
    state.tag_redraw(context)


class RESECT_OT_activate_photo_match(Reporting, bpy.types.Operator):
    """Switch to this photo match: it becomes the scene camera and its photo is shown"""

    bl_idname = "resect.activate_photo_match"
    bl_label = "Activate Photo Match"
    bl_options = {"REGISTER", "UNDO"}

    camera: StringProperty(name="Camera")
    # A local object and one linked from another file may share a name: the row says which.
    library: StringProperty(name="Library", description="The file it is linked from (none: this file's own)")

    def run(self, context):
        same = [o for o in context.scene.objects if o.name == self.camera]
        # objects.get() takes whichever comes first, the linked one too: the row's own one.
        cam = next((o for o in same if (o.library.filepath if o.library else "") == self.library), None)
        cam = cam or (same[0] if same else None)
        if not state.is_photo_match(cam):
            raise ResectionError(rpt_("'{name}' is not a photo-match camera").format(name=self.camera))
        activate(context, cam, self.report)
        if cam.photo_match.image is not None:
            # A file opened with its own layout (e.g. the block sample) may have no Image Editor:
            # one is made, as by New Photo Match, so that the photo is shown to pick on.
            photo_editor.show_soon(context, cam.photo_match.image)
        return {"FINISHED"}


def _photo_match_items(_self, context):
    # Blender keeps only the strings Python holds on to: the list lives on the function.
    _photo_match_items.items = [(cam.name, cam.name, "") for cam in state.photo_matches(context.scene)] or [
        ("", "", "")
    ]
    return _photo_match_items.items


class RESECT_OT_find_photo_match(Reporting, bpy.types.Operator):
    """Find a photo match by name and switch to it (for scenes with many, e.g. a COLMAP import)"""

    bl_idname = "resect.find_photo_match"
    bl_label = "Find Photo Match"
    bl_options = {"REGISTER", "UNDO"}
    bl_property = "camera"

    camera: EnumProperty(name="Camera", items=_photo_match_items)

    @classmethod
    def poll(cls, context):
        if not state.photo_matches(context.scene):
            cls.poll_message_set("The scene has no photo matches")
            return False
        return True

    def invoke(self, context, _event):
        context.window_manager.invoke_search_popup(self)
        return {"RUNNING_MODAL"}

    def run(self, context):
        cam = context.scene.objects.get(self.camera)
        if not state.is_photo_match(cam):
            raise ResectionError(rpt_("'{name}' is not a photo-match camera").format(name=self.camera))
        activate(context, cam, self.report)
        return {"FINISHED"}


class RESECT_OT_add_control_point(Reporting, bpy.types.Operator):
    """Add control points: an Empty at the 3D cursor, or one at each selected mesh vertex"""

    bl_idname = "resect.add_control_point"
    bl_label = "Add Control Point"
    bl_options = {"REGISTER", "UNDO"}

    source: EnumProperty(
        name="At",
        items=[
            ("CURSOR", "3D Cursor", "One control point at the 3D cursor"),
            ("VERTICES", "Selected Vertices", "One control point at each selected mesh vertex"),
        ],
        default="CURSOR",
    )
    name: StringProperty(name="Name", default="CP")

    def run(self, context):
        photo_setup.check_name(self.name)
        if self.source == "CURSOR":
            locations = [context.scene.cursor.location.copy()]
        else:
            locations = _selected_vertex_locations(context)
            if not locations:
                raise ResectionError(rpt_("No mesh vertices are selected"))
        was_edit = context.mode == "EDIT_MESH"
        if was_edit:
            bpy.ops.object.mode_set(mode="OBJECT")
        made = [photo_setup.add_control_point(context, self.name, loc) for loc in locations]
        if was_edit:
            bpy.ops.object.mode_set(mode="EDIT")
        self.report(
            {"INFO"},
            rpt_("Added {n} control point(s): {names}").format(
                n=len(made), names=", ".join(o.name for o in made)
            ),
        )
        state.tag_redraw(context)
        return {"FINISHED"}


def _selected_vertex_locations(context):
    """World positions of the selected vertices of the selected meshes (edit or object mode)."""
    out = []
    for obj in context.selected_objects or [context.active_object]:
        if obj is None or obj.type != "MESH":
            continue
        if obj.mode == "EDIT":
            obj.update_from_editmode()
        mw = obj.matrix_world
        out += [mw @ v.co for v in obj.data.vertices if v.select]
    return out


def _report_new_origin(operator, context, had_origin):
    """Say so when an import has just placed the scene at a local origin (a global change)."""
    if had_origin or georef.ORIGIN not in context.scene:
        return
    o = georef.origin(context.scene)
    operator.report(
        {"INFO"},
        rpt_(
            "The scene is placed at a local origin ({x:.1f}, {y:.1f}, {z:.1f}) so that Blender's "
            "float32 locations keep millimetres; results are in the original coordinates"
        ).format(x=o[0], y=o[1], z=o[2]),
    )


class RESECT_OT_import_control_points(ImportReporting, bpy.types.Operator, ImportHelper):
    """Import control points (name, X, Y, Z, optional sigma, accuracies or description) from a CSV or
    whitespace text file, a Leica GSI file or a LandXML file (its COGO points)"""

    bl_idname = "resect.import_control_points"
    bl_label = "Import Control Points"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.csv;*.txt;*.xyz;*.dat;*.gsi;*.xml", options={"HIDDEN"})
    north_first: BoolProperty(
        name="North First",
        description="The file lists northings before eastings (name, N, E, Z: a PNEZD file, or X "
        "north in the geodetic convention); off: name, E, N, Z. A header naming Easting and "
        "Northing is read by its names either way",
        default=False,
    )

    def run(self, context):
        had_origin = georef.ORIGIN in context.scene
        notes = []
        with state.busy(context):
            text = photo_setup.read_survey_file(self.filepath)
            added, moved = photo_setup.import_control_points(context, text, self.north_first, notes)
        self.report(
            {"INFO"},
            rpt_("Imported {added} control point(s), moved {moved}").format(
                added=len(added), moved=len(moved)
            ),
        )
        _report_new_origin(self, context, had_origin)
        # Warnings last: the status bar shows only the last report.
        for note in [*notes, photo_setup.renamed_note(added)]:
            if note:
                self.report({"WARNING"}, note)
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_import_gcp_list(ImportReporting, bpy.types.Operator, ImportHelper):
    """Import an OpenDroneMap gcp_list.txt: control points, and the image points of the photo matches
    whose photos it names"""

    bl_idname = "resect.import_gcp_list"
    bl_label = "Import GCP List (OpenDroneMap)"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.txt", options={"HIDDEN"})

    def run(self, context):
        had_origin = georef.ORIGIN in context.scene
        notes = []
        with state.busy(context):
            text = photo_setup.read_survey_file(self.filepath)
            empties, counts = photo_setup.import_odm(context, text, notes)
        per = ", ".join(rpt_("{n} in '{camera}'").format(n=n, camera=c) for c, n in counts.items())
        self.report(
            {"INFO"},
            rpt_("Imported {n} control point(s); image points: {per}").format(
                n=len(empties), per=per or rpt_("no photo match named in the file")
            ),
        )
        _report_new_origin(self, context, had_origin)
        for note in notes:  # last: the status bar shows only the last report
            self.report({"WARNING"}, note)
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_import_colmap(ImportReporting, bpy.types.Operator, ImportHelper):
    """Import a COLMAP model (cameras, images, points3D: .txt or .bin): a photo match per image at
    its pose, a lens group per camera and a tie point per 3D point, picked in every image that sees it"""

    bl_idname = "resect.import_colmap"
    bl_label = "Import COLMAP Model"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default=";".join(colmap_import.FILE_NAMES), options={"HIDDEN"})
    image_folder: StringProperty(
        name="Photos",
        description="The folder of the photos; empty: the images folder beside the model (COLMAP's "
        "layout), then the model's own folder",
        subtype="DIR_PATH",
        default="",
    )
    refine_lenses: BoolProperty(
        name="Refine Lenses",
        description="Let Solve Block refine the focal length, principal point and distortion COLMAP "
        "found (off: they are kept as they are)",
        default=False,
    )

    def run(self, context):
        model = colmap_import.read_model(self.filepath, self.image_folder)  # every check, no change
        cams, ties, messages = colmap_import.build(context, model, self.refine_lenses)
        activate(context, cams[0], self.report)
        self.report(
            {"INFO"},
            rpt_("Imported {photos} photo match(es), {lenses} lens group(s) and {ties} tie point(s)").format(
                photos=len(cams), lenses=len(model.lenses), ties=len(ties)
            ),
        )
        for msg in messages:  # last: the status bar shows only the last report
            self.report({"WARNING"}, msg)
        state.tag_redraw(context)
        return {"FINISHED"}


def _poll_block(cls, context):
    why = block.ready(context.scene)
    if why:
        cls.poll_message_set(why)
        return False
    return True


class RESECT_OT_export_block_colmap(Reporting, bpy.types.Operator, ExportHelper):
    """Export the block as a COLMAP text model with its tracks (a folder): the solved or imported
    photo matches, their lenses, and every control and tie point whose position is known"""

    bl_idname = "resect.export_block_colmap"
    bl_label = "Export Block to COLMAP"
    bl_options = {"REGISTER"}  # writes files, changes no Blender data

    filename_ext = ""
    failure = n_("Cannot export the block: {error}")
    handled = (ResectionError, OSError)

    @classmethod
    def poll(cls, context):
        return _poll_block(cls, context)

    def run(self, context):
        notes = []
        written = block_export.export_colmap(context, self.filepath, overwrite=True, notes=notes)  # asked
        for note in notes:
            self.report({"INFO"}, note)
        self.report({"INFO"}, rpt_("Wrote {path}").format(path=", ".join(written)))
        return {"FINISHED"}


class RESECT_OT_export_gcp_list(Reporting, bpy.types.Operator, ExportHelper):
    """Export the block's control points with their image points as OpenDroneMap's gcp_list.txt"""

    bl_idname = "resect.export_gcp_list"
    bl_label = "Export GCP List (OpenDroneMap)"
    bl_options = {"REGISTER"}  # writes a file, changes no Blender data

    filename_ext = ".txt"
    filter_glob: StringProperty(default="*.txt", options={"HIDDEN"})
    crs: StringProperty(
        name="Coordinate System",
        description="The projected coordinate system of the control points, as ODM reads it: "
        "EPSG:<code>, a PROJ string, or WGS84 UTM <zone><N|S>",
        default="",
    )
    failure = n_("Cannot export the GCP list: {error}")
    handled = (ResectionError, OSError)

    @classmethod
    def poll(cls, context):
        return _poll_block(cls, context)

    def invoke(self, context, event):
        if not self.filepath:  # ODM looks for this name
            self.filepath = os.path.join(os.path.dirname(bpy.data.filepath), odm_export.FILE_NAME)
        return super().invoke(context, event)

    def run(self, context):
        notes = []
        path = block_export.export_gcp_list(context, self.filepath, self.crs, overwrite=True, notes=notes)
        for note in notes:
            self.report({"INFO"}, note)
        self.report({"INFO"}, rpt_("Wrote {path}").format(path=path))
        heights = odm_export.height_note(self.crs)
        if heights:  # last: the status bar shows only the last report
            self.report({"WARNING"}, heights)
        return {"FINISHED"}


class RESECT_OT_import_pairs(ImportReporting, bpy.types.Operator, ImportHelper):
    """Import the image points of this photo match from a CSV (name,X,Y,Z,u,v or name,u,v)"""

    bl_idname = "resect.import_pairs"
    bl_label = "Import Pairs"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.csv;*.txt", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return _poll_local_photo_match(cls, context)

    def run(self, context):
        cam = state.active_photo_match(context)
        with state.busy(context):
            n = photo_setup.import_pairs(context, cam, photo_setup.read_survey_file(self.filepath))
        self.report(
            {"INFO"}, rpt_("Imported {n} image point(s) into '{camera}'").format(n=n, camera=cam.name)
        )
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_export_pairs(Reporting, bpy.types.Operator, ExportHelper):
    """Export the pairs of this photo match as CSV: name, X, Y, Z (exact), u, v"""

    bl_idname = "resect.export_pairs"
    bl_label = "Export Pairs"
    bl_options = {"REGISTER"}  # writes a file, changes no Blender data

    filename_ext = ".csv"
    filter_glob: StringProperty(default="*.csv", options={"HIDDEN"})
    failure = n_("Cannot export the pairs: {error}")
    handled = (ResectionError, OSError)

    @classmethod
    def poll(cls, context):
        return _poll_photo_match(cls, context)

    def run(self, context):
        text = photo_setup.export_pairs(context, state.active_photo_match(context))
        # As every export: whole or not at all, and a folder that cannot be written named plainly.
        exports.write_files({Path(bpy.path.abspath(self.filepath)): text})
        self.report({"INFO"}, rpt_("Wrote {path}").format(path=self.filepath))
        return {"FINISHED"}


def _selected_empties(context):
    return [o for o in context.selected_objects if o.type == "EMPTY"]


class RESECT_OT_mark_control_points(Reporting, bpy.types.Operator):
    """Mark the selected Empties as control points and gather them in the Control Points collection"""

    bl_idname = "resect.mark_control_points"
    bl_label = "Mark Selected Empties"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not any(o.type == "EMPTY" for o in context.selected_objects):
            cls.poll_message_set("Select one or more Empties")
            return False
        return state.poll_note(cls, photo_setup.linked_empties_note(_selected_empties(context)))

    def run(self, context):
        marked = photo_setup.mark_control_points(context, _selected_empties(context))
        self.report({"INFO"}, rpt_("{n} Empties are now control points").format(n=len(marked)))
        return {"FINISHED"}


class RESECT_OT_solve(Reporting, bpy.types.Operator):
    """Find the camera's position and rotation from the pairs and place it to match the photo"""

    bl_idname = "resect.solve"
    bl_label = "Solve"
    bl_options = {"REGISTER", "UNDO"}

    from_pose: BoolProperty(
        name="From Current Pose",
        description=(
            "Start from the camera's current position and rotation (the initial approximation): "
            "then three pairs are enough"
        ),
        default=False,
        options={"SKIP_SAVE"},
    )
    failure = n_("Cannot solve '{camera}': {error}")  # from Python, 'ERROR': bpy.ops raises RuntimeError

    @classmethod
    def poll(cls, context):
        # Greyed out on a linked one; solving.solve_camera refuses it too (placement.check) if run anyway.
        return _poll_local_photo_match(cls, context)

    def invoke(self, context, _event):
        # From a button the panel shows a failure in full in its red box, and the status bar says it:
        # an error report would also open a popup at the mouse, which holds every key until the
        # mouse leaves it (issue 14: two Ctrl+Z right after it did nothing).
        self.failure_level = "WARNING"
        return self.execute(context)

    def reason(self, exc):
        return live.gui_message(exc)

    def refuse(self, context, exc):
        live.set_error(context, state.active_photo_match(context), exc)  # for the panel's red box
        super().refuse(context, exc)

    def run(self, context):
        cam = state.active_photo_match(context)
        initial = photo_problem.initial_from_pose(cam, context.scene) if self.from_pose else None
        result, messages = solving.solve_camera(context, cam, progress=True, initial=initial)
        for msg in messages:
            self.report({"INFO"}, msg)
        lens_note = live.lens_note(context, cam, result)  # a wrong lens rather than a wrong pair
        if lens_note:
            self.report({"WARNING"}, lens_note)
        for warning in result.get("warnings", []):
            self.report({"WARNING"}, warning)
        # Says so when an unknown focal length was freed (issue 14: the user must be told).
        self.report({"INFO"}, solving.summary(result) + focal_policy.solve_note(cam, result))
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_solve_all(Reporting, bpy.types.Operator):
    """Solve every photo match of the scene"""

    bl_idname = "resect.solve_all"
    bl_label = "Solve All"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        cams = state.photo_matches(context.scene)
        if not cams:
            cls.poll_message_set("The scene has no photo matches")
            return False
        return state.poll_note(cls, state.all_linked_note(cams))  # a linked one alone fails with its note

    def run(self, context):
        done, failed = 0, []
        for cam in state.photo_matches(context.scene):
            try:
                solving.solve_camera(context, cam, progress=True)
                done += 1
            except ResectionError as exc:
                if not state.linked_note(cam):  # a linked one is read-only: its failure is only reported
                    live.set_error(context, cam, exc)
                failed.append(f"{cam.name}: {exc}")
        if failed:
            self.report(
                {"WARNING"},
                rpt_("Solved {done}; failed {n}: {failures}").format(
                    done=done, n=len(failed), failures="; ".join(failed)
                ),
            )
        else:
            self.report({"INFO"}, rpt_("Solved {n} photo match(es)").format(n=done))
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_new_tie_point(Reporting, bpy.types.Operator):
    """Add a tie point (a point seen in several photos, position unknown): the next click on each
    photo pairs it there, and Solve Block finds its position"""

    bl_idname = "resect.new_tie_point"
    bl_label = "New Tie Point"
    bl_options = {"REGISTER", "UNDO"}

    name: StringProperty(name="Name", default="Tie")

    def run(self, context):
        empty = photo_setup.add_tie_point(context, self.name)
        # The active object is the next click's point in every photo (control_list.py, rule 2).
        for obj in context.view_layer.objects:
            obj.select_set(False)
        if empty.name in context.view_layer.objects:
            empty.select_set(True)
            context.view_layer.objects.active = empty
        cam = state.active_photo_match(context)
        if cam is not None and not state.linked_note(cam):  # a linked one is read-only (and not picked on)
            cam.photo_match.next_control = empty
        self.report(
            {"INFO"}, rpt_("Added tie point '{name}': click it in each photo").format(name=empty.name)
        )
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_solve_block(Reporting, bpy.types.Operator):
    """Solve every photo match of the scene together: shared lenses, tie points and control in one
    adjustment; places every camera and every tie point"""

    bl_idname = "resect.solve_block"
    bl_label = "Solve Block"
    bl_options = {"REGISTER", "UNDO"}
    failure = n_("Cannot solve the block: {error}")

    @classmethod
    def poll(cls, context):
        return state.poll_note(cls, block.ready(context.scene) or block.linked_note(context.scene))

    def invoke(self, context, _event):
        self.failure_level = "WARNING"  # as Solve: the status bar says it, no popup at the mouse
        return self.execute(context)

    def reason(self, exc):
        return live.gui_message(exc)

    def run(self, context):
        result, messages = block.solve_block(context)
        for msg in messages:
            self.report({"INFO"}, msg)
        for warning in result.get("warnings", []):
            self.report({"WARNING"}, warning)
        ties = [p for p in result["points"] if p["kind"] == "tie" and p["world"] is not None]
        oriented = sum(1 for p in result["photos"] if p["oriented"])
        total = len(state.photo_matches(context.scene))
        sigma0 = result["sigma0"]
        self.report(
            {"INFO"},
            rpt_(
                "Block solved: {photos} of {total} photo match(es) placed, {ties} tie point(s), "
                "sigma0 {sigma0}"
            ).format(
                photos=oriented,
                total=total,
                ties=len(ties),
                sigma0="-" if sigma0 is None else f"{sigma0:.3f} px",
            ),
        )
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_measure_tie_points(Reporting, bpy.types.Operator):
    """Measure every tie point picked in two or more solved photos: its 3D position and standard
    errors from the photos, with the cameras held as they are"""

    bl_idname = "resect.measure_tie_points"
    bl_label = "Measure Tie Points"
    bl_options = {"REGISTER", "UNDO"}
    failure = n_("Cannot measure: {error}")

    @classmethod
    def poll(cls, context):
        scene = context.scene
        names = measure.measurable(scene)
        if not names:
            cls.poll_message_set("Pick a tie point in two or more solved photos first")
            return False
        # The block is read with every camera checked (block.block_input), the tie points moved.
        return state.poll_note(
            cls, block.linked_note(scene, ties=False) or measure.linked_ties_note(scene, names)
        )

    def run(self, context):
        measured, missed, notes = measure.measure(context)
        for note in notes:
            self.report({"INFO"}, note)
        self.report(
            {"INFO"},
            rpt_("Measured {n} tie point(s): {names}").format(n=len(measured), names=", ".join(measured)),
        )
        if missed:
            self.report(
                {"WARNING"},
                rpt_("Not measured (rays nearly parallel or behind a camera): {names}").format(
                    names=", ".join(missed)
                ),
            )
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_pair_remove(Reporting, bpy.types.Operator):
    """Remove the active pair from the photo match"""

    bl_idname = "resect.pair_remove"
    bl_label = "Remove Pair"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        cam = state.active_photo_match(context)
        if cam is None or not cam.photo_match.points:
            cls.poll_message_set("The active photo match has no pairs")
            return False
        return state.poll_local(cls, cam)

    def run(self, context):
        pm = state.active_photo_match(context).photo_match
        index = min(pm.active_point, len(pm.points) - 1)
        name = pm.points[index].name
        pm.points.remove(index)
        pm.active_point = max(0, min(index, len(pm.points) - 1))
        self.report({"INFO"}, rpt_("Removed pair '{name}'").format(name=name))
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_pair_auto(Reporting, bpy.types.Operator):
    """Pair image points that have no control point with the control point of the same name"""

    bl_idname = "resect.pair_auto"
    bl_label = "Pair by Name"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _poll_local_photo_match(cls, context)

    def run(self, context):
        n = photo_setup.auto_pair(context.scene, state.active_photo_match(context))
        self.report({"INFO"}, rpt_("Paired {n} point(s) by name").format(n=n))
        return {"FINISHED"}


class RESECT_OT_export_camera(Reporting, bpy.types.Operator, ExportHelper):
    """Export the solved camera: JSON report, OpenCV (YAML or JSON) or COLMAP text (a folder)"""

    bl_idname = "resect.export_camera"
    bl_label = "Export Camera"
    bl_options = {"REGISTER"}  # writes a file, changes no Blender data

    filename_ext = ".json"
    format: EnumProperty(
        name="Format",
        items=[
            ("json", "JSON Report", "The solve with every residual, standard error and warning"),
            (
                "opencv-yaml",
                "OpenCV YAML",
                "camera_matrix, distortion_coefficients, rvec, tvec (cv2.FileStorage)",
            ),
            ("opencv-json", "OpenCV JSON", "The same as OpenCV's FileStorage JSON"),
            ("colmap", "COLMAP Text", "cameras.txt, images.txt and points3D.txt in a folder of that name"),
        ],
        default="json",
    )
    failure = n_("Cannot export '{camera}': {error}")
    handled = (ResectionError, OSError)

    @classmethod
    def poll(cls, context):
        return _poll_solved(cls, context)

    def check(self, context):
        # The file browser asks after every change of the format: the name's extension follows it.
        path = export_path(self.filepath, self.format)
        changed = path != self.filepath
        self.filepath = path
        return changed

    def run(self, context):
        cam = state.active_photo_match(context)
        path = self.filepath
        if self.format == "opencv-yaml" and path.endswith(".json"):
            path = path[: -len(".json")] + ".yaml"
        if self.format == "colmap" and path.endswith(".json"):
            path = path[: -len(".json")]
        written = solving.export(cam, path, self.format, overwrite=True)  # the file browser asked
        self.report({"INFO"}, rpt_("Wrote {path}").format(path=", ".join(written)))
        if cam.photo_match.orientation_note:
            # Programs that turn a photo by its EXIF on reading (OpenCV's imread, most viewers) see
            # another picture than the one this camera is for.
            self.report(
                {"WARNING"},
                rpt_(
                    "The camera is for the photo as stored, which its EXIF Orientation turns in other "
                    "programs: read it unturned there (OpenCV: cv2.IMREAD_IGNORE_ORIENTATION); for an "
                    "upright camera, open the photo anew and press Turn Upright before picking"
                ),
            )
        return {"FINISHED"}


EXPORT_EXTENSIONS = {"json": ".json", "opencv-yaml": ".yaml", "opencv-json": ".json", "colmap": ""}


def export_path(path, fmt):
    """`path` with the extension of export format `fmt` (none for COLMAP's folder)."""
    head, name = os.path.split(path)
    if not name:
        return path
    stem, ext = os.path.splitext(name)
    if ext.lower() not in {".json", ".yaml", ".yml"}:
        stem = name
    return os.path.join(head, stem + EXPORT_EXTENSIONS.get(fmt, ".json"))


class RESECT_OT_write_report_image(Reporting, bpy.types.Operator, ExportHelper):
    """Write a PNG of the photo with the points, reprojections, residual vectors and a caption"""

    bl_idname = "resect.write_report_image"
    bl_label = "Write Report Image"
    bl_options = {"REGISTER"}  # writes a file, changes no Blender data

    filename_ext = ".png"
    filter_glob: StringProperty(default="*.png", options={"HIDDEN"})
    failure = n_("Cannot write the report image: {error}")
    handled = (ResectionError, OSError, RuntimeError)

    @classmethod
    def poll(cls, context):
        return _poll_solved(cls, context)

    def run(self, context):
        path = report_image.write_for(state.active_photo_match(context), context.scene, self.filepath)
        self.report({"INFO"}, rpt_("Wrote {path}").format(path=path))
        return {"FINISHED"}


class RESECT_OT_import_fspy(ImportReporting, bpy.types.Operator, ImportHelper):
    """Import an fSpy project: its photo, vanishing lines, origin and reference distance become a photo
    match, placed as fSpy places it and then solved by least squares"""

    bl_idname = "resect.import_fspy"
    bl_label = "Import fSpy Project"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".fspy"
    filter_glob: StringProperty(default="*.fspy", options={"HIDDEN"})
    handled = (ResectionError, OSError)

    def run(self, context):
        cam, fspy, result, messages = fspy_import.import_fspy(context, self.filepath)
        activate(context, cam, self.report)
        photo_editor.show(context, cam.photo_match.image)
        for msg in messages:
            self.report({"INFO"}, msg)
        text = rpt_("fSpy's camera: focal length {f:.2f} px").format(f=fspy.focal_px)
        if result is not None:
            text += "; " + solving.summary(result)
        self.report({"INFO"}, text)
        state.tag_redraw(context)
        return {"FINISHED"}


class RESECT_OT_focal_prior_from_lens(Reporting, bpy.types.Operator):
    """Use the camera's lens (from EXIF, or as set) as the focal length prior"""

    bl_idname = "resect.focal_prior_from_lens"
    bl_label = "Prior from Lens"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _poll_local_photo_match(cls, context)

    def run(self, context):
        cam = state.active_photo_match(context)
        priors = cam.photo_match.priors
        priors.use_focal, priors.focal_mm = True, cam.data.lens
        self.report({"INFO"}, rpt_("Focal length prior {mm:.2f} mm").format(mm=cam.data.lens))
        return {"FINISHED"}


class RESECT_OT_turn_upright(Reporting, bpy.types.Operator):
    """Use the photo turned as its EXIF Orientation says (a copy packed in the .blend), before picking"""

    bl_idname = "resect.turn_upright"
    bl_label = "Turn Upright"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not _poll_local_photo_match(cls, context):
            return False
        pm = state.active_photo_match(context).photo_match
        if not pm.orientation_note:
            cls.poll_message_set("The photo is shown as it displays: its EXIF does not turn it")
            return False
        if len(pm.points) or len(pm.lines):
            cls.poll_message_set("Turn the photo before picking: remove its pairs and lines first")
            return False
        return True

    def run(self, context):
        cam = state.active_photo_match(context)
        self.report({"INFO"}, upright.turn_upright(context, cam))
        activate(context, cam, self.report)  # the render resolution and the Image Editors follow
        photo_editor.show(context, cam.photo_match.image)
        return {"FINISHED"}


classes = (
    RESECT_OT_turn_upright,
    RESECT_OT_import_fspy,
    RESECT_OT_focal_prior_from_lens,
    RESECT_OT_write_report_image,
    RESECT_OT_export_camera,
    RESECT_OT_new_photo_match,
    RESECT_OT_activate_photo_match,
    RESECT_OT_find_photo_match,
    RESECT_OT_add_control_point,
    RESECT_OT_import_control_points,
    RESECT_OT_import_gcp_list,
    RESECT_OT_import_colmap,
    RESECT_OT_export_block_colmap,
    RESECT_OT_export_gcp_list,
    RESECT_OT_import_pairs,
    RESECT_OT_export_pairs,
    RESECT_OT_mark_control_points,
    RESECT_OT_solve,
    RESECT_OT_solve_all,
    RESECT_OT_new_tie_point,
    RESECT_OT_solve_block,
    RESECT_OT_measure_tie_points,
    RESECT_OT_pair_remove,
    RESECT_OT_pair_auto,
)
register, unregister = bpy.utils.register_classes_factory(classes)
