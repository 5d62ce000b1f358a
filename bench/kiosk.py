"""Kiosk benchmark: tap-to-instructions time in headless Chromium, bundle size per POI."""

import json
import shutil
import statistics
from contextlib import contextmanager
from pathlib import Path

from bench.common import ROOT, table
from g2g_build import pipeline

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]


@contextmanager
def chromium():
    """Debian's headless Chromium, driven by Playwright, closed on leaving."""
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=shutil.which("chromium") or "/usr/bin/chromium", args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def site_size(site):
    files = [p for p in site.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files), files


TAPS_JS = """async (targets) => {
    const out = [];
    for (const t of targets) {
        const t0 = performance.now();
        await window.G2G.setDest(t);
        await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));  // after the frame that paints it
        out.push(performance.now() - t0);
    }
    return out;
}"""


def read_js(path, name):
    text = path.read_text("utf-8")
    return json.loads(text[text.index("=", text.index(name)) + 1:].rstrip().rstrip(";"))


KIND_TAPS_JS = """async (kinds) => {
    const out = [];
    for (let n = 0; n < 11; n++) for (const k of kinds) {
        const t0 = performance.now();
        await window.G2G.nearest(k);
        await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
        out.push(performance.now() - t0);
    }
    return out;
}"""


def kind_taps(site, kiosk):
    """Milliseconds from a tap on a "nearest" button to the frame that paints the route, eleven
    rounds of every kind the venue has (the first round reads the origin's file)."""
    kinds = read_js(site / "data" / "venue.js", "G2G_VENUE")["kinds"]
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(f"file://{site}/index.html?kiosk={kiosk}")
        page.wait_for_selector("#dest")
        times = page.evaluate(KIND_TAPS_JS, kinds) if kinds else []
    return times[len(kinds):]


def modes_screenshots(vout):
    """docs/kiosk-nearest.png (the one-tap buttons, the nearest restroom chosen),
    docs/kiosk-large-contrast.png (large text with high contrast), docs/kiosk-ar.png and
    docs/kiosk-zh.png (a floor change in Arabic, right to left, and in Chinese), orio's
    information desk."""
    site = (vout / "site").resolve()
    with chromium() as browser:
        for query, name in (("to=nearest:restroom", "kiosk-nearest.png"),
                            ("to=f-09&view=large,contrast", "kiosk-large-contrast.png"),
                            ("to=f-10&lang=ar", "kiosk-ar.png"), ("to=f-10&lang=zh-Hans", "kiosk-zh.png")):
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(f"file://{site}/index.html?kiosk=info&{query}")
            page.wait_for_selector("body[data-route-shown]")
            page.screenshot(path=str(ROOT / "docs" / name))
            page.close()


def portrait_screenshots(vout):
    """docs/kiosk-portrait.png, docs/kiosk-portrait-low.png and docs/kiosk-portrait-ar.png: a
    1080 x 1920 totem at orio's information desk (the default view, low reach, Arabic), the
    route to the first floor's restrooms."""
    site = (vout / "site").resolve()
    with chromium() as browser:
        for query, name in (("", "kiosk-portrait.png"), ("&reach=low", "kiosk-portrait-low.png"),
                            ("&lang=ar", "kiosk-portrait-ar.png")):
            page = browser.new_page(viewport={"width": 1080, "height": 1920})
            page.goto(f"file://{site}/index.html?kiosk=info&to=f-10{query}")
            page.wait_for_selector("body[data-route-shown='info>f-10'] #qr:not([hidden])")
            page.evaluate("() => document.fonts.ready")
            page.screenshot(path=str(ROOT / "docs" / name))
            page.close()


def tap_times(site, kiosk, targets, screenshot=None):
    """Milliseconds from choosing each target to the frame that paints its route, the first
    once the kiosk page says it is ready (``body[data-ready]``: its files read and its search
    done, as a kiosk is between visitors); and the milliseconds from navigation to ready."""
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(f"file://{site}/index.html?kiosk={kiosk}")
        page.wait_for_selector("body[data-ready]", state="attached")
        ready = page.evaluate("performance.now()")
        times = page.evaluate(TAPS_JS, targets)
        if screenshot:
            target, path = screenshot
            page.evaluate(f"window.G2G.setDest({json.dumps(target)})")
            page.wait_for_selector(f"body[data-route-shown='{kiosk}>{target}']")
            page.screenshot(path=str(path))
    return times, ready


