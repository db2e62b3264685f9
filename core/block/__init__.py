# SPDX-License-Identifier: GPL-3.0-or-later
"""A bundle adjustment over a block of photos: tie points, shared lenses and control, numpy only.

Modules, from the bottom up:

- :mod:`.observations`: the block as arrays (photos, lenses, points, image observations).
- :mod:`.model`: the collinearity model of one photo's observations with its derivatives.
- :mod:`.schur`: the normal equations with the 3x3 point blocks eliminated (Schur complement), the
  reduced camera system by Cholesky, and the covariances recovered from it.
- :mod:`.lm`: the Levenberg-Marquardt driver with Boge's checking values.
- :mod:`core.closed_forms.triangulate`, :mod:`~core.closed_forms.relative`,
  :mod:`~core.closed_forms.similarity`: closed forms for the start.
- :mod:`.bootstrap`: orientation of the whole block without initial values.
- :mod:`.statistics`: sigma0, standard errors and data snooping over all observations.
- :mod:`.diagnostics`: plain words for what the block cannot determine.
- :mod:`.contract`: ``adjust_json(dict) -> dict``.
- :mod:`.adjust`: the whole adjustment end to end; :mod:`.measure`: new points with the poses held.
- COLMAP's text model and OpenDroneMap's gcp_list.txt are in :mod:`core.formats`.
"""

from .contract import adjust_json  # noqa: E402

__all__ = ["adjust_json"]
