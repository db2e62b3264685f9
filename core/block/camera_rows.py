# SPDX-License-Identifier: GPL-3.0-or-later
"""Rows of the block that depend on one photo's camera only: its line segments and its priors.

A segment along a world direction (an axis, or the direction between two control points), a segment
on the 3D line through two fixed control points (its two rows need the block's world frame, so they
enter once the block is placed on its control, as the height does), and the priors on the focal
length, the principal point (both of the photo's lens), the roll and the height (the station's
world Z above a plane) involve the photo's pose and lens columns but no point: in the
normal equations they add to the camera block U and g_c only (schur.assemble), so the Schur
elimination of the points is as before.
The residual models are those of the single photo (core/adjustment/lines.py, priors.py), whitened,
in image units here (no reduction by a starting principal distance). Their derivatives are central
differences in the block's own parameters (the scaled station, the local rotation, the lens values).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..adjustment import lines, priors, selfcal
from . import model

# The priors that are functions of the world frame, not only of the camera's attitude and lens.
WORLD_FRAME = ("height", "reference", "origin")

# Central-difference steps: radians and scaled world units, and a fraction of the focal length.
POSE_STEP = 1e-6
LENS_STEP = 1e-6


@dataclass
class PhotoRows:
    """The camera-only observations of one photo (block index), in its photo frame: segments along
    directions or on 3D lines (their two points in world coordinates here: lines_in_frame) and the
    priors focal_length, principal_point, roll, height, reference and origin."""

    photo: int
    lines: lines.Lines | None
    priors: list  # priors.Prior: focal_length, principal_point, roll, height
    segments: list = field(default_factory=list)  # the enabled line_input.Segments, as in `lines`

    def without(self, name):
        """These rows without the segment `name` (left out by data snooping)."""
        keep = np.array([n != name for n in self.lines.names])
        kept = self.lines.subset(keep) if keep.any() else None
        return PhotoRows(self.photo, kept, self.priors, [s for s in self.segments if s.name != name])

    @property
    def count(self):
        n = self.lines.rows if self.lines is not None else 0
        return n + sum(2 if p.name in ("principal_point", "origin") else 1 for p in self.priors)


def build(photo, segments, spec):
    """The PhotoRows of a photo from its enabled direction Segments and PhotoPriors (or None if empty)."""
    on = [s for s in segments if s.enabled]
    line_set = None
    if on:
        n = len(on)
        through = np.array([s.through is not None for s in on])
        line_set = lines.Lines(
            [s.name for s in on],
            np.array([s.ends for s in on]).reshape(n, 2, 2),
            np.array([s.sigma for s in on], dtype=float),
            np.array([np.full(3, np.nan) if s.through is not None else s.direction for s in on]).reshape(
                n, 3
            ),
            np.array([np.full((2, 3), np.nan) if s.through is None else s.through for s in on]).reshape(
                n, 2, 3
            ),
            through,
        )
    # A focal length or principal point given with sigma 0 is fixed (not a prior) in a block.
    focal = spec.focal_length is not None and spec.focal_length[1] > 0.0
    pp = spec.principal_point is not None and spec.principal_point[1] > 0.0
    items = priors.photo_priors(spec, focal, pp)
    if spec.origin is not None:
        items.append(priors.Prior("origin", spec.origin[0], spec.origin[1]))
    if line_set is None and not items:
        return None
    return PhotoRows(photo, line_set, items, on)


def frame_priors(rows, centroid, scale, placed=True):
    """The photo's priors in the block's frame (image units unscaled; the height needs the world
    frame: world = centroid + scale * scaled). Not yet placed (a relative block), none of the priors
    that need the world frame (height, reference, origin)."""
    items = rows.priors if placed else [p for p in rows.priors if p.name not in WORLD_FRAME]
    return priors.Priors(items, np.asarray(centroid, dtype=float), scale, 1.0, np.zeros(2))


def lines_in_frame(rows, centroid, scale, placed=True):
    """The photo's segments with the points of the 3D lines in the block's scaled frame (scaled =
    (world - centroid) / scale); not yet placed, the direction segments only. None if none."""
    ln = rows.lines
    if ln is None:
        return None
    if not placed:
        ln = ln.subset(~ln.is_through)
        return ln if ln.names else None
    ln = ln.subset(np.ones(len(ln.names), dtype=bool))
    ln.through = (ln.through - np.asarray(centroid, dtype=float)) / scale
    return ln


def _rows(line_set, station, cam_to_world, interior, pri):
    """The whitened rows (observed - computed) of one photo for its camera values: the segments'
    (lines.line_rows: the direction ones first, then two per 3D line) and the priors'."""
    state = selfcal.State(station, cam_to_world, interior[0], interior[1:3])
    out = [] if line_set is None else [lines.line_rows(line_set, state, 1.0)]
    out.append(pri.rows(state))
    return np.concatenate(out)


