# SPDX-License-Identifier: GPL-3.0-or-later
"""The photo on the model (project_photo.py, bake_texture.py) on the sample house, the installed extension.

The sample's photo was rendered by Cycles from a known camera (sample_blend/make_sample.py); the
house's meshes are the model. After a solve from the sample's picks, a render through the solved
camera of the model wearing the photo (projected, or baked into a texture) must give the photo back:
the mean absolute difference over the pixels the model covers, away from its outline (the coverage
mask eroded), is measured, printed and held below 2 % of the intensity range. Comparison images go
to docs/ when PR_DOCS_IMAGES is set.
"""

import importlib
import os
import re

import bpy
import numpy as np
import pytest
from mathutils import Vector

from tests.blender.env import MODULE, ROOT
from tests.blender.test_mesh_points import SAMPLE, T

HOUSE = ("Walls", "Roof", "Chimney", "Front frames", "Side frames", "Step", "Path")
LIMIT = 0.02  # of the intensity range 0..1
ERODE_PX = 3  # the coverage mask is eroded by this many pixels of the full-size photo
DOCS = ROOT / "docs"


def _top_down(image):
    w, h = image.size
    buf = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(buf)
    return buf.reshape(h, w, 4)[::-1].astype(float)


def _render(path, percentage=100):
    """The scene rendered through its camera to a PNG (colours unchanged), read back (rows from the top)."""
    scene = bpy.context.scene
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.dither_intensity = 0.0
    scene.render.film_transparent = True
    scene.render.resolution_percentage = percentage
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    pixels = _top_down(image)
    bpy.data.images.remove(image)
    return pixels


def _box_down(pixels, factor):
    h, w = pixels.shape[0] // factor, pixels.shape[1] // factor
    return pixels[: h * factor, : w * factor].reshape(h, factor, w, factor, -1).mean(axis=(1, 3))


def _erode(mask, n):
    out = mask.copy()
    for _ in range(n):
        out[1:-1, 1:-1] &= out[:-2, 1:-1] & out[2:, 1:-1] & out[1:-1, :-2] & out[1:-1, 2:]
        out[[0, -1], :] = False
        out[:, [0, -1]] = False
    return out


def _difference(render, photo, erode):
    """(mean absolute difference over the eroded coverage, the mask, the difference image)."""
    covered = _erode(render[..., 3] > 0.999, erode)
    diff = np.abs(render[..., :3] - photo[..., :3]).mean(axis=2)
    return float(diff[covered].mean()), covered, diff


def _save_docs(name, *panels):
    """The panels (height, width, 3 or 4) side by side, about 300 px wide each, as docs/NAME.png,
    when PR_DOCS_IMAGES is set."""
    if not os.environ.get("PR_DOCS_IMAGES"):
        return
    strip = np.concatenate([p[..., :3] for p in panels], axis=1)
    strip = _box_down(strip, max(1, round(panels[0].shape[1] / 300)))
    out = np.ones((*strip.shape[:2], 4))
    out[..., :3] = strip
    image = bpy.data.images.new(name, out.shape[1], out.shape[0])
    image.pixels.foreach_set(out[::-1].astype(np.float32).ravel())
    image.filepath_raw = str(DOCS / f"{name}.png")
    image.file_format = "PNG"
    image.save()
    bpy.data.images.remove(image)


def _compare_panels(render, photo, diff, covered):
    """Photo | render (black where the model is not) | |difference| x 10 over the measured pixels."""
    heat = np.clip(diff * 10.0, 0.0, 1.0) * covered
    return photo, np.where(render[..., 3:] > 0, render[..., :3], 0.0), np.stack([heat] * 3, axis=2)


def _select(names):
    for obj in bpy.context.scene.objects:
        obj.select_set(obj.name in names)
    bpy.context.view_layer.objects.active = bpy.data.objects[names[0]]


def _cycles(samples=16):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False


