"""Stage order and cache: the only module that calls stages in sequence.

Each stage's output is keyed by its inputs (cache.key) and reused when the key exists, so a
rebuild recomputes only what an edit touched. Routes are made one (profile, origin) at a
time and written as each finishes; the site, the HDF5 file and the report are staged as one
generation and published together (``store.Generation``), and a lock keeps two builds of one
venue apart.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import logging
import re
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict
from functools import lru_cache, partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from g2g_build import cache as cachemod
from g2g_build import (artefacts, changes, cluster, overlay, phrasebook, phrasing, pieces, raster, site, status,
                       store, summary, venue)
from g2g_build.errors import BuildError, G2GError, VenueError
from g2g_build.model import LINE_SOURCES, PORTAL_KINDS, PROFILES, Grid

log = logging.getLogger(__name__)
BUNDLE_LIBRARIES = ("numpy", "numba", "opencv-python-headless", "h5py", "jinja2", "torch", "transformers",
                    "tokenizers", "gguf")


def _module_source(module: str) -> bytes:
    """The source of one of the package's modules."""
    return (Path(__file__).parent / f"{module}.py").read_bytes()


@lru_cache(maxsize=None)
def _code_key(stage: str) -> str:
    """Hash of the source a stage runs and of its libraries' versions (once per process)."""
    blob = b"".join(_module_source(m) for m in artefacts.CODE[stage])
    blob += "\n".join(cachemod.library_versions(artefacts.LIBRARIES[stage])).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


# errors of a folder that cannot be written: read-only, not ours, or full
_WRITE_ERRNOS = {errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EDQUOT}


def _as_os_error(exc: BaseException | None) -> OSError | None:
    """The OSError behind ``exc`` with an errno (h5py raises them so): itself or its cause."""
    while exc is not None:
        if isinstance(exc, OSError) and exc.errno is not None:
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


def _write_error(exc: Exception, fallback) -> BuildError | None:
    """One line naming the path that cannot be written, when that is what ``exc`` is."""
    os_error = _as_os_error(exc)
    if os_error is None or os_error.errno not in _WRITE_ERRNOS:
        return None
    where = os_error.filename or fallback
    return BuildError(f"{where}: cannot write: {os_error.strerror or os_error} (the published site is unchanged)")


@contextmanager
def _lock(path: Path):
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(path, "a")
    except OSError as exc:
        raise (_write_error(exc, path) or exc) from None
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BuildError(f"{path.parent}: another build of this venue is running (lock {path.name})") from None
        yield


class _Timer:
    """Wall seconds per stage, which stages ran, and (``kernel_seconds``) the seconds the per-origin
    kernels took summed over threads: {"search", "steps"}. A stage that cannot write names
    ``where`` (the build folder) when the error itself names no path."""

    def __init__(self, where: Path):
        self.where = where
        self.stages, self.seconds = {}, {}
        self.kernel_seconds = {"search": 0.0, "steps": 0.0}

    @contextmanager
    def __call__(self, stage):
        t = time.perf_counter()
        try:
            yield
        except G2GError:
            raise
        except Exception as exc:
            if (err := _write_error(exc, self.where)) is not None:
                raise err from None
            log.error("stage %s failed", stage)
            raise BuildError(f"stage {stage} failed: {type(exc).__name__}: {exc}") from exc
        finally:
            self.seconds[stage] = round(self.seconds.get(stage, 0) + time.perf_counter() - t, 3)

    def mark(self, stage, ran: bool):
        if ran or stage not in self.stages:
            self.stages[stage] = "run" if ran else "reused"


def venue_name(venue_dir: Path, need_toml: bool = True) -> str:
    name = Path(venue_dir).name
    if ".." in Path(venue_dir).parts:
        raise VenueError(f"{venue_dir}: venue name must be a folder name, not a path with '..'")
    if not _NAME.match(name):
        raise VenueError(f"{venue_dir}: venue name {name!r} must be letters, digits, '_' or '-'")
    if need_toml and not (Path(venue_dir) / "venue.toml").is_file():
        raise VenueError(f"{venue_dir}/venue.toml: not found")
    return name


