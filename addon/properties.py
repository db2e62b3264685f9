# SPDX-License-Identifier: GPL-3.0-or-later
"""RNA state of Photo Resection: everything lives in the .blend and survives undo.

- ``Object.photo_match`` (PR_PhotoMatch): on a camera, its photo, image points, settings and last
  result. One camera per photo; several photo matches can live in one scene.
  Its lines (PR_Line), origin and reference distance (PR_Reference) and camera priors (PR_Priors)
  are what the Draw Lines tool (line_tool.py) and the panel edit; photo_problem.py reads them.
- ``Object.photo_control`` (PR_ControlPoint): on an Empty, marks it as a control point (known
  position) or a tie point (position unknown, found by Solve Block), and keeps a tie point's
  standard errors and covariance from the last block adjustment.
- ``Scene.photo_block`` (PR_BlockDisplay): how the block's tie points are shown (error ellipsoids).
Update callbacks only tag redraws: they run whenever the property is set (by the UI, a script or
one of our own operators, in the middle of its work), so anything more there, and above all an
operator call, would run at times nobody chose.
"""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from . import state


def _redraw(self, context):
    state.tag_redraw(context)


def _is_empty(self, obj):
    return obj.type == "EMPTY"


def _control_index_get(pm):
    obj = pm.next_control
    return bpy.data.objects.find(obj.name) if obj is not None else -1


def _control_index_set(pm, value):
    # A click in the control-point list (control_list.py) chooses the next control point.
    pm.next_control = bpy.data.objects[value] if 0 <= value < len(bpy.data.objects) else None


class PR_ImagePoint(bpy.types.PropertyGroup):
    """A point picked on the photo, paired with a control point."""

    # `name` (inherited) is the pair's name: by default the control point's name.
    control_point: PointerProperty(
        type=bpy.types.Object,
        name="Control Point",
        description="The Empty at the known 3D position of this image point",
        poll=_is_empty,
        update=_redraw,
    )
    image: FloatVectorProperty(
        name="Pixel",
        description="Position on the photo in pixels: origin at the top-left corner, v down",
        size=2,
        precision=2,
        update=_redraw,
    )
    enabled: BoolProperty(name="Use", description="Use this pair in the solve", default=True)
    weight: FloatProperty(
        name="Weight",
        description="Weight of this pair in the least squares (1 = normal)",
        default=1.0,
        min=1e-6,
        soft_max=10.0,
    )
    is_check: BoolProperty(
        name="Check Point",
        description="Keep this pair out of the solve; its residual is an independent accuracy figure",
        default=False,
    )
    flag: StringProperty(default="", description="After a solve: 'outlier' or 'check'")
    has_residual: BoolProperty(default=False)
    residual: FloatVectorProperty(
        name="Residual",
        description="Picked minus reprojected position after the last solve, in pixels (v down)",
        size=2,
        precision=3,
    )
    # Set when a click's pair looked wrong (picking.py): left out of every solve until the user decides.
    held_out: BoolProperty(
        name="Held Out",
        description="This pair looked wrong when it was picked: it stays out of the solve until you keep it",
        default=False,
        update=_redraw,
    )


# A line's world direction: an axis (the sign does not matter to the solve) or two control points.
DIRECTIONS = (
    ("x", "X", "Along the world X axis (drawn red)"),
    ("y", "Y", "Along the world Y axis (drawn green)"),
    ("z", "Z", "Along the world Z axis (drawn blue)"),
    ("-x", "-X", "Along the world X axis, pointing the other way"),
    ("-y", "-Y", "Along the world Y axis, pointing the other way"),
    ("-z", "-Z", "Along the world Z axis, pointing the other way"),
    ("POINTS", "Points", "Parallel to the line from one control point to another (drawn grey)"),
)
AXES = (
    ("x", "X", "The world X axis"),
    ("y", "Y", "The world Y axis"),
    ("z", "Z", "The world Z axis"),
)


