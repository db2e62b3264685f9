# SPDX-License-Identifier: GPL-3.0-or-later
"""A camera from lines, points and priors together: exact without noise, the least-squares optimum with it.

The optimum is checked against scipy.optimize.least_squares on the residual model written here
independently (pixels, v down): for a segment along a direction, the distances of both endpoints from
the line through its midpoint and the direction's vanishing point; for a segment on a 3D line, from
the projected line; points by their reprojection; priors as (value - computed) / sigma.
"""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core.contract import solve_json
from synth.line_scenes import (
    SIZE,
    house_camera,
    house_edges,
    lines_input,
    random_camera,
    room_camera,
    room_edges,
    segments,
)

AXES = {"x": [1.0, 0, 0], "y": [0, 1.0, 0], "z": [0, 0, 1.0]}


def rot_err(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


@pytest.mark.parametrize("scene", ["room", "house"])
def test_noise_free_lines_give_the_camera_to_machine_precision(scene):
    cam, edges = (room_camera(), room_edges()) if scene == "room" else (house_camera(), house_edges())
    out = solve_json(lines_input(cam, segments(cam, edges)))
    assert abs(out["focal_length"] - cam.focal) / cam.focal < 1e-9
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
    assert rot_err(out["rotation"], cam.cam_to_world) < 1e-9
    assert out["solved"] == ["focal_length"]
    assert all(max(map(abs, line["residuals"])) < 1e-6 for line in out["lines"])
    assert "focal length: from the vanishing points" in " ".join(out["constraints"])
    assert "scale: from the reference distance" in " ".join(out["constraints"])


def test_three_vanishing_points_give_the_principal_point_noise_free():
    cam = room_camera(pp_offset=(35.0, -22.0))
    data = lines_input(cam, segments(cam, room_edges()))
    del data["principal_point"]
    data["solve"] = {"principal_point": True}
    out = solve_json(data)
    assert np.allclose(out["principal_point"], cam.pp, atol=1e-7)
    assert abs(out["focal_length"] - cam.focal) < 1e-7
    assert rot_err(out["rotation"], cam.cam_to_world) < 1e-9
    assert any("orthocentre" in c for c in out["constraints"])
    assert out["solved"] == ["focal_length", "principal_point"]


def test_one_vanishing_point_a_known_focal_length_and_the_roll():
    cam = house_camera(roll_deg=0.0)
    xs = [line for line in segments(cam, house_edges()) if line["direction"] == "x"]
    data = lines_input(
        cam, xs, focal_length={"value": cam.focal, "sigma": 0}, roll={"value": 0.0, "sigma": 0}
    )
    out = solve_json(data)
    assert rot_err(out["rotation"], cam.cam_to_world) < 1e-9
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
    assert any("roll" in c for c in out["constraints"])


def test_the_camera_height_gives_the_scale():
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()), height={"value": cam.station[2], "sigma": 0})
    del data["priors"]["reference"]
    out = solve_json(data)
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
    assert any("camera height" in c for c in out["constraints"])


def test_two_control_points_with_lines_place_the_camera():
    cam = house_camera()
    world = np.array([[10.0, 0, 6], [0, 8, 0]])
    pts = [{"name": n, "world": w.tolist(), "image": cam.project(w)[0].tolist()} for n, w in zip("AB", world)]
    data = {"image_units": "px", "image_size": list(SIZE), "principal_point": cam.pp.tolist(), "points": pts}
    data["lines"] = segments(cam, house_edges())
    out = solve_json(data)
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
    assert any("control points" in c for c in out["constraints"])
    assert out["lines"] and out["residuals"][0]["name"] == "A"


def test_lines_in_mm_give_the_same_camera_as_in_pixels():
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()))
    px = solve_json(data)

    def mm(p):
        return [p[0] - SIZE[0] / 2, SIZE[1] / 2 - p[1]]  # the photo frame, 1 unit per pixel

    mm_data = {
        "image_units": "mm",
        "principal_point": mm(cam.pp),
        "lines": [dict(line, endpoints=[mm(e) for e in line["endpoints"]]) for line in data["lines"]],
        "priors": {
            "origin": {"image": mm(data["priors"]["origin"]["image"])},
            "reference": dict(
                data["priors"]["reference"], image=[mm(e) for e in data["priors"]["reference"]["image"]]
            ),
        },
    }
    out = solve_json(mm_data)
    assert abs(out["focal_length"] - px["focal_length"]) < 1e-8
    assert np.allclose(out["position"], px["position"], atol=1e-9)


# --- the noisy optimum against an independent least squares ----------------------------------------


