"""Stage order and cache: the only module that calls stages in sequence.

Each stage's output is keyed by its inputs (cache.key) and reused when the key exists, so a
rebuild recomputes only what an edit touched; the site and the HDF5 file are swapped in
atomically at the end, and a lock keeps two builds of one venue apart.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import re
import time
from contextlib import contextmanager
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path

import h5py
import numpy as np
from tqdm import tqdm

from g2g_build import cache as cachemod
from g2g_build import commands, graph, phrasing, raster, routing, site, store, venue
from g2g_build.errors import BuildError, G2GError, VenueError
from g2g_build.model import PROFILES, Grid, Step

log = logging.getLogger(__name__)
VERSIONS = {"grid": 1, "routes": 1, "steps": 1}
# Each stage's key also covers the source of the modules it runs, so an upgrade of the tool
# never reuses an artefact made by older code.
CODE = {"grid": ("raster", "imdf", "model"), "routes": ("graph", "routing", "_kernels", "model"),
        "steps": ("commands", "_sight", "model")}


@lru_cache(maxsize=None)
def _code_key(stage: str) -> str:
    """Hash of the source a stage runs (read once per process)."""
    here = Path(__file__).parent
    blob = b"".join((here / f"{m}.py").read_bytes() for m in CODE[stage] if (here / f"{m}.py").is_file())
    return hashlib.sha256(blob).hexdigest()[:16]


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


@contextmanager
def _lock(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BuildError(f"{path.parent}: another build of this venue is running (lock {path.name})") from None
        yield


class _Timer:
    def __init__(self):
        self.stages, self.seconds = {}, {}

    @contextmanager
    def __call__(self, stage):
        t = time.perf_counter()
        try:
            yield
        except G2GError:
            raise
        except Exception as exc:
            log.error("stage %s failed", stage)
            raise BuildError(f"stage {stage} failed: {type(exc).__name__}: {exc}") from exc
        finally:
            self.seconds[stage] = round(self.seconds.get(stage, 0) + time.perf_counter() - t, 3)

    def mark(self, stage, ran: bool):
        if ran or stage not in self.stages:
            self.stages[stage] = "run" if ran else "reused"


def venue_name(venue_dir: Path) -> str:
    name = Path(venue_dir).name
    if ".." in Path(venue_dir).parts:
        raise VenueError(f"{venue_dir}: venue name must be a folder name, not a path with '..'")
    if not _NAME.match(name):
        raise VenueError(f"{venue_dir}: venue name {name!r} must be letters, digits, '_' or '-'")
    if not (Path(venue_dir) / "venue.toml").is_file():
        raise VenueError(f"{venue_dir}/venue.toml: not found")
    return name


def build_venue(venue_dir: Path, out: Path = Path("build"), render: str = "template",
                model: str | None = None) -> dict:
    """Build one venue's HDF5 file and kiosk site; returns the report (also report.json)."""
    venue_dir = Path(venue_dir)
    name = venue_name(venue_dir)
    vout = Path(out) / name
    toml_path = venue_dir / "venue.toml"
    with _lock(vout / ".lock"):
        t0 = time.perf_counter()
        timer = _Timer()
        with timer("venue"):
            spec = venue.parse_venue(store.read_text(toml_path), toml_path, venue_dir)
        timer.mark("venue", True)
        cache = cachemod.Cache(vout / "cache")
        hashes = cachemod.FileHashes(vout / "cache" / "files.json")
        bundle = _bundle_key(toml_path, spec, hashes, render, model)
        previous = _previous_report(vout, name)
        if previous and previous.get("bundle_key") == bundle:
            # nothing the bundle depends on changed: keep it, say so, render nothing
            for stage in ("grid", "routes", "steps", "phrases", "site"):
                timer.mark(stage, False)
            if render == "slm":
                timer.mark("slm", False)
            n = previous["lines"]["requested"]
            report = {**previous, "stages": timer.stages, "routes_changed": 0, "newly_unreachable": {},
                      "lines": {**previous["lines"], "cached": n, "rendered": 0},
                      "seconds": {**timer.seconds, "total": round(time.perf_counter() - t0, 3)}}
            store.write_json(vout / "report.json", report, pretty=True)
            hashes.save()
            return report
        grids, images, grid_keys = _grids(spec, cache, hashes, timer)
        spec = venue.place_pois(spec, grids, toml_path)
        tables, table_keys = _tables(spec, grids, grid_keys, cache, timer)
        with timer("steps"):
            routes, changed, lost = _routes(spec, grids, tables, table_keys, cache, timer)
        with timer("phrases"):
            lines = _phrase(spec, routes, render, model, cache, timer)
        with timer("site"):
            files = site.build_site(spec, grids, images, routes)
        timer.mark("site", True)
        unreachable = {p: int((~np.isfinite(t["dist"])).sum()) for p, t in tables.items()}
        report = {"venue": name, "bundle_key": bundle, "stages": timer.stages, "routes_changed": changed,
                  "newly_unreachable": lost,
                  "unreachable": unreachable, "lines": lines["counts"], "model": lines["model"],
                  "seconds": {**timer.seconds, "total": round(time.perf_counter() - t0, 3)}}
        with timer("write"):
            store.write_h5(vout / f"{name}.h5", lambda f: _fill_h5(f, spec, grids, tables, routes))
            store.write_site(vout / "site", files)
            store.write_json(vout / "report.json", report, pretty=True)
            hashes.save()
        return report


