"""The build's stages, declared doit-style.

Each ``Stage`` names what it takes (the results of earlier stages, by name), what it writes
besides its result (cache stages, groups of the staged HDF5 file, site files: each of those
is written by one stage only), and its compute, which returns a frozen result. A stage
reads the results it takes and never changes them. ``run`` runs ``STAGES`` in order and
publishes what they wrote.

Each compute says in the report whether its stage ran or reused its work (``timer.mark``).
A cached stage keys its work by its inputs (``cache.key``) and reuses it when the key
exists, so a rebuild recomputes only what an edit touched: a floor's grid by its image and
parameters, a floor's pieces by its cells and its POIs and portal ends, a model pattern by
the pattern, the model and the code. The rest is cheap and runs whenever the bundle changed.
"""

from __future__ import annotations

import hashlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any, Callable

import numpy as np
from tqdm import tqdm

from g2g_build import limits
from g2g_build.pipeline import route_file
from g2g_build.disk import artefacts, cache as cachemod
from g2g_build.kiosk import site, status
from g2g_build.routing import overlay, pieces, zones as zonesmod
from g2g_build.sources.images import build_grid, read_gray
from g2g_build.sources import convert, placement, walking
from g2g_build.text import phrasebook, phrasing, summary
from g2g_build.schema import LINE_SOURCES, PORTAL_KINDS, PROFILES, Grid
from g2g_build.text.wording import Decisions


@dataclass(frozen=True)
class Build:
    """What every stage may read: the parsed venue, the files it was parsed from as they were
    read (``inputs``: every stage takes its input bytes from there, never from the disk), the
    options, and where it writes (the cache, the staged generation and its open HDF5 file)
    and reports (``timer``)."""
    spec: Any
    toml_path: Path
    cache: Any
    inputs: Any
    timer: Any
    before: Any                        # changes.Previous of the published generation, or None
    gen: Any
    h5: Any
    render: str
    model_path: str | None
    runner: Any


@dataclass(frozen=True)
class Stage:
    name: str
    takes: tuple[str, ...]             # earlier stages' results, by name
    writes: tuple[str, ...]            # cache stages, HDF5 groups and site files it writes
    compute: Callable                  # (build, *taken results) -> frozen result
    report: str = ""                   # its name in the report (seconds, stages) where not ``name``: the
                                       # final phrases are timed as "slm", the model's work in them

    @property
    def reported(self) -> str:
        return self.report or self.name


@dataclass(frozen=True)
class Grids:
    grids: dict                        # floor id -> Grid
    images: dict                       # floor id -> grey image (None for a floor of a model source)
    keys: dict                         # floor id -> digest of its cells
    pictures: dict                     # floor id -> the PNG behind its map (site.floor_png)


@dataclass(frozen=True)
class VenuePieces:
    """Every floor's pieces (``pieces.FloorPieces``), with the venue they were made for."""
    spec: Any                          # the venue with each POI placed on its grid
    layout: Any
    floors: tuple                      # pieces.FloorPieces per floor, the venue's numbers
    recomputed: tuple                  # ids of the floors whose searches ran
    made_of: tuple                     # per floor, the HDF5 attributes of its pieces (artefacts.MADE_OF ...)
    kernel_seconds: dict               # {"search", "steps"}: summed over threads
    kept: int                          # pieces of recomputed floors whose points and steps were the last build's


@dataclass(frozen=True)
class Zones:
    masks: tuple                       # per zone, its cells on its floor ((H, W) bool)
    tables: tuple                      # per zone, zones.ZonePieces (the venue's numbers)
    recomputed: tuple                  # ids of the zones whose searches ran


@dataclass(frozen=True)
class OverlayLines:
    """The overlay (``overlay.Overlay``) with the phrasebook ids of its pieces' and rides' lines."""
    ov: Any
    book: Any                          # phrasebook.Phrasebook: ids of every piece's lines
    piece_lines: tuple                 # per floor, its pieces' line ids
    rides: np.ndarray                  # portal hops: (from, to, portal, line id)
    zone_lines: tuple = ()             # per zone, its pieces' line ids


@dataclass(frozen=True)
class RoutesWritten:
    """What writing every route into the HDF5 file left: the summary book of their shapes and
    the counts of changed and unreachable routes."""
    sbook: Any                         # summary.SummaryBook of every route's (and alternative's) shape
    changed: int
    newly_unreachable: dict
    unreachable: dict
    across: dict                       # {profile: unreachable pairs of POIs in two buildings}, or {} for one building


