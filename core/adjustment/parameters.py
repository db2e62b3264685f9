# SPDX-License-Identifier: GPL-3.0-or-later
"""Parameter names: the one table of the solved parameters' names, for the solver, messages and JSON.

The solver's parameters have one layout (selfcal.py): the station X0, Y0, Z0, the rotation, then the
interior parameters focal_length, x0, y0 (the principal point) and k1, k2, k3 (radial distortion,
distortion.py). The refinement updates the rotation by three small angles about the camera axes;
the statistics carry their covariance over to omega, phi, kappa (rotation.py), the names under which
every result lists the rotation. The JSON output keys that hold these names ("parameters", the
"distortion" keys) are spelled as here.
"""

STATION = ("X0", "Y0", "Z0")
ANGLES = ("omega", "phi", "kappa")
POSE = STATION + ANGLES
DISTORTION = ("k1", "k2", "k3")
INTERIOR = ("focal_length", "x0", "y0", *DISTORTION)
# The name of each position of the solver's layout, as results report it (positions 3-5 hold the
# local rotation while solving, reported as omega, phi, kappa).
NAMES = POSE + INTERIOR

# How a message names a parameter; the others go by their symbol.
_IN_WORDS = {"focal_length": "the focal length", "x0": "the principal point x", "y0": "the principal point y"}


def in_words(name):
    """A parameter's name as a message says it: 'the focal length', 'X0', 'omega'."""
    return _IN_WORDS.get(name, name)