def _grids(spec, cache, hashes, timer):
    """Grid per floor, reused when the floor's image (or IMDF file) and parameters are the same."""
    grids, images, grid_keys = {}, {}, {}
    for f in spec.floors:
        with timer("grid"):
            if f.image is not None:
                images[f.id] = store.read_gray(f.image, f"floors '{f.id}'.image")
                src = hashes(f.image)
            else:
                images[f.id] = None
                src = hashes(spec.imdf)
            params = {k: v for k, v in asdict(f).items() if k not in ("image", "name")}
            k = cachemod.key("grid", VERSIONS["grid"], params, [src, _code_key("grid")])
            hit = cache.get_arrays("grid", k)
            if hit is None:
                g = _make_grid(spec, f, images[f.id])
                cache.put_arrays("grid", k, {"free": g.free, "crop": np.array(g.crop), "cell_px": np.array(g.cell_px)})
            else:
                g = Grid(f.id, hit["free"].astype(bool), tuple(int(v) for v in hit["crop"]),
                         tuple(float(v) for v in hit["cell_px"]))
            timer.mark("grid", hit is None)
            timer.mark(f"grid:{f.id}", hit is None)
            grids[f.id], grid_keys[f.id] = g, k
    return grids, images, grid_keys


def _tables(spec, grids, grid_keys, cache, timer):
    """All-pairs route table per profile."""
    poi_params = [[p.id, p.floor, list(p.cell)] for p in spec.pois]
    tables, table_keys = {}, {}
    for profile in PROFILES:
        with timer("routes"):
            # keyed by the portals the profile may use, not its name: a venue without stairs
            # or escalators computes its step-free table once
            usable = [asdict(p) for p in spec.portals if p.kind in PROFILES[profile]]
            k = cachemod.key("routes", VERSIONS["routes"],
                             {"pois": poi_params, "portals": usable, "cell_size_m": spec.cell_size_m,
                              "floors": [f.id for f in spec.floors]},
                             [grid_keys[f.id] for f in spec.floors] + [_code_key("routes")])
            hit = cache.get_arrays("routes", k)
            timer.mark("routes", hit is None)
            if hit is None:
                gr = graph.build_graph([grids[f.id] for f in spec.floors], spec.portals, profile,
                                       spec.cell_size_m)
                nodes = [gr.node(p.floor, *p.cell) for p in spec.pois]
                with tqdm(total=len(nodes), desc=f"routes {profile}", unit="src", leave=False,
                          disable=None) as bar:
                    t = routing.all_pairs(gr, nodes, profile, progress=bar.update)
                hit = {"dist": t.dist, "offsets": t.offsets, "corners": t.corners, "turns": t.turns}
                cache.put_arrays("routes", k, hit)
            tables[profile], table_keys[profile] = hit, k
    return tables, table_keys