@dataclass(frozen=True)
class Phrases:
    """The phrasebook's lines and the summary book's entries: text per language, the
    template parts of each line, the English sources, model patterns and model, counts."""
    text: dict
    templates: dict                    # the template text, per language (``text`` but the model's English)
    parts: dict
    signatures: list                   # what each line's template text was made from
    source: tuple
    pattern: tuple
    digest: tuple                      # (phrasebook.template_digest, names_digest)
    used: tuple
    model_id: str
    counts: dict
    summaries: dict
    summary_sources: tuple
    summary_counts: dict


@dataclass(frozen=True)
class Site:
    status: Callable                   # the published site -> the status file this one carries


def grids(b: Build) -> Grids:
    """Grid per floor, reused when the floor's image (or its model level) and parameters are
    the same; a digest of each floor's cells; and the picture behind each floor's map, reused
    with its grid."""
    spec, out, images, keys, pictures = b.spec, {}, {}, {}, {}
    for f in spec.floors:
        if f.image is not None:
            field = f"floors '{f.id}'.image"
            images[f.id] = read_gray(f.image, field, b.inputs.read(f.image, limits.MAX_FILE_BYTES, field))
            src = b.inputs.sha(f.image)
        else:
            images[f.id] = None
            src = convert.level_key(spec, f)
        params = {k: v for k, v in asdict(f).items() if k not in ("image", "name")}
        k = cachemod.key(artefacts.GRID, artefacts.VERSIONS[artefacts.GRID], params,
                         [src, cachemod.code_key(artefacts.GRID)])
        hit = b.cache.get_npz(artefacts.GRID, k, ("free", "crop", "cell_px"))
        if hit is None:
            g = make_grid(spec, f, images[f.id])
            b.cache.put_npz(artefacts.GRID, k, {"free": g.free, "crop": np.array(g.crop), "cell_px": np.array(g.cell_px)})
        else:
            g = Grid(f.id, hit["free"].astype(bool), tuple(int(v) for v in hit["crop"]),
                     tuple(float(v) for v in hit["cell_px"]))
        b.timer.mark("grid", hit is None)
        b.timer.mark(f"grid:{f.id}", hit is None)
        # what the floor's pieces are keyed by: its cells, so an edit that changes none reruns nothing
        out[f.id], keys[f.id] = g, hashlib.sha256(np.packbits(g.free).tobytes()
                                                  + str(g.free.shape).encode()).hexdigest()[:32]
        pk = cachemod.key(artefacts.PICTURE, 1, {}, [k, cachemod.code_key(artefacts.PICTURE)])
        hit = b.cache.get_npz(artefacts.GRID, pk, ("png",))
        if hit is None:
            pictures[f.id] = site.floor_png(images[f.id], g.free, g.crop)
            b.cache.put_npz(artefacts.GRID, pk, {"png": np.frombuffer(pictures[f.id], np.uint8)})
        else:
            pictures[f.id] = hit["png"].tobytes()
    return Grids(out, images, keys, pictures)


def make_grid(spec, f, image):
    if image is not None:
        return build_grid(image, f)
    return convert.build_grid(spec, f)


