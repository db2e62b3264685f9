# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Photo Match" sidebar tab, in the Image Editor and in the 3D View."""

import bpy
from bpy.app.translations import pgettext_iface as iface_

from ..core import ResectionError
from . import (
    block,
    control_list,
    focal_policy,
    georef,
    line_overlay,
    live,
    photo_problem,
    photo_setup,
    picking,
    result_text,
    solving,
    state,
)

# Blender's collection colour icons nearest the axis colours of the overlay (line_overlay.py).
AXIS_ICONS = {"x": "COLLECTION_COLOR_01", "y": "COLLECTION_COLOR_04", "z": "COLLECTION_COLOR_05"}


class PR_UL_pairs(bpy.types.UIList):
    """Pairs of image points and control points, with their residuals after a solve"""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        split = layout.split(factor=0.72, align=True)
        row = split.row(align=True)
        row.prop(item, "enabled", text="")
        sub = row.row()
        sub.alert = item.control_point is None
        cp = item.control_point
        # The paired Empty is named only when it differs from the pair (by default they match).
        text = item.name
        if cp is None or cp.name != item.name:
            text += " > " + (cp.name if cp is not None else iface_("unpaired"))
        icon = "EMPTY_AXIS" if cp is not None else "ERROR"
        if item.held_out:
            sub.alert, icon = True, "CANCEL"
        elif item.flag == "outlier":
            sub.alert, icon = True, "ERROR"
        elif item.is_check:
            icon = "HIDE_OFF"
        sub.label(text=text, icon=icon, translate=False)  # names are the user's
        row = split.row(align=True)
        if item.weight != 1.0:
            row.label(text=iface_("w {weight:g}").format(weight=item.weight), translate=False)
        if item.has_residual:
            r = (item.residual[0] ** 2 + item.residual[1] ** 2) ** 0.5
            row.label(text=iface_("{r:.1f} px").format(r=r), translate=False)
        else:
            row.label(text="-")


# More photo matches than this (a COLMAP import) are found by name instead of listed.
LISTED_MATCHES = 12


class PR_UL_lines(bpy.types.UIList):
    """Lines drawn on the photo: their axis (as the overlay colours them) and residual after a solve"""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        split = layout.split(factor=0.6, align=True)
        row = split.row(align=True)
        row.prop(item, "enabled", text="")
        sub = row.row()
        worst = item.name == line_overlay.worst_line(data) and len(data.lines) > 1
        sub.alert = worst or bool(item.flag)
        axis = item.direction.lstrip("-") if not item.use_through else ""
        sub.label(text=item.name, icon=AXIS_ICONS.get(axis, "COLLECTION_COLOR_NONE"), translate=False)
        row = split.row(align=True)
        row.prop(item, "direction", text="")
        row.label(text=iface_("{r:.1f} px").format(r=item.rms) if item.has_residual else "-", translate=False)


def draw_lines(layout, context, cam, width):
    """The lines of the photo (the Draw Lines tool draws them), the origin and the reference distance."""
    pm = cam.photo_match
    layout.label(text=iface_("Lines in {name}").format(name=cam.name), icon="IPO_LINEAR", translate=False)
    row = layout.row(align=True)
    row.operator("wm.tool_set_by_id", text="Draw Lines", icon="GREASEPENCIL").name = picking.LINE_TOOL
    row.prop(pm, "new_line_direction", expand=True)
    layout.template_list("PR_UL_lines", "", pm, "lines", pm, "active_line", rows=3)
    # Offered where signs were given: by Import fSpy, or a line along a negative axis.
    if pm.signed_directions or any(line.direction.startswith("-") for line in pm.lines):
        layout.prop(pm, "signed_directions")
    if 0 <= pm.active_line < len(pm.lines):
        line = pm.lines[pm.active_line]
        col = layout.column(align=True)
        col.prop(line, "name", text="Line")
        col.prop(line, "use_through")
        if line.use_through:
            col.prop(line, "through_a")
            col.prop(line, "through_b")
        else:
            col.prop(line, "direction")
            if line.direction == "POINTS":
                col.prop(line, "direction_from")
                col.prop(line, "direction_to")
        col.prop(line, "sigma")
        if line.has_residual:
            text = iface_("Residuals {a:.2f}, {b:.2f} px").format(a=line.residual[0], b=line.residual[1])
            col.label(text=text, translate=False)
    ref = pm.reference
    box = layout.box()
    col = box.column(align=True)
    row = col.row(align=True)
    row.prop(ref, "use_origin")
    if ref.use_origin:
        row.prop(ref, "origin", text="")
    col.prop(ref, "use_distance")
    if ref.use_distance:
        row = col.row(align=True)
        row.prop(ref, "axis", expand=True)
        col.prop(ref, "length")
        col.prop(ref, "sigma")
        if ref.use_anchor:
            row = col.row(align=True)
            row.prop(ref, "use_anchor")
            row.prop(ref, "anchor", text="")
    if not (ref.use_origin and ref.use_distance) and pm.lines:
        wrapped(
            box,
            iface_("Draw Lines, Mode Origin / Reference: click the origin, drag a known length"),
            width,
            "INFO",
        )


