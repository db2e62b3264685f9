# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake Photo Texture: the photos of the solved cameras baked into a mesh's UV map, with numpy.

For each texel of the texture (uv_raster.py): its 3D point (the UV triangle's barycentrics applied
to the evaluated mesh's world vertices) and face normal; for each camera, the point's photo pixel
through the overlay's projection (camera_view.to_pixel, core/geometry/image_projection.py), whether the
camera sees it (facing it, inside the photo, not farther than the camera's depth map allows:
camera_view.occlusion_tolerance, the test Project Photo's material makes), and the photo's colour
there (bilinear). The cameras are blended by weights (Debevec, Taylor and Malik 1996, view-dependent
texture mapping: the better the view, the larger its weight), normalised per texel:

    w = visibility * cos(incidence) * (c / distance)^2 * frame_feather

cos(incidence) (c / d)^2 is how many photo pixels fall on a unit of surface (the photo's resolution
there). `visibility` is the fraction of a 3 x 3 neighbourhood of the depth map that sees the point and
`frame_feather` falls to 0 at the photo's border, so weights fade out near occlusion boundaries and
frame edges instead of jumping: no seam where the best camera changes. Texels no camera sees are
grey (project_photo.NOT_SEEN); colours bleed MARGIN texels past the UV islands.

A mesh without a usable UV map (none, outside 0..1, or overlapping itself) gets a new one, UV_NAME,
from Blender's Smart UV Project; the report says so.
"""

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_
from bpy.props import EnumProperty, IntProperty

from ..core import ResectionError
from . import camera_view, project_photo, state, uv_raster
from .reporting import Reporting

UV_NAME = "Photo UV"
MARGIN = 16  # texels of colour bled past the UV islands' edges
FEATHER_PX = 24.0  # photo pixels over which a camera's weight fades out at its photo's border
NEIGHBOUR = 1  # depth-map pixels between the samples of the soft visibility
OVERLAP_SHARE = 0.002  # a UV map with more of its texels covered twice overlaps itself
# The largest texture, as the operator offers: the bake holds about 200 bytes a texel (barycentrics,
# points, normals, each photo's pixels and weights), 3.5 GB at 4096 px (measured 14.6 GB at 8192).
MAX_SIZE = 4096


def _photo_pixels(image):
    """The photo's pixels (height, width, 4), rows from the top (Blender stores them from the bottom)."""
    w, h = image.size
    buf = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(buf)
    return buf.reshape(h, w, 4)[::-1]


def sample_bilinear(pixels, uv):
    """Colours (N, C) of an image (height, width, C; top row first) at photo pixels (N, 2), the
    pixel frame's continuous coordinates (pixel (0, 0) spans [0, 1] x [0, 1]); clamped at the edges."""
    h, w = pixels.shape[:2]
    x = np.clip(uv[:, 0] - 0.5, 0.0, w - 1.0)
    y = np.clip(uv[:, 1] - 0.5, 0.0, h - 1.0)
    x0, y0 = np.minimum(x.astype(int), w - 2), np.minimum(y.astype(int), h - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    top = pixels[y0, x0] * (1 - fx) + pixels[y0, x0 + 1] * fx
    bottom = pixels[y0 + 1, x0] * (1 - fx) + pixels[y0 + 1, x0 + 1] * fx
    return top * (1 - fy) + bottom * fy


def _mesh_arrays(obj, depsgraph, uv_name):
    """(world triangles (T, 3, 3), UV triangles (T, 3, 2)) of the evaluated object."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        n = len(mesh.loop_triangles)
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        verts = np.empty(n * 3, dtype=np.int32)
        loops = np.empty(n * 3, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", verts)
        mesh.loop_triangles.foreach_get("loops", loops)
        layer = mesh.uv_layers.get(uv_name)
        if layer is None:
            raise ResectionError(
                rpt_(
                    "the modifiers of '{obj}' leave its mesh without the UV map '{uv}' (a Remesh does): "
                    "apply them first, or bake a copy without them"
                ).format(obj=obj.name, uv=uv_name)
            )
        uv = np.empty(len(mesh.loops) * 2)
        layer.data.foreach_get("uv", uv)
    finally:
        evaluated.to_mesh_clear()
    mw = np.array(obj.matrix_world, dtype=float)
    world = co.reshape(-1, 3) @ mw[:3, :3].T + mw[:3, 3]
    # A mirroring matrix (a negative scale) reverses the winding: wound back, so that the face
    # normals below point outwards, as Blender shades them.
    order = [0, 2, 1] if np.linalg.det(mw[:3, :3]) < 0.0 else [0, 1, 2]
    verts, loops = verts.reshape(n, 3)[:, order], loops.reshape(n, 3)[:, order]
    return world[verts].reshape(n, 3, 3), uv.reshape(-1, 2)[loops].reshape(n, 3, 2)


def _usable_uv(obj, depsgraph, size, progress=None):
    """The name of the object's active UV map if a bake can use it, else None; with its raster."""
    layer = obj.data.uv_layers.active
    if layer is None:
        return None, None
    tris, uvs = _mesh_arrays(obj, depsgraph, layer.name)
    if uvs.size and (uvs.min() < -1e-6 or uvs.max() > 1 + 1e-6):
        return None, None
    raster = uv_raster.rasterise(uvs, size, progress)
    if not _raster_usable(raster):
        return None, None
    return layer.name, (tris, raster)


def smart_uv(context, obj):
    """A new UV map UV_NAME on the mesh, unwrapped by Blender's Smart UV Project; the render UV
    map (what the mesh's own materials use) is left as it was."""
    mesh = obj.data
    layer = mesh.uv_layers.get(UV_NAME) or mesh.uv_layers.new(name=UV_NAME, do_init=False)
    if layer is None:  # Blender's limit of UV maps per mesh
        raise ResectionError(
            rpt_("'{}' has no room for another UV map: remove one, or give it one in 0..1").format(obj.name)
        )
    name = layer.name
    # By name: edit mode reallocates the mesh's layers, so no reference to one may outlive it.
    render = next((uv.name for uv in mesh.uv_layers if uv.active_render), None)
    mesh.uv_layers.active = layer
    del layer
    view_layer = context.view_layer
    active, selected = view_layer.objects.active, list(context.selected_objects)
    for o in selected:
        o.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj
    try:
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.uv.smart_project(island_margin=0.004)
    except RuntimeError as exc:  # Blender's own refusal: said once, as a message
        raise ResectionError(
            rpt_("Smart UV Project cannot unwrap '{obj}': {error}").format(obj=obj.name, error=exc)
        ) from None
    finally:
        if obj.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        obj.select_set(False)
        for o in selected:
            o.select_set(True)
        view_layer.objects.active = active
    if render is not None and render in mesh.uv_layers:
        mesh.uv_layers[render].active_render = True
    return name


def _unwrappable(context, obj):
    """ResectionError, before anything changes, when Smart UV Project cannot unwrap the mesh: it
    edits the mesh itself in Edit Mode, which needs the object in the view layer, enabled, with faces."""
    if obj.name not in context.view_layer.objects:
        raise ResectionError(
            rpt_("'{}' is not in this view layer: link it to the scene, so its UV map can be made").format(
                obj.name
            )
        )
    if obj.hide_viewport:
        raise ResectionError(
            rpt_("'{}' is disabled in the viewports: enable it, so its UV map can be made").format(obj.name)
        )
    if not obj.visible_get():  # hidden (H), or its collection hidden in this view layer
        raise ResectionError(
            rpt_("'{}' is hidden: show it (and its collection), so its UV map can be made").format(obj.name)
        )
    if not obj.data.polygons:
        raise ResectionError(
            rpt_(
                "'{}' gets its faces from its modifiers, and Smart UV Project unwraps the mesh's own: "
                "apply them first, or give the mesh a UV map"
            ).format(obj.name)
        )


def _uv_state(obj):
    """What Smart UV Project changes on the mesh: the active UV map's name, and UV_NAME's coordinates
    (None if the mesh has no such map)."""
    layers = obj.data.uv_layers
    old = layers.get(UV_NAME)
    coords = None
    if old is not None:
        coords = np.empty(len(old.data) * 2)
        old.data.foreach_get("uv", coords)
    return (layers.active.name if layers.active else None), coords


def _restore_uv(obj, saved):
    """The mesh's UV maps as _uv_state found them (a bake refused after Smart UV Project)."""
    active, coords = saved
    layers = obj.data.uv_layers
    if coords is None and UV_NAME in layers:
        layers.remove(layers[UV_NAME])
    elif coords is not None and UV_NAME in layers:
        layers[UV_NAME].data.foreach_set("uv", coords)
    if active is not None and active in layers:
        layers.active = layers[active]


def _made_uv(context, obj, size, progress):
    """(name, world triangles, raster) of a new UV map by Smart UV Project; ResectionError, the mesh
    as it was, when the evaluated mesh cannot use it (its modifiers drop or overlap it)."""
    _unwrappable(context, obj)
    saved = _uv_state(obj)
    try:
        name = smart_uv(context, obj)
        tris, uvs = _mesh_arrays(obj, context.evaluated_depsgraph_get(), name)
        raster = uv_raster.rasterise(uvs, size, progress)
        if not np.any(raster[0] >= 0):
            raise ResectionError(rpt_("Smart UV Project made no UV map of '{}'").format(obj.name))
        if not _raster_usable(raster):
            raise ResectionError(
                rpt_(
                    "the modifiers of '{}' (a Mirror or an Array) lay its new UV map over itself, so one "
                    "part would show another's photo: apply them first, then bake"
                ).format(obj.name)
            )
    except ResectionError:
        _restore_uv(obj, saved)
        raise
    return name, tris, raster


def _raster_usable(raster):
    """True when a UV map's raster covers texels and lays no more than OVERLAP_SHARE of them twice."""
    covered = np.count_nonzero(raster[0] >= 0)
    return covered > 0 and raster[2] <= OVERLAP_SHARE * covered


def camera_weights(view, photo, tree, points, normals, progress=None):
    """(weights (N,), colours (N, 4)) of one camera, whose photo's pixels are `photo` (top row
    first), for texel points and unit normals (N, 3)."""
    width = min(view.size[0], project_photo.DEPTH_WIDTH)
    depth = camera_view.depth_map(view, tree, width, progress)
    dh, dw = depth.shape
    w_photo, h_photo = view.size
    pixel = camera_view.to_pixel(view, points)
    to_station = view.station - points
    distance = np.linalg.norm(to_station, axis=1)
    cos = np.einsum("ij,ij->i", normals, to_station) / np.maximum(distance, 1e-12)
    ok = np.all(np.isfinite(pixel), axis=1) & (cos > 0.0)
    u = np.where(ok, pixel[:, 0], -1.0)
    v = np.where(ok, pixel[:, 1], -1.0)
    ok &= (u >= 0) & (u <= w_photo) & (v >= 0) & (v <= h_photo)
    tol = camera_view.occlusion_tolerance(distance, cos, w_photo / dw / view.principal_distance)
    col, row = np.floor(u * dw / w_photo).astype(int), np.floor(v * dh / h_photo).astype(int)
    seen = np.zeros(len(points))
    for dr in (-NEIGHBOUR, 0, NEIGHBOUR):
        for dc in (-NEIGHBOUR, 0, NEIGHBOUR):
            d = depth[np.clip(row + dr, 0, dh - 1), np.clip(col + dc, 0, dw - 1)]
            seen += distance <= d + tol
    # The texel's own ray decides; its neighbours only soften the weight near an occlusion boundary.
    own = distance <= depth[np.clip(row, 0, dh - 1), np.clip(col, 0, dw - 1)] + tol
    visibility = np.where(ok & own, seen / 9.0, 0.0)
    border = np.minimum.reduce([u, w_photo - u, v, h_photo - v])
    feather = np.clip(border / FEATHER_PX, 0.0, 1.0)
    weight = visibility * cos * (view.principal_distance / np.maximum(distance, 1e-12)) ** 2 * feather
    colour = np.zeros((len(points), 4))
    if np.any(weight > 0):
        colour[weight > 0] = sample_bilinear(photo, pixel[weight > 0])
    return weight, colour


def linked_note(obj):
    """Why the mesh `obj` cannot be baked (linked from a library: it cannot get the material), or ""."""
    if obj.library is None and obj.data.library is None:
        return ""
    return rpt_("'{}' is linked from a library and cannot be baked").format(obj.name)


def _texture_size(size):
    """A whole number of pixels from 16 to MAX_SIZE (512 or 512.0), else ResectionError naming what was
    given (never a size cut down or a text read as a number)."""
    try:
        value = None if isinstance(size, (bool, str, bytes)) else float(size)
    except (TypeError, ValueError, OverflowError):
        value = None
    if value is None or not value.is_integer() or not 16 <= value <= MAX_SIZE:
        raise ResectionError(
            rpt_("the texture size must be a whole number of pixels from 16 to {most}, got {size!r}").format(
                most=MAX_SIZE, size=size
            )
        )
    return int(value)


def bake(context, cams, obj, size, progress=None, margin=MARGIN):
    """The baked image of `obj` from the photos of `cams` and a material showing it; returns
    (image, material, notes)."""
    if obj is None or obj.type != "MESH":
        raise ResectionError(rpt_("select a mesh object to bake the photo texture of"))
    linked = linked_note(obj)
    if linked:
        raise ResectionError(linked)
    size = _texture_size(size)
    views = [(cam, camera_view.solved_view(cam)) for cam in cams]
    if not views:
        raise ResectionError(rpt_("no solved photo-match camera to bake the photo texture from"))
    report = progress or (lambda _f: None)
    notes = []
    context.view_layer.update()
    depsgraph = context.evaluated_depsgraph_get()
    if not len(obj.evaluated_get(depsgraph).data.polygons):
        raise ResectionError(rpt_("'{}' has no faces to bake the photo texture onto").format(obj.name))
    uv_name, found = _usable_uv(obj, depsgraph, size, lambda f: report(0.05 * f))
    if uv_name is None:
        had = obj.data.uv_layers.active.name if obj.data.uv_layers.active else None
        uv_name, tris, raster = _made_uv(context, obj, size, lambda f: report(0.05 + 0.05 * f))
        notes.append(
            rpt_(
                "'{obj}' had no UV map a texture can use{had}: Smart UV Project made a new one, '{uv}'"
            ).format(
                obj=obj.name,
                had=rpt_(" ('{}' overlaps or leaves 0..1)").format(had) if had else "",
                uv=uv_name,
            )
        )
    else:
        tris, raster = found
    tri_of, bary, _ = raster
    report(0.1)
    texels = tri_of >= 0
    t = tri_of[texels]
    points = np.einsum("nk,nkj->nj", bary[texels].astype(float), tris[t])
    face_normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    face_normals /= np.maximum(np.linalg.norm(face_normals, axis=1, keepdims=True), 1e-300)
    normals = face_normals[t]
    tree = camera_view.scene_tree(context)
    total_w = np.zeros(len(points))
    total_c = np.zeros((len(points), 4))
    for i, (cam, view) in enumerate(views):
        w, c = camera_weights(
            view,
            _photo_pixels(cam.photo_match.image),
            tree,
            points,
            normals,
            lambda f, i=i: report(0.1 + 0.8 * (i + f) / len(views)),
        )
        total_w += w
        total_c += w[:, None] * c
    seen = total_w > 0
    colour = np.empty((size, size, 4), dtype=np.float32)
    colour[...] = project_photo.NOT_SEEN
    filled = np.zeros((size, size), dtype=bool)
    texel_colour = np.where(seen[:, None], total_c / np.maximum(total_w, 1e-300)[:, None], 0.0)
    colour[texels] = texel_colour
    filled[texels] = seen
    colour, grown = uv_raster.bleed(colour, filled, margin)
    colour[~grown] = project_photo.NOT_SEEN
    colour[..., 3] = 1.0
    report(0.95)
    share = np.count_nonzero(seen) / max(len(points), 1)
    if share < 0.999:
        notes.append(
            rpt_("{p:.0f} % of the surface of '{obj}' is seen by no photo (grey)").format(
                p=100 * (1 - share), obj=obj.name
            )
        )
    image = _image(f"{obj.name} photo texture", size, colour)
    mat = _material(f"Baked photo of {obj.name}", image, uv_name)
    project_photo.assign(obj, mat)
    report(1.0)
    return image, mat, notes


def _image(name, size, colour):
    image = bpy.data.images.get(name)
    if image is not None and (tuple(image.size) != (size, size) or image.is_float):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(name, size, size, alpha=False)
    image.colorspace_settings.name = "sRGB"
    image.pixels.foreach_set(colour.astype(np.float32).ravel())
    image.file_format = "PNG"
    image.pack()
    return image


def _material(name, image, uv_name):
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender 4.x
        mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = uv_name
    uv.location = (-600, 0)
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.location = (-400, 0)
    links.new(uv.outputs["UV"], tex.inputs["Vector"])
    emission = nodes.new("ShaderNodeEmission")  # the photo's colours as photographed
    emission.location = (-100, 0)
    links.new(tex.outputs["Color"], emission.inputs["Color"])
    out = nodes.new("ShaderNodeOutputMaterial")
    out.location = (100, 0)
    links.new(emission.outputs[0], out.inputs["Surface"])
    nodes.active = tex  # Workbench's texture colour shows the active image
    return mat


def solved_cameras(scene):
    return [cam for cam in state.photo_matches(scene) if cam.photo_match.has_result]


class RESECT_OT_bake_photo_texture(Reporting, bpy.types.Operator):
    """Bake the photos of the solved cameras into the active mesh's UV map (a new one by Smart UV
    Project if it has none it can use), blending them where several see the surface"""

    bl_idname = "resect.bake_photo_texture"
    bl_label = "Bake Photo Texture"
    bl_options = {"REGISTER", "UNDO"}

    size: EnumProperty(
        name="Size",
        description="Width and height of the texture in pixels",
        items=[(str(s), f"{s} px", "") for s in (512, 1024, 2048, MAX_SIZE)],
        default="2048",
    )
    cameras: EnumProperty(
        name="Photos",
        items=[
            ("ALL", "All Solved", "Blend every solved photo of the scene"),
            ("ACTIVE", "Scene Camera", "Only the photo of the scene camera (or the active photo match)"),
        ],
        default="ALL",
    )
    margin: IntProperty(name="Margin", default=MARGIN, min=0, max=64, options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Make the mesh to bake the photo texture of the active object")
            return False
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to bake the photo texture")
            return False
        if not solved_cameras(context.scene):
            cls.poll_message_set("Solve a photo-match camera first: its photo is what is baked")
            return False
        return state.poll_note(cls, linked_note(obj))

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "size")
        layout.prop(self, "cameras")
        obj = context.active_object
        if obj is not None and obj.type == "MESH" and not obj.data.uv_layers:
            layout.label(text="No UV map: Smart UV Project will make one", icon="INFO")

    def run(self, context):
        obj = context.active_object
        if self.cameras == "ACTIVE":
            cam = state.active_photo_match(context)
            cams = [cam] if cam is not None else []
        else:
            cams = solved_cameras(context.scene)
        wm = context.window_manager
        wm.progress_begin(0.0, 1.0)
        try:
            image, mat, notes = bake(context, cams, obj, int(self.size), wm.progress_update, self.margin)
        finally:
            wm.progress_end()
        self.report(
            {"INFO"},
            rpt_(
                "Baked {n} photo(s) into '{image}' ({size} px, packed in the .blend), shown by '{mat}'"
            ).format(n=len(cams), image=image.name, size=self.size, mat=mat.name),
        )
        for note in notes:  # last: the status bar shows only the last report
            self.report({"WARNING"}, note)
        state.tag_redraw(context)
        return {"FINISHED"}


classes = (RESECT_OT_bake_photo_texture,)
register, unregister = bpy.utils.register_classes_factory(classes)