def floor_pieces(b: Build, g: Grids) -> VenuePieces:
    """The venue with its POIs placed, and every floor's pieces, each reused from the cache
    when its grid and its POIs and portal ends are as before; the floors to compute go out
    as one stream of batches of their sources. A floor whose cells alone changed keeps the
    last build's drawn points and steps of every piece whose path is as it was and that
    reads no changed cell (``pieces.last_build``)."""
    spec = placement.place_pois(b.spec, g.grids, b.toml_path, g.images)
    layout = overlay.make_layout(spec)
    searches = [cachemod.key(artefacts.PIECES, artefacts.VERSIONS[artefacts.PIECES], pieces.task_params(spec, layout, k),
                             [cachemod.code_key(artefacts.PIECES)]) for k in range(len(spec.floors))]
    keys = [cachemod.key(artefacts.PIECES, artefacts.VERSIONS[artefacts.PIECES], searches[k], [g.keys[f.id]])
            for k, f in enumerate(spec.floors)]
    out = [None] * len(spec.floors)
    for k, f in enumerate(spec.floors):
        hit = b.cache.get_npz(artefacts.PIECES, keys[k], pieces.FloorPieces.FIELDS)
        out[k] = None if hit is None else pieces.FloorPieces(**hit)
        b.timer.mark(f"pieces:{f.id}", hit is None)
    todo = [k for k in range(len(spec.floors)) if out[k] is None]
    b.timer.mark("pieces", bool(todo))
    tasks = {k: pieces.floor_task(g.grids[spec.floors[k].id], spec, layout, k,
                                  _last_build(b, spec.floors[k].id, searches[k], g.grids[spec.floors[k].id]))
             for k in todo}
    seconds, kept = {"search": 0.0, "steps": 0.0}, 0
    for k, fp, search_s, steps_s, n in _searches(b.runner, tasks):
        out[k] = fp
        seconds["search"] += search_s
        seconds["steps"] += steps_s
        kept += n
        b.cache.put_npz(artefacts.PIECES, keys[k], fp.arrays())
    made_of = tuple({artefacts.PIECES_KEY: keys[k], artefacts.SEARCHES_KEY: searches[k],
                     artefacts.MADE_OF: cachemod.key(artefacts.STORED_PIECES, 1,
                                                     {"floor": k, "pois": layout.floor_pois[k].tolist()},
                                                     [keys[k], cachemod.code_key(artefacts.STORED_PIECES)])}
                    for k in range(len(out)))
    return VenuePieces(spec, layout, tuple(pieces.globalize(fp, layout.floor_pois[k], k) for k, fp in enumerate(out)),
                  tuple(spec.floors[k].id for k in todo), made_of, seconds, kept)


def _last_build(b: Build, fid: str, searches: str, grid: Grid):
    """Floor ``fid``'s pieces of the published build when its searches were the same but
    for the cells (``searches``: their key without the grid), with its cells then; or None."""
    last = b.before.floor(fid, searches) if b.before else None
    hit = None if last is None else b.cache.get_npz(artefacts.PIECES, last[0], pieces.FloorPieces.FIELDS)
    return None if hit is None else pieces.last_build(pieces.FloorPieces(**hit), last[1], grid.free)


def _searches(runner, tasks: dict):
    """(floor, its pieces, search seconds, steps seconds, pieces kept from the last build)
    for each floor of ``tasks``, as the last of its batches of sources comes back from the
    runner (summed over its batches). Batches come back as they finish, so no slot waits
    behind a slow one."""
    work = [(k, a, c) for k in tasks for a, c in pieces.batches(len(tasks[k].source_cells), runner.slots)]
    left = {k: sum(w[0] == k for w in work) for k in tasks}
    for k in tasks:                             # a floor with no sources
        if not left[k]:
            yield k, pieces.join([pieces.source_batch(tasks[k], 0, 0)[0]]), 0.0, 0.0, 0
    shared = {k: runner.share(tasks[k]) for k in tasks if left[k]}
    done, sums = {k: {} for k in tasks}, {k: [0.0, 0.0, 0] for k in tasks}
    with tqdm(total=len(work), desc="pieces", unit="batch", leave=False, disable=None) as bar:
        for i, (res, *figures) in runner.map_unordered(pieces.source_batch, [(shared[k], a, c) for k, a, c in work],
                                                       ahead=2):
            k = work[i][0]
            done[k][i] = res
            sums[k] = [x + y for x, y in zip(sums[k], figures)]
            left[k] -= 1
            bar.update(1)
            if not left[k]:
                yield k, pieces.join([done[k].pop(j) for j in sorted(done[k])]), *sums[k]


