import json
import math
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from g2g_build import commands, pipeline
from tests.conftest import ROOT, routes_of, site_routes
from tests.test_commands import exact_segment_clear

TURN_RANGE = {"straight": (0, 20), "slight": (20, 45), "plain": (45, 135), "sharp": (135, 170), "uturn": (170, 181)}


def _heading(p, q):
    return math.degrees(math.atan2(-(q[0] - p[0]), q[1] - p[1]))


def replay(route, pois, free):
    """Follow the structured steps along the drawn legs and return where the walker ends.

    Each walking step covers the polyline segments its metres add up to; its main direction
    is its longest segment: depart / continue name that compass heading, a turn's side and
    size agree with the change from the previous step's main direction (20 degrees of slack
    for bends folded in as straight or short)."""
    legs = [(leg["floor"], [tuple(p) for p in leg["polyline"]]) for leg in route["legs"]]
    li, seg, prev = 0, 0, None
    for s in route["steps"]:
        if s["kind"] == "portal":
            assert legs[li][0] == s["from_floor"] or s["portal_kind"] == "elevator"
            li, seg, prev = li + 1, 0, None
            while legs[li][0] != s["to_floor"]:
                li += 1
            continue
        if s["kind"] == "arrive":
            break
        floor, poly = legs[li]
        assert s["floor"] == floor
        left, covered = s["exact_m"], []
        while left > 0.02 and seg < len(poly) - 1:
            p, q = poly[seg], poly[seg + 1]
            covered.append((math.dist(p, q), _heading(p, q)))
            left -= covered[-1][0] * route["_cell_m"]
            seg += 1
        assert left < 0.02, "a step walks past the end of its leg"
        main = max(covered)[1] if covered else prev
        if s["kind"] in ("depart", "continue") and covered:
            assert commands.COMPASS[int(round(main / 45.0)) % 8] == s["heading"], (s, main)
        elif s["kind"] == "turn" and prev is not None:
            delta = (main - prev + 180) % 360 - 180
            kind = "uturn" if s["turn"] == "uturn" else s["turn"].split("_")[0]
            lo, hi = TURN_RANGE["plain" if kind in ("left", "right") else kind]
            assert lo - 20 <= abs(delta) < hi + 20, (s, delta)
            if abs(delta) > 20 and s["turn"] != "uturn":
                assert ("left" in s["turn"]) == (delta > 0), (s, delta)
        prev = main
    floor, poly = legs[li]
    assert seg == len(poly) - 1, "steps stop short of the destination"
    return floor, poly[-1]


def check_bundle(vout: Path, name: str):
    """The data-contract and instruction checks shared by the mini and orio builds."""
    site = vout / "site"
    venue = json.loads((site / "data" / "venue.js").read_text().split("=", 1)[1].rstrip().rstrip(";"))
    pois = {p["id"]: p for p in venue["pois"]}
    with h5py.File(vout / f"{name}.h5") as f:
        free = {fl: f[f"floors/{fl}/free"][()].astype(bool) for fl in f["floors"]}
        ids = [x.decode() for x in f["pois"]["id"]]
        dist = f["routes/default/dist_m"][()]
    assert ids == list(pois)
    turns = named = 0
    seen = 0
    decoded = {}
    for profile, origin, target, r in routes_of(vout):
        seen += 1
        if (profile, origin) not in decoded:
            decoded[(profile, origin)] = site_routes(vout, profile, origin)
        kiosk = decoded[(profile, origin)].pop(target)       # what the page shows equals the export
        assert kiosk["legs"] == r["legs"] and kiosk["text"] == r["text"]
        assert kiosk["distance_m"] == r["distance_m"] and kiosk["floors"] == [s["floor"] for s in r["steps"]]
        r["_cell_m"] = CELL_M[name]
        for leg in r["legs"]:
            for a, b in zip(leg["polyline"][:-1], leg["polyline"][1:]):
                assert exact_segment_clear(free[leg["floor"]], a, b), (origin, target, leg["floor"], a, b)
        floor, end = replay(r, pois, free)
        assert floor == pois[target]["floor"] and list(end) == pois[target]["cell"]
        assert r["legs"][0]["polyline"][0] == pois[origin]["cell"]
        assert len(r["source"]) == len(r["steps"])
        for lang, lines in r["text"].items():
            assert len(lines) == len(r["steps"])
            for i, (line, s) in enumerate(zip(lines, r["steps"])):
                assert line.startswith(f"{i + 1}. ")
                if s["distance_m"] is not None:
                    assert f" {s['distance_m']} m" in line, (line, s)
                if s["landmark"]:
                    assert pois[s["landmark"]]["name"] in line
                if s["kind"] in ("portal",) and s["to_floor"]:
                    assert venue_floor_name(venue, s["to_floor"]) in line
        if profile == "default":
            i, j = ids.index(origin), ids.index(target)
            assert r["distance_m"] == pytest.approx(dist[i, j], abs=0.06)
        assert r["text"]["en"] == r["template"]["en"] or "slm" in r["source"]
        for s in r["steps"]:
            if s["kind"] == "turn":
                turns += 1
                named += s["landmark"] is not None
    assert not any(decoded.values())                           # no route in the site the export lacks
    return seen, turns, named, venue


