# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic scenes with straight edges: a room and a house, projected through a known camera.

For the line tests (tests/core/test_lines_*.py) and the benchmark (bench/lines.py). Every number here
is the truth they compare against; nothing is computed by the code under test.
The camera convention is the core's: cam_to_world's columns are the camera axes (x right, y up, the
camera looks along -z), pixels u right and v down with the image centre at (w / 2, h / 2).
"""

import numpy as np

SIZE = (1920.0, 1080.0)


def look_at(station, target, up=(0.0, 0.0, 1.0)):
    """cam_to_world of a camera at `station` looking at `target`, level (no roll)."""
    back = np.asarray(station, float) - np.asarray(target, float)
    z = back / np.linalg.norm(back)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def roll(cam_to_world, degrees):
    """The camera turned about its viewing axis by `degrees`."""
    a = np.radians(degrees)
    turn = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return cam_to_world @ turn


class Camera:
    def __init__(self, station, cam_to_world, focal=1200.0, pp_offset=(0.0, 0.0), size=SIZE):
        self.station = np.asarray(station, float)
        self.cam_to_world = np.asarray(cam_to_world, float)
        self.focal = float(focal)
        self.size = size
        # The principal point in pixels.
        self.pp = np.array([size[0] / 2 + pp_offset[0], size[1] / 2 - pp_offset[1]])

    def project(self, world):
        """Pixels (n, 2) of world points (n, 3); raises if one is behind the camera."""
        q = (np.atleast_2d(world) - self.station) @ self.cam_to_world
        assert np.all(q[:, 2] < 0), "a point is behind the camera"
        x = -self.focal * q[:, 0] / q[:, 2]
        y = -self.focal * q[:, 1] / q[:, 2]
        return np.stack([self.pp[0] + x, self.pp[1] - y], axis=1)

    def visible(self, world):
        q = (np.atleast_2d(world) - self.station) @ self.cam_to_world
        if not np.all(q[:, 2] < 0):
            return False
        px = self.project(world)
        return bool(np.all((px >= 0) & (px <= np.array(self.size))))


def room_edges():
    """Edges (name, axis, A, B) of a 6 x 5 x 3 room (corner at the origin) with a door, a window and
    shelves, seen from the opposite corner: -x and -y point into the scene (fSpy's sign)."""
    e = []
    for z in (0.0, 0.9, 2.1, 3.0):
        e.append((f"wall_y0_x_{z}", "-x", (0.3, 0.0, z), (3.6, 0.0, z)))
    for z in (0.0, 1.0, 2.2, 3.0):
        e.append((f"wall_x0_y_{z}", "-y", (0.0, 0.4, z), (0.0, 4.6, z)))
    for x in (0.0, 1.5, 2.5, 4.0):
        e.append((f"wall_y0_z_{x}", "z", (x, 0.0, 0.2), (x, 0.0, 2.8)))
    for y in (1.2, 3.3):
        e.append((f"wall_x0_z_{y}", "z", (0.0, y, 0.2), (0.0, y, 2.6)))
    for y in (1.0, 2.5):
        e.append((f"floor_x_{y}", "-x", (0.5, y, 0.0), (3.0, y, 0.0)))
    for x in (1.0, 2.0):
        e.append((f"floor_y_{x}", "-y", (x, 0.5, 0.0), (x, 3.0, 0.0)))
    return e


def room_camera(focal=1200.0, pp_offset=(0.0, 0.0), roll_deg=0.0):
    station = (5.2, 4.4, 1.6)
    r = roll(look_at(station, (1.0, 0.8, 1.2)), roll_deg)
    return Camera(station, r, focal, pp_offset)


def house_edges():
    """Edges of a 10 x 8 x 6 house seen from outside: walls, eaves, windows."""
    e = []
    for z in (0.0, 1.0, 2.5, 4.0, 6.0):
        e.append((f"front_x_{z}", "x", (0.0, 0.0, z), (10.0, 0.0, z)))
    for z in (0.0, 1.0, 2.5, 4.0, 6.0):
        e.append((f"side_y_{z}", "y", (0.0, 0.0, z), (0.0, 8.0, z)))
    for x in (0.0, 2.0, 5.0, 8.0, 10.0):
        e.append((f"front_z_{x}", "z", (x, 0.0, 0.0), (x, 0.0, 6.0)))
    for y in (2.0, 6.0, 8.0):
        e.append((f"side_z_{y}", "z", (0.0, y, 0.0), (0.0, y, 6.0)))
    return e


def house_camera(focal=1500.0, pp_offset=(0.0, 0.0), roll_deg=0.0):
    station = (-12.0, -14.0, 1.7)
    r = roll(look_at(station, (4.0, 4.0, 3.0)), roll_deg)
    return Camera(station, r, focal, pp_offset)


def random_camera(rng, kind):
    """A camera moved at random about the room's or the house's (kind "room" or "house"): station,
    target, roll (+-5 degrees) and focal length (900 to 1800 px) drawn from rng, in that order."""
    if kind == "room":
        station = np.array([5.2, 4.4, 1.6]) + rng.uniform(-0.3, 0.3, 3)
        target = np.array([1.0, 0.8, 1.2]) + rng.uniform(-0.4, 0.4, 3)
    else:
        station = np.array([-12.0, -14.0, 1.7]) + rng.uniform(-2.0, 2.0, 3) * [1, 1, 0.4]
        target = np.array([4.0, 4.0, 3.0]) + rng.uniform(-1.5, 1.5, 3)
    return Camera(station, roll(look_at(station, target), rng.uniform(-5, 5)), rng.uniform(900.0, 1800.0))


def segments(camera, edges, noise=0.0, rng=None, shorten=0.1):
    """Contract lines of the visible edges: endpoints a little inside each edge, plus Gaussian noise."""
    rng = rng or np.random.default_rng(1)
    out = []
    for name, axis, a, b in edges:
        a, b = np.asarray(a, float), np.asarray(b, float)
        p, q = a + shorten * (b - a), b - shorten * (b - a)
        if not camera.visible(np.array([p, q])):
            continue
        ends = camera.project(np.array([p, q])) + noise * rng.standard_normal((2, 2))
        out.append(
            {
                "name": name,
                "endpoints": ends.tolist(),
                "direction": axis,
                "sigma": max(noise, 1e-3) if noise else 1.0,
            }
        )
    return out


def by_axis(lines):
    out = {}
    for line in lines:
        out.setdefault(line["direction"].lstrip("-"), []).append(line)
    return out


def lines_input(camera, lines, **priors):
    """The contract's input for one photo of `lines`: the principal point known, the world origin's
    pixel and a reference distance of 2 along x (from (1, 0, 0) to (3, 0, 0)), both exact; `priors`
    are added to those (or replace them)."""
    origin = camera.project(np.zeros(3))[0]
    ref = camera.project(np.array([[1.0, 0, 0], [3.0, 0, 0]]))
    p = {
        "origin": {"image": origin.tolist()},
        "reference": {"axis": "x", "image": ref.tolist(), "length": 2.0},
    }
    p.update(priors)
    return {
        "image_units": "px",
        "image_size": list(SIZE),
        "principal_point": camera.pp.tolist(),
        "lines": lines,
        "priors": p,
    }
