"""Scale benchmark: a generated 2048 x 2048 floor with 500 POIs, built with --render template."""

import os
import resource
import subprocess
import sys
import time

import cv2
import numpy as np

from bench.common import ROOT, table


def make_venue(root, size=2048, n_pois=500, seed=7):
    """A city-block floor: 8-px corridors every 64 px, walled rooms with doors, 500 POIs."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 255, np.uint8)
    img[:2, :] = img[-2:, :] = img[:, :2] = img[:, -2:] = 0
    for y0 in range(0, size, 64):
        for x0 in range(0, size, 64):
            # a block of four rooms inside the corridor ring
            b0, b1 = y0 + 8, y0 + 64
            c0, c1 = x0 + 8, x0 + 64
            img[b0:b0 + 2, c0:c1] = img[b1 - 2:b1, c0:c1] = 0
            img[b0:b1, c0:c0 + 2] = img[b0:b1, c1 - 2:c1] = 0
            img[(b0 + b1) // 2, c0:c1] = 0
            img[b0:b1, (c0 + c1) // 2] = 0
            for door in ((b0, c0 + 10), (b1 - 2, c1 - 20), (b0 + 10, c0), (b0 + 40, c1 - 2)):
                img[door[0]:door[0] + 2 if door[0] in (b0, b1 - 2) else door[0] + 8,
                    door[1]:door[1] + 8 if door[0] in (b0, b1 - 2) else door[1] + 2] = 255
            img[b0 + 10:b0 + 18, (c0 + c1) // 2] = 255          # inner doors
            img[(b0 + b1) // 2, c0 + 10:c0 + 18] = 255
            img[(b0 + b1) // 2, c1 - 20:c1 - 12] = 255
            img[b1 - 20:b1 - 12, (c0 + c1) // 2] = 255
    root.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(root / "floor.png"), img)
    free = img > 128
    rr, cc = np.nonzero(free)
    pick = rng.choice(len(rr), n_pois, replace=False)
    lines = ['name = "scale"', "cell_size_m = 0.25", 'languages = ["en"]', "",
             "[[floors]]", 'id = "F"', 'name = "Floor"', 'image = "floor.png"', f"grid = [{size}, {size}]", ""]
    for i, k in enumerate(pick):
        lines += ["[[pois]]", f'id = "p{i}"', f'name = "Place {i}"', f"cell = [{rr[k]}, {cc[k]}]", 'floor = "F"', ""]
    (root / "venue.toml").write_text("\n".join(lines))


def run(quick=False):
    size, n = (512, 100) if quick else (2048, 500)
    venue = ROOT / "build" / "bench-scale" / "venues" / "scale"
    make_venue(venue, size, n)
    out = ROOT / "build" / "bench-scale" / "out"
    subprocess.run(["rm", "-rf", str(out)])
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "g2g_build", "build", str(venue), "--out", str(out), "--render", "template"],
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    secs = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    if r.returncode:
        return [table("Scale", ["result"], [[f"failed: {r.stderr.strip()[-300:]}"]])]
    import json
    rep = json.loads((out / "scale" / "report.json").read_text())
    site = sum(p.stat().st_size for p in (out / "scale" / "site").resolve().rglob("*") if p.is_file())
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in rep["seconds"].items() if v >= 1 and k != "total")
    return [table(f"Scale: generated {size} x {size} floor, {n} POIs, --render template",
                  ["routes", "wall time", "peak memory (RSS)", "site size", "slowest stages"],
                  [[2 * n * (n - 1) - sum(rep["unreachable"].values()), f"{secs:.0f} s", f"{peak:.0f} MB",
                    f"{site / 1e9:.2f} GB", stages]])]