def evaluate(block, lay, state, with_jacobians=True):
    """[(layout photo index, rows (m,), Jacobian (m, K) of the computed values or None)]."""
    out = []
    position = {int(p): i for i, p in enumerate(lay.photos)}
    for rows in block.camera_rows:
        if rows is None or rows.photo not in position:
            continue
        i, p = position[rows.photo], rows.photo
        lens = block.photo_lens[p]
        interior = state.interior(lens)
        placed = lay.centroid is not None
        pri = frame_priors(rows, lay.centroid if placed else np.zeros(3), lay.scale, placed)
        line_set = lines_in_frame(rows, lay.centroid, lay.scale, placed)
        v = _rows(line_set, state.stations[p], state.rotations[p], interior, pri)
        jac = None
        if with_jacobians:
            jac = np.zeros((len(v), lay.width))
            for k in range(6):
                step = np.zeros(6)
                step[k] = POSE_STEP
                plus = _rows(
                    line_set,
                    state.stations[p] + step[:3],
                    model.update_rotation(state.rotations[p], step[3:]),
                    interior,
                    pri,
                )
                minus = _rows(
                    line_set,
                    state.stations[p] - step[:3],
                    model.update_rotation(state.rotations[p], -step[3:]),
                    interior,
                    pri,
                )
                jac[:, k] = -(plus - minus) / (2.0 * POSE_STEP)
            for col, slot in enumerate(lay.lens_slots[lens]):
                h = LENS_STEP * abs(interior[0])
                up, down = interior.copy(), interior.copy()
                up[slot] += h
                down[slot] -= h
                plus = _rows(line_set, state.stations[p], state.rotations[p], up, pri)
                minus = _rows(line_set, state.stations[p], state.rotations[p], down, pri)
                jac[:, 6 + col] = -(plus - minus) / (2.0 * h)
        out.append((i, v, jac))
    return out


def cost(extra):
    return float(sum(v @ v for _, v, _ in extra)) if extra else 0.0


def count(extra):
    return int(sum(len(v) for _, v, _ in extra)) if extra else 0


def finite(extra):
    return all(np.all(np.isfinite(v)) for _, v, _ in extra) and math.isfinite(cost(extra))


def origin_behind(block, lay, state):
    """The block photos of the layout whose origin prior's world point (0, 0, 0) is behind the camera,
    where its image cannot be (a wrong origin pixel, or the control in another frame)."""
    if lay.centroid is None:
        return []
    origin = -np.asarray(lay.centroid, dtype=float) / lay.scale
    out = []
    for p in lay.photos:
        rows = block.camera_rows[int(p)] if block.camera_rows else None
        if rows is None or not any(item.name == "origin" for item in rows.priors):
            continue
        q = (origin - state.stations[p]) @ state.rotations[p]
        if not q[2] < 0.0:  # the camera looks along its -z (selfcal.py)
            out.append(int(p))
    return out