def build_venue(venue_dir: Path, out: Path = Path("build"), render: str = "template",
                model: str | None = None, runner: "cluster.Runner | None" = None) -> dict:
    """Build one venue's HDF5 file and kiosk site; returns the report (also report.json).

    The site, the HDF5 file and the report are staged as one generation and committed
    together (``store.Generation``); routes are computed, written and dropped one
    (profile, origin) at a time, in this process or on Dask (``runner``, see ``cluster``).
    """
    venue_dir = Path(venue_dir)
    name = venue_name(venue_dir)
    vout = Path(out) / name
    toml_path = venue_dir / "venue.toml"
    try:
        return _build(venue_dir, name, vout, toml_path, render, model, runner or cluster.Runner())
    except G2GError:
        raise
    except Exception as exc:
        if (err := _write_error(exc, vout)) is not None:
            raise err from None
        raise


def _build(venue_dir, name, vout, toml_path, render, model, runner):
    with _lock(vout / ".lock"):
        store.mark(vout, name)
        t0 = time.perf_counter()
        timer = _Timer(vout)
        with timer("venue"):
            spec = venue.parse_venue(store.read_text(toml_path), toml_path, venue_dir)
        timer.mark("venue", True)
        cache = cachemod.Cache(vout / "cache")
        cachemod.remove_temp_files(cache.root)         # writes a crash cut short
        hashes = cachemod.FileHashes(cache)
        bundle = _bundle_key(toml_path, spec, hashes, render, model)
        current = store.committed(vout)
        previous = store.read_json(current / "report.json") if current else None
        if previous and previous.get("bundle_key") == bundle and store.verify(current, name):
            # nothing the bundle depends on changed and it is whole: keep it, render nothing
            for stage in ("grid", "pieces", "routes", "phrases", "site"):
                timer.mark(stage, False)
            if render == "slm":
                timer.mark("slm", False)
            store.link_current(vout, name)
            report = {**previous, "stages": timer.stages, "routes_changed": 0, "newly_unreachable": {},
                      "piece_files": {"written": 0, "kept": previous["piece_files"]["written"]
                                      + previous["piece_files"]["kept"]},
                      "pieces": {**previous["pieces"], "floors_recomputed": [], "recomputed": 0},
                      "lines": {**previous["lines"], "cached": previous["lines"]["patterns"], "rendered": 0},
                      "seconds": {**timer.seconds, "total": round(time.perf_counter() - t0, 3)}}
            store.write_json(current / "report.json", report, pretty=True)
            hashes.save()
            return report
        grids, images, grid_keys = _grids(spec, cache, hashes, timer)
        spec = venue.place_pois(spec, grids, toml_path, images)
        before = changes.Previous.read(current, name)
        gen = store.Generation(vout, name)
        try:
            report = _build_generation(spec, name, grids, images, grid_keys, cache, timer, gen, before,
                                       render, model, runner)
            report = {"venue": name, "bundle_key": bundle, **report, "stages": timer.stages,
                      "seconds": {**timer.seconds, "total": round(time.perf_counter() - t0, 3)},
                      "cpu_seconds": {k: round(v, 3) for k, v in timer.kernel_seconds.items()}}
            with timer("write"):
                hashes.save()
                gen.commit(report, cache)
        except BaseException:
            gen.abandon()
            raise
        return report


