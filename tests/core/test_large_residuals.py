# SPDX-License-Identifier: GPL-3.0-or-later
"""A camera that fits its points far worse than any noise is not presented as sound: photos in mm
(no pixel size, judged against the spread of the image points) and blocks of pixel photos."""

import numpy as np

from core import Problem, ResectionError, adjust_json, solve
from synth import block_scenes, scenes

LARGE = "the residuals are large"


def _large(warnings):
    return [w for w in warnings if w.startswith(LARGE)]


def test_unrelated_image_points_in_mm_are_not_a_sound_camera():
    rng = np.random.default_rng(11)
    warned = 0
    for trial in range(12):
        scene = scenes.KINDS[("general", "oblique", "aerial-utm")[trial % 3]](rng, int(rng.integers(6, 30)))
        # Image points of another, unrelated scene in the same photo: no camera fits them.
        spread = np.ptp(scene.photo, axis=0)
        photo = scene.photo.mean(axis=0) + rng.uniform(-0.5, 0.5, scene.photo.shape) * spread
        names = [f"P{i}" for i in range(len(photo))]
        try:
            sol = solve(Problem(scene.world, photo, scene.principal_distance, names=names))
        except ResectionError:  # no camera at all: one clear message is the other right answer
            continue
        if sol.outliers:  # a pair found wrong is its own warning
            continue
        (warning,) = _large(sol.warnings)
        v = sol.residuals
        worst = names[int(np.argmax(np.sum(v * v, axis=1)))]
        assert f"RMS {sol.rms:.3g} image units" in warning and f"first ({worst})" in warning
        warned += 1
    assert warned >= 6, warned


def test_clean_photos_in_mm_get_no_large_residual_warning():
    rng = np.random.default_rng(12)
    for trial in range(60):
        kind = ("general", "oblique", "planar", "aerial-utm")[trial % 4]
        scene = scenes.KINDS[kind](rng, int(rng.integers(4, 60)))
        photo = scene.noisy(rng, float(rng.uniform(0.1, 3.0)))
        for options in ({}, {"detect_outliers": False}):
            sol = solve(Problem(scene.world, photo, scene.principal_distance, **options))
            assert not _large(sol.warnings), (trial, kind, sol.warnings)


def test_a_mirror_warning_is_not_repeated_as_large_residuals():
    rng = np.random.default_rng(13)
    scene = scenes.KINDS["general"](rng, 20)
    photo = scene.noisy(rng, 1.0) * np.array([1.0, -1.0])
    sol = solve(Problem(scene.world, photo, scene.principal_distance))
    assert sol.warnings[0].startswith("the image points look mirrored")
    assert not _large(sol.warnings)


def _mirrored_control(data):
    for c in data["control_points"]:
        c["world"][0] = -c["world"][0]
    return data


def test_a_block_that_fits_far_worse_than_picking_noise_says_so():
    blk = block_scenes.building(np.random.default_rng(2))
    rng = np.random.default_rng(5)
    clean = adjust_json(blk.to_json(rng, noise_px=0.5))
    assert clean["sigma0"] < 1.0 and not _large(clean["warnings"])
    cases = {
        "mirrored control": _mirrored_control(blk.to_json(rng, noise_px=0.5)),
        "focal length 1000 times": blk.to_json(rng, noise_px=0.5, lens_focal=blk.focal * 1000.0),
    }
    for case, data in cases.items():
        out = adjust_json(data)
        assert out["sigma0"] > 5.0, case
        (warning,) = _large(out["warnings"])
        assert "px" in warning and "control points' axes are not mirrored" in warning, case
        # A flagged pick that does not explain the misfit leaves the warning standing.
        assert ("without the flagged picks" in warning) == bool(out["outliers"]), case