def closures_screenshot(vout, path):
    """docs/closures.png: orio's kiosk with the up escalator closed by `status`: the banner
    and the route around it (by the elevator)."""
    import subprocess
    import sys
    from datetime import datetime, timedelta
    until = (datetime.now().astimezone() + timedelta(hours=2)).replace(minute=0, second=0, microsecond=0).isoformat()
    subprocess.run([sys.executable, "-m", "g2g_build", "status", str(vout), "--close", "esc-up", "--reason",
                    "Cleaning in progress", "--until", until], cwd=ROOT, check=True, capture_output=True)
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(f"file://{(vout / 'site').resolve()}/index.html?kiosk=info&to=f-09")
        page.wait_for_selector("body[data-route-shown='info>f-09']")
        page.click("#tab-L1")
        page.screenshot(path=str(path))
    subprocess.run([sys.executable, "-m", "g2g_build", "status", str(vout), "--open", "esc-up"], cwd=ROOT, check=True,
                   capture_output=True)


def zone_screenshot(vout, path):
    """docs/closures-zone.png: orio's kiosk with its central corridor (zone ``corridor``)
    closed by `status`: the banner, the corridor hatched on the ground floor, and the route
    to Caffè Centrale around it (up the escalator, along the first floor, down the lift)."""
    import subprocess
    import sys
    subprocess.run([sys.executable, "-m", "g2g_build", "status", str(vout), "--close", "zone:corridor", "--reason",
                    "Floor cleaning"], cwd=ROOT, check=True, capture_output=True)
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(f"file://{(vout / 'site').resolve()}/index.html?kiosk=info&to=g-13")
        page.wait_for_selector("body[data-route-shown='info>g-13']")
        page.screenshot(path=str(path))
    subprocess.run([sys.executable, "-m", "g2g_build", "status", str(vout), "--open", "zone:corridor"], cwd=ROOT,
                   check=True, capture_output=True)


def browser_taps(site, kiosk, n):
    """(first tap, median of the next ``n``, navigation to ready) in ms for a built site."""
    pois = [p["id"] for p in read_js(site / "data" / "venue.js", "G2G_VENUE")["pois"]]
    times, ready = tap_times(site.resolve(), kiosk, [t for t in pois if t != kiosk][:n + 1])
    return times[0], statistics.median(times[1:]), ready


NARITA = ROOT.parent / "shared" / "data" / "real-venues" / "narita-mlit" / "geojson"
GATE, PLATFORM = ("N2-3F", "中央口"), ("RN2-B1F", "JR改札")   # T2's departures entrance; the station's JR gate


def narita_venue(out):
    """Narita from ../shared as `init --mlit` makes it, built with --render template into
    ``out``; (venue dir, seconds) or None without the data."""
    import subprocess
    import sys
    import time
    if not NARITA.is_dir():
        return None
    vdir = out / "venues" / "narita"
    if vdir.exists():
        shutil.rmtree(vdir)
    vdir.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "g2g_build", "init", str(vdir), "--mlit", str(NARITA), "--cell-size", "0.5"],
                   cwd=ROOT, check=True, capture_output=True)
    t0 = time.perf_counter()
    pipeline.build_venue(vdir, out, render="template")
    return vdir, time.perf_counter() - t0


def first_route(site, kiosk, target):
    """(bytes the page loads, ms from navigation to the route shown) for ``?kiosk=&to=``:
    every file the page reads, summed from disk."""
    from urllib.parse import unquote, urlparse
    seen = set()
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.on("request", lambda r: seen.add(unquote(urlparse(r.url).path)) if r.url.startswith("file:") else None)
        page.goto(f"file://{site}/index.html?kiosk={kiosk}&to={target}")
        page.wait_for_selector(f"body[data-route-shown='{kiosk}>{target}']", state="attached", timeout=60000)
        ms = page.evaluate("performance.now()")
    return sum(Path(p).stat().st_size for p in seen if Path(p).is_file()), ms


def narita_rows(out):
    """Narita built from ../shared as `init --mlit` makes it: its kiosk (``narita_kiosk``)."""
    made = narita_venue(out)
    if made is None:
        return []
    vdir, seconds = made
    return narita_kiosk((out / "narita" / "site").resolve(), f"build {seconds:.0f} s")


