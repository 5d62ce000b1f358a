"""Scale benchmark: a generated 4-floor venue (1024 x 1024 cells a floor at 0.5 m), 8
elevators, 8 escalators and 4 stairs, built with --render template at 125, 250, 500 and
1,000 POIs; the kiosk's first tap and tap-to-route timed in headless Chromium."""

import json
import os
import statistics
import subprocess
import sys
import time

import cv2
import numpy as np

from bench.common import ROOT, table

FLOORS = 4


def floor_image(size: int, seed: int) -> np.ndarray:
    """A city-block floor: 8-px corridors every 64 px, blocks of four walled rooms with doors
    (where the doors are varies with ``seed``)."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 255, np.uint8)
    img[:2, :] = img[-2:, :] = img[:, :2] = img[:, -2:] = 0
    for y0 in range(0, size - 63, 64):
        for x0 in range(0, size - 63, 64):
            b0, b1, c0, c1 = y0 + 8, y0 + 64, x0 + 8, x0 + 64
            img[b0:b0 + 2, c0:c1] = img[b1 - 2:b1, c0:c1] = 0
            img[b0:b1, c0:c0 + 2] = img[b0:b1, c1 - 2:c1] = 0
            mr, mc = (b0 + b1) // 2, (c0 + c1) // 2
            img[mr, c0:c1] = 0
            img[b0:b1, mc] = 0
            o = int(rng.integers(4, 18))
            img[b0:b0 + 2, c0 + o:c0 + o + 8] = 255            # outer doors, one per side
            img[b1 - 2:b1, c1 - o - 8:c1 - o] = 255
            img[b0 + o:b0 + o + 8, c0:c0 + 2] = 255
            img[b1 - o - 8:b1 - o, c1 - 2:c1] = 255
            img[b0 + 10:b0 + 18, mc] = img[b1 - 20:b1 - 12, mc] = 255   # inner doors
            img[mr, c0 + 10:c0 + 18] = img[mr, c1 - 20:c1 - 12] = 255
    return img


def make_venue(root, n_pois=1000, size=1024, seed=7, languages=("en", "it")):
    """venue.toml + floor images; POIs are the first ``n_pois`` of one fixed draw of 1,000,
    so the smaller venues are subsets of the larger."""
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    frees = []
    for k in range(FLOORS):
        img = floor_image(size, seed + k)
        cv2.imwrite(str(root / f"floor{k}.png"), img)
        frees.append(img > 128)
    # portals stand in the corridor crossings (free on every floor)
    crossings = [(y, x) for y in range(3, size - 8, 64) for x in range(3, size - 8, 64)]
    spots = [crossings[i] for i in rng.choice(len(crossings), 20, replace=False)]
    lines = ['name = "scale"', 'title = "Scale Terminal"', "cell_size_m = 0.5", f"languages = {json.dumps(list(languages))}",
             'public_url = "https://example.org/scale"', ""]
    for k in range(FLOORS):
        lines += ["[[floors]]", f'id = "F{k}"', f'name = "Level {k}"', f'image = "floor{k}.png"',
                  f"grid = [{size}, {size}]", f"ordinal = {k}", ""]
    every = ", ".join(f'["F{k}", {{r}}, {{c}}]' for k in range(FLOORS))
    for i, (r, c) in enumerate(spots):
        if i < 8:
            lines += ["[[portals]]", f'id = "lift{i}"', 'kind = "elevator"', f"cells = [{every.format(r=r, c=c)}]",
                      "cost_m = 20", ""]
        elif i < 16:
            k = (i - 8) % (FLOORS - 1)
            a, b = (k, k + 1) if i % 2 == 0 else (k + 1, k)
            lines += ["[[portals]]", f'id = "esc{i}"', 'kind = "escalator"',
                      f'cells = [["F{a}", {r}, {c}], ["F{b}", {r}, {c}]]', "one_way = true", "cost_m = 12", ""]
        else:
            lines += ["[[portals]]", f'id = "stairs{i}"', 'kind = "stairs"', f"cells = [{every.format(r=r, c=c)}]",
                      "cost_m = 10", ""]
    taken = {(k, r, c) for r, c in spots for k in range(FLOORS)}
    pois = []
    while len(pois) < 1000:
        k = int(rng.integers(FLOORS))
        rr, cc = np.nonzero(frees[k])
        j = int(rng.integers(len(rr)))
        cell = (k, int(rr[j]), int(cc[j]))
        if cell not in taken:
            taken.add(cell)
            pois.append(cell)
    for i, (k, r, c) in enumerate(pois[:n_pois]):
        lines += ["[[pois]]", f'id = "p{i}"', f'name = "Place {i}"',      # a restroom every 50 places
                  f'category = "{"restroom" if i % 50 == 25 else "shop"}"', f'floor = "F{k}"',
                  f"cell = [{r}, {c}]"] + (["kiosk = true"] if i < 4 else []) + [""]
    (root / "venue.toml").write_text("\n".join(lines))


def build(n, quiet=True, languages=("en", "it"), clean=True):
    venue = ROOT / "build" / "bench-scale" / "venues" / f"scale{n}"
    make_venue(venue, n, languages=languages)
    out = ROOT / "build" / "bench-scale" / "out"
    if clean:
        subprocess.run(["rm", "-rf", str(out / venue.name)])
    t = time.perf_counter()
    # peak RSS of the build's own process: VmHWM (ru_maxrss would survive exec from this one)
    code = ("import sys; from g2g_build.cli import main; sys.argv = sys.argv[1:]\n"
            "try:\n    main()\nfinally:\n"
            "    print('PEAK_KB', [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')][0],"
            " file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code, "g2g_build", "build", str(venue), "--out", str(out),
                        "--render", "template"], capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    secs = time.perf_counter() - t
    if r.returncode:
        raise RuntimeError(r.stderr[-2000:])
    peak = int(r.stderr.rsplit("PEAK_KB", 1)[1].split()[0]) / 1024
    vout = out / venue.name
    return vout, secs, peak


def kiosk_taps(vout, taps=15):
    """First tap once the kiosk page is ready, tap-to-route and load to ready, headless
    Chromium, file://."""
    from bench.kiosk import browser_taps
    return browser_taps(vout / "site", "p0", taps)


