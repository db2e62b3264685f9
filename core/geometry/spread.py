# SPDX-License-Identifier: GPL-3.0-or-later
"""The RMS spread of image points about their centroid: the scale-free yardstick for residuals.

A fit is judged by its RMS residual relative to this spread (pose_search.SUSPICIOUS, the block's
NEIGHBOUR_SUSPICIOUS, the diagnostics' LARGE_RESIDUAL_SPREAD), so the same test holds in pixels, mm
or reduced coordinates.
"""

import math

import numpy as np


def rms_spread(xy):
    """sqrt(sum |x_i - mean(x)|^2 / n) for points xy of shape (n, 2) (image) or (n, 3) (world)."""
    # np.add.reduce rather than mean/sum: the same bits, without their per-call overhead.
    centred = xy - np.add.reduce(xy, axis=0) / len(xy)
    return math.sqrt(float(np.add.reduce(centred * centred, axis=None)) / len(xy))