def narita_kiosk(site, note=""):
    """What one kiosk of Narita loads and how soon it shows a route: the POI with the largest
    piece file, and T2's departures entrance to the station's JR gate; taps once ready; the
    screenshot of that route (docs/kiosk-narita.png)."""
    pois = read_js(site / "data" / "venue.js", "G2G_VENUE")["pois"]
    at = {(p["floor"], p["name"]): p["id"] for p in pois}
    pieces = sorted((site / "data" / "pieces" / "pois").glob("*.js"), key=lambda p: p.stat().st_size)
    gate, platform = at.get(GATE, pois[0]["id"]), at.get(PLATFORM, pois[1]["id"])
    rows = []
    for label, kiosk, target in (("the largest piece file", pieces[-1].stem, gate), ("gate -> station", gate, platform)):
        loaded, ms = first_route(site, kiosk, target)
        rows.append(["narita", f"{label} ({kiosk})", len(pois), f"{loaded / 1e6:.2f} MB", f"{ms:.0f} ms", ""])
    times, ready = tap_times(site, gate, [p["id"] for p in pois if p["id"] != gate][::13][:41])
    with chromium() as browser:                      # the route's end, on the station's floor
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(f"file://{site}/index.html?kiosk={gate}&to={platform}")
        page.wait_for_selector(f"body[data-route-shown='{gate}>{platform}']", state="attached", timeout=60000)
        page.click(f"#tab-{next(p['floor'] for p in pois if p['id'] == platform)}")
        page.screenshot(path=str(ROOT / "docs" / "kiosk-narita.png"), full_page=True)
    rows.append(["narita", f"taps from {gate}, once ready" + (f" ({note})" if note else ""), len(times), "", f"ready {ready:.0f} ms",
                 f"first {times[0]:.1f} ms, median {statistics.median(times[1:]):.1f} ms, max {max(times):.1f} ms"])
    return [table("Kiosk of Narita (MLIT, the whole airport, --render template): what one kiosk loads",
                  ["venue", "kiosk", "POIs / taps", "bytes loaded", "navigation to route shown", "taps"], rows)]


def run(quick=False):
    out = ROOT / "build" / "bench-kiosk"
    rows, size_rows = [], []
    for name in ("orio", "hospital", "vegalsa"):
        pipeline.build_venue(ROOT / "venues" / name, out, render="template")
        site = (out / name / "site").resolve()
        venue = read_js(site / "data" / "venue.js", "G2G_VENUE")
        pois = [p["id"] for p in venue["pois"]]
        kiosk = next((p["id"] for p in venue["pois"] if p["kiosk"]), pois[0])
        total, files = site_size(site)
        per_origin = [p.stat().st_size for p in (site / "data" / "pieces" / "pois").glob("*.js")]
        routes = 2 * len(pois) * (len(pois) - 1)
        size_rows.append([name, len(pois), f"{total / 1e6:.2f} MB", f"{total / routes:.0f} B",
                          f"{statistics.median(per_origin) / 1e3:.1f} kB"])
        shot = ("f-03", ROOT / "docs" / "kiosk.png") if name == "orio" else None
        times, ready = tap_times(site, kiosk, [t for t in pois if t != kiosk][:40], shot)
        if name == "orio":
            closures_screenshot(out / name, ROOT / "docs" / "closures.png")
            zone_screenshot(out / name, ROOT / "docs" / "closures-zone.png")
            modes_screenshots(out / name)
            portrait_screenshots(out / name)
        kinds = kind_taps(site, kiosk)
        rows.append([name, len(times), f"{ready:.0f} ms", f"{times[0]:.1f} ms", f"{statistics.median(times[1:]):.1f} ms",
                     f"{sorted(times)[int(len(times) * 0.95) - 1]:.1f} ms", f"{max(times[1:]):.1f} ms",
                     f"{sum(t < 50 for t in times[1:])} / {len(times) - 1}",
                     f"{statistics.median(kinds):.1f} ms ({len(kinds)})" if kinds else "none"])
    narita = [] if quick else narita_rows(out)
    return narita + [table("Kiosk: destination chosen -> instructions and route painted (headless Chromium, file://)",
                  ["venue", "taps", "load to ready (files read, search done)", "first tap, once ready", "median",
                   "p95", "max", "under 50 ms",
                   "a 'nearest' button: median (taps)"], rows),
            table("Bundle size", ["venue", "POIs", "site", "per route (both profiles, all languages)",
                                  "per POI's piece file (median)"], size_rows)]