def zone_pieces(b: Build, g: Grids, p: VenuePieces) -> Zones:
    """Each zone's cells, and the pieces of its floor that change when they are blocked
    (``zones``): reused from the cache while the floor's pieces and the zone's cells are as
    before; then which other zones of its floor each of them enters."""
    spec = p.spec
    masks = zonesmod.masks(spec, g.grids, b.toml_path)
    floors = [next(k for k, f in enumerate(spec.floors) if f.id == z.floor) for z in spec.zones]
    keys = [cachemod.key(artefacts.ZONES, artefacts.VERSIONS[artefacts.ZONES], {"cells": zonesmod.mask_key(inside)},
                         [p.made_of[k][artefacts.PIECES_KEY], cachemod.code_key(artefacts.ZONES)])
            for inside, k in zip(masks, floors)]
    hits = [b.cache.get_npz(artefacts.ZONES, key, ("piece", *pieces.FloorPieces.FIELDS)) for key in keys]

    def search(z):                                 # (the kernels release the GIL: zones on every core)
        k = floors[z]
        task = zonesmod.blocked_task(g.grids[spec.zones[z].floor], masks[z], spec, p.layout, k)
        ids, fp = zonesmod.search(task, p.floors[k], masks[z])
        return ids, fp if fp is not None else pieces.join([zonesmod._empty(0)])
    todo = [z for z, hit in enumerate(hits) if hit is None]
    with ThreadPoolExecutor(b.runner.threads) as pool:
        made = dict(zip(todo, pool.map(search, todo)))
    tables = []
    for z, (zone, hit, k) in enumerate(zip(spec.zones, hits, floors)):
        if hit is None:
            ids, fp = made[z]
            b.cache.put_npz(artefacts.ZONES, keys[z], {"piece": ids, **fp.arrays()})
        else:
            ids, fp = hit.pop("piece"), pieces.FloorPieces(**hit)
        b.timer.mark(f"zones:{zone.id}", hit is None)
        tables.append((k, ids, pieces.globalize(fp, p.layout.floor_pois[k], k)))
    ran = tuple(spec.zones[z].id for z in todo)
    b.timer.mark("zones", bool(ran))
    return Zones(tuple(masks), tuple(zonesmod.with_enters(tables, masks, floors)), ran)


def venue_overlay(b: Build, g: Grids, p: VenuePieces, z: Zones) -> OverlayLines:
    """The overlay of every floor's pieces and the portal hops, the phrasebook ids of the
    pieces' lines, and the venue, its floors' pieces and the overlay in the HDF5 file."""
    spec = p.spec
    book = phrasebook.Phrasebook(b.before.keys if b.before else ())
    ov = overlay.make_overlay(p.layout, list(p.floors), [PORTAL_KINDS.index(q.kind) for q in spec.portals],
                              [f.ordinal for f in spec.floors], spec.cell_shape)
    piece_lines = tuple(book.ids_of(fp.line_keys, fp.line_of) for fp in p.floors)
    ride_rows = overlay.rides(ov, spec.portals)
    rides = np.column_stack([ride_rows[:, :3], book.ids(ride_rows[:, 3:])]) if len(ride_rows) else \
        np.zeros((0, 4), np.int64)
    route_file.fill_venue_h5(b.h5.f, spec, g.grids)
    b.h5.layout(p.layout, rides)
    for f, fp, lines, attrs in zip(spec.floors, p.floors, piece_lines, p.made_of):
        b.h5.pieces(f.id, fp, lines, attrs, b.before.path if b.before else None)
    zone_lines = tuple(book.ids_of(zp.pieces.line_keys, zp.pieces.line_of) for zp in z.tables)
    for zone, zp, lines, inside in zip(spec.zones, z.tables, zone_lines, z.masks):
        b.h5.zone(zone, zp, lines, inside)
    b.timer.mark("overlay", True)
    return OverlayLines(ov, book, piece_lines, rides, zone_lines)