def independent_optimum(data, cam, free_pp, points=(), through=(), sigma_ref=0.01):
    """scipy's least squares of the residual model written here, from the true camera."""
    r0 = cam.cam_to_world
    pp_fixed = np.array(data.get("principal_point", cam.pp), dtype=float)
    lines = [line for line in data["lines"] if "through" not in line]
    pri = data["priors"]

    def unpack(x):
        r = r0 @ Rotation.from_rotvec(x[3:6]).as_matrix()
        pp = x[7:9] if free_pp else pp_fixed
        return x[:3], r, x[6], pp

    def pixel(station, r, f, pp, world):
        q = (np.atleast_2d(world) - station) @ r
        return np.stack([pp[0] - f * q[:, 0] / q[:, 2], pp[1] + f * q[:, 1] / q[:, 2]], axis=1)

    def distances(ends, line):
        ends = np.asarray(ends, dtype=float)
        return (ends @ line[:2] + line[2]) / math.hypot(line[0], line[1])

    def fun(x):
        station, r, f, pp = unpack(x)
        out = []
        for line in lines:
            d = r.T @ np.array(AXES[line["direction"].lstrip("-")])
            vp = np.array([pp[0] * -d[2] + f * d[0], pp[1] * -d[2] - f * d[1], -d[2]])
            ends = np.asarray(line["endpoints"], dtype=float)
            mid = np.append(ends.mean(axis=0), 1.0)
            out += list(distances(ends, np.cross(mid, vp)) / line.get("sigma", 1.0))
        for line, (a, b) in through:
            pa, pb = pixel(station, r, f, pp, np.array([a, b]))
            out += list(
                distances(line["endpoints"], np.cross(np.append(pa, 1), np.append(pb, 1)))
                / line.get("sigma", 1.0)
            )
        for world, image in points:
            out += list(np.asarray(image) - pixel(station, r, f, pp, world)[0])
        out += list(np.asarray(pri["origin"]["image"]) - pixel(station, r, f, pp, np.zeros(3))[0])
        ref = pri["reference"]
        a = np.array(AXES[ref["axis"]])
        s = []
        for u, v in ref["image"]:
            ray = r @ np.array([u - pp[0], -(v - pp[1]), -f])
            m = np.array([[ray @ ray, -(ray @ a)], [ray @ a, -(a @ a)]])
            s.append(np.linalg.solve(m, [-(ray @ station), -(a @ station)])[1])
        out.append((ref["length"] - abs(s[1] - s[0])) / sigma_ref)
        if "focal_length" in pri:
            out.append((pri["focal_length"]["value"] - f) / pri["focal_length"]["sigma"])
        if "roll" in pri:
            roll = math.degrees(math.atan2(r[2, 0], r[2, 1]))
            out.append((pri["roll"]["value"] - roll) / pri["roll"]["sigma"])
        return np.array(out)

    x0 = np.r_[cam.station, np.zeros(3), cam.focal, cam.pp if free_pp else []]
    # Central differences (MINPACK's forward ones stop early on these scales with scipy 1.11).
    opts = {
        "jac": "3-point",
        "x_scale": "jac",
        "xtol": 1e-15,
        "ftol": 1e-15,
        "gtol": 1e-15,
        "max_nfev": 20000,
    }
    sol = least_squares(fun, x0, method="trf", **opts)
    station, r, f, pp = unpack(sol.x)
    return station, r, f, pp, float(sol.fun @ sol.fun), len(sol.fun) - len(x0)


@pytest.mark.parametrize("seed", range(3))
def test_noisy_house_is_at_the_independent_optimum(seed):
    rng = np.random.default_rng(10 + seed)
    cam = house_camera(pp_offset=(12.0, 8.0))
    data = lines_input(cam, segments(cam, house_edges(), noise=1.0, rng=rng))
    for line in data["lines"]:
        line["sigma"] = 1.0
    data["priors"]["reference"]["sigma"] = 0.01
    data["priors"]["origin"]["image"] = (
        np.array(data["priors"]["origin"]["image"]) + rng.normal(0, 1, 2)
    ).tolist()
    out = solve_json(data)
    station, r, f, _, cost, dof = independent_optimum(data, cam, free_pp=False)
    assert abs(out["focal_length"] - f) / f < 1e-8
    assert np.linalg.norm(np.array(out["position"]) - station) < 1e-8 * np.linalg.norm(station)
    assert rot_err(out["rotation"], r) < 1e-8
    # The same statistics: sigma0 from the independent sum of squares and redundancy.
    assert out["sigma0"] == pytest.approx(math.sqrt(cost / (dof - len(data["lines"]))), rel=1e-6)
    # A noisy camera is not the truth: the optimum is some way off it, within a few standard errors.
    std = out["std_errors"]["focal_length"]
    assert 0 < std < 50 and abs(out["focal_length"] - cam.focal) < 5 * std