def _build_generation(spec, name, grids, images, grid_keys, cache, timer, gen, before, render, model, runner):
    """Fill one staged generation: every floor's pieces and the overlay into the HDF5 file,
    each profile's route tables and summaries, then the phrasebook and the site. Returns the
    report's build figures."""
    book = phrasebook.Phrasebook(before.keys if before else ())
    sbook = summary.SummaryBook(before.summary_keys if before else ())
    layout = overlay.make_layout(spec)
    floors = _floor_pieces(spec, grids, grid_keys, layout, cache, timer, runner)
    ov = overlay.make_overlay(layout, floors, [PORTAL_KINDS.index(p.kind) for p in spec.portals],
                              [f.ordinal for f in spec.floors], spec.cell_shape)
    with timer("routes"):
        piece_lines = [book.ids_of(fp.line_keys, fp.line_of) for fp in floors]
        ride_rows = overlay.rides(ov, spec.portals)
        rides = np.column_stack([ride_rows[:, :3], book.ids(ride_rows[:, 3:])]) if len(ride_rows) else \
            np.zeros((0, 4), np.int64)
    h5 = store.RouteFile(gen.h5)
    try:
        with timer("write"):
            store.fill_venue_h5(h5.f, spec, grids)
            h5.layout(layout, rides)
            for f, fp, lines in zip(spec.floors, floors, piece_lines):
                h5.pieces(f.id, fp, lines)
        with timer("routes"):
            # the book's template entries are what the page writes for a shape it lacks: the
            # alternatives' shapes are worth a pass only when the model writes the summaries
            changed, lost, unreachable = _routes(spec, ov, sbook, h5, before, runner.threads,
                                                 closures=render == "slm" and "en" in spec.languages)
        timer.mark("routes", True)
        with timer("phrases"):
            lines, line_job = _phrase(spec, book, render, model, cache, before)
            summaries, summary_sources, summary_counts, summary_job = _summaries(spec, sbook, render, model, cache)
            _write_english(line_job, summary_job, lines, summaries, summary_sources, model, timer, runner)
        with timer("write"):
            store.fill_phrasebook_h5(h5.f, book, lines["text"], lines["parts"], lines["source"], lines["pattern"],
                                     lines["digest"])
            store.fill_summaries_h5(h5.f, sbook, summaries, summary_sources)
    finally:
        with timer("write"):
            h5.close()
    with timer("site"):
        for rel, data in site.static_files(spec, grids, images, list(PROFILES), lines["text"], lines["parts"],
                                           summaries, sbook, ov, rides, floors).items():
            gen.write(rel, data)
        for rel, data in site.piece_files(spec, ov, floors, piece_lines):
            gen.write(rel, data, reuse=True)
        portal_ids = [p.id for p in spec.portals]
        gen.status = lambda published: status.carried(published, portal_ids)
    timer.mark("site", True)
    return {"routes_changed": changed, "newly_unreachable": lost, "unreachable": unreachable,
            "pieces": {"floors_recomputed": [f.id for f in spec.floors if timer.stages[f"pieces:{f.id}"] == "run"],
                       "recomputed": sum(len(fp.turns) for f, fp in zip(spec.floors, floors)
                                         if timer.stages[f"pieces:{f.id}"] == "run"),
                       "total": sum(len(fp.turns) for fp in floors)},
            "piece_files": {"written": gen.rewritten, "kept": gen.kept},
            "lines": lines["counts"], "model": lines["model"], "summaries": summary_counts}


def clean(vout: Path, keep: int = 2) -> dict:
    """Keep the newest ``keep`` generations (and the committed one) and the cache entries
    they used; remove the rest and whatever a crash left behind. Only in a folder a build
    made (its marker, ``store.MARKER``), and only when everything in its ``gens/`` and
    ``cache/`` is the tool's own: otherwise exit 2 and nothing is removed."""
    vout = Path(vout)
    if vout.is_symlink() or not vout.is_dir() or store.read_marker(vout) != vout.name:
        raise VenueError(f"{vout}: not a build folder of g2g_build (no {store.MARKER} naming venue "
                         f"{vout.name!r}; a build writes one): nothing removed")
    alien = store.foreign(vout)
    if alien:
        shown = ", ".join(str(p.relative_to(vout)) for p in alien[:5]) + (", …" if len(alien) > 5 else "")
        raise VenueError(f"{vout}: {len(alien)} entries the tool did not make ({shown}): move them out of gens/ "
                         "and cache/ first; nothing removed")
    with _lock(vout / ".lock"):
        return store.prune(vout, max(keep, 1), cachemod.Cache(vout / "cache"))


