# SPDX-License-Identifier: GPL-3.0-or-later
"""Project Photo and Bake Photo Texture on meshes users have: mirrored by a negative scale, with
modifiers that drop, mirror or make the faces and UVs, disabled in the viewports, and photos replaced
after the solve. Each gives the right texture or one message with the mesh as it was."""

import importlib

import bpy
import numpy as np
import pytest

from tests.blender.env import MODULE

GREY = 0.18  # project_photo.NOT_SEEN's grey in the baked pixels


def _grey_share(image):
    w, h = image.size
    pixels = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    rgb = pixels.reshape(-1, 4)[:, :3]
    return float(np.mean(np.all(np.abs(rgb - GREY) < 1e-3, axis=1)))


def _box(name, scale_x, uv=True):
    """A box in front of the house (seen by the sample's camera), symmetric in x."""
    mesh = bpy.data.meshes.new(name)
    corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh.from_pydata(corners, [], faces)
    if uv:
        layer = mesh.uv_layers.new(name="UVMap")
        for k, loop in enumerate(layer.data):  # each face its own square of 0.25, as the default cube's
            face, corner = divmod(k, 4)
            du, dv = [(0, 0), (1, 0), (1, 1), (0, 1)][corner]
            loop.uv = ((face % 4 + du) * 0.25, (face // 4 + dv) * 0.25)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.location, obj.scale = (0.0, -7.5, 1.0), (2.0 * scale_x, 0.5, 1.0)
    bpy.context.view_layer.update()
    return obj


def _lathe(obj):
    """The object's mesh made a profile of edges, turned into a surface by a Screw modifier: its
    faces come from the modifier alone."""
    obj.data.clear_geometry()
    obj.data.from_pydata([(1, 0, 0), (1, 0, 1), (1.2, 0, 1.5)], [(0, 1), (1, 2)], [])
    obj.modifiers.new("Screw", "SCREW")
    return obj


def _state(obj):
    """What a refused bake must leave as it was: the mesh's UV maps, its mode, its materials."""
    layers = obj.data.uv_layers
    return (
        [uv.name for uv in layers],
        layers.active.name if layers.active else None,
        obj.mode,
        [s.material for s in obj.material_slots],
        sorted(bpy.data.images.keys()),
    )


def test_a_mirrored_object_bakes_and_projects_as_the_same_object_unmirrored(solved):
    """A negative scale reverses the triangles' winding: before, the bake and the depth map took the
    box's front for its back (the texture 88 % grey instead of 55 %, Project Photo masking it)."""
    api, cam = solved
    camera_view = importlib.import_module(MODULE + ".addon.camera_view")
    view = camera_view.solved_view(cam)
    shares, depths = [], []
    for scale in (1.0, -1.0):
        box = _box(f"Box {scale:+g}", scale)
        shares.append(_grey_share(api.bake_photo_texture([cam], box, 256)))
        depths.append(camera_view.depth_map(view, camera_view.scene_tree(bpy.context), 120))
        bpy.data.objects.remove(box)
    assert shares[0] < 0.8  # the box is seen: its front and a side are coloured
    assert abs(shares[0] - shares[1]) < 0.05, shares  # before the fix: 0.33 apart
    assert np.array_equal(depths[0] == 0.0, depths[1] == 0.0)  # no face taken for a back face
    assert np.abs(depths[0] - depths[1]).max() < 1e-4


def test_a_good_uv_map_of_small_islands_is_used_at_every_size(solved, capsys):
    """Texel centres on a quad's diagonal lie on both its triangles: before, counted as an overlap,
    so the cube's own UV map was replaced at 512 and 1024 px."""
    api, cam = solved
    box = _box("Box", 1.0)
    for size in (512, 1024):
        bpy.context.view_layer.objects.active = box
        capsys.readouterr()
        assert bpy.ops.resect.bake_photo_texture(size=str(size)) == {"FINISHED"}
        assert "Smart UV Project" not in capsys.readouterr().out
        assert [uv.name for uv in box.data.uv_layers] == ["UVMap"]


def test_a_modifier_that_drops_the_uv_maps_is_refused_changing_nothing(solved):
    api, cam = solved
    for uv in (True, False):
        box = _box(f"Remeshed {uv}", 1.0, uv=uv)
        box.modifiers.new("Remesh", "REMESH")
        before = _state(box)
        with pytest.raises(api.ResectionError, match="leave its mesh without the UV map"):
            api.bake_photo_texture([cam], box, 256)
        assert _state(box) == before


def test_a_mirror_modifier_that_overlaps_the_new_uv_map_is_refused_changing_nothing(solved):
    """Smart UV Project unwraps the mesh's own half; the Mirror modifier lays its copy over it, so one
    half would show the other's photo (before: baked so, without a word)."""
    api, cam = solved
    box = _box("Half", 1.0, uv=False)
    mesh = box.data
    mesh.clear_geometry()
    mesh.from_pydata(
        [(0, -0.5, -0.5), (0.5, -0.5, -0.5), (0.5, 0.5, -0.5), (0, 0.5, -0.5)]
        + [(0, -0.5, 0.5), (0.5, -0.5, 0.5), (0.5, 0.5, 0.5), (0, 0.5, 0.5)],
        [],
        [(0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (4, 5, 6, 7), (0, 3, 2, 1)],
    )
    box.modifiers.new("Mirror", "MIRROR")
    before = _state(box)
    with pytest.raises(api.ResectionError, match="lay its new UV map over itself"):
        api.bake_photo_texture([cam], box, 256)
    assert _state(box) == before


def test_a_refused_bake_gives_an_earlier_photo_uv_back_as_it_was(solved):
    """A mesh baked before has its 'Photo UV'; a Mirror modifier added since makes the new unwrap
    overlap: the refusal gives back the old coordinates and the active map (before: both changed)."""
    api, cam = solved
    box = _box("Half", 1.0)
    layers = box.data.uv_layers
    photo_uv = layers.new(name="Photo UV")
    for k, loop in enumerate(photo_uv.data):
        loop.uv = (0.01 * (k % 7), 0.02 * (k % 5))
    layers.active = layers["UVMap"]
    box.data.uv_layers["UVMap"].data[0].uv = (2.0, 2.0)  # outside 0..1: the bake makes its own
    box.modifiers.new("Mirror", "MIRROR")
    before = _state(box)
    coords = [tuple(loop.uv) for loop in layers["Photo UV"].data]
    with pytest.raises(api.ResectionError, match="lay its new UV map over itself"):
        api.bake_photo_texture([cam], box, 256)
    assert _state(box) == before
    assert [tuple(loop.uv) for loop in layers["Photo UV"].data] == coords


@pytest.mark.parametrize("how", ["disabled", "hidden", "not in the view layer", "faces from a modifier"])
def test_a_mesh_smart_uv_cannot_unwrap_is_refused_before_anything_changes(solved, how):
    """Before: Blender's RuntimeError as a traceback, a 'Photo UV' map left behind, and (faces from a
    modifier) the object left in Edit Mode."""
    api, cam = solved
    box = _box("Box", 1.0, uv=False)
    expected = {
        "disabled": "is disabled in the viewports",
        "hidden": "is hidden: show it",
        "not in the view layer": "is not in this view layer",
        "faces from a modifier": "gets its faces from its modifiers",
    }[how]
    if how == "disabled":
        box.hide_viewport = True
    elif how == "hidden":  # H: Smart UV Project unwraps nothing of a hidden mesh
        box.hide_set(True)
    elif how == "not in the view layer":
        bpy.context.scene.collection.objects.unlink(box)
    else:
        _lathe(box)
    bpy.context.view_layer.update()
    before = _state(box)
    with pytest.raises(api.ResectionError, match=expected):
        api.bake_photo_texture([cam], box, 256)
    assert _state(box) == before


def test_project_photo_counts_the_faces_a_modifier_makes(solved):
    api, cam = solved
    lathe = _lathe(_box("Lathe", 1.0, uv=False))
    _mat, targets = api.project_photo(cam, [lathe])  # before: "Lathe has no faces"
    assert targets == [lathe] and lathe.material_slots[0].material.name == f"Photo of {cam.name}"


def test_a_photo_replaced_by_another_shape_after_the_solve_is_not_projected(solved):
    """The camera was solved on the 1200 x 800 photo: another shape's pixels through it would be a
    texture from the wrong photo (before: projected and baked without a word)."""
    api, cam = solved
    image = cam.photo_match.image
    image.scale(600, 600)  # the pixels another photo of another shape would give
    assert tuple(image.size) == (600, 600)
    step = bpy.data.objects["Step"]
    with pytest.raises(api.ResectionError, match="its shape differs"):
        api.project_photo(cam, [step])
    with pytest.raises(api.ResectionError, match="its shape differs"):
        api.bake_photo_texture([cam], step, 256)


def test_a_missing_photo_is_said_missing_not_unsolved(solved, tmp_path):
    api, cam = solved
    image = cam.photo_match.image
    if image.packed_file:
        image.unpack(method="REMOVE")
    image.filepath = str(tmp_path / "gone.png")
    image.reload()
    with pytest.raises(api.ResectionError, match="has no pixels \\(is the file .*gone.png' missing\\?\\)"):
        api.project_photo(cam, [bpy.data.objects["Step"]])
    with pytest.raises(api.ResectionError, match="has no pixels"):
        api.bake_photo_texture([cam], bpy.data.objects["Step"], 256)


def test_the_texture_size_is_at_most_4096(solved):
    api, cam = solved
    with pytest.raises(api.ResectionError, match="from 16 to 4096, got 8192"):
        api.bake_photo_texture([cam], bpy.data.objects["Step"], 8192)