def test_noisy_room_with_points_a_through_line_and_priors_is_at_the_independent_optimum():
    rng = np.random.default_rng(7)
    cam = room_camera(pp_offset=(25.0, -15.0))
    lines = segments(cam, room_edges(), noise=0.7, rng=rng)
    for line in lines:
        line["sigma"] = 0.7
    a, b = np.array([0.0, 0.0, 3.0]), np.array([0.0, 5.0, 3.0])  # the ceiling edge of the wall x = 0
    ends = cam.project(np.array([a + 0.2 * (b - a), a + 0.7 * (b - a)])) + rng.normal(0, 0.7, (2, 2))
    through = {"name": "ceiling", "endpoints": ends.tolist(), "through": ["C1", "C2"], "sigma": 0.7}
    world = {
        "P1": [2.0, 0.0, 1.0],
        "P2": [0.0, 3.0, 2.0],
        "P3": [4.0, 0.0, 2.5],
        "C1": a.tolist(),
        "C2": b.tolist(),
    }
    pts = []
    for name, w in world.items():
        image = cam.project(np.array(w))[0] + (rng.normal(0, 1, 2) if name.startswith("P") else 0)
        pts.append({"name": name, "world": w, "image": image.tolist(), "enabled": name.startswith("P")})
    data = lines_input(
        cam,
        lines + [through],
        focal_length={"value": 1190.0, "sigma": 20.0},
        roll={"value": 0.0, "sigma": 0.5},
    )
    data["points"] = pts
    data["priors"]["reference"]["sigma"] = 0.01
    del data["principal_point"]
    data["solve"] = {"principal_point": True}
    out = solve_json(data)
    points = [(np.array(p["world"]), p["image"]) for p in pts if p["enabled"]]
    station, r, f, pp, cost, dof = independent_optimum(
        data, cam, free_pp=True, points=points, through=[(through, (a, b))]
    )
    assert abs(out["focal_length"] - f) / f < 1e-8
    assert np.allclose(out["principal_point"], pp, atol=1e-6)
    assert np.linalg.norm(np.array(out["position"]) - station) < 1e-8 * np.linalg.norm(station)
    assert rot_err(out["rotation"], r) < 1e-8
    direction_lines = len(lines)
    assert out["sigma0"] == pytest.approx(math.sqrt(cost / (dof - direction_lines)), rel=1e-6)
    names = [p["name"] for p in out["priors"]]
    assert names == ["focal_length", "roll", "reference", "origin"]
    assert out["lines"][-1]["name"] == "ceiling" and len(out["lines"][-1]["residuals"]) == 2


def test_the_direction_segments_derivatives_are_those_of_their_residuals():
    """The analytic derivatives (lines.direction_jacobian) against central differences of the residuals."""
    from core.adjustment import lines as line_model
    from core.adjustment import selfcal
    from core.geometry import rotation
    from core.line_input import segments_from_json

    cam = room_camera(pp_offset=(20.0, 10.0))
    segs = segments_from_json(segments(cam, room_edges(), noise=1.0), SIZE, {})
    c0, pp0 = 1100.0, np.array([5.0, -3.0])
    n = len(segs)
    model_lines = line_model.Lines(
        [s.name for s in segs],
        np.array([(s.ends - pp0) / c0 for s in segs]),
        np.ones(n),
        np.array([s.direction for s in segs]),
        np.full((n, 2, 3), np.nan),
        np.zeros(n, dtype=bool),
    )
    state = selfcal.State(np.array([0.1, 0.2, 0.3]), cam.cam_to_world, 1.05, np.array([0.01, -0.02]))
    analytic = line_model.direction_jacobian(model_lines, state)
    h = 1e-6

    def r1(s):
        return line_model.line_residuals(model_lines, s)[:, 0]

    for j in range(9):
        a, b = state.copy(), state.copy()
        if j < 3:
            a.station[j] += h
            b.station[j] -= h
        elif j < 6:
            w = np.zeros(3)
            w[j - 3] = h
            a.cam_to_world = state.cam_to_world @ rotation.expm_so3(w)
            b.cam_to_world = state.cam_to_world @ rotation.expm_so3(-w)
        elif j == 6:
            a.f += h
            b.f -= h
        else:
            a.p[j - 7] += h
            b.p[j - 7] -= h
        numeric = (r1(a) - r1(b)) / (2 * h)
        assert np.abs(analytic[:, j] - numeric).max() < 1e-8 * np.abs(analytic).max()


@pytest.mark.parametrize("seed", range(20))
def test_random_noise_free_cameras_are_recovered(seed):
    """Cameras moved at random about the scenes (as bench/lines.py does), noise-free: the truth."""
    kind = "room" if seed % 2 else "house"
    cam = random_camera(np.random.default_rng(seed), kind)
    edges = room_edges() if kind == "room" else house_edges()
    out = solve_json(lines_input(cam, segments(cam, edges)))
    assert abs(out["focal_length"] - cam.focal) / cam.focal < 1e-9
    assert np.linalg.norm(np.array(out["position"]) - cam.station) < 1e-9 * np.linalg.norm(cam.station)
    assert rot_err(out["rotation"], cam.cam_to_world) < 1e-9
    assert not out["warnings"]


def test_the_constraints_say_what_fixed_what():
    cam = house_camera()
    data = lines_input(cam, segments(cam, house_edges()), focal_length={"value": 1490.0, "sigma": 20.0})
    out = solve_json(data)
    assert out["constraints"] == [
        "principal point: fixed",
        "focal length: from the vanishing points of x and y and the prior 1490 +- 20",
        "rotation: from the vanishing points of x and y and z",
        "position: from the origin; scale: from the reference distance",
    ]
    assert [p["name"] for p in out["priors"]] == ["focal_length", "reference", "origin"]
    assert out["priors"][1]["normalised"] is None  # the reference is fixed (no sigma given)