def routes(b: Build, p: VenuePieces, o: OverlayLines) -> RoutesWritten:
    """Every origin's routes of each profile over the overlay, on every core: their N x N
    rows in the HDF5 file, their summaries in the book and their change counts against the
    last build; then, when the model writes the summaries, the summary shapes of each
    profile's routes with any one portal closed (only origins whose routes take that portal
    can change: the others' routes stay as they are), so the model writes those too (the
    book's template entries are what the page writes for a shape it lacks)."""
    spec, ov, before, h5 = p.spec, o.ov, b.before, b.h5
    sbook = summary.SummaryBook(before.summary_keys if before else ())
    n = len(spec.pois)
    ids, portal_ids = [q.id for q in spec.pois], [q.id for q in spec.portals]
    piece_hash = overlay.piece_hashes(ov)
    changed, lost, unreachable, takes, across = 0, {}, {}, {}, {}
    buildings = {f.id: f.building for f in spec.floors}
    building = np.array([sorted(set(buildings.values())).index(buildings[q.floor]) for q in spec.pois], np.int64)
    with ThreadPoolExecutor(b.runner.threads) as pool:
        for profile in PROFILES:
            h5.profile(profile, n, {"speed_mps": walking.speed(spec, profile)})
            open_hops = overlay.hop_open(ov, portal_ids, profile)
            lost[profile], unreachable[profile], takes[profile] = [], 0, []
            rows = pool.map(partial(overlay.rows, ov, open_hops, piece_hash=piece_hash, cell_size_m=spec.cell_size_m),
                            range(n))
            for i, r in enumerate(rows):
                h5.origin(i, dist_m=r.dist * spec.cell_size_m,
                          distance_m=np.where(np.isfinite(r.dist), np.round(r.dist * spec.cell_size_m, 1), np.inf),
                          turns=r.turns, hash=r.hashes, summary=sbook.ids_of(r.codes, partial(r.key_of, ov)))
                takes[profile].append(set(r.portals.tolist()))
            reached = np.isfinite(h5.tables["dist_m"]) & ~np.eye(n, dtype=bool)
            c, gone = before.changed(profile, ids, h5.tables["hash"], reached) if before else (int(reached.sum()), [])
            changed += c
            lost[profile] += gone
            unreachable[profile] = int(n * n - reached.sum() - n)             # the origins themselves are not pairs
            across[profile] = int((~np.isfinite(h5.tables["dist_m"]) & (building[:, None] != building[None, :])).sum())
            h5.end_profile(profile)
            if before is not None:
                changed += before.gone(profile, ids)
        closures = b.render == "slm" and "en" in spec.languages
        for profile in PROFILES if closures else ():      # a closed portal's alternatives: their summaries
            for c, closed in enumerate(portal_ids):
                open_hops = overlay.hop_open(ov, portal_ids, profile, (closed,))
                origins = [i for i in range(n) if c in takes[profile][i]]
                for r in pool.map(partial(overlay.rows, ov, open_hops, piece_hash=None, cell_size_m=spec.cell_size_m),
                                  origins):
                    sbook.add(r.codes, partial(r.key_of, ov))
    b.timer.mark("routes", True)
    return RoutesWritten(sbook, changed, {q: v for q, v in lost.items() if v}, unreachable,
                  across if len(set(buildings.values())) > 1 else {})


def phrases(b: Build, p: VenuePieces, o: OverlayLines, r: RoutesWritten) -> Phrases:
    """Every line of the phrasebook and every entry of the summary book in every language,
    from the templates (the model's English comes after, ``final_phrases``)."""
    spec, book, before = p.spec, o.book, b.before
    names = _ids(spec)
    poi_names = {lang: {q.id: q.name_in(lang) for q in spec.pois} for lang in spec.languages}
    floor_names = {lang: {f.id: f.name_in(lang) for f in spec.floors} for lang in spec.languages}
    digest = (phrasebook.template_digest(spec.languages),
              phrasebook.names_digest(spec.languages, poi_names, floor_names, names))
    parts, signatures, reused = book.templates(spec.languages, names, poi_names, floor_names,
                                               before.templates if before else None, digest)
    used = tuple(np.flatnonzero(book.used).tolist())
    n = int(r.sbook.used.sum())
    b.timer.mark("phrases", True)
    counts = {"requested": len(used), "templates_reused": reused, "patterns": 0, "cached": 0, "rendered": 0,
              **{lang: _all_template(len(used)) for lang in spec.languages}}
    templates = {lang: tuple(phrasing.joined(q) if q else "" for q in lines) for lang, lines in parts.items()}
    return Phrases(text=templates, templates=templates, parts=parts, signatures=signatures, source=("template",) * len(book), pattern=("",) * len(book),
                   digest=digest, used=used, model_id="template", counts=counts,
                   summaries={lang: tuple(r.sbook.templates(lang, floor_names[lang], names["floor"]))
                              for lang in spec.languages},
                   summary_sources=("template",) * len(r.sbook),
                   summary_counts={"requested": n, **{lang: _all_template(n) for lang in spec.languages}})


def _ids(spec) -> dict:
    """The ids a line may name, by kind, in the venue's order (what line keys index)."""
    return {"poi": [q.id for q in spec.pois], "floor": [f.id for f in spec.floors],
            "portal": [q.id for q in spec.portals]}


def _all_template(n: int) -> dict:
    return {s: n if s == "template" else 0 for s in LINE_SOURCES}


