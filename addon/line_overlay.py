# SPDX-License-Identifier: GPL-3.0-or-later
"""What the overlay draws for lines: each segment in its axis's colour, its endpoints, the world
origin and the reference distance, in region coordinates (overlay.py draws them; testable here).

The colours are Blender's own for the axes (its default theme's X, Y and Z, as in the gizmos and
in fSpy); lines along the direction between two control points are grey.
"""

import math

AXIS_X = (1.0, 0.2, 0.322, 1.0)
AXIS_Y = (0.545, 0.863, 0.0, 1.0)
AXIS_Z = (0.157, 0.565, 1.0, 1.0)
OTHER = (0.7, 0.7, 0.7, 1.0)
DIMMED = (0.45, 0.45, 0.45, 0.7)  # a line left out of the solve
WORST = (1.0, 0.3, 1.0, 1.0)  # magenta, as a flagged pair: the worst line, or one flagged by the core
ORIGIN = (1.0, 1.0, 1.0, 1.0)
REFERENCE = (1.0, 0.85, 0.1, 1.0)  # yellow, as picked points
COLOURS = {"x": AXIS_X, "y": AXIS_Y, "z": AXIS_Z}
HANDLE = 3.0  # half size of an endpoint's square, screen pixels


def colour(line):
    if not line.enabled:
        return DIMMED
    if line.use_through or line.direction == "POINTS":
        return OTHER
    return COLOURS[line.direction.lstrip("-")]


def worst_line(pm):
    """The name of the enabled line with the largest RMS residual after the last solve, or ''."""
    solved = [line for line in pm.lines if line.enabled and line.has_residual]
    return max(solved, key=lambda line: line.rms).name if solved else ""


def _square(x, y, r=HANDLE):
    a, b, c, d = (x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)
    return [a, b, b, c, c, d, d, a]


def geometry(pm, to_region):
    """{"lines": {colour: [p, q, ...]}, "labels": [(x, y, text, colour)]} of the photo match's lines,
    origin and reference distance; to_region maps photo pixels to region points."""
    lines, labels = {}, []
    worst = worst_line(pm)
    for line in pm.lines:
        a, b = to_region(*line.endpoint_a), to_region(*line.endpoint_b)
        c = colour(line)
        lines.setdefault(c, []).extend([a, b, *_square(*a), *_square(*b)])
        flagged = line.name == worst or line.flag == "outlier"
        text = line.name
        if line.has_residual:
            text += f" {line.rms:.1f} px"
        mid = ((a[0] + b[0]) / 2.0 + 6.0, (a[1] + b[1]) / 2.0 + 4.0)
        labels.append((*mid, text, WORST if flagged and len(pm.lines) > 1 else c))
    ref = pm.reference
    if ref.use_origin:
        x, y = to_region(*ref.origin)
        ring = []
        for k in range(16):
            t0, t1 = 2 * math.pi * k / 16, 2 * math.pi * (k + 1) / 16
            ring += [(x + 7 * math.cos(t), y + 7 * math.sin(t)) for t in (t0, t1)]
        lines.setdefault(ORIGIN, []).extend([*ring, (x - 10, y), (x + 10, y), (x, y - 10), (x, y + 10)])
        labels.append((x + 10, y + 6, "Origin", ORIGIN))
    if ref.use_distance:
        a, b = to_region(*ref.point_a), to_region(*ref.point_b)
        lines.setdefault(REFERENCE, []).extend([a, b, *_square(*a, 4.0), *_square(*b, 4.0)])
        labels.append(
            ((a[0] + b[0]) / 2.0 + 6.0, (a[1] + b[1]) / 2.0 - 14.0, f"{ref.axis.upper()} ref", REFERENCE)
        )
    return {"lines": lines, "labels": labels}
