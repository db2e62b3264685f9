# SPDX-License-Identifier: GPL-3.0-or-later
"""Rampal's Casa Grande example (seed 000): the least-squares optimum of the printed data."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from core import solve_json
from core.closed_forms.rampal import RampalTriangle
from synth import scenes

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "casa_grande.json"
# The paper's printed results (metres).
PAPER_CLOSED_FORM = np.array([432584.4881, 3633271.4521, 5140.3832])
PAPER_RESEC1 = np.array([432585.1824, 3633272.8913, 5140.1709])
PIXEL_MM = 0.015  # a 15 um scan of the 230 mm frame


@pytest.fixture(scope="module")
def data():
    return json.loads(EXAMPLE.read_text())


@pytest.fixture(scope="module")
def result(data):
    return solve_json(data)


def _arrays(data):
    world = np.array([p["world"] for p in data["points"]])
    photo = np.array([p["image"] for p in data["points"]])
    return world, photo


def test_reaches_the_least_squares_optimum(data, result):
    assert result["converged"]
    world, photo = _arrays(data)
    cv = scenes.opencv_refined(world, photo, data["focal_length"])
    assert cv is not None
    # OpenCV's refined solution (on centred coordinates) is an independent optimiser of the same cost.
    assert np.linalg.norm(np.array(result["position"]) - cv[0]) < 1e-6
    ours_ssr = sum(r["image"][0] ** 2 + r["image"][1] ** 2 for r in result["residuals"])
    assert ours_ssr <= cv[2] * (1 + 1e-9)
    # The optimum leaves residuals under 1 um (anchors: the paper's station leaves about 8 um).
    assert result["rms"] < 1e-3
    assert max(abs(v) for r in result["residuals"] for v in r["image"]) < 1e-3


def _ssr(world, photo, c, station, m):
    q = (world - station) @ m.T
    return float(np.sum((photo + c * q[:, :2] / q[:, 2:3]) ** 2))


def test_every_small_move_increases_the_residuals(data, result):
    """The optimum is a minimum: moving the station or turning the camera only makes things worse."""
    world, photo = _arrays(data)
    c = data["focal_length"]
    station, m = np.array(result["position"]), np.array(result["rotation"]).T
    base = _ssr(world, photo, c, station, m)
    assert base == pytest.approx(len(photo) * result["rms"] ** 2, rel=1e-9)
    for k in range(3):
        for sign in (-1.0, 1.0):
            step = np.zeros(3)
            step[k] = sign * 0.01  # 1 cm
            assert _ssr(world, photo, c, station + step, m) > base
            turn = np.zeros(3)
            turn[k] = sign * 1e-6  # 0.2 arc-seconds
            k_mat = np.array([[0, -turn[2], turn[1]], [turn[2], 0, -turn[0]], [-turn[1], turn[0], 0]])
            assert _ssr(world, photo, c, station, (np.eye(3) - k_mat) @ m) > base


def test_paper_values_are_a_few_metres_from_the_optimum(result):
    pos = np.array(result["position"])
    for paper in (PAPER_CLOSED_FORM, PAPER_RESEC1):
        d = np.linalg.norm(pos - paper)
        assert 1.0 < d < 10.0


def test_paper_station_leaves_larger_residuals(data, result):
    """At RESEC-1's station even the best rotation leaves residuals several times the optimum's."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    world, photo = _arrays(data)
    c = data["focal_length"]
    m0 = np.array(result["rotation"]).T

    def residuals(rotvec):
        m = Rotation.from_rotvec(rotvec).as_matrix() @ m0
        q = (world - PAPER_RESEC1) @ m.T
        return (photo + c * q[:, :2] / q[:, 2:3]).ravel()

    best = least_squares(residuals, np.zeros(3), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    rms_paper = math.sqrt(2 * best.cost / len(photo))
    assert rms_paper > 3 * result["rms"]
    # The paper's RESEC-1 station leaves about 8 um at its best rotation (README, Casa Grande).
    assert rms_paper == pytest.approx(8e-3, rel=0.5)


def test_pixels_and_millimetres_agree(data, result):
    width = height = 15360.0
    px = {
        "image_units": "px",
        "image_size": [width, height],
        "focal_length": data["focal_length"] / PIXEL_MM,
        "points": [
            {
                "name": p["name"],
                "world": p["world"],
                "image": [
                    p["image"][0] / PIXEL_MM + width / 2,
                    height / 2 - p["image"][1] / PIXEL_MM,
                ],
            }
            for p in data["points"]
        ],
    }
    out = solve_json(px)
    assert np.allclose(out["position"], result["position"], atol=1e-6, rtol=0)
    assert np.allclose(out["rotation"], result["rotation"], atol=1e-12)
    # Residuals in pixels are the mm residuals over the pixel size, with v pointing down.
    mm = np.array([r["image"] for r in result["residuals"]])
    pix = np.array([r["image"] for r in out["residuals"]])
    assert np.allclose(pix[:, 0] * PIXEL_MM, mm[:, 0], atol=1e-9)
    assert np.allclose(-pix[:, 1] * PIXEL_MM, mm[:, 1], atol=1e-9)
    assert out["principal_point"] == [width / 2, height / 2]


def test_raw_and_centred_coordinates_agree(data, result):
    offset = np.array([430000.0, 3630000.0, 0.0])
    local = dict(data)
    local["points"] = [dict(p, world=list(np.array(p["world"]) - offset)) for p in data["points"]]
    out = solve_json(local)
    assert np.allclose(np.array(out["position"]) + offset, result["position"], atol=1e-6, rtol=0)
    assert np.allclose(out["std_errors"]["position"], result["std_errors"]["position"], rtol=1e-6)


def test_rampal_triangle_quantities(data):
    """The apex angles and ground sides of the paper, from the printed data (eqs. 14-16)."""
    world, photo = _arrays(data)
    tri = RampalTriangle(world[:3], photo[:3], data["focal_length"])
    # D1, D2, D3 as printed (to their printed precision, except D1: 1611.9354 prints a typo'd digit).
    assert tri.d[1] == pytest.approx(1559.754, abs=1e-3)
    assert tri.d[2] == pytest.approx(2230.0891, abs=1e-3)
    assert tri.d[0] == pytest.approx(1611.94, abs=0.01)
    # theta' prints as 17.552 deg; the data give 17.855 deg (the README of the seeds says so).
    assert math.degrees(tri.theta[0]) == pytest.approx(17.855, abs=1e-3)
    assert math.degrees(tri.theta[1]) == pytest.approx(15.3550, abs=1e-3)
    assert math.degrees(tri.theta[2]) == pytest.approx(23.3910, abs=1e-3)
    # a' to d' as printed; e' and f' print 67.3674 and 89.2416, the data give 67.709 and 88.900.
    expected = [71.4410, 90.7038, 108.1732, 56.4716]
    assert np.allclose(np.degrees(tri.base[:4]), expected, atol=1e-3)
    assert sum(np.degrees(tri.base[4:])) + math.degrees(tri.theta[2]) == pytest.approx(180.0)


def test_rampal_slant_distances_match_the_exact_station(data, result):
    """Eqs. 7-17 iterated to convergence give the slant distances of an exact three-point fit."""
    world, photo = _arrays(data)
    tri = RampalTriangle(world[:3], photo[:3], data["focal_length"])
    angles = tri.solve_angles()
    assert angles is not None
    s = tri.slant_distances(angles)
    # The paper prints S1 = 5253.3998, S2 = 4938.7064, S3 = 5612.1550 (pocket-calculator precision).
    assert np.allclose(s, [5253.3998, 4938.7064, 5612.1550], rtol=1e-3)
    # Consistency of the three triangles at convergence: eqs. 7-9 hold exactly.
    assert np.abs(tri.conditions(angles)).max() < 1e-6
    # And they are the distances from the least-squares station to within its standard error.
    d = np.linalg.norm(world[:3] - np.array(result["position"]), axis=1)
    assert np.allclose(s, d, atol=3.0)


def test_rampal_small_angle_solution_is_a_first_approximation(data):
    world, photo = _arrays(data)
    tri = RampalTriangle(world[:3], photo[:3], data["focal_length"])
    first = np.degrees(tri.small_angle_solution())
    final = np.degrees(tri.solve_angles())
    # Paper: alpha = 1.40696, beta = 0.55618, gamma = -1.89419 from its (partly misprinted) angles.
    assert np.all(np.abs(first - final) < 0.5)
    assert np.all(np.abs(first) < 3.0)
