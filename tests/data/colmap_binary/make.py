# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes this folder's COLMAP model twice, by pycolmap (COLMAP's own writer): bin/ and text/.

A small synthetic block (core's synth.block_scenes, 4 photos, 40 tie points, radial distortion) is
written as a text model by the core's writer, read by pycolmap and written again by pycolmap as a
binary model (bin/) and as a text model (text/), so that the add-on's tests, run where pycolmap does
not install (numpy 1.x under bpy 5.0), still read files that COLMAP's code wrote. CC0 data.

    .venv/bin/python tests/data/colmap_binary/make.py      (pycolmap 4.2.1)
"""

import pathlib
import shutil
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

import numpy as np  # noqa: E402
import pycolmap  # noqa: E402

from core import adjust_json  # noqa: E402
from core.formats import colmap_text  # noqa: E402
from synth import block_scenes  # noqa: E402


def main():
    rng = np.random.default_rng(5)
    blk = block_scenes.building(rng, n_photos=4, n_ties=40)
    blk.k = (-0.05, 0.01, 0.0)
    blk.project()
    data = blk.to_json(rng, noise_px=0.3, solve={"distortion": ["k1", "k2"]})
    with tempfile.TemporaryDirectory() as tmp:
        colmap_text.write(data, adjust_json(data), tmp)
        rec = pycolmap.Reconstruction()
        rec.read_text(tmp)
    for sub, write in (("bin", rec.write_binary), ("text", rec.write_text)):
        shutil.rmtree(HERE / sub, ignore_errors=True)
        (HERE / sub).mkdir()
        write(str(HERE / sub))
    print(f"pycolmap {pycolmap.__version__}: {rec.num_images()} images, {rec.num_points3D()} points")


if __name__ == "__main__":
    main()
