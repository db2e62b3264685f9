# SPDX-License-Identifier: GPL-3.0-or-later
"""`make demo`: install the built extension into an isolated Blender user folder, open the sample,
solve it headless, print the summary, and write build/demo/solved.blend and build/demo/overlay.png.
With --block, also open the block sample, run Solve Block as a user does (the operator), compare
the cameras and tie points with the truth kept by sample_blend/make_block.py, and write
build/demo/block_solved.blend; a block that does not solve, or solves far from the truth, fails.

Run with the bpy module's Python:
python scripts/demo.py --zip dist/... --sample ... --out build/demo [--block sample_blend/block.blend]
"""

import argparse
import importlib
import importlib.util
import json
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# A block "solves" when every camera is this close to its true pose (the picks have 0.3 px noise).
BLOCK_POSITION_TOLERANCE_M = 0.1
BLOCK_ROTATION_TOLERANCE_DEG = 0.5
BLOCK_FOCAL_TOLERANCE_MM = 0.5


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--zip", required=True)
    parser.add_argument("--sample", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--block", help="the block sample (sample_blend/block.blend), solved after the first")
    args = parser.parse_args(argv)
    out = os.path.abspath(args.out)
    os.makedirs(os.path.join(out, "tmp"), exist_ok=True)
    # Keep Blender out of $HOME: user resources and temporary files live in the demo folder.
    os.environ["BLENDER_USER_RESOURCES"] = os.path.join(out, "user")
    os.environ["TMPDIR"] = os.path.join(out, "tmp")

    import bpy

    result = bpy.ops.extensions.package_install_files(
        filepath=os.path.abspath(args.zip), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        print("error: the extension could not be installed", file=sys.stderr)
        return 2
    package = "bl_ext.user_default.photo_resection"
    api = importlib.import_module(package + ".addon.api")
    report_image = importlib.import_module(package + ".addon.report_image")
    angles = importlib.import_module(package + ".core.adjustment.parameters").ANGLES

    bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.sample))
    scene = bpy.context.scene
    cam = scene.camera
    try:
        res = api.solve(cam)
    except api.ResectionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    std = res["std_errors"]
    print(
        f"Photo match '{cam.name}': {len(res['residuals'])} points, seed {res['seed']['method']}, "
        f"{res['iterations']} iterations, converged: {res['converged']}"
    )
    print(f"RMS {res['rms']:.3f} px, sigma0 {res['sigma0']:.3f} px")
    for axis, v, s in zip("XYZ", res["position"], std["position"]):
        print(f"  {axis}0    = {v:10.4f} m   +- {s:.4f} m")
    for name, v, s in zip(angles, res["omega_phi_kappa"], std["omega_phi_kappa"]):
        print(f"  {name:5s} = {v:10.4f} deg +- {s:.4f} deg")
    print(
        f"  focal length {cam.data.lens:.3f} mm (sensor {cam.data.sensor_width:g} mm), "
        f"shift ({cam.data.shift_x:.4f}, {cam.data.shift_y:.4f})"
    )
    worst = max(res["residuals"], key=lambda r: r["image"][0] ** 2 + r["image"][1] ** 2)
    print(f"  largest residual: {worst['name']} ({worst['image'][0]:.3f}, {worst['image'][1]:.3f}) px")

    solved = os.path.join(out, "solved.blend")
    overlay = os.path.join(out, "overlay.png")
    pixels = report_image.match_overlay(
        cam, scene, os.path.join(out, "tmp", "render.png"), residual_scale=50.0
    )
    report_image.save_png(pixels, overlay)
    bpy.ops.wm.save_as_mainfile(filepath=solved, compress=True)
    with open(os.path.join(out, "result.json"), "w", encoding="utf-8") as f:
        json.dump(res, f, indent=2)
    print(f"wrote {solved}\nwrote {overlay} (photo and render through the solved camera; residuals x50)")
    if args.block:
        return solve_block_sample(args.block, out)
    return 0


def _make_block():
    """sample_blend/make_block.py, for the true cameras and corners of the block sample."""
    path = os.path.join(ROOT, "sample_blend", "make_block.py")
    spec = importlib.util.spec_from_file_location("make_block", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def rotation_error_deg(a, b):
    """The angle of the rotation between two 3x3 rotations (nested rows), in degrees."""
    trace = sum(a[k][i] * b[k][i] for i in range(3) for k in range(3))  # trace(A^T B)
    return math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0))))


