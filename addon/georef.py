# SPDX-License-Identifier: GPL-3.0-or-later
"""Georeferenced control without float32 loss: exact coordinates on the Empty, a local origin.

Blender keeps object locations in float32 (about 3 cm of resolution at 430 000 m). The exact float64
world coordinates of an imported control point are kept in an ID property of its Empty (ID
properties hold doubles), and the scene is placed at a local origin (an ID property of the scene,
chosen on the first import): the Empty sits at `world - origin`. The solve reads the exact values
(unless the Empty was moved since), so results are in the original coordinates, to the millimetre.
"""

import math

import bpy
from bpy.app.translations import pgettext_rpt as rpt_
from mathutils import Vector

from ..core import ResectionError
from ..core.validation import MAX_COORDINATE
from .reporting import shown_names

EXACT = "photo_resection_world"
ORIGIN = "photo_resection_origin"
# An Empty whose location differs from its exact value by more than this was moved by hand.
MOVED = 1e-3
# Coordinates beyond this make a local origin worth it (float32 keeps millimetres up to ~16 km).
LARGE = 1e4


def origin(scene):
    """The scene's local origin (float64), (0, 0, 0) when none is set; ResectionError when its custom
    property (editable in the Scene Properties) is not three finite numbers: every world position
    would be off by an unknown amount."""
    value = scene.get(ORIGIN)
    if value is None:
        return (0.0, 0.0, 0.0)
    xyz = _numbers(value)
    if xyz is None:
        raise ResectionError(
            rpt_(
                "the scene's custom property '{name}' (its local origin) is not three finite numbers: "
                "set it to the origin's X, Y, Z in Scene Properties > Custom Properties, or delete it if "
                "the scene was never placed at one"
            ).format(name=ORIGIN)
        )
    return xyz


def _numbers(value, count=3):
    """`value` (an ID property) as `count` finite floats, or None."""
    try:
        xyz = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        return None
    return xyz if len(xyz) == count and all(math.isfinite(v) for v in xyz) else None


def check_coordinates(named):
    """Refuse (ResectionError, before any change) world coordinates the solver refuses too: beyond
    MAX_COORDINATE no local origin keeps them apart in float32 (a wrong column or unit, a typo)."""
    huge = [name for name, xyz in named if any(abs(v) > MAX_COORDINATE for v in xyz)]
    if huge:
        shown = shown_names(huge)
        raise ResectionError(
            rpt_(
                "{names}: the coordinates are too large (beyond {limit:g}): check the columns and units"
            ).format(names=shown, limit=MAX_COORDINATE)
        )


def choose_origin(scene, coordinates):
    """Set a local origin for these coordinates if they are large and none is set; returns it."""
    if scene.get(ORIGIN) is None and coordinates:
        far = max(max(abs(c) for c in xyz) for xyz in coordinates)
        if far > LARGE:
            n = len(coordinates)
            # Round to 100 m so the offset reads well in the panel and reports.
            scene[ORIGIN] = [round(sum(xyz[k] for xyz in coordinates) / n, -2) for k in range(3)]
    return origin(scene)


def set_exact(empty, scene, xyz):
    """Place `empty` at exact world coordinates `xyz` (float64) relative to the scene's origin."""
    o = origin(scene)
    empty[EXACT] = [float(v) for v in xyz]
    empty.location = Vector((xyz[0] - o[0], xyz[1] - o[1], xyz[2] - o[2]))


class EvaluatedObjects:
    """`obj in EvaluatedObjects()`: whether Blender evaluates `obj` (world_matrix's `evaluated`). A
    shown object is; for a hidden one the depsgraph's objects are read, once for many questions."""

    def __init__(self):
        self._pointers = None

    def __contains__(self, obj):
        if obj.visible_get():
            return True
        if self._pointers is None:
            self._pointers = {o.original.as_pointer() for o in bpy.context.view_layer.depsgraph.objects}
        return obj.as_pointer() in self._pointers