def test_project_photo_through_the_solved_camera_gives_the_photo_back(solved, tmp_path):
    api, cam = solved
    photo = _top_down(cam.photo_match.image)
    meshes = [o.name for o in bpy.context.scene.objects if o.type == "MESH"]
    _select(meshes)
    assert bpy.ops.resect.project_photo("EXEC_DEFAULT", True) == {"FINISHED"}
    mat = bpy.data.materials["Photo of " + cam.name]
    for name in meshes:
        assert all(s.link == "OBJECT" and s.material == mat for s in bpy.data.objects[name].material_slots)
    _cycles()
    render = _render(tmp_path / "projected.png", 50)
    mad, covered, diff = _difference(render, _box_down(photo, 2), ERODE_PX // 2 + 1)
    print(
        f"\nProject Photo, Cycles at 600 x 400: mean |render - photo| = {mad * 100:.2f} % over "
        f"{covered.mean() * 100:.0f} % of the frame"
    )
    _save_docs("project_photo_compare", *_compare_panels(render, _box_down(photo, 2), diff, covered))
    assert covered.mean() > 0.5
    assert mad < LIMIT


def _look_from(location, target):
    data = bpy.data.cameras.new("Witness")
    data.lens = 24.0
    obj = bpy.data.objects.new("Witness", data)
    bpy.context.scene.collection.objects.link(obj)
    obj.location = location
    obj.rotation_euler = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()
    return obj


def test_faces_the_camera_does_not_see_are_masked(solved, tmp_path):
    from bpy_extras.object_utils import world_to_camera_view

    api, cam = solved
    scene = bpy.context.scene
    meshes = [o for o in scene.objects if o.type == "MESH"]
    mat, targets = api.project_photo(cam, meshes)
    assert len(targets) == len(meshes)
    mat.node_tree.nodes["Not seen"].inputs["Color"].default_value = (1.0, 0.0, 1.0, 1.0)
    station = cam.matrix_world.translation.copy()
    depsgraph = bpy.context.evaluated_depsgraph_get()

    def hidden(point):
        """Something stands between the solved camera and the point (Blender's own ray cast)."""
        ray = Vector(point) - station
        return scene.ray_cast(depsgraph, station, ray.normalized(), distance=ray.length - 0.05)[0]

    def top(x, y):
        """The surface point seen from straight above (x, y)."""
        hit, location, *_ = scene.ray_cast(depsgraph, Vector((x, y, 50.0)), Vector((0.0, 0.0, -1.0)))
        assert hit
        return tuple(location)

    # The truth of each point, from the geometry alone: hidden, or facing away, or seen.
    ground_behind = top(0.5, T.house.HY + 1.5)
    back_slope = top(0.0, T.house.HY * 0.5)  # the roof's slope that faces +y, away from the camera
    assert ground_behind[2] == pytest.approx(0.0) and hidden(ground_behind)
    assert station.y < -T.house.HY  # the camera is in front: the back slope turns its back to it
    seen = {
        "the ground in front of the house": top(4.0, -T.house.HY - 4.0),
        "the front roof slope": top(1.0, -T.house.HY * 0.5),
        "the path": top(0.0, -7.0),
    }
    for label, point in seen.items():
        assert not hidden(point), label
    # A witness camera high above the house sees the roof's two slopes and the ground around it.
    scene.camera = _look_from((1.0, 6.0, 32.0), (0.0, 0.0, 1.0))
    _cycles(8)
    scene.render.resolution_x, scene.render.resolution_y = 480, 360
    render = _render(tmp_path / "witness.png")
    if os.environ.get("PR_DOCS_IMAGES"):  # the masked faces from behind the house, for README
        scene.camera = _look_from((-15.0, -6.0, 8.0), (0.0, 0.0, 1.5))
        behind = _render(tmp_path / "behind.png")
        scene.camera = _look_from((1.0, 6.0, 32.0), (0.0, 0.0, 1.0))
        _save_docs("project_photo_mask", behind, render)

    def colour(world):
        v = world_to_camera_view(scene, scene.camera, Vector(world))
        col, row = int(v.x * 480), int((1.0 - v.y) * 360)
        assert 2 <= col < 478 and 2 <= row < 358 and v.z > 0, world
        return render[row - 2 : row + 3, col - 2 : col + 3, :3].mean(axis=(0, 1))

    magenta = np.array([1.0, 0.0, 1.0])
    for label, point in (
        ("the ground behind the house (hidden by it)", ground_behind),
        ("the back roof slope", back_slope),
    ):
        assert np.abs(colour(point) - magenta).max() < 0.05, label
    for label, point in seen.items():
        assert np.abs(colour(point) - magenta).max() > 0.3, label


def test_bake_photo_texture_reproduces_the_photo(solved, tmp_path):
    api, cam = solved
    photo = _top_down(cam.photo_match.image)
    # The house as one mesh, as a scan or a CAD model would come.
    _select(HOUSE)
    bpy.ops.object.join()
    house = bpy.context.view_layer.objects.active
    assert house.name in HOUSE
    image = api.bake_photo_texture([cam], house, 2048)
    assert image.packed_file is not None and tuple(image.size) == (2048, 2048)
    mat = house.material_slots[0].material
    assert mat.name == "Baked photo of " + house.name
    assert house.data.uv_layers.get("Photo UV") is not None
    # Only the house in the render (the ground is not baked), flat texture colours: Workbench.
    bpy.data.objects["Ground"].hide_render = True
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "FLAT"
    scene.display.shading.color_type = "TEXTURE"
    # Anti-aliasing would filter the photo a second time (the photo's pixels are already Cycles'
    # filtered samples): the render that should give them back samples each pixel's centre once.
    # The anti-aliased figure is printed too.
    scene.display.render_aa = "8"
    smoothed, _, _ = _difference(_render(tmp_path / "baked_aa.png"), photo, ERODE_PX)
    scene.display.render_aa = "OFF"
    render = _render(tmp_path / "baked.png")
    mad, covered, diff = _difference(render, photo, ERODE_PX)
    print(
        f"\nBake Photo Texture (2048 px), Workbench at 1200 x 800: mean |render - photo| = "
        f"{mad * 100:.2f} % over {covered.mean() * 100:.0f} % of the frame "
        f"({smoothed * 100:.2f} % with 8 x anti-aliasing)"
    )
    _save_docs("bake_photo_texture_compare", *_compare_panels(render, photo, diff, covered))
    assert covered.mean() > 0.1
    assert mad < LIMIT


def test_the_material_maps_through_the_lens_distortion_as_the_overlay_does(solved, tmp_path):
    """With distortion and shift, the material's photo position of a surface point is the overlay's
    (core/image_projection.py): the photo is swapped for a gradient whose colour is its own (u, v)."""
    api, cam = solved
    core = importlib.import_module(MODULE + ".core.geometry.image_projection")
    pm = cam.photo_match
    pm.k1, pm.k2, pm.k3 = -0.12, 0.05, 0.01
    scene = bpy.context.scene
    meshes = [o for o in scene.objects if o.type == "MESH"]
    mat, _ = api.project_photo(cam, meshes)
    w, h = pm.image.size
    gradient = bpy.data.images.new("gradient", w, h, float_buffer=True)
    gradient.colorspace_settings.name = "Non-Color"
    cols, rows = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
    rgba = np.stack([cols, rows, np.zeros_like(cols), np.ones_like(cols)], axis=2)  # v up, as UV
    gradient.pixels.foreach_set(rgba.astype(np.float32).ravel())
    photo_node = mat.node_tree.nodes["Photo"]
    photo_node.image = gradient
    photo_node.interpolation = "Linear"
    mat.node_tree.nodes["Not seen"].inputs["Color"].default_value = (5.0, 5.0, 5.0, 1.0)
    _cycles(1)
    scene.cycles.filter_width = 0.01  # each pixel's value at its centre
    scene.view_settings.view_transform = "Raw"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.resolution_percentage = 25
    scene.render.film_transparent = True
    scene.render.filepath = str(tmp_path / "uv.exr")
    bpy.ops.render.render(write_still=True)
    out = bpy.data.images.load(str(tmp_path / "uv.exr"))
    render = _top_down(out)
    rh, rw = render.shape[:2]
    # The surface point at each sampled pixel centre, by Blender's own camera frame and ray cast.
    frame = [cam.matrix_world @ c for c in cam.data.view_frame(scene=scene)]  # tr, br, bl, tl
    tr, br, _bl, tl = frame
    station = cam.matrix_world.translation
    depsgraph = bpy.context.evaluated_depsgraph_get()
    errors = []
    for row in range(4, rh - 4, 6):
        for col in range(4, rw - 4, 6):
            value = render[row, col]
            if value[3] < 0.999 or value[0] > 2.0:  # sky, or masked
                continue
            a, b = (col + 0.5) / rw, (row + 0.5) / rh
            target = tl + (tr - tl) * a + (br - tr) * b
            hit, location, *_ = scene.ray_cast(depsgraph, station, (target - station).normalized())
            if not hit:
                continue
            expected = core.world_to_pixel([tuple(location)], *_core_view(cam, scene), (pm.k1, pm.k2, pm.k3))[
                0
            ]
            got = (value[0] * w, (1.0 - value[1]) * h)
            errors.append(np.hypot(got[0] - expected[0], got[1] - expected[1]))
    errors = np.array(errors)
    print(
        f"\nmaterial vs overlay projection (k1 -0.12, k2 0.05, k3 0.01): {len(errors)} pixels, "
        f"median {np.median(errors):.3f} px, 99th percentile {np.percentile(errors, 99):.3f} px"
    )
    assert len(errors) > 800
    assert np.median(errors) < 0.05 and np.percentile(errors, 99) < 0.5


def _core_view(cam, scene):
    """(station, cam_to_world, principal distance, principal point, size) of the camera, the overlay's."""
    problem = importlib.import_module(MODULE + ".addon.photo_problem")
    size = tuple(cam.photo_match.image.size)
    c, pp = problem.camera_interior(cam, size)
    station, cam_to_world = problem.camera_pose(cam)
    return station, cam_to_world, c, pp, size


def _slots(names):
    return {
        n: [(s.link, s.material.name if s.material else None) for s in bpy.data.objects[n].material_slots]
        for n in names
    }


def test_refusals_change_nothing(api):
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLE))
    api = importlib.import_module(MODULE + ".addon.api")
    cam = bpy.context.scene.camera
    _select(list(HOUSE))
    before = (_slots(HOUSE), sorted(bpy.data.materials.keys()), sorted(bpy.data.images.keys()))
    assert not bpy.ops.resect.project_photo.poll()  # not solved yet
    assert not bpy.ops.resect.bake_photo_texture.poll()
    with pytest.raises(api.ResectionError, match="not been solved"):
        api.project_photo(cam, [bpy.data.objects["Walls"]])
    with pytest.raises(api.ResectionError, match="not been solved"):
        api.bake_photo_texture([cam], bpy.data.objects["Step"], 256)
    api.solve(cam)
    with pytest.raises(api.ResectionError, match="meshes"):
        api.project_photo(cam, [bpy.data.objects["Wall FL base"]])  # an Empty: no surface
    with pytest.raises(api.ResectionError, match="texture size"):
        api.bake_photo_texture([cam], bpy.data.objects["Step"], 4)
    # A script's wrong types: one message each, never a TypeError or a size quietly cut down.
    for size in ("big", 512.5, float("inf"), None, True):
        words = r"texture size must be a whole number.*got " + re.escape(repr(size))
        with pytest.raises(api.ResectionError, match=words):
            api.bake_photo_texture([cam], bpy.data.objects["Step"], size)
    for objects in (None, 5, "Walls", bpy.data.objects["Walls"]):
        with pytest.raises(api.ResectionError, match="objects to project the photo onto must be a list"):
            api.project_photo(cam, objects)
    with pytest.raises(api.ResectionError, match="cameras to bake from must be a list"):
        api.bake_photo_texture(None, bpy.data.objects["Step"], 512)
    with pytest.raises(api.ResectionError, match="mesh"):
        api.bake_photo_texture([cam], bpy.data.objects["Wall FL base"], 256)
    with pytest.raises(api.ResectionError, match="no solved"):
        api.bake_photo_texture([], bpy.data.objects["Step"], 256)
    empty_mesh = bpy.data.objects.new("No faces", bpy.data.meshes.new("No faces"))
    bpy.context.scene.collection.objects.link(empty_mesh)
    with pytest.raises(api.ResectionError, match="no faces"):
        api.bake_photo_texture([cam], empty_mesh, 256)
    assert not empty_mesh.data.uv_layers
    with pytest.raises(api.ResectionError, match="No faces has no faces"):
        api.project_photo(cam, [empty_mesh])
    assert not empty_mesh.material_slots
    bpy.data.objects.remove(empty_mesh)
    assert (_slots(HOUSE), sorted(bpy.data.materials.keys()), sorted(bpy.data.images.keys())) == before
    for obj in bpy.context.scene.objects:
        obj.select_set(False)
    assert not bpy.ops.resect.project_photo.poll()  # nothing selected
    _select(list(HOUSE))
    assert bpy.ops.resect.project_photo.poll()