def _grids(spec, cache, hashes, timer):
    """Grid per floor, reused when the floor's image (or IMDF file) and parameters are the same;
    and a digest of each floor's cells."""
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
            k = cachemod.key("grid", artefacts.VERSIONS["grid"], params, [src, _code_key("grid")])
            hit = cache.get_npz("grid", k, ("free", "crop", "cell_px"))
            if hit is None:
                g = make_grid(spec, f, images[f.id])
                cache.put_npz("grid", k, {"free": g.free, "crop": np.array(g.crop), "cell_px": np.array(g.cell_px)})
            else:
                g = Grid(f.id, hit["free"].astype(bool), tuple(int(v) for v in hit["crop"]),
                         tuple(float(v) for v in hit["cell_px"]))
            timer.mark("grid", hit is None)
            timer.mark(f"grid:{f.id}", hit is None)
            # what the floor's pieces are keyed by: its cells, so an edit that changes none reruns nothing
            grids[f.id], grid_keys[f.id] = g, hashlib.sha256(np.packbits(g.free).tobytes()
                                                             + str(g.free.shape).encode()).hexdigest()[:32]
    return grids, images, grid_keys


def _bundle_key(toml_path: Path, spec, hashes, render: str, model: str | None) -> str:
    """Everything the site and HDF5 file depend on: the venue's files, the options, the code."""
    here = Path(__file__).parent
    code = sorted(p for p in here.rglob("*") if p.is_file() and p.suffix in (".py", ".json"))
    inputs = [hashes(toml_path)] + [hashes(f.image) for f in spec.floors if f.image is not None]
    inputs += [hashlib.sha256(data).hexdigest()[:16] for data in site.template_files(spec.root).values()]
    if spec.theme_logo is not None:
        inputs.append(hashes(spec.theme_logo))
    if spec.imdf is not None:
        inputs.append(hashes(spec.imdf))
    inputs.append(sorted(spec.wording_approve) + ["|"] + sorted(spec.wording_reject))   # the operator's review
    if render == "slm":
        from g2g_build import slm
        src = Path(model) if model else slm.bundled_gguf()
        inputs.append(f"{src}:{slm._file_id(src) if src.exists() else 'missing'}")
    inputs += [hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in code]
    inputs += [hashlib.sha256(phrasing.phrase_file(lang).read_bytes()).hexdigest()[:16] for lang in spec.languages]
    inputs += cachemod.library_versions(BUNDLE_LIBRARIES)
    return cachemod.key("bundle", 1, {"render": render, "model": model}, inputs)


def make_grid(spec, f, image):
    if image is not None:
        return raster.build_grid(image, f)
    from g2g_build import imdf
    return imdf.build_grid(spec, f)