def _activates(op, cam):
    """Point an activate_photo_match button at `cam`: by name and the file it is linked from, as a
    local and a linked photo match may share a name."""
    op.camera = cam.name
    op.library = cam.library.filepath if cam.library else ""


class PhotoMatchPanel:
    bl_region_type = "UI"
    bl_category = "Photo Match"
    bl_label = "Photo Match"

    def draw(self, context):
        layout = self.layout
        scene = context.scene
        cam = state.active_photo_match(context)
        layout.operator("resect.new_photo_match", icon="IMAGE_DATA")
        row = layout.row(align=True)  # photo matches from other tools' projects
        row.operator("resect.import_colmap", text="COLMAP", icon="IMPORT")
        row.operator("resect.import_fspy", text="fSpy", icon="IMPORT")
        matches = state.photo_matches(scene)
        if len(matches) > 1:
            box = layout.box()
            row = box.row()
            if len(matches) <= LISTED_MATCHES:
                row.label(text="Photo matches")
            else:  # a long list would push the rest off the panel: the active one and a search
                row.label(text=iface_("Photo matches: {n}").format(n=len(matches)), translate=False)
                row.operator("resect.find_photo_match", text="", icon="VIEWZOOM")
            shown = matches if len(matches) <= LISTED_MATCHES else [cam] if cam else []
            for obj in shown:
                row = box.row()
                row.prop(obj.photo_match, "in_block", text="")  # Solve Block takes it (tooltip)
                op = row.operator(
                    "resect.activate_photo_match",
                    text=obj.name,
                    translate=False,
                    icon="RADIOBUT_ON" if obj == cam else "RADIOBUT_OFF",
                    depress=obj == cam,
                )
                _activates(op, obj)
            row = box.row(align=True)
            row.operator("resect.solve_all", icon="FILE_REFRESH")
            row.operator("resect.solve_block", icon="CON_CAMERASOLVER")
            box.operator("resect.measure_tie_points", icon="DRIVER_DISTANCE")
            row = box.row(align=True)  # the block to COLMAP or ODM (tooltips say which)
            row.operator("resect.export_block_colmap", text="COLMAP", icon="EXPORT")
            row.operator("resect.export_gcp_list", text="GCP List", icon="EXPORT")
        if cam is None:
            draw_control_points(layout, context, None)
            layout.label(text="No photo match selected", icon="INFO")
            return
        pm = cam.photo_match
        width = wrap_width(context)

        # The outcome first: Solve, how it went, and what is wrong, above the fold. Above Solve, why
        # it and the other buttons are greyed out on a linked one (their tooltips say how to fix it).
        if state.linked_note(cam):
            wrapped(layout, iface_("Linked from a library: read-only"), width, "LIBRARY_DATA_DIRECT")
        row = layout.row(align=True)
        row.operator("resect.solve", icon="CON_CAMERASOLVER")
        row.prop(pm, "live_solve", text="Live")
        if live.usable_pairs(cam) == 3:  # the core solves three pairs from an initial approximation
            op = layout.operator("resect.solve", text="From Current Pose", icon="CAMERA_DATA")
            op.from_pose = True
        error = current_error(context, cam)
        if error:
            box = layout.box()
            box.alert = True
            wrapped(box, error, width, "ERROR")
        result = photo_problem.last_result(cam)
        if result is not None:
            draw_summary(layout, result, pm, width)
            frame = photo_setup.frame_note(scene, cam)
            if frame:
                box = layout.box()
                wrapped(box, frame, width, "ERROR")
                op = box.operator(
                    "resect.activate_photo_match", text="Use Photo Resolution", icon="IMAGE_DATA"
                )
                _activates(op, cam)

        # The camera model at a glance: focal length, fixed or solved, and where it came from.
        box = layout.box()
        box.label(text=focal_policy.model_text(cam), icon="CAMERA_DATA", translate=False)
        box.prop(pm, "lens_group", text="Lens Group", icon="LINKED")
        row = box.row(align=True)
        row.prop(cam.data, "lens", text="mm")
        row.prop(pm, "solve_focal", text="Solve", toggle=True)
        if not pm.focal_source:
            row.prop(pm, "focal_unknown", text="Unknown", toggle=True)
        if pm.focal_source:
            wrapped(box, pm.focal_source, width, "INFO")
        if pm.exif_note:
            wrapped(box, pm.exif_note, width, "ERROR")
        if pm.orientation_note:
            wrapped(box, pm.orientation_note, width, "ERROR")
            box.operator("resect.turn_upright", icon="FILE_REFRESH")
        hint = focal_policy.hint(cam)
        if hint:
            wrapped(box, hint, width, "INFO")

        # What the next click on the photo takes, and the list to choose it from.
        draw_control_points(layout, context, cam)

        layout.label(text=iface_("Pairs in {name}").format(name=cam.name), icon="IMAGE_DATA", translate=False)
        layout.template_list("PR_UL_pairs", "", pm, "points", pm, "active_point", rows=4)
        if 0 <= pm.active_point < len(pm.points):
            pair = pm.points[pm.active_point]
            if pair.held_out:
                box = layout.box()
                box.alert = True
                wrapped(box, iface_("Held out: this pair looked wrong when it was picked"), width, "ERROR")
                box.operator("resect.keep_pair", icon="CHECKMARK")
            col = layout.column(align=True)
            col.prop(pair, "name", text="Pair")
            col.prop(pair, "control_point", text="Empty")
            col.prop(pair, "image", text="Pixel")
            col.prop(pair, "weight")
            col.prop(pair, "is_check")
            if pair.flag == "outlier":
                col.label(text="Flagged: looks wrong (see warnings)", icon="ERROR")
        row = layout.row(align=True)
        row.operator("resect.pair_remove", icon="REMOVE", text="Remove")
        row.operator("resect.pair_auto", icon="LINKED", text="By Name")
        row = layout.row(align=True)
        row.operator("resect.import_pairs", icon="IMPORT", text="Import")
        row.operator("resect.export_pairs", icon="EXPORT", text="Export")
        draw_lines(layout, context, cam, width)

        # What the points cannot determine, said before solving (diagnostics only, no solve).
        notes = [px_words(live.gui_message(n)) for n in solving.diagnose(context, cam)]
        notes = [n for n in notes if n != error]
        if notes:
            box = layout.box()
            for note in notes:
                wrapped(box, note, width, "INFO")
        if result is not None:
            draw_result(layout.box(), result, width)
            row = layout.row(align=True)
            row.operator("resect.export_camera", icon="EXPORT", text="Export")
            row.operator("resect.write_report_image", text="Report Image", icon="IMAGE_DATA")
            row = layout.row(align=True)
            row.operator("resect.project_photo", text="Project Photo", icon="MOD_UVPROJECT")
            row.operator("resect.bake_photo_texture", text="Bake Texture", icon="TEXTURE")


