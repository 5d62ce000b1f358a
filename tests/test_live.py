"""Live venues in real headless Chromium: the page composes every route from pieces as
`route --json` has it, reroutes around a portal closed by `status` without a rebuild (its
60 s reload, on the page's own clock), says when no step-free route is left, survives a
broken status file; and `status` writes that one file, checked like venue.toml."""

import json
import shutil
import subprocess
import sys
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest

from bench.common import tree_digest
from g2g_build import export, pipeline
from tests.conftest import CHROMIUM, MINI, ROOT, poll
from tests.test_site import url

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed (make browser)")


def status(vout, *args):
    return subprocess.run([sys.executable, "-m", "g2g_build", "status", str(vout), *args], capture_output=True,
                          text=True, cwd=ROOT)


def open_page(browser, vout, query="", clock=False):
    pg = browser.new_page()
    pg.messages = []
    pg.on("console", lambda m: pg.messages.append((m.type, m.text)))
    pg.on("pageerror", lambda e: pg.messages.append(("pageerror", str(e))))
    if clock:
        pg.clock.install()
    pg.goto(f"{url(vout)}/index.html{query}")
    poll(pg, "() => window.G2G !== undefined")
    return pg


def exported(vout, profile, closed=()):
    with export.Routes(vout) as routes:
        return {(o, t): r for i, o in enumerate(routes.ids) for t, r in routes.origin_routes(profile, i, closed)}


COMPOSE_ALL = """async ([pairs, profile, closed]) => {
    const out = {};
    for (const [o, t] of pairs) out[o + '>' + t] = await G2G.compose(o, t, profile, closed);
    return out; }"""


def assert_page_equals_export(pg, vout, profile, closed=()):
    want = exported(vout, profile, closed)
    ids = [p["id"] for p in json.loads((vout / "site/data/venue.js").read_text().split("=", 1)[1].rstrip().rstrip(";"))["pois"]]
    pairs = [[o, t] for o in ids for t in ids if o != t]
    got = pg.evaluate(COMPOSE_ALL, [pairs, profile, list(closed)])
    for o, t in pairs:
        g, r = got[f"{o}>{t}"], want.get((o, t))
        if r is None:
            assert g is None, (o, t)
            continue
        assert g is not None, (o, t)
        assert g["legs"] == r["legs"] and g["text"] == r["text"]["en"], (o, t)
        assert g["summary"] == r["summary"]["en"] and (g["distance_m"], g["time_s"]) == (r["distance_m"], r["time_s"])
    return want


def test_every_orio_pair_in_the_page_is_route_json(browser, orio_site):
    pg = open_page(browser, orio_site)
    for profile in ("default", "step_free"):
        want = assert_page_equals_export(pg, orio_site, profile)
        assert len(want) == 34 * 33
    sample = json.loads(subprocess.run([sys.executable, "-m", "g2g_build", "route", str(orio_site), "info", "f-09", "--json"],
                                       capture_output=True, text=True, cwd=ROOT, check=True).stdout)
    assert sample == exported(orio_site, "default")[("info", "f-09")]         # export and route --json agree
    assert not [m for m in pg.messages if m[0] in ("error", "pageerror")]
    pg.close()


SCRIPTS = "() => Array.from(document.scripts, s => s.getAttribute('src')).filter(Boolean)"


def test_a_kiosk_reads_its_files_while_it_waits_and_a_tap_then_reads_none(browser, orio_site):
    """A kiosk page reads its own piece file and every exit's after load and then says it is
    ready; every tap after that, from any floor to any floor, loads no file, and shows
    what `route --json` gives."""
    pg = open_page(browser, orio_site, "?kiosk=info")
    pg.wait_for_selector("body[data-ready]", state="attached")
    before = pg.evaluate(SCRIPTS)
    assert "data/pieces/pois/info.js" in before and any(s.startswith("data/pieces/exits/") for s in before)
    want = exported(orio_site, "default")
    for target in ("f-09", "g-05", "parking"):             # up a floor, its own floor, an entrance
        pg.evaluate(f"G2G.setDest({json.dumps(target)})")
        pg.wait_for_selector(f"body[data-route-shown='info>{target}']", state="attached")
        assert pg.evaluate("G2G.route()")["text"] == want[("info", target)]["text"]["en"]
    assert pg.evaluate(SCRIPTS) == before
    pg.close()


def _uses(route, portal):
    return any(s["kind"] == "portal" and s["portal"] == portal for s in route["steps"])


