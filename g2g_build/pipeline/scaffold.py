"""``python -m g2g_build init venues/<name> --image plan.png [--image first.png] --cell-size 0.5``
(or ``--imdf archive``, ``--osm building.osm.pbf``): a venue.toml to start from. From plans: the floors filled in, a square
grid and crop suggested for each plan, one POI placed on a free spot of the first plan (a
venue needs two to route between: add the second) and commented examples of POIs and portals
in px. From a model source (an IMDF archive, folder, zip or GeoJSON, an OSM file; ``sources.FORMATS``): the
venue's title and languages from the source, read and converted once to say what it holds
(``sources.report.table``), so the file builds as it is written."""

from __future__ import annotations

import json
import math
import shutil
import tomllib
from pathlib import Path

import imagesize
import numpy as np

from g2g_build import pipeline, sources
from g2g_build.disk.files import atomic_write
from g2g_build.disk.inputs import read_text
from g2g_build.sources.images import build_grid, choose_ink_below, read_gray
from g2g_build.errors import VenueError
from g2g_build.schema import FloorSpec
from g2g_build.text.phrasing import available_languages, language_of
from g2g_build.sources import convert

DEFAULT_CELL_PX = 8


def init(venue_dir: Path, images: list[Path], source_path: Path | None, cell_size_m: float,
         px_per_m: float | None, source: str = "imdf", options: dict | None = None,
         languages: list[str] | None = None, update: bool = False) -> Path:
    """Write ``venue_dir/venue.toml`` (and copy the plans, or the source's file or folder,
    beside it); returns its path. Refuses to overwrite a venue.toml unless ``update``: then
    the plans given are added as new floors at its end (and ``languages`` replace its
    languages line), every other line as the operator left it. A model source is read and
    converted first, so a source that cannot be built is refused here (its table of what it
    holds: ``last_report``). What init chose or assumed (the scale, each plan's
    ``ink_below``, what --update changed): ``last_notes``."""
    venue_dir = Path(venue_dir)
    name = venue_dir.name
    pipeline.venue_name(venue_dir, need_toml=False)
    toml = venue_dir / "venue.toml"
    langs = _languages(languages)
    last_notes.clear()
    if update and toml.exists():
        return _update(toml, images, source_path, px_per_m, langs)
    _check_args(toml, venue_dir, images, source_path, cell_size_m, px_per_m)
    sources = images or [source_path]
    if source_path:
        head, body = _model_toml(name, source, Path(source_path), cell_size_m, dict(options or {}), langs)
    else:
        head = [f"name = {_toml(name)}", f'title = {_toml(name.replace("-", " ").replace("_", " ").title())}',
                f"cell_size_m = {cell_size_m:g}", _languages_line(langs or ["en"])]
        cell_px = _cell_px(cell_size_m, px_per_m)
        floors, first, ends = _plans(images, cell_px, cell_size_m, 0, [])
        head.append(_scale(cell_px, cell_size_m, px_per_m))
        body = floors + _first_pois(first, ends)
    text = "\n".join(head + [""] + body) + "\n"
    tomllib.loads(text)                                  # what init writes always parses
    _write(toml, text, _copies(venue_dir, sources))
    return toml