def _previous_report(vout: Path, name: str) -> dict | None:
    path = vout / "report.json"
    if not (path.is_file() and (vout / "site" / "index.html").is_file() and (vout / f"{name}.h5").is_file()):
        return None
    try:
        return store.read_json(path)
    except (OSError, ValueError):
        return None


def _bundle_key(toml_path: Path, spec, hashes, render: str, model: str | None) -> str:
    """Everything the site and HDF5 file depend on: the venue's files, the options, the code."""
    here = Path(__file__).parent
    code = sorted(p for p in here.rglob("*") if p.is_file() and p.suffix in (".py", ".json", ".j2", ".js", ".css"))
    inputs = [hashes(toml_path)] + [hashes(f.image) for f in spec.floors if f.image is not None]
    if spec.imdf is not None:
        inputs.append(hashes(spec.imdf))
    if render == "slm":
        from g2g_build import slm
        src = Path(model) if model else slm.bundled_gguf()
        inputs.append(f"{src}:{slm._file_id(src) if src.exists() else 'missing'}")
    inputs += [hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in code]
    return cachemod.key("bundle", 1, {"render": render, "model": model}, inputs)


def _make_grid(spec, f, image):
    if image is not None:
        return raster.build_grid(image, f)
    from g2g_build import imdf
    return imdf.build_grid(spec, f)


def _route_hash(route: dict) -> str:
    return hashlib.sha256(json.dumps(route, sort_keys=True).encode()).hexdigest()[:16]


def _routes(spec, grids, tables, table_keys, cache, timer):
    """Route dicts (legs, terse, steps) per profile and origin; counts routes that changed."""
    floors = [f.id for f in spec.floors]
    free = {f: grids[f].free for f in floors}
    lookup = {}
    for p in spec.portals:
        for a, b in zip(p.cells, p.cells[1:]):
            ka = (floors.index(a[0]), a[1], a[2])
            kb = (floors.index(b[0]), b[1], b[2])
            lookup[(ka, kb)] = lookup[(kb, ka)] = p
    ctx = commands.route_context(
        spec, free, lambda a, b: lookup[(tuple(int(v) for v in a), tuple(int(v) for v in b))])
    routes, hashes = {}, {}
    n = len(spec.pois)
    step_params = {"spec": [spec.cell_size_m, spec.min_segment_m, spec.landmark_radius_m,
                            spec.walking_speed_mps, spec.step_free_speed_mps,
                            [(p.id, p.floor, list(p.cell)) for p in spec.pois],
                            [(f.id, f.ordinal) for f in spec.floors]]}
    for profile, t in tables.items():
        k = cachemod.key("steps", VERSIONS["steps"], {**step_params, "profile": profile},
                         [table_keys[profile], _code_key("steps")])   # the table key covers the grids
        hit = cache.get_json("steps", k)
        twin = next((p for p in routes if table_keys[p] == table_keys[profile]), None)
        if hit is None and twin is not None:
            # the same table as an earlier profile (no portal it may not use): the same
            # routes, walked at this profile's speed
            speed = spec.step_free_speed_mps if profile == "step_free" else spec.walking_speed_mps
            hit = {o: {t: {**r, "time_s": round(r["distance_m"] / speed, 1)} for t, r in row.items()}
                   for o, row in routes[twin].items()}
        timer.mark("steps", hit is None)
        if hit is None:
            hit = {}
            dist, offsets, corners = t["dist"], t["offsets"], t["corners"]
            for i, a in enumerate(spec.pois):
                row = {}
                for j, b in enumerate(spec.pois):
                    if i == j or not np.isfinite(dist[i, j]):
                        continue
                    c = corners[offsets[i * n + j]:offsets[i * n + j + 1]].astype(np.int64)
                    r = commands.build_route(ctx, c, a, b, profile, float(dist[i, j]))
                    row[b.id] = {"distance_m": r.distance_m, "time_s": r.time_s,
                                 "legs": [{"floor": fl, "polyline": [list(x) for x in poly]} for fl, poly in r.legs],
                                 "terse": list(r.terse), "steps": [s.as_json() for s in r.steps],
                                 "origin": a.id, "target": b.id}
                hit[a.id] = row
            cache.put_json("steps", k, hit)
        routes[profile] = hit
        for o, row in hit.items():
            for tgt, r in row.items():
                hashes[f"{profile}/{o}/{tgt}"] = _route_hash(r)
    last_path = cache.root / "last_routes.json"
    last = store.read_json(last_path) if last_path.is_file() else {}
    changed = sum(1 for k, v in hashes.items() if last.get(k) != v) + sum(1 for k in last if k not in hashes)
    ids = {p.id for p in spec.pois}
    lost = {}
    for k in last:
        profile, o, t = k.split("/", 2)
        if k not in hashes and o in ids and t in ids:
            lost.setdefault(profile, []).append([o, t])
    store.write_json(last_path, hashes)
    return routes, changed, lost


