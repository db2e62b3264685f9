# SPDX-License-Identifier: GPL-3.0-or-later
"""File formats: survey tables, OpenDroneMap, fSpy and COLMAP files read, exports written."""
