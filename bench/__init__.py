# SPDX-License-Identifier: GPL-3.0-or-later
"""Benchmarks (``make bench``): printed figures, never timed assertions.

Every library is timed on one thread: the BLAS and OpenMP pools are limited here, before numpy is
imported, and OpenCV and COLMAP are told so where they are called.
"""

import os

THREADS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
for _key, _value in THREADS.items():
    os.environ.setdefault(_key, _value)
