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
import os
import re
import time
from contextlib import contextmanager
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path

import numpy as np
from tqdm import tqdm

from g2g_build import cache as cachemod
from g2g_build import _encode, changes, cluster, graph, origin, phrasebook, raster, site, store, summary, venue
from g2g_build.errors import BuildError, G2GError, VenueError
from g2g_build.model import LINE_SOURCES, PROFILES, Grid

log = logging.getLogger(__name__)
VERSIONS = {"grid": 1, "routes": 1, "steps": 1}
# Each stage's key also covers the source of the modules it runs, so an upgrade of the tool
# never reuses an artefact made by older code.
CODE = {"grid": ("raster", "imdf", "store", "model"), "routes": ("graph", "routing", "_kernels", "model"),
        "steps": ("origin", "_steps", "_sight", "model")}
# ... and the versions of the libraries whose results shape its output
LIBRARIES = {"grid": ("numpy", "opencv-python-headless"), "routes": ("numpy", "numba"),
             "steps": ("numpy", "numba")}
BUNDLE_LIBRARIES = ("numpy", "numba", "opencv-python-headless", "h5py", "jinja2", "torch", "transformers",
                    "tokenizers", "gguf")


def _module_source(module: str) -> bytes:
    """The source of one of the package's modules."""
    return (Path(__file__).parent / f"{module}.py").read_bytes()


@lru_cache(maxsize=None)
def _code_key(stage: str) -> str:
    """Hash of the source a stage runs and of its libraries' versions (once per process)."""
    blob = b"".join(_module_source(m) for m in CODE[stage])
    blob += "\n".join(cachemod.library_versions(LIBRARIES[stage])).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


# errors of a folder that cannot be written: read-only, not ours, or full
_WRITE_ERRNOS = {errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EDQUOT}


def _as_os_error(exc: Exception) -> OSError | None:
    """The OSError behind ``exc``: itself, or the errno HDF5 puts in its messages
    ("file write failed: ... filename = '…', ..., errno = 28, ...")."""
    if isinstance(exc, OSError) and exc.errno is not None:
        return exc
    m = re.search(r"errno = (\d+)", str(exc))
    if m is None:
        return None
    f = re.search(r"filename = '([^']*)'", str(exc))
    return OSError(int(m.group(1)), os.strerror(int(m.group(1))), f.group(1) if f else None)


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
    """Wall seconds per stage, which stages ran, and (``cpu``) the seconds the per-origin
    kernels took summed over threads: {"search", "steps"}. A stage that cannot write names
    ``where`` (the build folder) when the error itself names no path."""

    def __init__(self, where: Path):
        self.where = where
        self.stages, self.seconds = {}, {}
        self.cpu = {"search": 0.0, "steps": 0.0}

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
            for stage in ("grid", "routes", "steps", "phrases", "site"):
                timer.mark(stage, False)
            if render == "slm":
                timer.mark("slm", False)
            store.link_current(vout, name)
            report = {**previous, "stages": timer.stages, "routes_changed": 0, "newly_unreachable": {},
                      "origin_files": {"written": 0, "kept": previous["origin_files"]["written"]
                                       + previous["origin_files"]["kept"]},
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
                      "cpu_seconds": {k: round(v, 3) for k, v in timer.cpu.items()}}
            with timer("write"):
                hashes.save()
                gen.commit(report, cache)
        except BaseException:
            gen.abandon()
            raise
        return report


