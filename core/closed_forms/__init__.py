# SPDX-License-Identifier: GPL-3.0-or-later
"""Closed forms: camera poses, focal lengths, tie points and relative orientations with no initial values."""