def _phrase(spec, routes, render, model, cache, timer):
    """Text lines for every route and language: templates, or the SLM with verification."""
    names = {p.id: p.name for p in spec.pois}
    floor_names = {f.id: f.name for f in spec.floors}
    counts = {"requested": 0, "cached": 0, "rendered": 0, "slm_verified": 0, "fallback": 0}
    jobs = []
    for profile, by_origin in routes.items():
        for o, row in by_origin.items():
            for tgt, r in row.items():
                steps = tuple(Step(**s) for s in r["steps"])
                r["text"] = {lang: phrasing.template_lines(steps, lang, names, floor_names)
                             for lang in spec.languages}
                r["source"] = ["template"] * len(steps)
                jobs.append((r, steps))
    timer.mark("phrases", True)
    if render == "template":
        return {"counts": counts, "model": "template"}
    from g2g_build import slm
    return slm.render_routes(jobs, spec, names, floor_names, model, cache, counts, timer)


def _fill_h5(f, spec, grids, tables, routes):
    for fl in spec.floors:
        g = grids[fl.id]
        ds = f.create_dataset(f"floors/{fl.id}/free", data=g.free.astype(np.uint8), compression="gzip")
        ds.attrs["name"] = fl.name
        ds.attrs["image"] = fl.image.name if fl.image else ""
        ds.attrs["crop"] = np.array(g.crop, np.int64)
        ds.attrs["cell_px"] = np.array(g.cell_px, np.float64)
        f[f"floors/{fl.id}"].attrs.update({"name": fl.name, "image": ds.attrs["image"],
                                          "crop": ds.attrs["crop"], "cell_px": ds.attrs["cell_px"]})
    dt = np.dtype([("id", "S64"), ("name", h5py.string_dtype("utf-8")), ("category", "S32"), ("floor", "S64"),
                   ("row", "i4"), ("col", "i4")])
    pois = np.array([(p.id.encode(), p.name, p.category.encode()[:32], p.floor.encode(), p.cell[0], p.cell[1])
                     for p in spec.pois], dtype=dt)
    f.create_dataset("pois", data=pois)
    for profile, t in tables.items():
        grp = f.create_group(f"routes/{profile}")
        grp.create_dataset("dist_m", data=(t["dist"] * spec.cell_size_m).astype(np.float32))
        grp.create_dataset("turns", data=t["turns"])
        grp.create_dataset("paths/offsets", data=t["offsets"], compression="gzip")
        grp.create_dataset("paths/corners", data=t["corners"], compression="gzip")
        texts = [json.dumps({"origin": o, "target": tg, "text": r["text"], "source": r["source"]},
                            ensure_ascii=False) for o, row in routes[profile].items() for tg, r in row.items()]
        grp.create_dataset("instructions", data=np.array(texts, dtype=h5py.string_dtype("utf-8")),
                           compression="gzip")