def _build_generation(spec, name, grids, images, grid_keys, cache, timer, gen, before, render, model, runner):
    """Fill one staged generation: per (profile, origin) routes into the HDF5 file and the
    site, then the phrasebook and the static files. Returns the report's build figures."""
    book = phrasebook.Phrasebook(before.keys if before else ())
    sbook = summary.SummaryBook(before.summary_keys if before else ())
    h5 = store.RouteFile(gen.h5)
    try:
        store.fill_venue_h5(h5.f, spec, grids)
        changed, lost, unreachable = 0, {}, {}
        for profile in PROFILES:
            c, l, u = _origins(spec, profile, grids, grid_keys, cache, timer, (book, sbook), gen, h5, before, runner)
            changed += c
            unreachable[profile] = u
            if l:
                lost[profile] = l
        with timer("phrases"):
            lines, line_job = _phrase(spec, book, render, model, cache)
            summaries, summary_sources, summary_counts, summary_job = _summaries(spec, sbook, render, model, cache)
            _write_english(line_job, summary_job, lines, summaries, summary_sources, model, timer, runner)
        store.fill_phrasebook_h5(h5.f, book, lines["text"], lines["template"], lines["source"])
        store.fill_summaries_h5(h5.f, sbook, summaries, summary_sources)
    finally:
        h5.close()
    with timer("site"):
        for rel, data in site.static_files(spec, grids, images, list(PROFILES), lines["text"], summaries).items():
            gen.write(rel, data)
    timer.mark("site", True)
    return {"routes_changed": changed, "newly_unreachable": lost, "unreachable": unreachable,
            "origin_files": {"written": gen.rewritten, "kept": gen.kept},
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
            hit = cache.get_npz("grid", k, ("free", "crop", "cell_px"))
            if hit is None:
                g = make_grid(spec, f, images[f.id])
                cache.put_npz("grid", k, {"free": g.free, "crop": np.array(g.crop), "cell_px": np.array(g.cell_px)})
            else:
                g = Grid(f.id, hit["free"].astype(bool), tuple(int(v) for v in hit["crop"]),
                         tuple(float(v) for v in hit["cell_px"]))
            timer.mark("grid", hit is None)
            timer.mark(f"grid:{f.id}", hit is None)
            grids[f.id], grid_keys[f.id] = g, k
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
    if render == "slm":
        from g2g_build import slm
        src = Path(model) if model else slm.bundled_gguf()
        inputs.append(f"{src}:{slm._file_id(src) if src.exists() else 'missing'}")
    inputs += [hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in code]
    inputs += cachemod.library_versions(BUNDLE_LIBRARIES)
    return cachemod.key("bundle", 1, {"render": render, "model": model}, inputs)


def make_grid(spec, f, image):
    if image is not None:
        return raster.build_grid(image, f)
    from g2g_build import imdf
    return imdf.build_grid(spec, f)


def _origin_keys(spec, profile, grid_keys):
    """The per-origin cache key's parts: the table key (grids, the portals the profile may
    use, POIs) and the parameters of the steps. Keyed by the usable portals, not the
    profile's name, so a venue without stairs or escalators computes its step-free routes once."""
    usable = [asdict(p) for p in spec.portals if p.kind in PROFILES[profile]]
    table = cachemod.key("routes", VERSIONS["routes"],
                         {"pois": [[p.id, p.floor, list(p.cell)] for p in spec.pois], "portals": usable,
                          "cell_size_m": spec.cell_size_m, "cell_shape": list(spec.cell_shape),
                          "floors": [f.id for f in spec.floors]},
                         [grid_keys[f.id] for f in spec.floors] + [_code_key("routes")])
    steps = {"spec": [spec.cell_size_m, list(spec.cell_shape), spec.min_segment_m, spec.landmark_radius_m,
                      [(f.id, f.ordinal) for f in spec.floors]]}
    return table, steps


def _origins(spec, profile, grids, grid_keys, cache, timer, book, gen, h5, before, runner):
    """Every origin of one profile: reuse or compute its routes, write its HDF5 rows and its
    site file, hand its lines to the phrasebook. Returns (routes changed, pairs newly
    unreachable, unreachable pairs)."""
    n = len(spec.pois)
    table_key, step_params = _origin_keys(spec, profile, grid_keys)
    h5.profile(profile, n, {"speed_mps": site.speed(spec, profile)})
    keys = [cachemod.key("origin", VERSIONS["steps"], {**step_params, "origin": p.id},
                         [table_key, _code_key("steps")]) for p in spec.pois]
    search = []

    def cached(i):
        hit = cache.get_npz("origin", keys[i], origin.OriginRoutes.FIELDS)
        return None if hit is None else origin.OriginRoutes(**hit)

    def task(i):
        """(function, arguments) that compute origin i; the graph is made at the first miss."""
        if not search:
            gr = graph.build_graph([grids[f.id] for f in spec.floors], spec.portals, profile, spec.cell_size_m,
                                   spec.cell_shape)
            search.append(runner.share(origin.prepare(gr, spec)))
        return origin.build_origin, (search[0], i)

    changed, lost, unreachable = 0, [], 0
    ids = [p.id for p in spec.pois]
    with tqdm(total=n, desc=f"routes {profile}", unit="origin", leave=False, disable=None) as bar:
        for i, res, ran in runner.in_order(n, cached, task, timer):
            if ran:
                res, search_s, steps_s = res
                timer.cpu["search"] += search_s
                timer.cpu["steps"] += steps_s
                cache.put_npz("origin", keys[i], res.arrays())
            timer.mark("routes", ran)
            timer.mark("steps", ran)
            with timer("write"):
                c, l, u = _write_origin(spec, profile, i, res, book, gen, h5, before, ids)
            changed, unreachable = changed + c, unreachable + u
            lost += l
            bar.update(1)
    if before is not None:
        changed += before.gone(profile, ids)
    return changed, lost, unreachable


def _write_origin(spec, profile, i, res, books, gen, h5, before, ids):
    """One origin's HDF5 rows and site file; its change count against the last build."""
    n = len(spec.pois)
    reach = np.isfinite(res.dist) & (np.arange(n) != i)
    distance = np.where(reach, np.round(res.dist * spec.cell_size_m, 1), np.where(np.arange(n) == i, 0.0, np.inf))
    decimetres = np.where(reach, np.round(distance * 10), 0).astype(np.int64)
    book, sbook = books
    lines = book.ids(res.steps)
    summaries = sbook.ids(res.steps, res.step_ptr, reach)
    hashes = _encode.route_hashes(decimetres, reach, res.points, res.point_ptr, res.steps, res.step_ptr)
    h5.origin(profile, i, dist_m=(res.dist * spec.cell_size_m).astype(np.float32), distance_m=distance,
              turns=res.turns, hashes=hashes, lines=lines, summary=summaries,
              tables={"paths": (res.corner_ptr, res.corners), "legs": (res.point_ptr, res.points),
                      "steps": (res.step_ptr, res.steps)})
    r0, c0 = spec.pois[i].cell
    body = _encode.routes_array(decimetres, reach, lines, res.points, res.point_ptr, res.steps, res.step_ptr,
                                summaries, r0, c0)
    poi = spec.pois[i].id
    gen.write(f"data/routes/{profile}/{poi}.js", site.origin_file(profile, poi, body.tobytes()), reuse=True)
    changed, lost = before.origin(profile, ids, i, hashes, reach) if before else (int(reach.sum()), [])
    return changed, lost, int((~np.isfinite(res.dist)).sum())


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
                          counts)
    return texts, sources, counts, job