def evaluated_objects():
    """A fresh EvaluatedObjects (the depsgraph as it is now)."""
    return EvaluatedObjects()


def world_matrix(obj, evaluated=None):
    """The object's world matrix as Blender shows it once the object is visible again.

    An object Blender does not evaluate (hidden in viewports, in a collection disabled in viewports
    or excluded from the view layer) keeps the matrix_world of its last evaluation, which a move
    since (its own, by a re-import, or its parent's) leaves stale. Its matrix is composed as Blender
    composes it: parent's world matrix @ parent inverse @ its own transform (matrix_basis holds the
    deltas). Constraints and bone parents of such an object cannot be composed here: see
    unevaluated_note. `evaluated`: evaluated_objects(), read once by a caller of many."""
    if obj.visible_get():  # shown, so evaluated: the common case, without the set (a drag step's cost)
        return obj.matrix_world
    evaluated = evaluated_objects() if evaluated is None else evaluated
    if obj in evaluated:
        return obj.matrix_world
    if obj.parent is None:
        return obj.matrix_basis
    if obj.parent_type != "OBJECT":
        return obj.matrix_world
    return world_matrix(obj.parent, evaluated) @ obj.matrix_parent_inverse @ obj.matrix_basis


def unevaluated_note(obj, evaluated=None):
    """Why world_matrix cannot give `obj`'s position (it is not evaluated and has constraints, a bone
    or vertex parent or a curve with Path Animation, it or an ancestor not evaluated either), or ""."""
    if obj.visible_get():
        return ""
    evaluated = evaluated_objects() if evaluated is None else evaluated
    node = obj
    while node is not None and node not in evaluated:
        parent = node.parent
        if (
            any(not c.mute and c.influence > 0.0 for c in node.constraints)
            or (parent is not None and node.parent_type != "OBJECT")
            or (parent is not None and parent.type == "CURVE" and parent.data.use_path)  # on its path
        ):
            return rpt_(
                "'{name}' is hidden in viewports (or its collection is disabled in viewports or "
                "excluded from the view layer), so Blender does not update its position (it has "
                "constraints, or a bone or path parent): show it, then solve"
            ).format(name=obj.name)
        node = node.parent
    return ""


def may_follow(obj, mover):
    """Whether `obj`'s world position may change when `mover` (the camera a drag moves) moves or
    the frame changes (playback during a drag): `mover` among it and its ancestors, or one of them
    with a constraint, animation data (keys, drivers) or a parent other than an object (a bone, a
    vertex, a curve with Path Animation). Errs on the side of True: it only decides what
    photo_problem.DragPoints reads again at every drag step."""
    node = obj
    while node is not None:
        if node == mover or len(node.constraints) or node.animation_data is not None:
            return True
        parent = node.parent
        if parent is not None and node.parent_type != "OBJECT":
            return True
        if parent is not None and parent.type == "CURVE" and parent.data.use_path:
            return True
        node = parent
    return False


def world(empty, scene, scene_origin=None, evaluated=None, shown=None):
    """The control point's world coordinates in float64, in the original (georeferenced) system.

    scene_origin, evaluated: origin(scene), evaluated_objects(), read once by a caller of many;
    shown: empty.visible_get() if the caller has it (then its matrix_world is current)."""
    o = origin(scene) if scene_origin is None else scene_origin
    loc = (empty.matrix_world if shown else world_matrix(empty, evaluated)).translation
    local = (loc.x + o[0], loc.y + o[1], loc.z + o[2])
    exact = empty.get(EXACT)
    if exact is not None and empty.parent is None:
        exact = _numbers(exact)  # an edited, malformed one is no better than the location: not used
        if exact is not None and math.dist(exact, local) <= MOVED:
            return exact
    return local


def to_local(scene, xyz):
    """World coordinates (original system) -> Blender's local scene coordinates."""
    o = origin(scene)
    return (xyz[0] - o[0], xyz[1] - o[1], xyz[2] - o[2])
