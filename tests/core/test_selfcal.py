# SPDX-License-Identifier: GPL-3.0-or-later
"""Self-calibration: focal length, principal point and radial distortion, exact and optimal."""

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core import Problem, solve, solve_json
from core.geometry.distortion import distort
from synth import scenes

SIZES = {"general": (640, 480), "planar": (640, 480), "oblique": (640, 480), "aerial-utm": (230, 230)}


@pytest.mark.parametrize("kind", sorted(scenes.KINDS))
def test_focal_length_noise_free_to_machine_precision(kind):
    rng = np.random.default_rng(31)
    for _ in range(5):
        s = scenes.KINDS[kind](rng, 10)
        sol = solve(Problem(s.world, s.photo, None, solve_focal=True, image_size=SIZES[kind]))
        assert sol.principal_distance == pytest.approx(s.principal_distance, rel=1e-9)
        scale = np.mean(np.linalg.norm(s.world - s.station, axis=1))
        assert np.linalg.norm(sol.station - s.station) / scale < 1e-9
        assert "focal_length" in sol.solved


def _scipy_optimum(world, photo, start, free_pp, k_terms):
    """An independent optimiser (scipy's trust-region least squares) of the same model."""
    c0 = start["c"]

    def unpack(x):
        rot = Rotation.from_rotvec(x[3:6]).as_matrix() @ start["R"]
        c = c0 * x[6]
        pp = x[7:9] if free_pp else np.zeros(2)
        k = np.zeros(3)
        k[: len(k_terms)] = x[9 : 9 + len(k_terms)] if free_pp else x[7 : 7 + len(k_terms)]
        return start["X0"] + x[:3], rot, c, pp, k

    def residuals(x):
        x0, rot, c, pp, k = unpack(x)
        q = (world - x0) @ rot
        xu = -q[:, :2] / q[:, 2:3]
        return (photo - (pp + c * distort(xu, k))).ravel()

    n_extra = (2 if free_pp else 0) + len(k_terms)
    x = np.zeros(7 + n_extra)
    x[6] = 1.0
    if free_pp:
        x[7:9] = start["pp"]
        x[9:] = start["k"][: len(k_terms)]
    else:
        x[7:] = start["k"][: len(k_terms)]
    fit = least_squares(residuals, x, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    return 2 * fit.cost


@pytest.mark.parametrize(
    "free_pp,k_terms",
    [(False, ()), (True, ()), (False, ("k1",)), (True, ("k1", "k2")), (True, ("k1", "k2", "k3"))],
)
def test_noisy_solution_is_the_least_squares_optimum(free_pp, k_terms):
    """At 1 px noise the solution's residuals are those of scipy's optimiser started from it."""
    rng = np.random.default_rng(7)
    for _ in range(4):
        s = scenes.epnp_scene(rng, 40)
        k_true = np.array([-0.08, 0.02, 0.0])
        photo = 800.0 * distort(s.photo / 800.0, k_true) + rng.normal(size=s.photo.shape)
        sol = solve(
            Problem(
                s.world,
                photo,
                760.0,
                solve_focal=True,
                solve_principal_point=free_pp,
                solve_distortion=k_terms,
                image_size=(640, 480),
            )
        )
        ours = float(np.nansum(sol.residuals**2))
        # scipy from a perturbed copy of our solution must not find a lower sum of squares.
        start = {
            "c": sol.principal_distance * 1.01,
            "R": Rotation.from_rotvec([0.002, -0.001, 0.001]).as_matrix() @ sol.cam_to_world,
            "X0": sol.station + 0.01,
            "pp": sol.principal_point,
            "k": sol.distortion,
        }
        theirs = _scipy_optimum(s.world, photo, start, free_pp, k_terms)
        assert ours <= theirs * (1 + 1e-7), (ours, theirs)


@pytest.mark.parametrize("kind, method", [("general", "DLT"), ("planar", "plane homography")])
def test_focal_length_from_nothing_starts_from_the_closed_form_s_own_camera(kind, method):
    """Exact photos: the DLT (plane homography) gives the pose too, the true one, as the seed."""
    rng = np.random.default_rng(17)
    for _ in range(5):
        s = scenes.KINDS[kind](rng, 10)
        sol = solve(Problem(s.world, s.photo, None, solve_focal=True, image_size=SIZES[kind]))
        assert sol.seed_method == method
        scale = np.mean(np.linalg.norm(s.world - s.station, axis=1))
        assert np.linalg.norm(sol.seed_station - s.station) / scale < 1e-9
        assert np.abs(sol.seed_cam_to_world - s.cam_to_world).max() < 1e-9


@pytest.mark.parametrize("kind", ["general", "planar", "oblique"])
def test_focal_length_from_nothing_is_the_optimum_of_the_true_camera_s_basin(kind):
    """10 points, 1 px noise: scipy started from the true camera finds no lower sum of squares.

    The solve tries its other starts (the scan of focal lengths) only when the closed form's start
    ends in a poor fit; a better minimum elsewhere would show here.
    """
    rng = np.random.default_rng(23)
    for _ in range(8):
        s = scenes.KINDS[kind](rng, 10)
        photo = s.noisy(rng, 1.0)
        sol = solve(Problem(s.world, photo, None, solve_focal=True, image_size=SIZES[kind]))
        ours = float(np.nansum(sol.residuals**2))
        start = {"c": s.principal_distance, "R": s.cam_to_world, "X0": s.station, "k": np.zeros(3)}
        theirs = _scipy_optimum(s.world, photo, start, False, ())
        assert ours <= theirs * (1 + 1e-7), (ours, theirs)


def test_distortion_noise_free_recovers_k1_k2_k3():
    rng = np.random.default_rng(9)
    s = scenes.epnp_scene(rng, 60)
    k_true = np.array([-0.15, 0.05, -0.01])
    photo = 800.0 * distort(s.photo / 800.0, k_true) + np.array([12.0, -7.0])
    sol = solve(
        Problem(
            s.world,
            photo,
            700.0,
            solve_focal=True,
            solve_principal_point=True,
            solve_distortion=("k1", "k2", "k3"),
            image_size=(640, 480),
        )
    )
    assert sol.principal_distance == pytest.approx(800.0, rel=1e-8)
    assert sol.principal_point == pytest.approx([12.0, -7.0], abs=1e-6)
    assert sol.distortion == pytest.approx(k_true, abs=1e-8)
    assert set(sol.std_intrinsics["distortion"]) == {"k1", "k2", "k3"}


def test_known_distortion_is_used_when_not_solved():
    rng = np.random.default_rng(10)
    s = scenes.epnp_scene(rng, 12)
    k = np.array([0.1, -0.02, 0.0])
    photo = 800.0 * distort(s.photo / 800.0, k)
    sol = solve(Problem(s.world, photo, 800.0, distortion=k))
    assert np.linalg.norm(sol.station - s.station) < 1e-9 * np.linalg.norm(s.station)
    assert sol.distortion == pytest.approx(k)


def test_contract_keys_for_self_calibration(six_points):
    data = dict(six_points)
    data.pop("focal_length")
    data["solve"] = {"focal_length": True, "principal_point": False, "distortion": []}
    out = solve_json(data)
    assert out["focal_length"] == pytest.approx(800.0, rel=1e-9)
    assert out["solved"] == ["focal_length"]
    assert out["std_errors"]["focal_length"] >= 0.0
    assert out["distortion"] == {"k1": 0.0, "k2": 0.0, "k3": 0.0}
    assert "focal_length" in out["parameters"] and len(out["correlation_all"]) == 7


def test_check_points_stay_out_of_the_solve():
    rng = np.random.default_rng(12)
    s = scenes.epnp_scene(rng, 12)
    photo = s.noisy(rng, 0.5)
    photo[3] += [40.0, -25.0]  # a check point far off: it must not pull the camera
    check = np.zeros(12, dtype=bool)
    check[[3, 7]] = True
    with_checks = solve(Problem(s.world, photo, 800.0, check=check))
    enabled = ~check
    without = solve(Problem(s.world, photo, 800.0, enabled=enabled))
    assert np.allclose(with_checks.station, without.station, atol=1e-12)
    assert with_checks.flags[3] == "check" and with_checks.flags[7] == "check"
    assert with_checks.flags[0] is None
    assert with_checks.check_rms == pytest.approx(
        np.sqrt(np.mean(np.sum(with_checks.residuals[[3, 7]] ** 2, axis=1))), rel=1e-12
    )
    assert with_checks.check_rms > 20.0


def test_focal_length_is_required_unless_solved(six_points):
    from core import ResectionError

    data = dict(six_points)
    data.pop("focal_length")
    with pytest.raises(ResectionError, match="focal_length"):
        solve_json(data)


def test_pixel_output_turns_the_principal_points_correlations_with_its_axis():
    """In pixels v0 = h/2 - y0: every correlation of the principal point's v changes sign, and a pixel
    solve reports what the same photo solved in a y-up frame reports, with that sign."""
    scene = scenes.epnp_scene(np.random.default_rng(11), 15)
    photo = scene.noisy(np.random.default_rng(12), 0.5)
    size = (640, 480)
    points = [
        {"name": f"P{i}", "world": [float(v) for v in w], "image": [float(v) for v in p]}
        for i, (w, p) in enumerate(zip(scene.world, photo))
    ]
    solve_all = {"focal_length": True, "principal_point": True, "distortion": ["k1"]}
    up = solve_json({"image_units": "mm", "focal_length": 780.0, "points": points, "solve": solve_all})
    pixels = [dict(p, image=[p["image"][0] + 320.0, 240.0 - p["image"][1]]) for p in points]
    down = solve_json(
        {
            "image_units": "px",
            "image_size": list(size),
            "focal_length": 780.0,
            "points": pixels,
            "solve": solve_all,
        }
    )
    assert up["parameters"] == down["parameters"]
    k = up["parameters"].index("y0")
    a, b = np.array(up["correlation_all"]), np.array(down["correlation_all"])
    sign = np.ones(len(a))
    sign[k] = -1.0
    assert np.allclose(b, a * np.outer(sign, sign), atol=1e-6)
    assert abs(a[k, up["parameters"].index("X0")]) > 1e-3  # the test has a sign to check