def _floor_pieces(spec, grids, grid_keys, layout, cache, timer, runner) -> list:
    """Every floor's pieces (``pieces.FloorPieces``, the venue's numbers), each reused from
    the cache when its grid and its POIs and portal ends are as before; the floors to
    compute go out as one stream of batches of their sources."""
    keys = [cachemod.key("pieces", artefacts.VERSIONS["pieces"], pieces.task_params(spec, layout, k),
                         [grid_keys[f.id], _code_key("pieces")]) for k, f in enumerate(spec.floors)]
    out = [None] * len(spec.floors)
    for k, f in enumerate(spec.floors):
        hit = cache.get_npz("pieces", keys[k], pieces.FloorPieces.FIELDS)
        out[k] = None if hit is None else pieces.FloorPieces(**hit)
        timer.mark(f"pieces:{f.id}", hit is None)
    todo = [k for k in range(len(spec.floors)) if out[k] is None]
    timer.mark("pieces", bool(todo))
    tasks = {k: pieces.floor_task(grids[spec.floors[k].id], spec, layout, k) for k in todo}
    work = [(k, a, b) for k in todo for a, b in pieces.batches(len(tasks[k].source_cells), runner.slots)]
    left = {k: sum(w[0] == k for w in work) for k in todo}
    shared, done = {}, {k: [] for k in todo}

    def task(i):
        k, a, b = work[i]
        if k not in shared:
            shared[k] = runner.share(tasks[k])
        return pieces.source_batch, (shared[k], a, b)
    with tqdm(total=len(work), desc="pieces", unit="batch", leave=False, disable=None) as bar:
        for i, (res, search_s, steps_s), _ in runner.in_order(len(work), lambda i: None, task, timer, stage="pieces"):
            timer.kernel_seconds["search"] += search_s
            timer.kernel_seconds["steps"] += steps_s
            k = work[i][0]
            done[k].append(res)
            left[k] -= 1
            if not left[k]:
                out[k] = pieces.join(done.pop(k))
                cache.put_npz("pieces", keys[k], out[k].arrays())
            bar.update(1)
    for k in todo:                             # a floor with no sources
        if out[k] is None:
            out[k] = pieces.join([pieces.source_batch(tasks[k], 0, 0)[0]])
            cache.put_npz("pieces", keys[k], out[k].arrays())
    return [pieces.globalize(fp, layout.floor_pois[k], k) for k, fp in enumerate(out)]


def _routes(spec, ov, sbook, h5, before, threads, closures: bool) -> tuple[int, dict, dict]:
    """Every origin's routes of each profile over the overlay, on every core: their N x N
    rows in the HDF5 file, their summaries in the book and their change counts against the
    last build; then, with ``closures``, the summary shapes of each profile's routes with
    any one portal closed (only origins whose routes take that portal can change: the
    others' routes stay as they are), so the model writes those too. Returns (routes
    changed, pairs newly unreachable by profile, unreachable pairs by profile)."""
    n = len(spec.pois)
    ids, portal_ids = [p.id for p in spec.pois], [p.id for p in spec.portals]
    piece_hash = overlay._overlay.piece_hashes(ov.pieces)
    changed, lost, unreachable, takes = 0, {}, {}, {}
    with ThreadPoolExecutor(threads) as pool:
        for profile in PROFILES:
            h5.profile(profile, n, {"speed_mps": site.speed(spec, profile)})
            open_hops = overlay.hop_open(ov, portal_ids, profile)
            lost[profile], unreachable[profile], takes[profile] = [], 0, []
            rows = pool.map(partial(overlay.rows, ov, open_hops, piece_hash=piece_hash, cell_size_m=spec.cell_size_m),
                            range(n))
            for i, r in enumerate(rows):
                reach = np.isfinite(r.dist) & (np.arange(n) != i)
                h5.origin(i, dist_m=r.dist * spec.cell_size_m,
                          distance_m=np.where(np.isfinite(r.dist), np.round(r.dist * spec.cell_size_m, 1), np.inf),
                          turns=r.turns, hash=r.hashes, summary=sbook.ids_of(r.codes, partial(r.key_of, ov)))
                c, l = before.origin(profile, ids, i, r.hashes, reach) if before else (int(reach.sum()), [])
                changed += c
                lost[profile] += l
                unreachable[profile] += int((~np.isfinite(r.dist)).sum())   # the origin is 0
                takes[profile].append(set(r.portals.tolist()))
            h5.end_profile(profile)
            if before is not None:
                changed += before.gone(profile, ids)
        for profile in PROFILES if closures else ():      # a closed portal's alternatives: their summaries
            for c, closed in enumerate(portal_ids):
                open_hops = overlay.hop_open(ov, portal_ids, profile, (closed,))
                origins = [i for i in range(n) if c in takes[profile][i]]
                for r in pool.map(partial(overlay.rows, ov, open_hops, piece_hash=None, cell_size_m=spec.cell_size_m),
                                  origins):
                    sbook.add(r.codes, partial(r.key_of, ov))
    return changed, {p: v for p, v in lost.items() if v}, unreachable