class PR_Line(bpy.types.PropertyGroup):
    """A straight edge drawn on the photo: a segment along a known world direction."""

    # `name` (inherited) is unique within the photo match (line_tool.add_line).
    endpoint_a: FloatVectorProperty(
        name="Start",
        description="First endpoint in pixels (top-left origin, v down)",
        size=2,
        precision=2,
        update=_redraw,
    )
    endpoint_b: FloatVectorProperty(
        name="End",
        description="Second endpoint in pixels (top-left origin, v down)",
        size=2,
        precision=2,
        update=_redraw,
    )
    direction: EnumProperty(
        name="Direction", description="The world direction of this edge", items=DIRECTIONS, update=_redraw
    )
    direction_from: PointerProperty(
        type=bpy.types.Object,
        name="From",
        description="Control point the direction starts at",
        poll=_is_empty,
    )
    direction_to: PointerProperty(
        type=bpy.types.Object, name="To", description="Control point the direction points to", poll=_is_empty
    )
    use_through: BoolProperty(
        name="Through Points",
        description="The edge lies on the 3D line through two control points (its direction follows)",
        default=False,
        update=_redraw,
    )
    through_a: PointerProperty(
        type=bpy.types.Object,
        name="Through",
        description="First control point on the edge's 3D line",
        poll=_is_empty,
    )
    through_b: PointerProperty(
        type=bpy.types.Object,
        name="And",
        description="Second control point on the edge's 3D line",
        poll=_is_empty,
    )
    sigma: FloatProperty(
        name="Sigma",
        description="Standard deviation of the endpoints across the line, in pixels",
        default=1.0,
        min=1e-3,
        soft_max=20.0,
    )
    enabled: BoolProperty(name="Use", description="Use this line in the solve", default=True, update=_redraw)
    # After a solve: the signed distances of both endpoints from the predicted image line (px).
    has_residual: BoolProperty(default=False)
    residual: FloatVectorProperty(name="Residual", size=2, precision=3)
    rms: FloatProperty(name="RMS", precision=3)
    flag: StringProperty(default="", description="After a solve: the core's flag (e.g. 'outlier')")


class PR_Reference(bpy.types.PropertyGroup):
    """The world origin's pixel and a reference distance: the position and scale without control points."""

    use_origin: BoolProperty(
        name="Origin",
        description="The world origin is at a pixel of the photo",
        default=False,
        update=_redraw,
    )
    origin: FloatVectorProperty(
        name="Origin Pixel",
        description="Where the world origin is on the photo, in pixels (top-left origin, v down)",
        size=2,
        precision=2,
        update=_redraw,
    )
    use_distance: BoolProperty(
        name="Reference Distance",
        description="A known length along an axis from the origin: the scale of the scene",
        default=False,
        update=_redraw,
    )
    point_a: FloatVectorProperty(
        name="Start",
        description="First end of the reference distance, in pixels",
        size=2,
        precision=2,
        update=_redraw,
    )
    point_b: FloatVectorProperty(
        name="End",
        description="Second end of the reference distance, in pixels",
        size=2,
        precision=2,
        update=_redraw,
    )
    use_anchor: BoolProperty(
        name="Anchor",
        description="The two ends lie on the axis line through the anchor pixel, not through the origin "
        "(fSpy's reference distance: the anchor is a point of the plane through the origin across the axis)",
        default=False,
        update=_redraw,
    )
    anchor: FloatVectorProperty(
        name="Anchor Pixel",
        description="Where the reference's axis line meets the plane through the origin across the axis, "
        "in pixels",
        size=2,
        precision=2,
        update=_redraw,
    )
    axis: EnumProperty(
        name="Axis",
        description="The axis the reference distance runs along (its line passes the origin or the anchor)",
        items=AXES,
        default="x",
        update=_redraw,
    )
    length: FloatProperty(
        name="Length",
        description="The real length between the two ends, in the scene's units",
        default=1.0,
        min=0.0,
        subtype="DISTANCE",
        unit="LENGTH",
    )
    sigma: FloatProperty(
        name="Sigma",
        description="Standard deviation of the length, in the scene's units (0: exact)",
        default=0.0,
        min=0.0,
        subtype="DISTANCE",
        unit="LENGTH",
    )


