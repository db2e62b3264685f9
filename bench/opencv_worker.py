# SPDX-License-Identifier: GPL-3.0-or-later
"""Times OpenCV's SQPnP + solvePnPRefineLM on scenes from a .npz file, in whatever Python runs it.

The benchmark runs this in a second environment holding the newest OpenCV wheel, so that both wheels
are measured on the same scenes: ``python bench/opencv_worker.py scenes.npz`` prints one JSON line
with the OpenCV version and the median seconds per call for every scene group. Needs numpy and cv2
only (no project code).
"""

import json
import statistics
import sys
import time

import numpy as np


def main(path):
    import cv2

    cv2.setNumThreads(1)
    data = np.load(path)
    out = {}
    for key in sorted({k.split("/", 1)[0] for k in data.files if "/" in k}):
        medians = []
        count = int(data[f"{key}/count"])
        for i in range(count):
            world, photo, c = data[f"{key}/{i}/world"], data[f"{key}/{i}/photo"], float(data[f"{key}/{i}/c"])
            obj = np.ascontiguousarray(world - world.mean(axis=0))
            img = np.ascontiguousarray(np.stack([photo[:, 0], -photo[:, 1]], axis=1))
            k = np.array([[c, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, 1.0]])

            def run(obj=obj, img=img, k=k):
                _, rvec, tvec = cv2.solvePnP(obj, img, k, None, flags=cv2.SOLVEPNP_SQPNP)
                cv2.solvePnPRefineLM(obj, img, k, None, rvec, tvec)

            run()
            samples = []
            for _ in range(int(data["repeat"])):
                t = time.perf_counter()
                run()
                samples.append(time.perf_counter() - t)
            medians.append(statistics.median(samples))
        out[key] = statistics.median(medians)
    print(json.dumps({"version": cv2.__version__, "numpy": np.__version__, "medians": out}))


if __name__ == "__main__":
    main(sys.argv[1])