def draw_control_points(layout, context, cam):
    """The scene's control points: the import buttons, the next click's point and the list."""
    scene = context.scene
    col = layout.column(align=True)
    col.label(text="Control points", icon="EMPTY_AXIS")
    row = col.row(align=True)
    row.operator("resect.import_control_points", text="Import", icon="IMPORT")
    row.operator("resect.import_gcp_list", text="GCP List", icon="IMPORT")
    row = col.row(align=True)
    row.operator("resect.add_control_point", text="At Cursor").source = "CURSOR"
    row.operator("resect.add_control_point", text="At Vertices").source = "VERTICES"
    row = col.row(align=True)
    row.operator("resect.mark_control_points", text="Mark Selected", icon="CHECKMARK")
    row.operator("resect.new_tie_point", text="New Tie Point", icon="MESH_CUBE")
    col.operator("resect.project_picks", text="Project Picks onto Mesh", icon="MOD_SHRINKWRAP")
    try:
        o = georef.origin(scene)
    except ResectionError as exc:  # an edited custom property: said here, no world position shown
        wrapped(col, str(exc), wrap_width(context), "ERROR")
    else:
        draw_measures(layout, context)
        if georef.ORIGIN in scene:
            text = iface_("Origin {x:.1f}, {y:.1f}, {z:.1f}").format(x=o[0], y=o[1], z=o[2])
            col.label(text=text, icon="ORIENTATION_GLOBAL", translate=False)
    if cam is None:
        return
    pm = cam.photo_match
    box = layout.box()
    wrapped(box, control_list.next_text(context, cam), wrap_width(context), "RESTRICT_SELECT_OFF")
    row = box.row(align=True)
    row.operator("resect.step_control_point", text="Previous", icon="TRIA_LEFT").direction = -1
    row.operator("resect.step_control_point", text="Next", icon="TRIA_RIGHT").direction = 1
    box.template_list("PR_UL_control_points", "", bpy.data, "objects", pm, "control_index", rows=5)
    chosen = pm.next_control
    if chosen is not None and scene.objects.get(chosen.name) is chosen:
        users = control_list.photos_using(scene, chosen)
        if users:
            text = iface_("{name} is in: {photos}").format(name=chosen.name, photos=", ".join(users))
        else:
            text = iface_("{name} is in no photo yet").format(name=chosen.name)
        wrapped(box, text, wrap_width(context), "IMAGE_DATA")