def test_a_mesh_without_faces_is_left_out_of_the_projection(solved):
    api, cam = solved
    empty_mesh = bpy.data.objects.new("Edges only", bpy.data.meshes.new("Edges only"))
    bpy.context.scene.collection.objects.link(empty_mesh)
    _select(["Edges only", "Step"])
    assert bpy.ops.resect.project_photo() == {"FINISHED"}
    assert bpy.data.objects["Step"].material_slots[0].material.name == f"Photo of {cam.name}"
    assert not empty_mesh.material_slots
    _mat, targets = api.project_photo(cam, [empty_mesh, bpy.data.objects["Path"]])
    assert [o.name for o in targets] == ["Path"] and not empty_mesh.material_slots


def test_both_commands_undo_in_one_step(solved):
    api, cam = solved
    names = ["Step", "Path"]
    _select(names)
    bpy.ops.ed.undo_push(message="start")
    start = (_slots(names), sorted(bpy.data.materials.keys()), sorted(bpy.data.images.keys()))
    uvs = [uv.name for uv in bpy.data.objects["Step"].data.uv_layers]
    assert bpy.ops.resect.project_photo("EXEC_DEFAULT", True) == {"FINISHED"}
    projected = (_slots(names), sorted(bpy.data.materials.keys()), sorted(bpy.data.images.keys()))
    assert projected != start
    assert bpy.ops.resect.bake_photo_texture("EXEC_DEFAULT", True, size="512") == {"FINISHED"}
    step = bpy.data.objects["Step"]  # the active object
    assert step.material_slots[0].material.name == "Baked photo of Step"
    assert bpy.data.images["Step photo texture"].packed_file is not None
    assert "Photo UV" in step.data.uv_layers
    bpy.ops.ed.undo()
    assert (_slots(names), sorted(bpy.data.materials.keys()), sorted(bpy.data.images.keys())) == projected
    assert "Photo UV" not in bpy.data.objects["Step"].data.uv_layers
    bpy.ops.ed.undo()
    assert (_slots(names), sorted(bpy.data.materials.keys()), sorted(bpy.data.images.keys())) == start
    assert [uv.name for uv in bpy.data.objects["Step"].data.uv_layers] == uvs


