"""Kiosk benchmark: tap-to-instructions time in headless Chromium, bundle size per POI."""

import json
import shutil
import statistics

from bench.common import ROOT, table
from g2g_build import pipeline

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]


def site_size(site):
    files = [p for p in site.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files), files


def run(quick=False):
    from playwright.sync_api import sync_playwright
    out = ROOT / "build" / "bench-kiosk"
    rows, size_rows = [], []
    for name in ("orio", "hospital", "vegalsa"):
        pipeline.build_venue(ROOT / "venues" / name, out, render="template")
        site = (out / name / "site").resolve()
        venue = json.loads((site / "data" / "venue.json").read_text())
        pois = [p["id"] for p in venue["pois"]]
        kiosk = next((p["id"] for p in venue["pois"] if p["kiosk"]), pois[0])
        total, files = site_size(site)
        per_origin = [p.stat().st_size for p in (site / "data" / "routes" / "default").glob("*.js")]
        size_rows.append([name, len(pois), f"{total / 1e6:.1f} MB", f"{total / len(pois) / 1e3:.0f} kB",
                          f"{statistics.median(per_origin) / 1e3:.0f} kB"])
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium") or "/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(f"file://{site}/index.html?kiosk={kiosk}")
            page.wait_for_selector("#dest")
            times = page.evaluate("""async (targets) => {
                const out = [];
                for (const t of targets) {
                    const t0 = performance.now();
                    await window.G2G.setDest(t);
                    await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));  // after the frame that paints it
                    out.push(performance.now() - t0);
                }
                return out;
            }""", [t for t in pois if t != kiosk][:40])
            if name == "orio":
                page.evaluate("window.G2G.setDest('f-03')")
                page.wait_for_selector("body[data-route-shown='info>f-03']")
                (ROOT / "docs").mkdir(exist_ok=True)
                page.screenshot(path=str(ROOT / "docs" / "kiosk.png"))
            browser.close()
        rows.append([name, len(times), f"{times[0]:.1f} ms", f"{statistics.median(times[1:]):.1f} ms",
                     f"{sorted(times)[int(len(times) * 0.95) - 1]:.1f} ms", f"{max(times[1:]):.1f} ms",
                     f"{sum(t < 50 for t in times[1:])} / {len(times) - 1}"])
    return [table("Kiosk: destination chosen -> instructions and route painted (headless Chromium, file://)",
                  ["venue", "taps", "first (loads the origin's data)", "median", "p95", "max", "under 50 ms"], rows),
            table("Bundle size", ["venue", "POIs", "site", "per POI", "per origin data file (median)"], size_rows)]