def final_phrases(b: Build, p: VenuePieces, o: OverlayLines, r: RoutesWritten, t: Phrases) -> Phrases:
    """The template phrases, with the English lines and summaries the model wrote where they
    verify and the operator's review allows (``slm``); the same phrases with templates only,
    or for a venue without English (the model writes English only)."""
    spec = p.spec
    if b.render != "slm" or "en" not in spec.languages:
        return t
    from g2g_build import slm
    decisions = Decisions(spec.wording_mode, spec.wording_approve, spec.wording_reject)
    poi_names, floor_names = {q.id: q.name_in("en") for q in spec.pois}, {f.id: f.name_in("en") for f in spec.floors}
    names = _ids(spec)
    line_job = slm.line_job([t.text["en"][i] for i in t.used], [o.book.step(i, names) for i in t.used], poi_names,
                            floor_names, b.model_path, b.cache, decisions)
    summary_job = slm.summary_job(t.summaries["en"], r.sbook.keys, poi_names, floor_names, names["floor"], b.model_path,
                                  b.cache, decisions) if t.summary_counts["requested"] else None
    jobs = [job for job in (summary_job, line_job) if job is not None]    # summaries first: theirs are the longest
    todo = [job for job in jobs if job.todo]
    b.timer.mark("slm", bool(todo))
    if todo:
        slm.write(todo, b.model_path, b.runner)
    lines = line_job.result()
    text, source, pattern = list(t.text["en"]), list(t.source), list(t.pattern)
    for i, line, src, pat in zip(t.used, lines.texts, lines.sources, lines.patterns):
        text[i], source[i], pattern[i] = line, src, pat
    out = {"text": {**t.text, "en": tuple(text)}, "source": tuple(source), "pattern": tuple(pattern),
           "model_id": lines.model_id, "counts": {**t.counts, **lines.counts}}
    if summary_job is not None:
        sums = summary_job.result()
        out.update(summaries={**t.summaries, "en": sums.texts}, summary_sources=sums.sources,
                   summary_counts={**t.summary_counts, **sums.counts})
    return replace(t, **out)


def phrasebook_h5(b: Build, r: RoutesWritten, o: OverlayLines, t: Phrases) -> None:
    """The phrasebook and the summary book into the HDF5 file."""
    route_file.fill_phrasebook_h5(b.h5.f, o.book, t.text, t.templates, t.parts, t.signatures, t.source, t.pattern,
                             t.digest)
    route_file.fill_summaries_h5(b.h5.f, r.sbook, t.summaries, t.summary_sources)
    b.timer.mark("phrasebook", True)


def site_files(b: Build, g: Grids, p: VenuePieces, z: Zones, o: OverlayLines, r: RoutesWritten, t: Phrases) -> Site:
    """The kiosk site: its static files, and the pieces' files (kept from the last
    generation where a floor's are unchanged)."""
    spec = p.spec
    for rel, data in site.static_files(spec, grids=g.grids, pictures=g.pictures, profiles=list(PROFILES), phrases=t.text,
                                       templates=t.templates, parts=t.parts, summaries=t.summaries, sbook=r.sbook, ov=o.ov, rides=o.rides,
                                       floors=list(p.floors), inputs=b.inputs).items():
        b.gen.write(rel, data)
    for rel, data in site.piece_files(spec, o.ov, list(p.floors), list(o.piece_lines)):
        b.gen.write(rel, data, reuse=True)
    for rel, data in site.zone_files(spec, o.ov, list(z.tables), list(o.zone_lines)):
        b.gen.write(rel, data, reuse=True)
    portal_ids, zone_ids = [q.id for q in spec.portals], [q.id for q in spec.zones]
    b.timer.mark("site", True)
    return Site(lambda published: status.carried(published, portal_ids, zone_ids))


STAGES = (
    Stage("grid", (), ("cache/grid",), grids),
    Stage("pieces", ("grid",), ("cache/pieces",), floor_pieces),
    Stage("zones", ("grid", "pieces"), ("cache/zones",), zone_pieces),
    Stage("overlay", ("grid", "pieces", "zones"), ("h5:pois", "h5:portals", "h5:floors", "h5:pieces", "h5:overlay",
                                                  "h5:zones"), venue_overlay),
    Stage("routes", ("pieces", "overlay"), ("h5:routes",), routes),
    Stage("phrases", ("pieces", "overlay", "routes"), (), phrases),
    Stage("final_phrases", ("pieces", "overlay", "routes", "phrases"), ("cache/patterns", "cache/summaries"),
          final_phrases, report="slm"),
    Stage("phrasebook", ("routes", "overlay", "final_phrases"), ("h5:phrasebook", "h5:summaries"), phrasebook_h5),
    Stage("site", ("grid", "pieces", "zones", "overlay", "routes", "final_phrases"), ("site/",), site_files),
)