def test_a_closed_escalator_reroutes_the_open_page_after_one_command(browser, orio_site, tmp_path):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    before = exported(vout, "default")
    target = next(t for (o, t), r in before.items() if o == "info" and _uses(r, "esc-up"))
    pg = open_page(browser, vout, f"?from=info&to={target}", clock=True)    # (a kiosk would reset when idle)
    pg.wait_for_selector(f"body[data-route-shown='info>{target}']")
    assert pg.locator("#closures").is_hidden()
    usual = pg.evaluate("G2G.route()")
    until = (datetime.now(timezone.utc) + timedelta(hours=3)).isoformat(timespec="seconds")
    site_before = tree_digest(vout / "site")
    t = time.perf_counter()
    r = status(vout, "--close", "esc-up", "--reason", "Cleaning", "--until", until)
    took = time.perf_counter() - t
    assert r.returncode == 0, r.stderr
    after = tree_digest(vout / "site")
    assert {k for k in set(site_before) | set(after) if site_before.get(k) != after.get(k)} == {"data/status.js"}
    assert took < 5                                                     # (the bench times it: well under a second)
    pg.clock.fast_forward("01:01")                                      # the page reads status.js every 60 s
    poll(pg, "() => !document.querySelector('#closures').hidden")
    banner = pg.locator("#closures").inner_text().replace("\u2068", "").replace("\u2069", "")   # names isolated
    assert "Out of service: Escalator up (Ground Floor – First Floor) until " in banner and "Cleaning." in banner
    assert "The route shown avoids it." in banner
    poll(pg, "legs => G2G.route() && JSON.stringify(G2G.route().legs) !== legs", json.dumps(usual["legs"], separators=(",", ":")))
    shown = pg.evaluate("G2G.route()")
    closed = exported(vout, "default", ("esc-up",))
    assert shown["text"] == closed[("info", target)]["text"]["en"] and shown["legs"] == closed[("info", target)]["legs"]
    esc = {tuple(c[1:]) + (c[0],) for c in json.loads((vout / "site/data/venue.js").read_text().split("=", 1)[1]
                                                       .rstrip().rstrip(";"))["portals"][0]["cells"]}
    for leg in shown["legs"]:                                           # no polyline enters the escalator's cells
        assert not any((r_, c_, leg["floor"]) in esc for r_, c_ in leg["polyline"])
    assert not _uses(closed[("info", target)], "esc-up")
    assert_page_equals_export(pg, vout, "default", ("esc-up",))         # every pair, as route --closed says
    assert status(vout, "--open", "esc-up").returncode == 0              # reopened: the usual route comes back
    pg.clock.fast_forward("01:01")
    poll(pg, "() => document.querySelector('#closures').hidden")
    poll(pg, "legs => G2G.route() && JSON.stringify(G2G.route().legs) === legs", json.dumps(usual["legs"], separators=(",", ":")))
    assert not [m for m in pg.messages if m[0] in ("error", "pageerror")]
    pg.close()


def test_a_closure_whose_time_has_passed_counts_as_open(browser, orio_site, tmp_path):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    soon = (datetime.now(timezone.utc) + timedelta(minutes=2)).isoformat(timespec="seconds")
    assert status(vout, "--close", "esc-up", "--until", soon).returncode == 0
    before = exported(vout, "default")
    target = next(t for (o, t), r in before.items() if o == "info" and _uses(r, "esc-up"))
    pg = open_page(browser, vout, f"?from=info&to={target}", clock=True)
    pg.wait_for_selector(f"body[data-route-shown='info>{target}']")
    assert pg.locator("#closures").is_visible() and not _uses_text(pg, "escalator up")
    pg.clock.fast_forward("03:00")                                      # past `until`, at the next reload
    poll(pg, "() => document.querySelector('#closures').hidden")
    poll(pg, "legs => G2G.route() && JSON.stringify(G2G.route().legs) === legs",
          json.dumps(before[("info", target)]["legs"], separators=(",", ":")))
    pg.close()


def _uses_text(pg, words):
    return words in pg.locator("#steps").inner_text()


def test_no_step_free_route_while_every_lift_is_closed(browser, tmp_path):
    """mini with a second lift and help text: close both lifts and a step-free route to the
    other floor does not exist; the page says so, naming the lifts, with the help line, and
    draws nothing; the default profile still goes by the stairs."""
    venue = tmp_path / "venues" / "mini"
    shutil.copytree(MINI, venue)
    toml = venue / "venue.toml"
    toml.write_text(toml.read_text().replace('public_url = "https://example.org/mini"',
                                             'public_url = "https://example.org/mini"\n'
                                             'help = "Ask at the Help Desk or call 555 0100."')
                    + '\n[[portals]]\nid = "lift-2"\nkind = "elevator"\nname = "North lift"\n'
                      'cells = [["A", 2, 12], ["B", 2, 12]]\ncost_m = 15\n')
    pipeline.build_venue(venue, tmp_path / "build", render="template")
    vout = tmp_path / "build" / "mini"
    for lift in ("lift", "lift-2"):
        assert status(vout, "--close", lift, "--reason", "Inspection").returncode == 0
    assert status(vout, "--list").stdout.count("closed") == 2
    assert not exported(vout, "step_free", ("lift", "lift-2")).get(("desk", "shop"))
    pg = open_page(browser, vout, "?kiosk=desk&to=shop&profile=step_free")
    pg.wait_for_selector("body[data-route-shown='desk>shop']")
    warn = pg.locator("#summary .warn").inner_text()
    assert warn.startswith("No step-free route to Shop B while ") and "North lift" in warn and "out of service" in warn
    assert warn.endswith("Ask at the Help Desk or call 555 0100.")
    assert pg.locator("polyline.route").count() == 0 and pg.locator("#steps li").count() == 0
    assert pg.evaluate("G2G.route()") is None
    default = pg.evaluate("G2G.compose('desk', 'shop', 'default')")
    assert "stairs" in " ".join(default["text"])
    pg.close()