def _update(toml: Path, images, source_path, px_per_m: float | None, langs: list[str]) -> Path:
    """``init --update``: the plans as new floors appended to venue.toml (its cell size; the
    scale of its first floor unless --px-per-m), ``langs`` as its languages line; nothing
    else of the file changes. What changed is said in ``last_notes``."""
    text = read_text(toml)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise VenueError(f"{toml}: TOML syntax error: {exc}") from None
    if source_path or doc.get("source", "images") != "images":
        raise VenueError(f"{toml}: init --update adds plans (--image) to a venue of plans; a model source's floors "
                         "come from the source")
    if not images and not langs:
        raise VenueError(f"{toml}: init --update: nothing to add (give --image, --languages or both)")
    cell = doc.get("cell_size_m", 1.0)
    floors = [t for t in doc.get("floors", []) if isinstance(t, dict)]
    if not isinstance(cell, (int, float)) or isinstance(cell, bool):
        raise VenueError(f"{toml}: cell_size_m = {cell!r}: init --update adds square cells only (add the floor by hand)")
    if px_per_m:
        cell_px = _cell_px(cell, px_per_m)
    else:
        cell_px = _floor_scale(toml, floors) or _cell_px(cell, None)
        if _floor_scale(toml, floors):
            last_notes.append(f"the new plans at {cell_px} px a {cell:g} m cell, the scale of the venue's first "
                              "floor (pass --px-per-m to change it)")
        else:
            _scale(cell_px, cell, None)
    lines = text.splitlines()
    if langs:
        lines = _set_languages(toml, lines, langs)
    body = []
    if images:
        _check_plans(toml.parent, images)
        ordinal = max([t.get("ordinal", i) for i, t in enumerate(floors)], default=-1) + 1
        body, _, _ = _plans(images, cell_px, cell, ordinal, [str(t.get("id", "")) for t in floors])
        added = [line.split('"')[1] for line in body if line.startswith("id = ")]
        last_notes.append(f"{toml}: added floor{'s' * (len(added) > 1)} {', '.join(map(repr, added))} at its end "
                          f"(ordinal{'s' * (len(added) > 1)} {', '.join(str(ordinal + k) for k in range(len(added)))});"
                          " every other line as it was")
    new = "\n".join(lines).rstrip("\n") + "\n" + ("\n# added by init --update\n" + "\n".join(body) if body else "")
    try:
        tomllib.loads(new)
    except tomllib.TOMLDecodeError as exc:
        raise VenueError(f"{toml}: init --update would not parse ({exc}): add the floors by hand") from None
    _write(toml, new.rstrip("\n") + "\n", _copies(toml.parent, images))
    return toml


def _floor_scale(toml: Path, floors: list[dict]) -> int | None:
    """The px a cell of the venue's first floor that has grid and crop, as a whole number."""
    for t in floors:
        grid, crop = t.get("grid"), t.get("crop")
        if isinstance(grid, list) and isinstance(crop, list) and len(grid) == 2 and len(crop) == 4:
            try:
                return max(1, round((crop[2] - crop[0]) / grid[1]))
            except (TypeError, ZeroDivisionError):
                return None
    return None


def _set_languages(toml: Path, lines: list[str], langs: list[str]) -> list[str]:
    """venue.toml's lines with its top-level ``languages`` line replaced (added after the
    first line when it has none), said in ``last_notes``."""
    import re
    head = next((i for i, line in enumerate(lines) if line.lstrip().startswith("[")), len(lines))
    at = [i for i in range(head) if re.match(r"\s*languages\s*=", lines[i])]
    try:
        whole = not at or "languages" in tomllib.loads(lines[at[0]])
    except tomllib.TOMLDecodeError:
        whole = False
    if not whole:
        raise VenueError(f"{toml}: line {at[0] + 1}: a languages list over several lines: set --languages by hand")
    new = _languages_line(langs)
    last_notes.append(f"{toml}: line {at[0] + 1 if at else 2}: " + (f"{lines[at[0]].strip()} -> " if at else "added ")
                      + new.split("  ")[0])
    return lines[:at[0]] + [new] + lines[at[0] + 1:] if at else lines[:1] + [new] + lines[1:]


def _check_plans(venue_dir: Path, images) -> None:
    for src in images:
        if not Path(src).is_file():
            raise VenueError(f"{src}: file not found")


def _write(toml: Path, text: str, copies) -> None:
    """The plans copied in (those not there yet), then venue.toml, atomically."""
    toml.parent.mkdir(parents=True, exist_ok=True)
    for src, dst in copies:
        if not dst.exists():
            shutil.copytree(src, dst) if src.is_dir() else shutil.copy2(src, dst)
    atomic_write(toml, text.encode())


