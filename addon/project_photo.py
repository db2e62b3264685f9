# SPDX-License-Identifier: GPL-3.0-or-later
"""Project Photo: a material that maps the photo onto meshes through the solved camera.

The node tree runs the overlay's projection (core/geometry/image_projection.py) in shader nodes:

1. camera coordinates q: the Texture Coordinate node's Object output with the camera as object
   (its matrix_world inverse; times the camera's scale, which Blender's camera view ignores);
2. reduced photo coordinates x_u = -q_xy / q_z (Boge's collinearity equations, collinearity.py);
3. Brown's radial distortion x_d = x_u (1 + k1 r^2 + k2 r^4 + k3 r^6) (distortion.py);
4. photo coordinates p + c x_d (pixels, y up, centre origin; interior.py), and the image texture's
   UV ((x + w/2) / w, (y + h/2) / h), which counts from the photo's bottom-left corner.

A point is masked ("Not seen" colour) when it is behind the camera, outside the photo, turns its back
to the camera, or lies farther than the depth map (camera_view.py, rendered by ray casts from the
station and packed as a float image beside the material) says the first surface is along its ray:
hidden behind other geometry. The depth test uses the same tolerance as the bake
(camera_view.occlusion_tolerance). The material holds the camera's interior, station and depth map
as they were when it was made: run Project Photo again after a new solve.

The photo is shown as an emission (the colours as photographed, whatever the scene's lights). Each
mesh gets the material in object-linked slots, so its own materials stay in its mesh data.
"""

import bpy
import numpy as np
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from . import camera_view, state
from .reporting import Reporting

NOT_SEEN = (0.18, 0.18, 0.18, 1.0)  # the masked colour, a neutral grey
DEPTH_WIDTH = 2048  # the depth map's width at most (the photo's own width when smaller)
MESH_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}