def _summaries(spec, sbook, render, model, cache):
    """The summary book's entries in every language from the templates. Returns (texts by
    language, English sources, counts, and the SLM's English job or None)."""
    n = int(sbook.used.sum())
    texts = {lang: sbook.templates(lang, {f.id: f.name_in(lang) for f in spec.floors}, [f.id for f in spec.floors])
             for lang in spec.languages}
    counts = {"requested": n, **{lang: {s: n if s == "template" else 0 for s in LINE_SOURCES} for lang in spec.languages}}
    sources = ["template"] * len(sbook)
    if render != "slm" or "en" not in spec.languages or not n:
        return texts, sources, counts, None
    from g2g_build import slm
    counts["en"]["template"] = 0
    job = slm.summary_job(texts["en"], sbook.keys, {p.id: p.name_in("en") for p in spec.pois},
                          {f.id: f.name_in("en") for f in spec.floors}, [f.id for f in spec.floors], model, cache,
                          counts, _decisions(spec))
    return texts, sources, counts, job


def _phrase(spec, book, render, model, cache, before):
    """The phrasebook's text: every line in every language from the templates. Returns
    ({"text", "template", "parts" (``phrasing.render_parts`` of the template), "source" (per
    English line: template, slm_rephrased, slm_copied or fallback), "counts", "model", "used"
    (the ids of the lines in use)}, and the SLM's English job or None)."""
    names = {"poi": [p.id for p in spec.pois], "floor": [f.id for f in spec.floors],
             "portal": [p.id for p in spec.portals]}
    poi_names = {lang: {p.id: p.name_in(lang) for p in spec.pois} for lang in spec.languages}
    floor_names = {lang: {f.id: f.name_in(lang) for f in spec.floors} for lang in spec.languages}
    digest = phrasebook.template_digest(spec.languages, poi_names, floor_names, names)
    known = before.templates.get(digest, {}) if before else {}
    parts = {lang: book.templates(lang, names, poi_names[lang], floor_names[lang], known.get(lang, ()))
             for lang in spec.languages}
    text = {lang: [phrasing.joined(p) if p else "" for p in lines] for lang, lines in parts.items()}
    template = {lang: list(lines) for lang, lines in text.items()}
    used = np.flatnonzero(book.used).tolist()
    counts = {"requested": len(used), "patterns": 0, "cached": 0, "rendered": 0,
              **{lang: {s: len(used) if s == "template" else 0 for s in LINE_SOURCES} for lang in spec.languages}}
    out = {"text": text, "template": template, "parts": parts, "source": ["template"] * len(book),
           "pattern": [""] * len(book),
           "counts": counts, "model": "template", "used": used, "digest": digest}
    if render == "template" or "en" not in spec.languages:      # the model writes English only
        return out, None
    from g2g_build import slm
    counts["en"]["template"] = 0
    return out, slm.line_job([text["en"][i] for i in used], [book.step(i, names) for i in used], poi_names["en"],
                             floor_names["en"], model, cache, counts, _decisions(spec))


def _decisions(spec):
    from g2g_build.wording import Decisions
    return Decisions(spec.wording_mode, spec.wording_approve, spec.wording_reject)


def _write_english(line_job, summary_job, lines, summaries, summary_sources, model, timer, runner):
    """The SLM's English lines and summaries, one stream of tasks (summaries first: theirs
    are the longest), into ``lines`` and ``summaries`` where they verify."""
    timer.mark("phrases", True)
    jobs = [job for job in (summary_job, line_job) if job is not None]
    todo = [job for job in jobs if job.todo]
    if jobs:
        timer.mark("slm", bool(todo))
    if todo:
        from g2g_build import slm
        with timer("slm"):
            slm.write(todo, model, runner)
    if line_job is not None:
        texts, sources, patterns, lines["model"] = line_job.result()
        for i, line, src, pattern in zip(lines["used"], texts, sources, patterns):
            lines["text"]["en"][i], lines["source"][i], lines["pattern"][i] = line, src, pattern
    if summary_job is not None:
        summaries["en"], summary_sources[:] = summary_job.result()
