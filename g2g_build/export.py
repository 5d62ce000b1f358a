"""Full route objects from a built venue's HDF5 file (``route`` and ``export`` commands).

The kiosk ships compact routes; this reads the full detail back: distance and time, the
drawn legs, the paper's terse commands, the structured steps, the text in every language
(numbered), the source of each English line and the template wording of every line.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from g2g_build import commands, site, summary
from g2g_build.errors import VenueError
from g2g_build.model import PROFILES, step_from_row


class Routes:
    """A built venue's routes, read from ``build/<venue>/<venue>.h5``."""

    def __init__(self, vout: Path):
        vout = Path(vout)
        path = vout / f"{vout.name}.h5"
        if not path.is_file():
            raise VenueError(f"{path}: not found (build the venue first)")
        self.path = path
        with self._reading():
            self.f = h5py.File(path, "r")
            self._read(self.f)

    @contextmanager
    def _reading(self):
        """A damaged file (truncated, not HDF5, another layout) is bad input, named."""
        try:
            yield
        except (OSError, KeyError, ValueError, TypeError) as exc:
            if getattr(self, "f", None) is not None:
                self.f.close()
            raise VenueError(f"{self.path}: not a readable build ({type(exc).__name__}: {str(exc)[:120]}): "
                             "rebuild the venue") from None

    def _read(self, f):
        self.ids = [x.decode() for x in f["pois"]["id"]]
        self.pos = {pid: i for i, pid in enumerate(self.ids)}
        self.floors = [str(x) for x in f.attrs["floor_order"]]
        self.floor_names = [f[f"floors/{fl}"].attrs["name"] for fl in self.floors]
        self.portals = [json.loads(x) for x in f["portals"].asstr()[()]]
        self.names = {"poi": self.ids, "floor": self.floors, "portal": [p["id"] for p in self.portals]}
        self.languages = [str(x) for x in f.attrs["languages"]]
        self.text = {lang: f[f"phrasebook/text/{lang}"].asstr()[()].tolist() for lang in self.languages}
        self.template = {lang: f[f"phrasebook/template/{lang}"].asstr()[()].tolist() for lang in self.languages}
        self.source = f["phrasebook/source"].asstr()[()].tolist()
        self.summaries = {lang: f[f"summaries/text/{lang}"].asstr()[()].tolist() for lang in self.languages}
        self.summary_source = f["summaries/source"].asstr()[()].tolist()
        self.poi_names = {lang: dict(zip(self.ids, json.loads(f.attrs["poi_names"])[lang])) for lang in self.languages}
        self.profiles = list(f["routes"])
        self._kinds = {prof: {} for prof in self.profiles}     # (cell, cell) -> the cheapest portal's kind
        for p in sorted(self.portals, key=lambda p: -p["cost_m"]):
            cells = [(self.floors.index(c[0]), c[1], c[2]) for c in p["cells"]]
            for prof in self.profiles:
                if p["kind"] in PROFILES.get(prof, ()):
                    for a, b in zip(cells, cells[1:]):
                        self._kinds[prof][(a, b)] = p["kind"]
                        if not p["one_way"]:
                            self._kinds[prof][(b, a)] = p["kind"]

    def close(self):
        self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def index(self, poi: str) -> int:
        if poi not in self.pos:
            raise VenueError(f"no POI {poi!r} in this build (have {', '.join(self.ids[:8])}"
                             f"{', …' if len(self.ids) > 8 else ''})")
        return self.pos[poi]

    def _group(self, profile):
        if profile not in self.profiles:
            raise VenueError(f"--profile {profile!r}: no such profile (have {', '.join(self.profiles)})")
        return self.f[f"routes/{profile}"]

    def _origin(self, profile: str, i: int):
        """Origin ``i``'s rows of every table, and ``at(j)``: the route to POI j."""
        with self._reading():
            return self._origin_rows(profile, i)

    def _origin_rows(self, profile: str, i: int):
        g = self._group(profile)
        n = len(self.ids)
        distance = g["distance_m"][i]
        speed = float(g.attrs["speed_mps"])
        sl = slice(i * n, (i + 1) * n + 1)
        po, lo, so = (g[f"{grp}/offsets"][sl] for grp in ("paths", "legs", "steps"))
        corners = g["paths/corners"][po[0]:po[-1]]
        points = g["legs/points"][lo[0]:lo[-1]]
        rows = g["steps/rows"][so[0]:so[-1]]
        line = g["steps/line"][so[0]:so[-1]]
        reachable = [j for j in range(n) if j != i and np.isfinite(distance[j])]
        summaries = g["summary"][i]

        def at(j):
            return self._route(profile, j, int(summaries[j]), float(distance[j]), speed, corners[po[j] - po[0]:po[j + 1] - po[0]],
                               points[lo[j] - lo[0]:lo[j + 1] - lo[0]], rows[so[j] - so[0]:so[j + 1] - so[0]],
                               line[so[j] - so[0]:so[j + 1] - so[0]])
        return reachable, at

    def origin_routes(self, profile: str, i: int):
        """(target, route object) for every reachable target of origin ``i``, in POI order."""
        reachable, at = self._origin(profile, i)
        for j in reachable:
            yield self.ids[j], at(j)

    def route(self, profile: str, origin: str, target: str) -> dict | None:
        """The full route, or None where the target cannot be reached (or is the origin)."""
        j = self.index(target)
        reachable, at = self._origin(profile, self.index(origin))
        return at(j) if j in reachable else None

    def _route(self, profile, target, summary_id, distance, speed, corners, points, rows, line) -> dict:
        legs = []
        for leg_no, k, r, c in points.tolist():
            if not legs or legs[-1][0] != leg_no:
                legs.append((leg_no, {"floor": self.floors[k], "polyline": []}))
            legs[-1][1]["polyline"].append([r, c])
        steps = [step_from_row(row, self.names).as_json() for row in rows]
        kinds = self._kinds[profile]
        ids = line.tolist()
        return {"distance_m": distance, "time_s": site.time_s(distance, speed),
                "legs": [leg for _, leg in legs],
                "terse": commands.terse_commands(corners.astype(np.int64), self.floor_names,
                                                 lambda a, b: kinds.get((tuple(map(int, a)), tuple(map(int, b))))),
                "steps": steps,
                "text": _numbered(self.text, ids), "template": _numbered(self.template, ids),
                "source": [self.source[k] for k in ids],
                "summary": {lang: summary.fill(book[summary_id], self.poi_names[lang][self.ids[target]], distance,
                                               site.time_s(distance, speed)) for lang, book in self.summaries.items()},
                "summary_source": {lang: "slm" if lang == "en" and self.summary_source[summary_id].startswith("slm")
                                   else "template" for lang in self.languages}}


def _numbered(book: dict, ids: list) -> dict:
    return {lang: [f"{n + 1}. {lines[k]}" for n, k in enumerate(ids)] for lang, lines in book.items()}


def as_text(route: dict, lang: str) -> str:
    return "\n".join(route["text"][lang])