class _Nodes:
    """A small builder of shader math, so the tree reads like the equations."""

    def __init__(self, tree):
        self.tree, self.count = tree, 0

    def node(self, kind, **props):
        n = self.tree.nodes.new(kind)
        for key, value in props.items():
            setattr(n, key, value)
        # In the order made, in columns of four, so the node editor shows the chain left to right.
        n.location = (-4200 + 200 * (self.count // 4), -200 * (self.count % 4))
        self.count += 1
        return n

    def link(self, out, socket):
        self.tree.links.new(out, socket)

    def _in(self, socket, value):
        if isinstance(value, bpy.types.NodeSocket):
            self.link(value, socket)
        else:
            socket.default_value = value

    def math(self, op, a, b=0.0, c=0.0):
        n = self.node("ShaderNodeMath", operation=op)
        for socket, value in zip(n.inputs, (a, b, c), strict=False):
            self._in(socket, value)
        return n.outputs[0]

    def vector(self, op, a, b=(0.0, 0.0, 0.0)):
        n = self.node("ShaderNodeVectorMath", operation=op)
        self._in(n.inputs[0], a)
        if op == "SCALE":
            self._in(n.inputs["Scale"], b)
        elif op not in {"LENGTH", "NORMALIZE"}:
            self._in(n.inputs[1], b)
        return n.outputs["Value" if op in {"LENGTH", "DOT_PRODUCT"} else "Vector"]

    def combine(self, x, y, z=0.0):
        n = self.node("ShaderNodeCombineXYZ")
        for socket, value in zip(n.inputs, (x, y, z), strict=True):
            self._in(socket, value)
        return n.outputs[0]

    def separate(self, v):
        n = self.node("ShaderNodeSeparateXYZ")
        self.link(v, n.inputs[0])
        return n.outputs

    def all_of(self, *conditions):
        out = conditions[0]
        for cond in conditions[1:]:
            out = self.math("MULTIPLY", out, cond)
        return out


def depth_image(view, tree, name, progress=None):
    """The depth map as a float image (Non-Color, packed), the photo's aspect, DEPTH_WIDTH at most."""
    width = min(view.size[0], DEPTH_WIDTH)
    depth = camera_view.depth_map(view, tree, width, progress)
    height = depth.shape[0]
    image = bpy.data.images.get(name)
    if image is not None and (tuple(image.size) != (width, height) or not image.is_float):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(name, width, height, alpha=False, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    rgba = np.zeros((height, width, 4), dtype=np.float32)
    rgba[..., :3] = depth[::-1, :, None]  # Blender's rows count from the bottom
    rgba[..., 3] = 1.0
    image.pixels.foreach_set(rgba.ravel())
    image.file_format = "OPEN_EXR"
    image.pack()
    return image


def build_material(mat, cam, view, depth):
    """Fill `mat`'s node tree with the projection of the camera's photo (see the module docstring)."""
    if mat.node_tree is None:  # Blender 4.x
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    b = _Nodes(tree)
    w, h = view.size
    c = view.principal_distance
    # The principal point in the photo frame (x right, y up, centre origin), pixels.
    px, py = view.principal_point[0] - w / 2.0, h / 2.0 - view.principal_point[1]
    k1, k2, k3 = view.k

    coords = b.node("ShaderNodeTexCoord", object=cam)
    scale = tuple(float(s) for s in cam.matrix_world.to_scale())
    q = b.vector("MULTIPLY", coords.outputs["Object"], scale)
    qx, qy, qz = b.separate(q)[:3]
    ahead = b.math("MULTIPLY", qz, -1.0)  # the distance in front of the camera along its axis
    front = b.math("GREATER_THAN", ahead, 0.0)
    xu, yu = b.math("DIVIDE", qx, ahead), b.math("DIVIDE", qy, ahead)
    r2 = b.math("ADD", b.math("MULTIPLY", xu, xu), b.math("MULTIPLY", yu, yu))
    # 1 + r2 (k1 + r2 (k2 + r2 k3)), Horner's form of Brown's polynomial.
    s = b.math("MULTIPLY_ADD", r2, b.math("MULTIPLY_ADD", r2, b.math("MULTIPLY_ADD", r2, k3, k2), k1), 1.0)
    u = b.math("MULTIPLY_ADD", b.math("MULTIPLY", xu, s), c / w, 0.5 + px / w)
    v = b.math("MULTIPLY_ADD", b.math("MULTIPLY", yu, s), c / h, 0.5 + py / h)
    uv = b.combine(u, v)
    inside = b.all_of(
        front,
        b.math("GREATER_THAN", u, 0.0),
        b.math("LESS_THAN", u, 1.0),
        b.math("GREATER_THAN", v, 0.0),
        b.math("LESS_THAN", v, 1.0),
    )

    photo = b.node("ShaderNodeTexImage", image=cam.photo_match.image, extension="EXTEND", label="Photo")
    photo.name = "Photo"
    b.link(uv, photo.inputs["Vector"])
    depth_node = b.node("ShaderNodeTexImage", image=depth, interpolation="Closest", extension="EXTEND")
    depth_node.name = depth_node.label = "Depth from camera"
    b.link(uv, depth_node.inputs["Vector"])

    # Facing the camera: the geometric normal (un-flipped where the render ray meets a back face,
    # which Cycles and EEVEE flip towards the viewer) against the direction to the station.
    geo = b.node("ShaderNodeNewGeometry")
    flip = b.math("MULTIPLY_ADD", geo.outputs["Backfacing"], -2.0, 1.0)
    normal = b.vector("SCALE", geo.outputs["True Normal"], flip)
    to_station = b.vector("SUBTRACT", tuple(view.station), geo.outputs["Position"])
    distance = b.vector("LENGTH", to_station)
    cos = b.vector("DOT_PRODUCT", normal, b.vector("NORMALIZE", to_station))
    facing = b.math("GREATER_THAN", cos, 0.0)
    # The tolerance of camera_view.occlusion_tolerance, term by term.
    pixel_angle = view.size[0] / depth.size[0] / c
    cos_c = b.math("MAXIMUM", cos, 1e-6)
    tan = b.math(
        "MINIMUM",
        b.math(
            "DIVIDE",
            b.math("SQRT", b.math("MULTIPLY_ADD", cos_c, b.math("MULTIPLY", cos_c, -1.0), 1.0)),
            cos_c,
        ),
        camera_view.MAX_SLOPE,
    )
    tol = b.math(
        "MULTIPLY_ADD",
        distance,
        b.math("MULTIPLY_ADD", tan, 1.5 * pixel_angle, camera_view.DEPTH_RELATIVE),
        camera_view.DEPTH_ABSOLUTE,
    )
    unhidden = b.math("LESS_THAN", distance, b.math("ADD", depth_node.outputs["Color"], tol))
    seen = b.all_of(inside, facing, unhidden)
    seen.node.name = seen.node.label = "Seen"

    shown = b.node("ShaderNodeEmission")
    b.link(photo.outputs["Color"], shown.inputs["Color"])
    masked = b.node("ShaderNodeEmission")
    masked.name = masked.label = "Not seen"
    masked.inputs["Color"].default_value = NOT_SEEN
    mix = b.node("ShaderNodeMixShader")
    b.link(seen, mix.inputs["Fac"])
    b.link(masked.outputs[0], mix.inputs[1])
    b.link(shown.outputs[0], mix.inputs[2])
    out = b.node("ShaderNodeOutputMaterial")
    b.link(mix.outputs[0], out.inputs["Surface"])
    tree.nodes.active = photo  # Workbench's texture colour shows the active image


def assign(obj, mat):
    """Show `mat` on every face of `obj` through object-linked slots (its mesh keeps its materials)."""
    if not obj.material_slots:
        obj.data.materials.append(None)
    for slot in obj.material_slots:
        slot.link = "OBJECT"
        slot.material = mat


def mesh_targets(objects):
    """The objects among `objects` that have a surface to project onto."""
    return [o for o in objects if o is not None and o.type in MESH_TYPES and o.data is not None]


def with_faces(targets, depsgraph=None):
    """The targets without the meshes that have no faces (nothing to show the photo on): those of the
    evaluated mesh (faces a modifier makes count) with the depsgraph, else, cheaply for a poll, the
    mesh's own or any modifier's."""
    if depsgraph is None:
        return [o for o in targets if o.type != "MESH" or o.data.polygons or o.modifiers]
    return [o for o in targets if o.type != "MESH" or o.evaluated_get(depsgraph).data.polygons]


def linked_note(targets):
    """Why the material cannot be given to `targets` (some are linked from a library), or ""."""
    linked = [o.name for o in targets if o.library is not None or o.data.library is not None]
    if not linked:
        return ""
    return rpt_("{} is linked from a library and cannot get a material").format(", ".join(linked))


def project(context, cam, objects, progress=None):
    """The projection material of `cam`'s photo on every object; returns (material, objects, the names
    of the meshes left out because they have no faces)."""
    view = camera_view.solved_view(cam)
    targets = mesh_targets(objects)
    if not targets:
        raise ResectionError(
            rpt_("select one or more meshes to project the photo of '{}' onto").format(cam.name)
        )
    # A mesh of vertices and edges only has no surface to show the photo on.
    depsgraph = context.evaluated_depsgraph_get()
    kept = with_faces(targets, depsgraph)
    faceless = [o.name for o in targets if o not in kept]
    targets = kept
    if not targets:
        raise ResectionError(
            rpt_("{} has no faces: the photo is shown on faces; select a mesh with faces").format(
                ", ".join(faceless)
            )
        )
    linked = linked_note(targets)
    if linked:
        raise ResectionError(linked)
    context.view_layer.update()
    tree = camera_view.scene_tree(context)
    depth = depth_image(view, tree, f"{cam.name} depth", progress)
    name = f"Photo of {cam.name}"
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    build_material(mat, cam, view, depth)
    for obj in targets:
        assign(obj, mat)
    return mat, targets, faceless


class RESECT_OT_project_photo(Reporting, bpy.types.Operator):
    """Give the selected meshes a material that shows the photo through the solved camera (lens,
    shift and distortion included); faces the camera does not see are masked in grey"""

    bl_idname = "resect.project_photo"
    bl_label = "Project Photo"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        cam = state.active_photo_match(context)
        if cam is None:
            cls.poll_message_set("Make a photo-match camera the scene camera (or the active object) first")
            return False
        if not cam.photo_match.has_result:
            cls.poll_message_set("Solve the camera first: its photo is projected through the solved camera")
            return False
        targets = mesh_targets(context.selected_objects)
        if not targets:
            cls.poll_message_set("Select the meshes to project the photo onto")
            return False
        return state.poll_note(cls, linked_note(with_faces(targets)))

    def run(self, context):
        cam = state.active_photo_match(context)
        wm = context.window_manager
        wm.progress_begin(0.0, 1.0)
        try:
            mat, targets, faceless = project(context, cam, context.selected_objects, wm.progress_update)
        finally:
            wm.progress_end()
        self.report(
            {"INFO"},
            rpt_(
                "'{mat}' shows the photo on {n} object(s); their own materials are kept in their meshes"
            ).format(mat=mat.name, n=len(targets)),
        )
        if faceless:  # last: the status bar shows only the last report, and this one must be seen
            self.report(
                {"WARNING"}, rpt_("Left out (no faces to show the photo on): {}").format(", ".join(faceless))
            )
        state.tag_redraw(context)
        return {"FINISHED"}


classes = (RESECT_OT_project_photo,)
register, unregister = bpy.utils.register_classes_factory(classes)
