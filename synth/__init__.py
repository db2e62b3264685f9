# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic data for the tests and the benchmark (scenes.py); never shipped in the extension."""