def _languages(given: list[str] | None) -> list[str]:
    """``--languages`` as the tool's language files (``ar-SA`` is ar), each known."""
    out = []
    for tag in given or []:
        lang = language_of(tag)
        if lang is None:
            raise VenueError(f"--languages {','.join(given)}: {tag!r} is not a language the tool speaks (have "
                             f"{', '.join(available_languages())})")
        out += [lang] if lang not in out else []
    return out


def _languages_line(langs: list[str], note: str = "") -> str:
    return (f"languages = {json.dumps(langs, ensure_ascii=False)}        # any of {' '.join(available_languages())}"
            + note)


def _cell_px(cell_size_m: float, px_per_m: float | None) -> int:
    cell_px = round(cell_size_m * px_per_m) if px_per_m else DEFAULT_CELL_PX
    if cell_px < 1:
        raise VenueError(f"--px-per-m {px_per_m}: a {cell_size_m:g} m cell would be under one pixel")
    return cell_px


def _scale(cell_px: int, cell_size_m: float, px_per_m: float | None) -> str:
    """The scale's comment in venue.toml; an assumed scale is also said (``last_notes``)."""
    if px_per_m:
        return f"# {cell_px} px of the plans are {cell_size_m:g} m (--px-per-m {px_per_m:g})"
    last_notes.append(f"assuming {cell_px / cell_size_m:g} px a metre ({cell_px} px a {cell_size_m:g} m cell); "
                      "measure a known length on the plan and pass --px-per-m")
    return (f"# ASSUMED: {cell_px} px of the plans are {cell_size_m:g} m. Measure a known length on the plan "
            "and set grid and crop (or --px-per-m) to match")


last_report: dict = {}                 # what the last init of a model source read (``sources.report``)
last_notes: list[str] = []             # what the last init chose or assumed, one line each


def _model_toml(name: str, source: str, path: Path, cell_size_m: float, options: dict,
                langs: list[str]) -> tuple[list, list]:
    """venue.toml's head and body for a model source: its title, the languages (``langs``,
    else English and the languages of its names the tool speaks), the source, its [import]
    options, and examples."""
    allowed = sources.options_of(source)
    for key in options:
        if key not in allowed:
            raise VenueError(f"--{key.replace('_', '-')}: not an option of {source} (have "
                             f"{', '.join(allowed)})")
    given = {k: options.get(k, d) for k, (_, d, _) in allowed.items()}
    model = sources.read(source, path, given)
    spoken = langs or ["en"] + sorted({lang for tag in model.languages if (lang := language_of(tag))} - {"en"})
    parts = convert.venue_parts(model, (cell_size_m, cell_size_m), given["door_width_m"], tuple(spoken))
    last_report.clear()
    last_report.update(parts.report, title=model.title, source=source, path=str(path), plane=model.plane,
                       languages=list(model.languages))
    others = ", ".join(t for t in model.languages if not language_of(t))
    credit = getattr(sources.reader(source), "ATTRIBUTION", "")     # what the format's licence asks the page to say
    head = [f"name = {_toml(name)}", f"title = {_toml(model.title or name)}",
            *([f"attribution = {_toml(credit)}"] if credit else []), f"cell_size_m = {cell_size_m:g}",
            _languages_line(spoken, f"; names in {others} are kept for search" if others else "")]
    body = [f"source = {_toml(source)}", f"{source} = {_toml(path.name)}", ""]
    body += ["[import]" if options else "# [import]"]
    body += [("" if k in options else "# ") + f"{k} = {json.dumps(v)}{' ' * max(1, 22 - len(k) - len(json.dumps(v)))}"
             f"# {allowed[k][2]}" for k, v in given.items()]
    body += ["", f"# floors, POIs and portals come from the {source} source; rename or add them here, e.g.",
             f'# [[floors]]\n# id = "{parts.floors[0].id}"\n# name = "Ground Floor"', "",
             "# two buildings the source does not join, joined by hand (a footbridge):",
             '# [[links]]\n# id = "bridge"\n# between = ["<a POI id>", "<a POI id of the other building>"]\n'
             "# cost_m = 120", "", EXAMPLES]
    return head, body