def test_a_broken_status_file_gives_the_usual_routes(browser, orio_site, tmp_path):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    target = "f-09"
    for broken in (b"window.G2G_STATUS = {not json", b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "x"}]};'):
        (vout / "site" / "data" / "status.js").write_bytes(broken)
        pg = open_page(browser, vout, f"?kiosk=info&to={target}")
        pg.wait_for_selector(f"body[data-route-shown='info>{target}']")
        assert pg.evaluate("G2G.route()")["text"] == exported(vout, "default")[("info", target)]["text"]["en"]
        assert pg.locator("#closures").is_hidden()
        assert any("status.js" in text for kind, text in pg.messages if kind in ("warning", "error", "pageerror"))
        pg.close()


def test_status_checks_its_input_and_the_file_like_venue_toml(orio_site, tmp_path):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    site = tree_digest(vout / "site")
    for args, message in ((["--close", "esc-9"], "--close 'esc-9': no such portal"),
                          (["--close", "lift", "--until", "tomorrow"], "--until = 'tomorrow': expected an ISO-8601 time"),
                          (["--close", "lift", "--until", "2001-01-01T00:00:00Z"], "already past"),
                          (["--open", "nope"], "--open 'nope': no such portal"),
                          (["--reason", "why"], "--reason and --until go with --close")):
        r = status(vout, *args)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
    assert tree_digest(vout / "site") == site                          # nothing written
    path = vout / "site" / "data" / "status.js"
    for text, message in ((b"window.G2G_STATUS = [1, 2];", "not a status file"),
                          (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "esc-9"}]};',
                           "closed[0].portal = 'esc-9': no such portal"),
                          (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift", "until": "2030-01-01T10:00"}]};',
                           "closed[0].until = '2030-01-01T10:00': give its offset")):
        path.write_bytes(text)
        r = status(vout, "--list")
        assert r.returncode == 2 and str(path) in r.stderr and message in r.stderr, r.stderr


def test_a_rebuild_keeps_the_closures(orio_site, tmp_path):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    assert status(vout, "--close", "lift", "--reason", "Repairs").returncode == 0
    text = (ROOT / "venues" / "orio" / "venue.toml").read_text()
    edited = tmp_path / "venues" / "orio"
    shutil.copytree(ROOT / "venues" / "orio", edited)
    (edited / "venue.toml").write_text(text.replace('title = "Orio Center"', 'title = "Orio Centre"'))
    pipeline.build_venue(edited, tmp_path, render="template")
    assert '"portal":"lift"' in (vout / "site" / "data" / "status.js").read_text()
    assert status(vout, "--list").stdout.strip() == "lift: closed (Repairs)"


def test_a_one_floor_edit_gives_what_a_clean_build_gives(browser, orio_site, tmp_path):
    """Orio with a shop front walled up on the first floor: the rebuild reruns that floor's
    searches only, and its export and its kiosk (text and polylines of every pair) are a
    clean build's of the edited venue. Line ids may differ, the words may not."""
    import cv2
    inc = tmp_path / "inc"
    shutil.copytree(orio_site.parent, inc, symlinks=True)
    edited = tmp_path / "venues" / "orio"
    shutil.copytree(ROOT / "venues" / "orio", edited)
    plan = cv2.imread(str(edited / "first.png"), cv2.IMREAD_GRAYSCALE)
    plan[272:344, 248:266] = 0                                    # a new wall across most of the corridor
    cv2.imwrite(str(edited / "first.png"), plan)
    r = pipeline.build_venue(edited, inc, render="template")
    assert r["pieces"]["floors_recomputed"] == ["L1"] and r["stages"]["pieces:L0"] == "reused"
    assert 0 < r["pieces"]["steps_kept"] < r["pieces"]["recomputed"]          # pieces the wall left alone
    clean = pipeline.build_venue(edited, tmp_path / "clean", render="template")
    assert clean["pieces"]["floors_recomputed"] == ["L0", "L1"] and r["routes_changed"] > 0
    lines = lambda out: sorted(json.dumps({"origin": o, "target": t, "profile": p, **rt}, sort_keys=True)
                               for p in ("default", "step_free") for (o, t), rt in exported(out, p).items())
    assert lines(inc / "orio") == lines(tmp_path / "clean" / "orio")
    ids = [o for o, _ in exported(inc / "orio", "default")]
    pairs = sorted({(o, t) for o in set(ids) for t in set(ids) if o != t})
    shown = []
    for out in (inc / "orio", tmp_path / "clean" / "orio"):
        pg = open_page(browser, out)
        got = pg.evaluate(COMPOSE_ALL, [[list(p) for p in pairs], "default", []])
        shown.append({k: (v["text"], v["legs"]) for k, v in got.items()})
        pg.close()
    assert shown[0] == shown[1]
