# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic data for the tests and the benchmark (single photos: scenes.py; blocks: block_scenes.py,
and block_oracle.py, scipy's independent adjustment); never shipped in the extension."""
