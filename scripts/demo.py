# SPDX-License-Identifier: GPL-3.0-or-later
"""`make demo`: install the built extension into an isolated Blender user folder, open the sample,
solve it headless, print the summary, and write build/demo/solved.blend and build/demo/overlay.png.

Run with the bpy module's Python: python scripts/demo.py --zip dist/... --sample ... --out build/demo
"""

import argparse
import importlib
import json
import os
import sys


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--zip", required=True)
    parser.add_argument("--sample", required=True)
    parser.add_argument("--out", required=True)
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
    return 0


if __name__ == "__main__":
    status = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # Leave at once: the bpy 4.2 module segfaults at interpreter exit after an add-on with RNA
    # property callbacks was enabled (bpy 5.x does not); everything is written by now.
    os._exit(status)