def run(quick=False):
    sizes = (125, 250) if quick else (125, 250, 500, 1000)
    rows = []
    for n in sizes:
        vout, secs, peak = build(n)
        rep = json.loads((vout / "report.json").read_text())
        site = sum(p.stat().st_size for p in (vout / "site").resolve().rglob("*") if p.is_file())
        pairs = n * (n - 1)
        routes = 2 * pairs - sum(rep["unreachable"].values())
        first, med, ready = kiosk_taps(vout)
        from bench.kiosk import kind_taps
        kinds = kind_taps((vout / "site").resolve(), "p0")
        stages = ", ".join(f"{k} {v:.0f} s" for k, v in rep["seconds"].items() if v >= 1 and k != "total")
        rows.append([n, routes, f"{secs:.0f} s", f"{peak:.0f} MB", f"{site / 1e6:.1f} MB",
                     f"{site / routes:.0f}", f"{site / pairs:.0f}", f"{first:.0f} ms ({ready:.0f} ms to ready)", f"{med:.1f} ms",
                     f"{statistics.median(kinds):.1f} ms", stages])
    return [table(f"Scale: generated {FLOORS} floors of 1024 x 1024 cells, 8 elevators, 8 escalators, 4 stairs, "
                  "--render template",
                  ["POIs", "routes (both profiles)", "wall time", "peak RSS", "site", "bytes / route",
                   "bytes / pair (both profiles)", "first tap, once ready (load to ready)", "tap-to-route (median)",
                   "nearest restroom tap (median, target 16.7 ms)", "stages"], rows)]