def draw_measures(layout, context):
    """The active tie point's adjusted position and standard errors, and the distance between two
    selected Empties with its standard error (block.distance)."""
    scene = context.scene
    obj = getattr(context, "active_object", None)
    if state.is_tie_point(obj):
        pc = obj.photo_control
        box = layout.box()
        col = box.column(align=True)
        col.label(text=iface_("Tie point {name}").format(name=obj.name), icon="MESH_CUBE", translate=False)
        if not pc.placed:
            text = iface_("Not solved yet: pick it in two photos, then Solve Block")
            wrapped(col, text, wrap_width(context), "INFO")
        else:
            xyz = georef.world(obj, scene)
            for axis, value, k in zip("XYZ", xyz, range(3)):
                err = iface_(" ± {e:.4f}").format(e=pc.std_error[k]) if pc.has_std_error else ""
                col.label(text=f"{axis} {value:.4f}{err}", translate=False)
    if any(state.is_tie_point(o) and o.photo_control.has_covariance for o in scene.objects):
        display = scene.photo_block
        col = layout.column(align=True)
        col.prop(display, "show_ellipsoids")
        sub = col.column(align=True)
        sub.active = display.show_ellipsoids
        sub.prop(display, "confidence")
        sub.prop(display, "exaggeration")
    selected = [o for o in getattr(context, "selected_objects", []) or [] if o.type == "EMPTY"]
    if len(selected) == 2:
        length, err = block.distance(selected[0], selected[1], scene)
        text = iface_("Distance {a} - {b}: {d:.4f}").format(a=selected[0].name, b=selected[1].name, d=length)
        if err is not None:
            text += iface_(" ± {e:.4f}").format(e=err)
        wrapped(layout.box(), text, wrap_width(context), "DRIVER_DISTANCE")


def wrap_width(context):
    """Characters per line that fit the sidebar as it is now (about 7 px a character at scale 1)."""
    region = getattr(context, "region", None)
    scale = context.preferences.system.ui_scale or 1.0  # 0 in background mode
    width = region.width if region is not None and region.type == "UI" else 300
    return max(20, int((width - 50) / (6.5 * scale)))


def wrapped(layout, text, width, icon):
    """A message in full: wrapped over as many lines as it needs, the icon on the first.

    `text` is shown as given: translated by the caller (iface_) or the core's own words."""
    col = layout.column(align=True)
    for i, line in enumerate(_wrap(text, width)):
        col.label(text=line, icon=icon if i == 0 else "BLANK1", translate=False)


def px_words(text):
    """Messages about pixel photos say px, the unit the user works in."""
    return text.replace("image units", "px")


def current_error(context, cam):
    """The last solve's error, only while the pairs are as they were when it happened."""
    pm = cam.photo_match
    if not pm.error:
        return ""
    if pm.error_input and pm.error_input != live.fingerprint(context, cam):
        return ""  # undone or changed since: that error no longer describes the scene
    return px_words(pm.error)


def draw_summary(layout, result, pm, width):
    """RMS, pairs used, the solve time and every warning in full, at the top of the panel."""
    box = layout.box()
    icon = "CHECKMARK" if result["converged"] and not result.get("warnings") else "ERROR"
    box.label(text=result_text.headline(result, iface_), icon=icon, translate=False)
    held = [p.name for p in pm.points if p.held_out]
    if held:
        wrapped(box, iface_("Held out (looked wrong): {names}").format(names=", ".join(held)), width, "ERROR")
    for warning in result.get("warnings", []):
        wrapped(box, px_words(warning), width, "ERROR")


