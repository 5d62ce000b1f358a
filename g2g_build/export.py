"""Full route objects from a built venue's HDF5 file (``route`` and ``export`` commands).

The file keeps every floor's pieces and the overlay, not the routes: a route is assembled
from its pieces on read (``overlay.origin_routes``), by the search the build and the kiosk
run, so ``--closed`` gives the alternative the kiosk shows with those portals closed. Each
route carries distance and time, the drawn legs, the paper's terse commands, the structured
steps, the text in every language (numbered), the source of each English line and the
template wording of every line.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from g2g_build import commands, overlay, phrasebook, pieces, site, summary
from g2g_build.errors import VenueError
from g2g_build.model import PORTAL_KINDS, step_from_row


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
        except (OSError, KeyError, ValueError, TypeError, IndexError) as exc:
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
        self.portal_ids = [p["id"] for p in self.portals]
        self.names = {"poi": self.ids, "floor": self.floors, "portal": self.portal_ids}
        self.languages = [str(x) for x in f.attrs["languages"]]
        self.text = {lang: f[f"phrasebook/text/{lang}"].asstr()[()].tolist() for lang in self.languages}
        self.template = {lang: f[f"phrasebook/template/{lang}"].asstr()[()].tolist() for lang in self.languages}
        self.source = f["phrasebook/source"].asstr()[()].tolist()
        used = f["phrasebook/used"][()]
        self.line_of = {tuple(k): i for i, k in enumerate(f["phrasebook/keys"][()].tolist()) if used[i]}
        self.summaries = {lang: f[f"summaries/text/{lang}"].asstr()[()].tolist() for lang in self.languages}
        self.summary_source = f["summaries/source"].asstr()[()].tolist()
        used = f["summaries/used"][()]
        keys = [tuple(tuple(v) if isinstance(v, list) else v for v in json.loads(k))
                for k in f["summaries/keys"].asstr()[()]]
        self.summary_of = {k: i for i, k in enumerate(keys) if used[i]}
        self.summary_parts = {lang: summary.parts(lang, dict(zip(self.floors, self.floor_names_in(lang))),
                                                  self.floors) for lang in self.languages}
        self.poi_names = {lang: dict(zip(self.ids, json.loads(f.attrs["poi_names"])[lang])) for lang in self.languages}
        self.profiles = list(f["routes"])
        self.cell_size_m = float(np.min(f.attrs["cell_size_m"]))
        cell = np.atleast_1d(np.asarray(f.attrs["cell_size_m"], np.float64))
        shape = (1.0, 1.0) if cell.size == 1 else (cell[0] / cell.min(), cell[1] / cell.min())
        layout = overlay.Layout(**{name: f[f"overlay/{name}"][()] for name in overlay.Layout.FIELDS},
                                n_floors=len(self.floors))
        floors = []
        for k, fl in enumerate(self.floors):
            g = f[f"pieces/{fl}"]
            floors.append(pieces.FloorPieces(
                moves=g["moves"][()], turns=g["turns"][()], corner_ptr=g["paths/offsets"][()],
                corners=g["paths/corners"][()], point_ptr=g["legs/offsets"][()], points=g["legs/points"][()],
                step_ptr=g["steps/offsets"][()], steps=g["steps/rows"][()]))
        ordinal = [int(f[f"floors/{fl}"].attrs["ordinal"]) for fl in self.floors]
        self.overlay = overlay.make_overlay(layout, floors, [PORTAL_KINDS.index(p["kind"]) for p in self.portals],
                                            ordinal, shape)
        self.speed = {prof: float(f[f"routes/{prof}"].attrs["speed_mps"]) for prof in self.profiles}

    def floor_names_in(self, lang: str) -> list[str]:
        return [name for name in json.loads(self.f.attrs["floor_names"])[lang]]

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

    def closed(self, ids) -> tuple[str, ...]:
        """``--closed`` portal ids, each one of the venue's."""
        for pid in ids:
            if pid not in self.portal_ids:
                raise VenueError(f"--closed {pid!r}: no such portal (have {', '.join(self.portal_ids[:8])}"
                                 f"{', …' if len(self.portal_ids) > 8 else ''})")
        return tuple(ids)

    def _open(self, profile: str, closed=()):
        if profile not in self.profiles:
            raise VenueError(f"--profile {profile!r}: no such profile (have {', '.join(self.profiles)})")
        return overlay.hop_open(self.overlay, self.portal_ids, profile, self.closed(closed))

    def origin_routes(self, profile: str, i: int, closed=()):
        """(target, route object) for every reachable target of origin ``i``, in POI order,
        with the ``closed`` portals out of use."""
        r = overlay.origin_routes(self.overlay, self._open(profile, closed), i)
        for j in range(len(self.ids)):
            if j != i and np.isfinite(r.dist[j]):
                yield self.ids[j], self._route(profile, i, j, r)

    def route(self, profile: str, origin: str, target: str, closed=()) -> dict | None:
        """The full route, or None where the target cannot be reached (or is the origin)."""
        i, j = self.index(origin), self.index(target)
        r = overlay.origin_routes(self.overlay, self._open(profile, closed), i)
        return self._route(profile, i, j, r) if j != i and np.isfinite(r.dist[j]) else None

    def _route(self, profile: str, i: int, j: int, r: overlay.OriginRoutes) -> dict:
        distance = float(np.round(r.dist[j] * self.cell_size_m, 1))
        time_s = site.time_s(distance, self.speed[profile])
        points = r.points[r.point_ptr[j]:r.point_ptr[j + 1]]
        rows = r.steps[r.step_ptr[j]:r.step_ptr[j + 1]]
        legs = []
        for leg_no, k, rr, cc in points.tolist():
            if not legs or legs[-1][0] != leg_no:
                legs.append((leg_no, {"floor": self.floors[k], "polyline": []}))
            legs[-1][1]["polyline"].append([rr, cc])
        ids = [self.line_of[tuple(k)] for k in phrasebook.spoken(rows).tolist()]
        key = summary.key_of(rows)
        sid = self.summary_of.get(key)
        target = self.poi_names
        return {"distance_m": distance, "time_s": time_s, "legs": [leg for _, leg in legs],
                "terse": commands.terse_commands(r.corners[r.corner_ptr[j]:r.corner_ptr[j + 1]].astype(np.int64),
                                                 self.floor_names, self._hops(r, j)),
                "steps": [step_from_row(row, self.names).as_json() for row in rows],
                "text": _numbered(self.text, ids), "template": _numbered(self.template, ids),
                "source": [self.source[k] for k in ids],
                "summary": {lang: summary.fill(book[sid] if sid is not None else
                                               summary.render_key(key, self.summary_parts[lang]),
                                               target[lang][self.ids[j]], distance, time_s)
                            for lang, book in self.summaries.items()},
                "summary_source": {lang: "slm" if lang == "en" and sid is not None
                                   and self.summary_source[sid].startswith("slm") else "template"
                                   for lang in self.languages}}

    def _hops(self, r: overlay.OriginRoutes, j: int) -> dict[int, str]:
        """{corner index: portal kind} of the hops of route j (from its chain)."""
        out, at, after_hop = {}, 0, False
        corner_ptr = self.overlay.pieces.corner_ptr
        for item in r.items[r.item_ptr[j]:r.item_ptr[j + 1]].tolist():
            if item >= 0:
                at += int(corner_ptr[item + 1] - corner_ptr[item])
                after_hop = False
                continue
            if after_hop:
                at += 1                                  # the end a second hop leaves from
            out[at - 1] = PORTAL_KINDS[self.overlay.portal_kind[self.overlay.hops.portal[-1 - item]]]
            after_hop = True
        return out


def _numbered(book: dict, ids: list) -> dict:
    return {lang: [f"{n + 1}. {lines[k]}" for n, k in enumerate(ids)] for lang, lines in book.items()}


def as_text(route: dict, lang: str) -> str:
    return "\n".join(route["text"][lang])
