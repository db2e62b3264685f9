# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic blocks of photos for the block-adjustment tests and bench/block.py.

A block is true cameras (station, cam_to_world), one lens (principal distance in pixels, principal
point, k1-k3), control points and tie points, and the exact pixel of every point in every photo that
sees it (in front, inside the image). ``to_json`` writes the input of ``core.adjust_json``.
"""

from dataclasses import dataclass, field

import numpy as np

from core.geometry import interior
from core.geometry.distortion import distort
from synth.scenes import look_at

SIZE = (1200.0, 800.0)


@dataclass
class Block:
    stations: np.ndarray  # (n, 3)
    rotations: np.ndarray  # (n, 3, 3) cam_to_world
    world: np.ndarray  # (m, 3) every point
    names: list
    control: np.ndarray  # (m,) bool
    focal: float = 1000.0
    pp: tuple = (0.0, 0.0)  # photo frame
    k: tuple = (0.0, 0.0, 0.0)
    size: tuple = SIZE
    seen: np.ndarray = None  # (n, m) bool
    pixels: np.ndarray = None  # (n, m, 2), exact
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.project()

    def project(self):
        n, m = len(self.stations), len(self.world)
        q = np.einsum("pmi,pij->pmj", self.world[None] - self.stations[:, None], self.rotations)
        with np.errstate(all="ignore"):
            xu = -q[..., :2] / q[..., 2:3]
            photo = np.asarray(self.pp) + self.focal * distort(xu.reshape(-1, 2), np.asarray(self.k)).reshape(
                n, m, 2
            )
        px = interior.photo_to_pixel(photo, self.size)
        inside = (
            (px[..., 0] > 0) & (px[..., 0] < self.size[0]) & (px[..., 1] > 0) & (px[..., 1] < self.size[1])
        )
        self.seen = (q[..., 2] < -1e-9) & inside if self.seen is None else self.seen
        self.pixels = px

    def to_json(self, rng=None, noise_px=0.0, solve=None, sigma=None, photos=None, lens_focal=None):
        pixels = self.pixels.copy()
        if rng is not None and noise_px:
            pixels += rng.normal(scale=noise_px, size=pixels.shape)
        lens = {"name": "cam", "focal_length": self.focal if lens_focal is None else lens_focal}
        lens["principal_point"] = list(map(float, interior.photo_to_pixel(np.asarray(self.pp), self.size)))
        if solve:
            lens["solve"] = solve
        control = []
        for j in np.flatnonzero(self.control):
            entry = {"name": self.names[j], "world": list(map(float, self.world[j]))}
            if sigma is not None:
                entry["sigma"] = sigma
            control.append(entry)
        out_photos = []
        for i in range(len(self.stations)) if photos is None else photos:
            pts = [
                {"name": self.names[j], "image": list(map(float, pixels[i, j]))}
                for j in np.flatnonzero(self.seen[i])
            ]
            out_photos.append(
                {
                    "name": f"IMG_{i}",
                    "lens": "cam",
                    "image_units": "px",
                    "image_size": list(self.size),
                    "points": pts,
                }
            )
        return {"lenses": [lens], "control_points": control, "photos": out_photos}

    def true_result(self, data, keep=None):
        """The true block as the result of adjusting `data` (from to_json, photos maybe renamed): what
        colmap_text.write takes. keep(name) chooses the points written as 3D points (default: all)."""
        lens = data["lenses"][0]
        return {
            "lenses": [
                {
                    "name": lens["name"],
                    "focal_length": self.focal,
                    "principal_point": lens["principal_point"],
                    "distortion": dict(zip(("k1", "k2", "k3"), self.k)),
                }
            ],
            "photos": [
                {
                    "name": p["name"],
                    "lens": lens["name"],
                    "image_units": "px",
                    "oriented": True,
                    "position": self.stations[i].tolist(),
                    "rotation": self.rotations[i].tolist(),
                    "residuals": [],
                }
                for i, p in enumerate(data["photos"])
            ],
            "points": [
                {"name": n, "world": self.world[j].tolist()}
                for j, n in enumerate(self.names)
                if keep is None or keep(n)
            ],
        }


def building(rng, n_photos=6, n_ties=150, n_control=8):
    """A 10 x 8 x 6 m box seen from n_photos stations around it; points on its four walls and roof."""
    lo, hi = np.array([-5.0, -4.0, 0.0]), np.array([5.0, 4.0, 6.0])
    n = n_ties + n_control
    pts = []
    for _ in range(n):
        face = rng.integers(5)
        p = rng.uniform(lo, hi)
        if face < 4:
            axis, side = divmod(face, 2)
            p[axis] = (lo if side == 0 else hi)[axis]
        else:
            p[2] = hi[2]
        pts.append(p)
    world = np.array(pts)
    angles = np.linspace(0.0, 2 * np.pi, n_photos, endpoint=False) + 0.3
    stations = np.stack([22 * np.cos(angles), 20 * np.sin(angles), 9.0 + 2.0 * np.sin(3 * angles)], axis=1)
    rotations = np.array([look_at(s, (0.0, 0.0, 2.5)) for s in stations])
    names = [f"C{j}" for j in range(n_control)] + [f"T{j}" for j in range(n_ties)]
    control = np.arange(n) < n_control
    blk = Block(stations, rotations, world, names, control, focal=1100.0, pp=(12.0, -8.0))
    # A wall is seen only from its outer side (the box hides the rest).
    normal = np.zeros((n, 3))
    for d in range(3):
        normal[np.isclose(world[:, d], lo[d]), d] = -1.0
        normal[np.isclose(world[:, d], hi[d]), d] = 1.0
    facing = np.einsum("pmi,mi->pm", stations[:, None] - world[None], normal) > 0.0
    blk.seen &= facing
    return blk


def strip(rng, n_photos=8, n_points=400, n_control=10, overlap=0.6, height=300.0, relief=20.0):
    """Vertical aerial photos in a line with the given forward overlap; points on rough ground."""
    focal = 1000.0
    footprint = height * SIZE[0] / focal
    base = footprint * (1.0 - overlap)
    xs = np.arange(n_photos) * base
    stations = np.stack(
        [xs, rng.normal(scale=2.0, size=n_photos), height + rng.normal(scale=3.0, size=n_photos)], axis=1
    )
    rotations = []
    for _ in range(n_photos):
        tilt = rng.normal(scale=0.02, size=3)
        from core.geometry.rotation import expm_so3

        rotations.append(expm_so3(tilt))
    half_y = 0.45 * height * SIZE[1] / focal
    n = n_points + n_control
    world = np.stack(
        [
            rng.uniform(xs[0] - 0.45 * footprint, xs[-1] + 0.45 * footprint, n),
            rng.uniform(-half_y, half_y, n),
            rng.uniform(0.0, relief, n),
        ],
        axis=1,
    )
    names = [f"GCP{j}" for j in range(n_control)] + [f"T{j}" for j in range(n_points)]
    control = np.arange(n) < n_control
    return Block(stations, np.array(rotations), world, names, control, focal=focal)


def grid(rng, rows, cols, n_points, n_control=20, overlap=0.6, side=0.3, height=300.0, relief=20.0):
    """A block of rows x cols vertical photos (forward overlap `overlap`, side overlap `side`)."""
    from core.geometry.rotation import expm_so3

    focal = 1000.0
    fx, fy = height * SIZE[0] / focal, height * SIZE[1] / focal
    xs = np.arange(cols) * fx * (1 - overlap)
    ys = np.arange(rows) * fy * (1 - side)
    gx, gy = np.meshgrid(xs, ys)
    n_photos = rows * cols
    stations = np.stack([gx.ravel(), gy.ravel(), height + rng.normal(scale=3.0, size=n_photos)], axis=1)
    rotations = np.array([expm_so3(rng.normal(scale=0.02, size=3)) for _ in range(n_photos)])
    n = n_points + n_control
    world = np.stack(
        [
            rng.uniform(-0.4 * fx, xs[-1] + 0.4 * fx, n),
            rng.uniform(-0.4 * fy, ys[-1] + 0.4 * fy, n),
            rng.uniform(0.0, relief, n),
        ],
        axis=1,
    )
    names = [f"GCP{j}" for j in range(n_control)] + [f"T{j}" for j in range(n_points)]
    return Block(stations, rotations, world, names, np.arange(n) < n_control, focal=focal)


def relative_pair(rng, n_ties=40):
    """Two photos of a scene with 3 control points seen in both: no photo can be resected alone."""
    world = np.concatenate([rng.uniform([-3, -3, -1], [3, 3, 1], (n_ties + 3, 3))])
    world[:3] = [[-2.0, -2.0, 0.0], [2.5, -1.5, 0.5], [0.0, 2.5, -0.5]]
    stations = np.array([[-3.0, -1.0, 12.0], [3.0, 1.0, 11.0]])
    rotations = np.array([look_at(s, (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)) for s in stations])
    names = ["A", "B", "C"] + [f"T{j}" for j in range(n_ties)]
    return Block(stations, rotations, world, names, np.arange(len(world)) < 3, focal=900.0)