def test_the_commands_are_in_the_panel_and_unregistered_with_the_extension(solved):
    import addon_utils

    from tests.blender.env import enable
    from tests.blender.test_editor import _draw_panel

    api, cam = solved
    bpy.context.view_layer.objects.active = cam
    drawn = {name for kind, name in _draw_panel() if kind == "operator"}
    assert {"resect.project_photo", "resect.bake_photo_texture"} <= drawn
    classes = [
        c
        for m in ("project_photo", "bake_texture")
        for c in importlib.import_module(f"{MODULE}.addon.{m}").classes
    ]
    assert len(classes) == 2 and all(c.is_registered for c in classes)
    addon_utils.disable(MODULE, default_set=True)
    assert not any(c.is_registered for c in classes)
    enable()


def _second_photo(api, tmp_path):
    """A second photo of the house from the front left (rendered as the sample's photo was) and its
    photo match, solved from the sample's control points it sees (picked at their true pixels)."""
    from tests.blender import helpers

    scene = bpy.context.scene
    truth = helpers.true_camera(lens=24.0, location=(-11.0, -10.0, 3.2), rotation=(1.42, 0.0, -0.78))
    scene.camera = truth
    scene.render.resolution_x, scene.render.resolution_y = 600, 400
    scene.render.resolution_percentage = 100
    path = str(tmp_path / "second.png")
    T.house.render_photo(scene, path, T.SAMPLES, T.NOISE_SEED)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    seen = []
    for name, point in T.CONTROL_POINTS.items():
        ray = Vector(point) - truth.location
        hit = scene.ray_cast(depsgraph, truth.location, ray.normalized(), distance=ray.length - 0.02)[0]
        u, v = helpers.pixel_of(scene, truth, point)
        if not hit and 5 < u < 595 and 5 < v < 395:
            seen.append((name, (u, v)))
    assert len(seen) >= 8
    second = api.new_photo_match(path)
    second.data.lens, second.data.sensor_width = 24.0, 36.0
    for name, uv in seen:
        api.add_image_point(second, bpy.data.objects[name], uv)
    api.solve(second)
    bpy.data.objects.remove(truth)
    return second


def test_two_photos_blend_into_one_texture_that_each_camera_sees_right(solved, tmp_path):
    api, cam = solved
    scene = bpy.context.scene
    second = _second_photo(api, tmp_path)
    _select(HOUSE)
    bpy.ops.object.join()
    house = bpy.context.view_layer.objects.active
    api.bake_photo_texture([cam, second], house, 2048)
    bpy.data.objects["Ground"].hide_render = True
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "FLAT"
    scene.display.shading.color_type = "TEXTURE"
    scene.display.render_aa = "OFF"
    results = {}
    for view, size in ((cam, (1200, 800)), (second, (600, 400))):
        scene.camera = view
        scene.render.resolution_x, scene.render.resolution_y = size
        render = _render(tmp_path / f"{view.name}.png")
        mad, covered, diff = _difference(render, _top_down(view.photo_match.image), ERODE_PX)
        results[view.name] = mad
        print(f"\ntwo photos baked, seen through '{view.name}': mean |render - photo| = {mad * 100:.2f} %")
        if view == second:
            _save_docs(
                "bake_two_photos_compare",
                *_compare_panels(render, _top_down(view.photo_match.image), diff, covered),
            )
    assert all(mad < LIMIT for mad in results.values()), results