def _wrap(text, width):
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}" if line else w
    return lines + [line] if line else lines


def draw_result(box, result, width=38):
    box.label(text="Last solve: details", icon="CHECKMARK" if result["converged"] else "ERROR")
    col = box.column(align=True)
    for line, alert in result_text.details(result, iface_):
        # The core's words on the constraints can be longer than the sidebar: wrapped, not cut.
        for k, part in enumerate(_wrap(line, width) or [line]):
            icon = "ERROR" if alert and k == 0 else "BLANK1" if alert else "NONE"
            col.label(text=part, icon=icon, translate=False)


class SubPanel:
    """A collapsed sub-panel of the Photo Match panel, shown when a photo match is active."""

    bl_region_type = "UI"
    bl_category = "Photo Match"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return state.active_photo_match(context) is not None


class CameraModelPanel(SubPanel):
    """Interior orientation: principal point, what to solve besides the pose, the distortion."""

    bl_label = "Camera Model"

    def draw(self, context):
        layout = self.layout
        pm = state.active_photo_match(context).photo_match
        layout.prop(pm, "use_image_centre")
        if not pm.use_image_centre:
            layout.prop(pm, "principal_point")
        col = layout.column(align=True)
        col.label(text="Solve also (unticked: held fixed)")
        row = col.row(align=True)
        row.prop(pm, "solve_focal", toggle=True)
        row.prop(pm, "solve_principal_point", toggle=True)
        row = col.row(align=True)
        for k in ("k1", "k2", "k3"):
            row.prop(pm, "solve_" + k, toggle=True)
        col.label(text="Radial distortion")
        row = col.row(align=True)
        for k in ("k1", "k2", "k3"):
            row.prop(pm, k)


class PriorsPanel(SubPanel):
    """What is known about the camera before the solve: each a toggle, a value and a sigma (0: fixed)."""

    bl_label = "Camera Priors"

    def draw(self, context):
        pr = state.active_photo_match(context).photo_match.priors
        layout = self.layout
        for use, values in (
            ("use_focal", ("focal_mm", "focal_sigma_mm")),
            ("use_centre", ("centre_sigma_px",)),
            ("use_roll", ("roll_deg", "roll_sigma_deg")),
            ("use_height", ("height", "height_sigma", "height_plane")),
        ):
            col = layout.column(align=True)
            col.prop(pr, use)
            if getattr(pr, use):
                for name in values:
                    col.prop(pr, name)
        layout.operator("resect.focal_prior_from_lens", icon="CAMERA_DATA")


class OptionsPanel(SubPanel):
    """Display and blunder options."""

    bl_label = "Options"

    def draw(self, context):
        layout = self.layout
        pm = state.active_photo_match(context).photo_match
        layout.prop(pm, "show_overlay")
        layout.prop(pm, "residual_scale")
        layout.prop(pm, "remove_outliers")


# The same panels in both editors: Blender needs one class per space type.
SPACES = {"image": "IMAGE_EDITOR", "view3d": "VIEW_3D"}


def _panels(mixin, name, parent=None):
    out = []
    for suffix, space in SPACES.items():
        attrs = {"bl_idname": f"PR_PT_{name}_{suffix}", "bl_space_type": space}
        if parent:
            attrs["bl_parent_id"] = f"PR_PT_{parent}_{suffix}"
        out.append(type(attrs["bl_idname"], (mixin, bpy.types.Panel), attrs))
    return out


classes = (
    PR_UL_pairs,
    PR_UL_lines,
    *_panels(PhotoMatchPanel, "photo_match"),
    *_panels(CameraModelPanel, "camera_model", parent="photo_match"),
    *_panels(PriorsPanel, "priors", parent="photo_match"),
    *_panels(OptionsPanel, "options", parent="photo_match"),
)
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def menu_import(self, _context):
    """File > Import: other tools' projects as photo matches (the File menu entries live here only)."""
    self.layout.operator("resect.import_colmap", text="COLMAP Model as Photo Matches")
    self.layout.operator("resect.import_fspy", text="fSpy Project (.fspy)")


def menu_export(self, _context):
    self.layout.operator("resect.export_block_colmap", text="Photo Match Block to COLMAP")
    self.layout.operator("resect.export_gcp_list", text="Photo Match GCP List (OpenDroneMap)")


def register():
    _register_classes()
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    _unregister_classes()
