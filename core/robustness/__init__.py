# SPDX-License-Identifier: GPL-3.0-or-later
"""Robustness and diagnostics: wrong and swapped pairs, and what the points cannot determine."""
