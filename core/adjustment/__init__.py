# SPDX-License-Identifier: GPL-3.0-or-later
"""Least-squares adjustment of one photo: the one Levenberg-Marquardt driver, camera models, statistics."""