def _check_args(toml: Path, venue_dir: Path, images, imdf, cell_size_m: float, px_per_m: float | None) -> None:
    if toml.exists():
        raise VenueError(f"{toml}: already exists: init writes a new venue; `init --update` adds the plans given "
                         "as new floors (and --languages) to it, keeping every edit")
    if bool(images) == bool(imdf):
        raise VenueError(f"{venue_dir}: give --image (one per floor, lowest first) or a model source (--imdf or "
                         "--osm), not several or none")
    if not 0.05 <= cell_size_m <= 10:
        raise VenueError(f"--cell-size {cell_size_m}: expected 0.05 to 10 metres per cell")
    if px_per_m is not None and not (math.isfinite(px_per_m) and 0 < px_per_m <= 10000):
        raise VenueError(f"--px-per-m {px_per_m}: expected a positive number of plan pixels per metre")
    for src in images or [imdf]:
        if not Path(src).is_file() and not (not images and Path(src).is_dir()):
            raise VenueError(f"{src}: file not found")


def _plans(images, cell_px: int, cell_size_m: float, ordinal: int, taken: list[str]) -> tuple[list, list, list]:
    """The [[floors]] of the plans (ids after those ``taken``, ordinals from ``ordinal``), each
    with the ``ink_below`` its histogram suggests (said in ``last_notes``); two free spots of
    the first plan (a first POI, an example's); and per floor (id, a free spot between those
    two) for the example stairs."""
    body, grids, ids = [], [], [t.lower() for t in taken]
    for k, src in enumerate(images):
        w, h = imagesize.get(str(src))
        if w <= 0 or h <= 0:
            raise VenueError(f"{src}: not a readable image (PNG, JPEG, BMP, TIFF or WebP)")
        rows, cols = h // cell_px, w // cell_px
        if rows < 2 or cols < 2:
            raise VenueError(f"{src}: {w} x {h} px is too small for cells of {cell_px} px")
        fid = next(f"L{n}" for n in range(ordinal + k, ordinal + k + len(ids) + 2) if f"l{n}" not in ids)
        ids.append(fid.lower())
        image = read_gray(Path(src), f"--image {src}")
        ink, why = choose_ink_below(image)
        last_notes.append(f"{src}: floor '{fid}': ink_below = {ink} ({why})")
        body += ["[[floors]]", f'id = "{fid}"', f'name = "Floor {ordinal + k}"', f"image = {_toml(Path(src).name)}",
                 f"grid = [{rows}, {cols}]                # square cells of {cell_px} px = {cell_size_m:g} m",
                 f"crop = [0, 0, {cols * cell_px}, {rows * cell_px}]",
                 f"ink_below = {ink}".ljust(35) + f"# darker pixels are walls (init: {why})",
                 'rule = "majority"                  # or "any" for plans drawn with 1-px lines',
                 f"ordinal = {ordinal + k}", ""]
        grids.append((fid, src, image, (rows, cols), ink))
    first = _free_spots(grids[0], cell_px, None)
    middle = [(a + b) / 2 for a, b in zip(*first)]
    return body, first, [(g[0], _free_spots(g, cell_px, middle)[0]) for g in grids]


def _first_pois(first, ends) -> list[str]:
    """A first POI (a kiosk) on the first plan's free spot, and examples on the plans."""
    (x, y), poi = first
    return ["[[pois]]", 'id = "start"', 'name = "Entrance"            # rename it, move it (px = [x, y] on the plan)',
            f'floor = "{ends[0][0]}"', f"px = [{x}, {y}]", "kiosk = true", "",
            "# a venue routes between at least two POIs: add the next one, e.g.", _examples(poi, ends)]