def solve_block_sample(path, out):
    """Solve Block on the block sample as a user does; print the summary against the truth, write
    block_solved.blend; returns the exit status (non-zero when the block did not solve)."""
    import bpy

    truth = _make_block()
    true_cams = truth.true_cameras()
    bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
    scene = bpy.context.scene
    cams = [o for o in scene.objects if o.type == "CAMERA" and o.photo_match.is_photo_match]
    ties = [o for o in scene.objects if o.type == "EMPTY" and o.photo_control.is_tie]
    controls = [o for o in scene.objects if o.type == "EMPTY" and o.photo_control.is_control]
    groups = {cam.photo_match.lens_group for cam in cams}
    print(
        f"\nBlock '{os.path.basename(path)}': {len(cams)} photo matches, {len(controls)} control points, "
        f"{len(ties)} tie points, lens groups: {', '.join(sorted(groups))}"
    )
    start = time.perf_counter()
    try:
        status = bpy.ops.resect.solve_block("EXEC_DEFAULT", True)
    except RuntimeError as exc:  # the operator's refusal (its report) arrives as the exception's text
        print(f"error: Solve Block failed: {exc}", file=sys.stderr)
        return 3
    seconds = time.perf_counter() - start
    if status != {"FINISHED"}:
        print(f"error: Solve Block returned {status}", file=sys.stderr)
        return 3
    failures = []
    cams = [bpy.data.objects[cam.name] for cam in cams]  # looked up again after the undo push
    results = {
        cam.name: json.loads(cam.photo_match.result_json) for cam in cams if cam.photo_match.has_result
    }
    failures += [f"{cam.name} was not oriented" for cam in cams if cam.name not in results]
    first = next(iter(results.values()), {})
    print(
        f"Solve Block: {len(results)} of {len(cams)} photos oriented in {seconds:.2f} s, "
        f"sigma0 {first.get('sigma0', float('nan')):.3f} px, {first.get('iterations')} iterations, "
        f"converged: {first.get('converged')}"
    )
    if not first.get("converged"):
        failures.append("the adjustment did not converge")
    print(
        f"  {'photo':<12} {'points':>6} {'RMS px':>7} {'position error m':>17} {'+- m':>7} "
        f"{'rotation error':>15}"
    )
    for cam in cams:
        res = results.get(cam.name)
        if res is None:
            continue
        true = true_cams[cam.name]
        mw = cam.matrix_world
        pos_err = math.dist(mw.translation, true["location"])
        rot_err = rotation_error_deg([[mw[i][j] for j in range(3)] for i in range(3)], true["rotation"])
        sigma = math.sqrt(sum(s * s for s in res["std_errors"]["position"]))
        print(
            f"  {cam.name:<12} {len(res['residuals']):>6} {res['rms']:>7.3f} {pos_err:>17.4f} "
            f"{sigma:>7.4f} {rot_err:>11.4f} deg"
        )
        if pos_err > BLOCK_POSITION_TOLERANCE_M or rot_err > BLOCK_ROTATION_TOLERANCE_DEG:
            failures.append(f"{cam.name} is {pos_err:.3f} m and {rot_err:.3f} deg from its true pose")
    for group in sorted(groups):  # one lens per group: its photos share the focal length solved
        members = [cam for cam in cams if cam.photo_match.lens_group == group and cam.name in results]
        if not members:
            continue
        cam, res = members[0], results[members[0].name]
        # The focal length's standard error is in pixels: over the photo's width it is the sensor's.
        std_px = (res.get("std_errors") or {}).get("focal_length")
        std = "" if std_px is None else f" +- {std_px * cam.data.sensor_width / res['image_size'][0]:.3f} mm"
        print(
            f"Lens '{group}' ({len(members)} photos): focal length {cam.data.lens:.3f} mm{std}, "
            f"true {truth.LENS_MM:.3f} mm, solved: {', '.join(res.get('solved') or ['nothing'])}"
        )
        if abs(cam.data.lens - truth.LENS_MM) > BLOCK_FOCAL_TOLERANCE_MM:
            failures.append(f"the lens '{group}' is {cam.data.lens:.3f} mm, the true one {truth.LENS_MM} mm")
    ties = [bpy.data.objects[t.name] for t in ties]
    placed = [t for t in ties if t.photo_control.placed and t.photo_control.has_std_error]
    if len(placed) < len(ties):
        failures.append(f"{len(ties) - len(placed)} tie points were not placed")
    if placed:
        errors = sorted(math.dist(t.matrix_world.translation, truth.house.FEATURES[t.name]) for t in placed)
        stds = sorted(math.sqrt(sum(s * s for s in t.photo_control.std_error)) for t in placed)
        print(
            f"Tie points: {len(placed)} of {len(ties)} placed; standard error (3D) median "
            f"{stds[len(stds) // 2]:.4f} m, largest {stds[-1]:.4f} m; distance to the true corner median "
            f"{errors[len(errors) // 2]:.4f} m, largest {errors[-1]:.4f} m"
        )
    solved = os.path.join(out, "block_solved.blend")
    bpy.ops.wm.save_as_mainfile(filepath=solved, compress=True)
    print(f"wrote {solved}")
    if failures:
        print("error: the block did not solve: " + "; ".join(failures), file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    status = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # Leave at once: the bpy 4.2 module segfaults at interpreter exit after an add-on with RNA
    # property callbacks was enabled (bpy 5.x does not); everything is written by now.
    os._exit(status)
