# SPDX-License-Identifier: GPL-3.0-or-later
"""The closed-form start chain of a photo with lines, each step against the true camera."""

import numpy as np
import pytest

from core.closed_forms import line_start, vanishing
from core.line_input import PhotoPriors, segments_from_json
from synth.line_scenes import SIZE, house_camera, house_edges, room_camera, room_edges, segments

E = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


def photo(px):
    """Pixels -> the photo frame (x right, y up, origin at the image centre): the tests' own conversion."""
    px = np.asarray(px, dtype=float)
    return np.stack([px[..., 0] - SIZE[0] / 2, SIZE[1] / 2 - px[..., 1]], axis=-1)


def true_vp(cam, axis):
    """The vanishing point (pixels) of a world axis: the projection of a point far along it."""
    d = cam.cam_to_world.T @ E[axis]
    return cam.pp + cam.focal * np.array([-d[0] / d[2], d[1] / d[2]])


def scene(name, **kw):
    cam = (room_camera if name == "room" else house_camera)(**kw)
    lines = segments(cam, room_edges() if name == "room" else house_edges())
    return cam, segments_from_json(lines, SIZE, {})


@pytest.mark.parametrize("name", ["room", "house"])
def test_each_direction_gets_its_vanishing_point(name):
    cam, segs = scene(name)
    groups = line_start.directions(segs)
    assert sorted(g.label.lstrip("-") for g in groups) == ["x", "y", "z"]
    for g in groups:
        vp = np.array(g.vp.point) * [1, -1]  # v down -> the photo frame's y up
        expected = photo(true_vp(cam, g.label.lstrip("-")))
        assert np.linalg.norm(vp - expected) < 1e-9 * np.linalg.norm(expected)


@pytest.mark.parametrize("name", ["room", "house"])
def test_three_vanishing_points_give_the_principal_point_and_two_the_focal_length(name):
    cam, segs = scene(name, pp_offset=(40.0, -25.0))
    groups = line_start.directions(segs)
    pp, how = line_start.principal_point(groups, None)
    assert np.allclose(pp, photo(cam.pp), atol=1e-6) and "orthocentre" in how
    f, how = line_start.focal_length(groups, pp)
    assert abs(f - cam.focal) < 1e-6 and "vanishing points" in how


@pytest.mark.parametrize("name", ["room", "house"])
def test_the_first_rotation_candidate_is_the_camera(name):
    cam, segs = scene(name)
    groups = line_start.directions(segs)
    cands, how = line_start.rotations(groups, cam.focal, photo(cam.pp))
    assert np.linalg.norm(cands[0] - cam.cam_to_world) < 1e-9
    assert len(cands) == 4 and "rotation" in how


def test_one_vanishing_point_and_the_roll_give_the_rotation():
    cam, segs = scene("house")
    xs = [s for s in segs if s.label == "x"]
    groups = line_start.directions(xs)
    cands, how = line_start.rotations(groups, cam.focal, photo(cam.pp), roll=(0.0, 0.0))
    assert np.linalg.norm(cands[0] - cam.cam_to_world) < 1e-9 and "roll" in how


def test_control_points_with_the_rotation_known_give_the_station_linearly():
    cam = house_camera()
    world = np.array([[0.0, 0, 0], [10, 0, 6], [0, 8, 3]])
    c = line_start.station_from_points(
        cam.cam_to_world, cam.focal, photo(cam.pp), world, photo(cam.project(world))
    )
    assert np.linalg.norm(c - cam.station) < 1e-9 * np.linalg.norm(cam.station)


@pytest.mark.parametrize("prior", ["reference", "height"])
def test_the_origin_and_a_reference_or_the_height_give_the_station(prior):
    cam = house_camera()
    origin = photo(cam.project(np.zeros(3))[0])
    spec = PhotoPriors(origin=(origin, 1.0))
    if prior == "reference":
        ref = photo(cam.project(np.array([[2.0, 0, 0], [7.0, 0, 0]])))
        spec.reference = {"axis": "x", "image": ref, "length": 5.0, "sigma": 0.0}
    else:
        spec.height = (cam.station[2], 0.0, 0.0)
    _, c, how = line_start.position(
        [cam.cam_to_world], cam.focal, photo(cam.pp), spec, np.zeros((0, 3)), np.zeros((0, 2))
    )
    assert np.linalg.norm(c - cam.station) < 1e-9 * np.linalg.norm(cam.station)
    assert ("reference distance" if prior == "reference" else "camera height") in how


def test_a_segment_on_the_wrong_axis_is_left_out_of_the_start():
    cam = house_camera()
    lines = segments(cam, house_edges(), noise=0.3, rng=np.random.default_rng(5))
    for line in lines:
        line["sigma"] = 0.3
    z = [line for line in lines if line["direction"] == "z"]
    z[2]["direction"] = "x"
    segs = segments_from_json(lines, SIZE, {})
    groups = line_start.directions(segs)
    x = next(g for g in groups if g.label == "x")
    expected = photo(true_vp(cam, "x"))
    error = np.linalg.norm(np.array(x.vp.point) * [1, -1] - expected)
    # With every segment the vanishing point is pulled far away; the start is within the noise.
    everything = vanishing.fit_vanishing_point(
        [line_start.v_down(segs[i].ends) for i in x.members], sigma_px=0.3
    )
    pulled = np.linalg.norm(np.array(everything.point) * [1, -1] - expected)
    print(f"\nx vanishing point off by {error:.2f} px (start) and {pulled:.1f} px (every segment)")
    assert error < 10.0 and pulled > 10 * error