def _phrase(spec, book, render, model, cache):
    """The phrasebook's text: every line in every language from the templates. Returns
    ({"text", "template", "source" (per English line: template, slm_rephrased, slm_copied or
    fallback), "counts", "model", "used" (the ids of the lines in use)}, and the SLM's English
    job or None)."""
    names = {"poi": [p.id for p in spec.pois], "floor": [f.id for f in spec.floors],
             "portal": [p.id for p in spec.portals]}
    poi_names = {lang: {p.id: p.name_in(lang) for p in spec.pois} for lang in spec.languages}
    floor_names = {lang: {f.id: f.name_in(lang) for f in spec.floors} for lang in spec.languages}
    text = {lang: book.templates(lang, names, poi_names[lang], floor_names[lang]) for lang in spec.languages}
    template = {lang: list(lines) for lang, lines in text.items()}
    used = np.flatnonzero(book.used).tolist()
    counts = {"requested": len(used), "patterns": 0, "cached": 0, "rendered": 0,
              **{lang: {s: len(used) if s == "template" else 0 for s in LINE_SOURCES} for lang in spec.languages}}
    out = {"text": text, "template": template, "source": ["template"] * len(book), "counts": counts,
           "model": "template", "used": used}
    if render == "template" or "en" not in spec.languages:      # the model writes English only
        return out, None
    from g2g_build import slm
    counts["en"]["template"] = 0
    return out, slm.line_job([text["en"][i] for i in used], [book.step(i, names) for i in used], poi_names["en"],
                             floor_names["en"], model, cache, counts)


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
        texts, sources, lines["model"] = line_job.result()
        for i, line, src in zip(lines["used"], texts, sources):
            lines["text"]["en"][i], lines["source"][i] = line, src
    if summary_job is not None:
        summaries["en"], summary_sources[:] = summary_job.result()
