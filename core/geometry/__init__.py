# SPDX-License-Identifier: GPL-3.0-or-later
"""Geometry: rotations, the collinearity equations, lens distortion and the image frames."""