class PR_Priors(bpy.types.PropertyGroup):
    """What is known about the camera before the solve, each with its standard deviation (0: fixed)."""

    use_focal: BoolProperty(
        name="Focal Length Prior",
        description="Weigh the focal length towards a known value (from EXIF or the lens)",
        default=False,
    )
    focal_mm: FloatProperty(
        name="Focal Length", description="The known focal length", default=50.0, min=0.1, unit="CAMERA"
    )
    focal_sigma_mm: FloatProperty(
        name="Sigma", description="Its standard deviation (0: fixed)", default=1.0, min=0.0, unit="CAMERA"
    )
    use_centre: BoolProperty(
        name="Principal Point at Centre",
        description="Weigh the principal point towards the centre of the photo",
        default=False,
    )
    centre_sigma_px: FloatProperty(
        name="Sigma", description="Standard deviation in pixels (0: fixed)", default=10.0, min=0.0
    )
    use_roll: BoolProperty(
        name="Zero Roll",
        description="The horizon is level: weigh the roll about the view axis towards 0",
        default=False,
    )
    roll_deg: FloatProperty(
        name="Roll", description="The roll about the view axis in degrees (0: the horizon level)", default=0.0
    )
    roll_sigma_deg: FloatProperty(
        name="Sigma", description="Standard deviation in degrees (0: fixed)", default=1.0, min=0.0
    )
    use_height: BoolProperty(
        name="Camera Height",
        description="The camera is at a known height above a plane Z = constant",
        default=False,
    )
    height: FloatProperty(
        name="Height",
        description="Camera height above the plane",
        default=1.6,
        subtype="DISTANCE",
        unit="LENGTH",
    )
    height_sigma: FloatProperty(
        name="Sigma",
        description="Its standard deviation (0: fixed)",
        default=0.1,
        min=0.0,
        subtype="DISTANCE",
        unit="LENGTH",
    )
    height_plane: FloatProperty(
        name="Plane Z",
        description="The height of the plane the camera height is measured from",
        default=0.0,
        subtype="DISTANCE",
        unit="LENGTH",
    )


class PR_PhotoMatch(bpy.types.PropertyGroup):
    """A photo matched by a camera: the image, the pairs, the settings and the last result."""

    is_photo_match: BoolProperty(default=False)
    image: PointerProperty(type=bpy.types.Image, name="Photo", update=_redraw)
    points: CollectionProperty(type=PR_ImagePoint)
    active_point: IntProperty(name="Active Pair", default=0, update=_redraw)
    lines: CollectionProperty(type=PR_Line)
    active_line: IntProperty(name="Active Line", default=0, update=_redraw)
    signed_directions: BoolProperty(
        name="Axis Signs as Drawn",
        description="Each line's axis, with its sign, runs into the scene towards its vanishing point "
        "(fSpy's rule, set by Import fSpy): it chooses among the half-turned cameras the lines fit equally. "
        "Off: the one with world +Z rising in the photo",
        default=False,
    )
    new_line_direction: EnumProperty(
        name="New Lines",
        description="The axis of the next line drawn (keys 1, 2, 3 or Shift+X, Y, Z in the Draw Lines tool)",
        items=DIRECTIONS[:3],
        default="x",
    )
    reference: PointerProperty(type=PR_Reference)
    priors: PointerProperty(type=PR_Priors)
    principal_point: FloatVectorProperty(
        name="Principal Point",
        description="Principal point in pixels (top-left origin, v down); the camera's shift follows it",
        size=2,
        precision=2,
    )
    use_image_centre: BoolProperty(
        name="Principal Point at Centre",
        description="Assume the principal point at the centre of the photo",
        default=True,
    )
    live_solve: BoolProperty(
        name="Live Solve",
        description="Re-solve while a point is dragged, moving the camera with it",
        default=True,
    )
    residual_scale: FloatProperty(
        name="Residual Scale",
        description="Exaggeration of the residual vectors drawn on the photo and in the camera view",
        default=20.0,
        min=1.0,
        soft_max=1000.0,
        update=_redraw,
    )
    show_overlay: BoolProperty(name="Show Overlay", default=True, update=_redraw)
    # What to solve besides the pose (locked when off), and the distortion in use.
    solve_focal: BoolProperty(name="Focal Length", description="Solve the focal length", default=False)
    solve_principal_point: BoolProperty(
        name="Principal Point",
        description="Solve the principal point (needs control off one plane)",
        default=False,
    )
    solve_k1: BoolProperty(name="k1", description="Solve the radial distortion k1", default=False)
    solve_k2: BoolProperty(name="k2", description="Solve the radial distortion k2", default=False)
    solve_k3: BoolProperty(name="k3", description="Solve the radial distortion k3", default=False)
    k1: FloatProperty(
        name="k1", description="Radial distortion (Brown, as Blender's 'Polynomial')", default=0.0
    )
    k2: FloatProperty(
        name="k2", description="Radial distortion (Brown, as Blender's 'Polynomial')", default=0.0
    )
    k3: FloatProperty(
        name="k3", description="Radial distortion (Brown, as Blender's 'Polynomial')", default=0.0
    )
    clip: PointerProperty(
        type=bpy.types.MovieClip,
        name="Undistorted Photo",
        description="The photo as a movie clip whose camera holds the solved distortion",
    )
    remove_outliers: BoolProperty(
        name="Leave Out Flagged Pairs",
        description="Solve without the pairs the blunder test flags as wrong or swapped",
        default=False,
    )
    # The last result (the core's output dict as JSON) and the few numbers the panel shows.
    has_result: BoolProperty(default=False)
    result_json: StringProperty(default="")
    error: StringProperty(default="", description="Why the last solve failed")
    focal_source: StringProperty(default="", description="Where the focal length came from")
    exif_note: StringProperty(default="", description="Why the photo's EXIF focal length was not used")
    orientation_note: StringProperty(
        default="", description="The photo's EXIF turns it for display elsewhere, which Blender does not"
    )
    # The control point the next click on the photo takes (control_list.py), and the list's index.
    next_control: PointerProperty(
        type=bpy.types.Object,
        name="Next Control Point",
        description="The control point the next click on the photo pairs with",
        poll=_is_empty,
        update=_redraw,
    )
    control_index: IntProperty(
        name="Control Point",
        description="Click a control point to make it the one the next click on the photo takes",
        get=lambda self: _control_index_get(self),
        set=lambda self, value: _control_index_set(self, value),
    )
    last_solve_ms: FloatProperty(default=0.0, description="How long the last solve took, milliseconds")
    error_input: StringProperty(default="", description="Digest of the input the last error was about")
    lens_group: StringProperty(
        name="Lens Group",
        description="Photo matches with the same lens group share one lens (focal length, principal "
        "point, distortion) in Solve Block; empty: a lens of its own",
        default="",
    )
    in_block: BoolProperty(
        name="In Block",
        description="Take part in Solve Block, Measure Tie Points and the block exports. Off: left out of "
        "them, the camera kept where it is",
        default=True,
        update=_redraw,
    )
    focal_unknown: BoolProperty(
        name="Lens Unknown",
        description="No trustworthy focal length (New Photo Match found none in EXIF): the solve frees it "
        "once the pairs allow. Untick if the focal length shown is right",
        default=False,
        update=_redraw,
    )


