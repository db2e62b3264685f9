# SPDX-License-Identifier: GPL-3.0-or-later
"""Rasterising a mesh's UV triangles onto a texture, and bleeding colours past the islands' edges.

Plain numpy (no bpy), for bake_texture.py. Texel (i, j) of a size x size texture (row i from the
bottom, Blender's order) has its centre at UV ((j + 0.5) / size, (i + 0.5) / size); a texel belongs
to the triangle whose UV triangle contains that centre (the top-left rule is not needed: a texel on
a shared edge may go to either triangle, both give the same 3D point).
"""

import numpy as np

EDGE = -1e-9  # barycentric tolerance on edges: shared edges leave no gap
# A texel counts as covered twice only where two triangles hold its centre inside by more than this:
# a centre on a shared edge or diagonal (both triangles' edge) is no overlap.
INSIDE = 1e-6


def rasterise(uv_triangles, size, progress=None):
    """(triangle, barycentrics, overlapped) per texel: triangle index (size, size), -1 for texels no
    triangle covers; barycentric weights (size, size, 3); the number of texels that more than one
    triangle covers inside (a UV map that overlaps itself). progress(fraction) is called now and
    then (a mesh of a million faces takes minutes)."""
    tri_of = np.full((size, size), -1, dtype=np.int32)
    bary = np.zeros((size, size, 3), dtype=np.float32)  # 4096 px: 200 MB, not 400
    inner = np.zeros((size, size), dtype=bool)  # held inside (not on an edge) by a triangle
    overlapped = 0
    px = np.asarray(uv_triangles, dtype=float) * size - 0.5  # texel-centre coordinates
    step = max(1, len(px) // 100)
    for t, (a, b, c) in enumerate(px):
        if progress is not None and t % step == 0:
            progress(t / len(px))
        lo = np.maximum(np.floor(np.minimum(np.minimum(a, b), c)).astype(int), 0)
        hi = np.minimum(np.ceil(np.maximum(np.maximum(a, b), c)).astype(int), size - 1)
        if np.any(hi < lo):
            continue
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(area) < 1e-12:
            continue
        xs, ys = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
        # Edge functions (signed areas) of the texel centre against each edge, over the triangle's.
        w_a = ((b[0] - xs) * (c[1] - ys) - (b[1] - ys) * (c[0] - xs)) / area
        w_b = ((c[0] - xs) * (a[1] - ys) - (c[1] - ys) * (a[0] - xs)) / area
        w_c = 1.0 - w_a - w_b
        inside = (w_a >= EDGE) & (w_b >= EDGE) & (w_c >= EDGE)
        if not inside.any():
            continue
        rows, cols = ys[inside], xs[inside]
        held = (w_a[inside] > INSIDE) & (w_b[inside] > INSIDE) & (w_c[inside] > INSIDE)
        overlapped += int(np.count_nonzero(inner[rows, cols] & held))
        inner[rows[held], cols[held]] = True
        tri_of[rows, cols] = t
        bary[rows, cols] = np.column_stack([w_a[inside], w_b[inside], w_c[inside]])
    return tri_of, bary, overlapped


def bleed(colour, filled, margin):
    """Extend colours (size, size, C) of the `filled` texels (size, size) `margin` texels outwards,
    each new texel the mean of its filled neighbours, so texture filtering at an island's edge never
    mixes in the background. Returns (colour, filled), both new arrays."""
    colour = np.asarray(colour, dtype=np.float32).copy()
    filled = filled.copy()
    h, w = filled.shape
    for _ in range(margin):
        # Only the band around the filled texels can grow: its bounding rows and columns.
        padded_c = np.pad(colour * filled[..., None], ((1, 1), (1, 1), (0, 0)))
        padded_f = np.pad(filled, 1).astype(np.float32)
        total = np.zeros_like(colour)
        count = np.zeros(filled.shape, dtype=np.float32)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                if dy == 1 and dx == 1:
                    continue
                total += padded_c[dy : dy + h, dx : dx + w]
                count += padded_f[dy : dy + h, dx : dx + w]
        grow = ~filled & (count > 0)
        if not grow.any():
            break
        colour[grow] = total[grow] / count[grow][:, None]
        filled |= grow
    return colour, filled