def _examples(poi, ends) -> str:
    """EXAMPLES with the POI at ``poi`` and the stairs at each floor's spot (``ends``: (floor
    id, [x, y]); a second end on the first floor again when there is one floor)."""
    stops = ends if len(ends) > 1 else ends + [("L1", ends[0][1])]
    stairs = ", ".join(f'["{fid}", {x}, {y}]' for fid, (x, y) in stops[:2])
    return (EXAMPLES.replace('# floor = "L0"', f'# floor = "{ends[0][0]}"')
            .replace("# px = [420, 310]   ", f"# px = [{poi[0]}, {poi[1]}]".ljust(20))
            .replace('# px = [["L0", 200, 120], ["L1", 200, 120]]', f"# px = [{stairs}]"
                     + ("     # once there is a floor L1" if len(ends) == 1 else "")))


def _copies(venue_dir: Path, sources) -> list[tuple[Path, Path]]:
    """(plan, where init copies it) for each plan (or source) not already in the folder;
    refuses names two plans share and files it would overwrite."""
    copies = [(Path(src), venue_dir / Path(src).name) for src in sources
              if Path(src).resolve() != (venue_dir / Path(src).name).resolve()]
    seen = {}
    for src, dst in copies:                              # one plan for several floors: copied once
        if dst.name in seen and (seen[dst.name].resolve() == src.resolve() or src.is_file() and
                                 seen[dst.name].read_bytes() == src.read_bytes()):
            continue
        if dst.name in seen:
            raise VenueError(f"{src}: another plan has the name {dst.name!r}: rename one (init copies them into "
                             f"{venue_dir})")
        seen[dst.name] = src
        same = dst.is_dir() and src.is_dir() and _same_tree(src, dst) or dst.is_file() and src.is_file() and \
            dst.read_bytes() == src.read_bytes()
        if (dst.exists() or dst.is_symlink()) and not same:
            raise VenueError(f"{dst}: already exists and is not {src}: init does not overwrite it (move it away, "
                             "or pass the file that is in the folder)")
    return [(src, venue_dir / name) for name, src in seen.items()]


def _same_tree(a: Path, b: Path) -> bool:
    files = lambda d: {p.relative_to(d): p for p in d.rglob("*") if p.is_file()}
    fa, fb = files(a), files(b)
    return fa.keys() == fb.keys() and all(fa[k].read_bytes() == fb[k].read_bytes() for k in fa)


def _toml(text: str) -> str:
    """``text`` as a TOML basic string (JSON's escapes are TOML's)."""
    return json.dumps(text, ensure_ascii=False)


EXAMPLES = """# [[pois]]
# id = "cafe"
# name = "Café"
# category = "food"
# floor = "L0"
# px = [420, 310]                  # plan pixels [x, y]; or m = [x, y] metres, or cell = [row, col]
#
# [[portals]]
# id = "stairs-1"
# kind = "stairs"                  # stairs | escalator | elevator | ramp
# px = [["L0", 200, 120], ["L1", 200, 120]]
# cost_m = 10"""


def _free_spots(plan, cell_px: int, near=None) -> list:
    """Two free spots (px centres of cells) of a plan's largest free region, on the grid the
    scaffold suggests (gridded as a build grids it, by the default majority rule): the cell
    nearest to ``near`` ([x, y] px; else the plan's middle), and the one furthest from it.
    ``plan``: (floor id, path, image, (rows, cols), ink_below)."""
    import cv2
    fid, src, image, (rows, cols), ink_below = plan
    grid = build_grid(image, FloorSpec(fid, fid, None, (rows, cols), ink_below=ink_below,
                                              crop=(0, 0, cols * cell_px, rows * cell_px)))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(grid.free.astype(np.uint8), connectivity=8)
    if n < 2:
        raise VenueError(f"{src}: the plan has no free cell at ink_below = {ink_below}: is it dark on light?")
    rr, cc = np.nonzero(labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA])))
    ty, tx = (rows / 2, cols / 2) if near is None else (near[1] / cell_px, near[0] / cell_px)
    a = int(np.argmin((rr + 0.5 - ty) ** 2 + (cc + 0.5 - tx) ** 2))
    b = int(np.argmax((rr - rr[a]) ** 2 + (cc - cc[a]) ** 2))
    return [[int(cc[k] * cell_px + cell_px // 2), int(rr[k] * cell_px + cell_px // 2)] for k in (a, b)]