class PR_ControlPoint(bpy.types.PropertyGroup):
    """Marks an Empty as a control point: a known 3D position for photo matching."""

    is_control: BoolProperty(name="Control Point", default=False, update=_redraw)
    is_tie: BoolProperty(
        name="Tie Point",
        description="A point seen in several photos whose position Solve Block finds",
        default=False,
        update=_redraw,
    )
    # After Solve Block: the tie point was placed (its position is known), and its standard errors.
    placed: BoolProperty(default=False)
    has_std_error: BoolProperty(default=False)
    std_error: FloatVectorProperty(
        name="Standard Error",
        description="Standard errors of the adjusted position in X, Y, Z (world units)",
        size=3,
        precision=5,
    )
    has_covariance: BoolProperty(default=False)
    covariance: FloatVectorProperty(
        name="Covariance",
        description="Covariance matrix of the adjusted position, row by row (world units squared)",
        size=9,
        precision=8,
    )


# Radius of the confidence ellipsoid in standard deviations: the square root of the chi-square
# quantile with 3 degrees of freedom (a 3D normal's squared Mahalanobis distance is chi-square(3)).
CONFIDENCE = {"68": 1.8724, "95": 2.7955, "99": 3.3682}


class PR_BlockDisplay(bpy.types.PropertyGroup):
    show_ellipsoids: BoolProperty(
        name="Error Ellipsoids",
        description="Draw each adjusted tie point's confidence ellipsoid in the 3D View",
        default=False,
        update=_redraw,
    )
    confidence: EnumProperty(
        name="Confidence",
        description="Probability that the true point lies inside its ellipsoid",
        items=[
            ("68", "68%", "1.87 standard deviations along each axis of the ellipsoid (68% of a 3D normal)"),
            ("95", "95%", "The usual confidence level of survey reports"),
            ("99", "99%", "A cautious bound"),
        ],
        default="95",
        update=_redraw,
    )
    exaggeration: FloatProperty(
        name="Exaggeration",
        description="Draw the ellipsoids this many times larger than they are, to see small ones",
        default=1.0,
        min=1.0,
        max=1e6,
        soft_max=1e4,
        update=_redraw,
    )


classes = (PR_ImagePoint, PR_Line, PR_Reference, PR_Priors, PR_PhotoMatch, PR_ControlPoint, PR_BlockDisplay)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.photo_match = PointerProperty(type=PR_PhotoMatch)
    bpy.types.Object.photo_control = PointerProperty(type=PR_ControlPoint)
    bpy.types.Scene.photo_block = PointerProperty(type=PR_BlockDisplay)


def unregister():
    del bpy.types.Scene.photo_block
    del bpy.types.Object.photo_control
    del bpy.types.Object.photo_match
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
