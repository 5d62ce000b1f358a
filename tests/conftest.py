import json
import math
import shutil
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "data"
MINI = ROOT / "tests" / "fixtures" / "mini"


def shared(sub: str) -> Path:
    """A folder of ../shared/data, or skip the test with the reason."""
    path = SHARED / sub
    if not path.is_dir():
        pytest.skip(f"{path} is absent: the shared real data is not beside this checkout")
    return path


@pytest.fixture
def mini(tmp_path) -> Path:
    """A writable copy of the two-floor mini venue."""
    dst = tmp_path / "venues" / "mini"
    shutil.copytree(MINI, dst)
    return dst


@pytest.fixture(scope="session")
def mini_build(tmp_path_factory):
    """One template build of the mini venue, shared by read-only tests."""
    from g2g_build import pipeline
    root = tmp_path_factory.mktemp("minibuild")
    venue_dir = root / "venues" / "mini"
    shutil.copytree(MINI, venue_dir)
    report = pipeline.build_venue(venue_dir, root / "build", render="template")
    return root / "build" / "mini", report


def routes_of(vout: Path, profile: str | None = None):
    """(profile, origin, target, full route) for every route of a build, from its HDF5 file."""
    from g2g_build import export
    with export.Routes(vout) as r:
        for p in [profile] if profile else r.profiles:
            for i, o in enumerate(r.ids):
                for t, route in r.origin_routes(p, i):
                    yield p, o, t, {**route, "origin": o, "target": t}


_DIGITS = {ch: i for i, ch in enumerate("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_")}


def _read_js(path: Path, name: str):
    text = path.read_text("utf-8")
    head = text.index("=", text.index(name) if name else 0)
    return json.loads(text[head + 1:].rstrip().rstrip(";"))


def read_venue(vout: Path) -> dict:
    """The kiosk's data/venue.js."""
    return _read_js(vout / "site" / "data" / "venue.js", "G2G_VENUE")


def site_routes(vout: Path, profile: str, origin: str) -> dict:
    """The kiosk's routes from one origin file, decoded here independently of the page:
    {target: {"distance_m", "legs", "text": {lang: numbered lines}, "floors", "summary": {lang: text}}}."""
    site = vout / "site"
    venue = _read_js(site / "data" / "venue.js", "G2G_VENUE")
    book = _read_js(site / "data" / "phrases.js", "G2G_PHRASES")
    summaries = _read_js(site / "data" / "summaries.js", "G2G_SUMMARIES")
    encoded = _read_js(site / "data" / "routes" / profile / f"{origin}.js", "]")
    pois = venue["pois"]
    start = next(p["cell"] for p in pois if p["id"] == origin)
    out = {}
    for poi, s in zip(pois, encoded):
        if not s:
            continue
        vals, z, shift = [], 0, 0
        for ch in s:
            d = _DIGITS[ch]
            z |= (d & 31) << shift
            shift += 5
            if not d & 32:
                vals.append(z >> 1 if z % 2 == 0 else -((z + 1) >> 1))
                z = shift = 0
        it = iter(vals)
        dm, n = next(it), next(it)
        ids = [next(it) for _ in range(n)]
        floors = [venue["floors"][next(it)]["id"] for _ in range(n)]
        legs, r, c = [], *start
        for _ in range(next(it)):
            floor, k = venue["floors"][next(it)]["id"], next(it)
            poly = []
            for _ in range(k):
                r, c = r + next(it), c + next(it)
                poly.append([r, c])
            legs.append({"floor": floor, "polyline": poly})
        sid = next(it)
        distance = dm / 10
        time_s = float(Decimal(distance / venue["speed_mps"][profile]).quantize(Decimal("0.1"), ROUND_HALF_UP))
        unit = 1 if distance < 10 else 5 if distance < 50 else 10 if distance < 200 else 50
        values = {"distance": str(max(1, int(unit * math.floor(distance / unit + 0.5)))),
                  "minutes": str(max(1, math.floor(time_s / 60 + 0.5)))}
        out[poi["id"]] = {"distance_m": distance, "legs": legs, "floors": floors,
                          "summary": {lang: entries[sid].replace("{destination}", poi["names"][lang])
                                      .replace("{distance}", values["distance"]).replace("{minutes}", values["minutes"])
                                      for lang, entries in summaries.items()},
                          "text": {lang: [f"{i + 1}. {lines[k]}" for i, k in enumerate(ids)]
                                   for lang, lines in book.items()}}
    return out