CELL_M = {"mini": 1.0, "orio": 0.5}


def venue_floor_name(venue, fid):
    return next(f["name"] for f in venue["floors"] if f["id"] == fid)


def test_mini_build_follows_the_contract(mini_build):
    vout, report = mini_build
    seen, turns, named, venue = check_bundle(vout, "mini")
    assert seen == 2 * 4 * 3
    assert report["unreachable"] == {"default": 0, "step_free": 0}
    assert set(report["stages"]) >= {"venue", "grid", "routes", "steps", "phrases", "site"}
    assert report["model"] == "template" and report["lines"]["fallback"] == 0
    with h5py.File(vout / "mini.h5") as f:
        ds = f["floors/A/free"]
        assert ds.shape == (20, 20) and ds.dtype == np.uint8
        assert ds.attrs["name"] == "Level A" and list(ds.attrs["crop"]) == [0, 0, 20, 20]
        assert list(ds.attrs["cell_px"]) == [1.0, 1.0]
        assert ds[10, 5] == 0 and ds[10, 16] == 1          # the wall and its door
        assert f["routes/step_free/dist_m"].shape == (4, 4)
    assert set(site_routes(vout, "default", "desk")) == {"cafe", "shop", "wc"}
    js = (vout / "site/data/routes/default/desk.js").read_text()
    assert js.startswith("(window.G2G_DATA") and "<b>" not in js
    assert not list((vout / "site").rglob("*.json"))          # no twins: the page reads .js only
    assert "<b>" not in (vout / "site/data/phrases.js").read_text()      # escaped for a script


def test_step_free_avoids_stairs(mini_build):
    vout, _ = mini_build
    by = {(p, o, t): r for p, o, t, r in routes_of(vout)}
    kinds = lambda r: [s["portal_kind"] for s in r["steps"] if s["kind"] == "portal"]
    assert kinds(by[("default", "desk", "shop")]) == ["stairs"]
    assert kinds(by[("step_free", "desk", "shop")]) == ["elevator"]
    assert by[("step_free", "desk", "shop")]["time_s"] > by[("default", "desk", "shop")]["time_s"]


@pytest.fixture(scope="module")
def orio_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("orio")
    report = pipeline.build_venue(ROOT / "venues" / "orio", out, render="template")
    return out / "orio", report


def test_orio_done_when(orio_build):
    vout, report = orio_build
    with h5py.File(vout / "orio.h5") as f:
        assert f["floors/L0/free"].shape == (80, 130) and f["floors/L1/free"].shape == (80, 100)
        n = len(f["pois"])
        d = f["routes/default/dist_m"][()]
    assert n >= 30
    assert np.isfinite(d).all() and (d[~np.eye(n, dtype=bool)] > 0).all()
    seen, turns, named, venue = check_bundle(vout, "orio")
    assert seen == 2 * n * (n - 1)
    assert named / turns >= 0.3, (named, turns)
    assert len(venue["languages"]) >= 2
    assert (vout / "site" / "index.html").is_file()


def test_cli_exit_codes(tmp_path, mini):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = lambda *a: subprocess.run([sys.executable, "-m", "g2g_build", "build", *a], capture_output=True,
                                    text=True, env=env, cwd=tmp_path)
    toml = mini / "venue.toml"
    toml.write_text(toml.read_text().replace('cell = [16, 3]', 'cell = [16, 33]'))
    r = run(str(mini), "--out", "out", "--render", "template")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert "pois[1].cell = [16, 33]" in r.stderr and "venue.toml" in r.stderr
    assert not (tmp_path / "out" / "mini" / "site").exists()
    r = run(str(tmp_path / "venues" / ".." / "x"), "--render", "template")
    assert r.returncode == 2 and "venue" in r.stderr
