"""``venues/<name>/venue.toml`` -> VenueSpec, validated up front.

Every error names the file, the field and the value, e.g.
``venues/orio/venue.toml: pois[3].floor = 'L9': no such floor (have 'L0', 'L1')``.
"""

from __future__ import annotations

import difflib
import logging
import math
import re
import tomllib
import unicodedata
from dataclasses import replace
from pathlib import Path

import numpy as np

from g2g_build import limits
from g2g_build.errors import VenueError
from g2g_build.model import PORTAL_KINDS, FloorSpec, Grid, PoiSpec, PortalSpec, VenueSpec

log = logging.getLogger(__name__)

RULES = ("majority", "any", "fraction")
_ID = re.compile(rf"^[A-Za-z0-9][A-Za-z0-9_.:-]{{0,{limits.MAX_ID - 1}}}$")

TOP_KEYS = {"name", "title", "cell_size_m", "public_url", "walking_speed_mps", "step_free_speed_mps",
            "min_segment_m", "landmark_radius_m", "languages", "source", "imdf", "floors",
            "pois", "portals"}
FLOOR_KEYS = {"id", "name", "names", "short_name", "image", "grid", "rule", "threshold", "ink_below", "crop",
              "mask", "ordinal"}
POI_KEYS = {"id", "name", "names", "category", "floor", "cell", "aliases", "kiosk", "snap", "facing"}
PORTAL_KEYS = {"id", "kind", "name", "cells", "one_way", "cost_m", "same_floor"}


class _Checker:
    """Builds error messages that name the file and the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str, value, why: str):
        shown = repr(value) if not isinstance(value, list) else str(value)
        raise VenueError(f"{self.path}: {field} = {shown}: {why}")

    def keys(self, table: dict, allowed: set, where: str):
        for key in table:
            if key not in allowed:
                near = difflib.get_close_matches(key, sorted(allowed), n=1)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                field = f"{where}.{key}" if where else key
                raise VenueError(f"{self.path}: {field}: unknown key{hint}")

    def get(self, table: dict, key: str, where: str, typ, default=None, required=False, limit=limits.MAX_NAME):
        field = f"{where}.{key}" if where else key
        if key not in table:
            if required:
                raise VenueError(f"{self.path}: {field}: missing")
            return default
        value = table[key]
        ok = isinstance(value, typ) and not (typ in (int, float, (int, float)) and isinstance(value, bool))
        if not ok:
            names = typ.__name__ if isinstance(typ, type) else " or ".join(t.__name__ for t in typ)
            self.fail(field, value, f"expected {names}")
        if isinstance(value, str):
            self.text(field, value, limit)
        elif isinstance(value, float) and not math.isfinite(value):
            self.fail(field, value, "expected a finite number")
        return value

    def text(self, field: str, value: str, limit: int = limits.MAX_NAME) -> str:
        """No control characters (a NUL, a newline in a name), at most ``limit`` characters."""
        if len(value) > limit:
            self.fail(field, value[:40] + "…", f"{len(value)} characters: at most {limit}")
        bad = next((ch for ch in value if unicodedata.category(ch) == "Cc"), None)
        if bad is not None:
            self.fail(field, value, f"control character U+{ord(bad):04X}: names are one line of text")
        return value

    def names(self, table: dict, where: str) -> tuple[tuple[str, str], ...]:
        """``names = {en = "First Floor", it = "Primo piano"}``: a name per language."""
        from g2g_build.phrasing import available_languages
        value = self.get(table, "names", where, dict, {})
        for lang, name in value.items():
            if lang not in available_languages():
                self.fail(f"{where}.names.{lang}", name, f"no such language (have {', '.join(available_languages())})")
            if not isinstance(name, str) or not name.strip():
                self.fail(f"{where}.names.{lang}", name, "expected a name")
            self.text(f"{where}.names.{lang}", name)
        return tuple(sorted(value.items()))

    def ident(self, table: dict, where: str) -> str:
        value = self.get(table, "id", where, str, required=True)
        if not _ID.match(value):
            self.fail(f"{where}.id", value, "ids are 1-64 letters, digits, '_', '.', ':' or '-'")
        return value

    def ints(self, value, n: int, field: str) -> tuple[int, ...]:
        if (not isinstance(value, list) or len(value) != n
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            self.fail(field, value, f"expected a list of {n} integers")
        return tuple(value)


def parse_venue(text: str, path: Path, root: Path) -> VenueSpec:
    """Parse and validate a venue.toml.

    Parameters
    ----------
    text : str
        The TOML text.
    path : Path
        How to name the file in messages (``venues/orio/venue.toml``).
    root : Path
        The venue folder; image paths are relative to it.

    Returns
    -------
    VenueSpec
    """
    ck = _Checker(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise VenueError(f"{path}: TOML syntax error: {exc}") from None
    ck.keys(doc, TOP_KEYS, "")
    name = ck.get(doc, "name", "", str, required=True)
    cell = float(ck.get(doc, "cell_size_m", "", (int, float), required=True))
    if not 0.05 <= cell <= 10:
        ck.fail("cell_size_m", cell, "expected 0.05 to 10 metres per cell")
    source = ck.get(doc, "source", "", str, "images")
    if source not in ("images", "imdf"):
        ck.fail("source", source, "expected 'images' or 'imdf'")
    langs = _languages(ck, ck.get(doc, "languages", "", list, ["en", "it"]))
    speeds = {}
    for key, default in (("walking_speed_mps", 1.2), ("step_free_speed_mps", 0.9),
                         ("min_segment_m", 2.0), ("landmark_radius_m", 12.0)):
        speeds[key] = float(ck.get(doc, key, "", (int, float), default))
        if not 0 < speeds[key] < 1000:
            ck.fail(key, speeds[key], "expected a positive number")
    common = dict(name=name, root=root, cell_size_m=cell,
                  public_url=_public_url(ck, ck.get(doc, "public_url", "", str, "", limit=limits.MAX_URL)),
                  title=ck.get(doc, "title", "", str, name), languages=tuple(langs), **speeds)
    if source == "imdf":
        from g2g_build import imdf  # the IMDF importer makes floors, POIs and portals
        rel = ck.get(doc, "imdf", "", str, required=True)
        return check_venue(_overlay(ck, imdf.venue_from_imdf(inside(ck, "imdf", rel, root), common, doc, ck), doc), ck)
    floors = tuple(_floor(ck, t, i, root) for i, t in enumerate(_tables(ck, doc, "floors")))
    if not floors:
        ck.fail("floors", [], "a venue needs at least one [[floors]] table")
    pois = tuple(_poi(ck, t, i) for i, t in enumerate(_tables(ck, doc, "pois")))
    portals = tuple(_portal(ck, t, i) for i, t in enumerate(_tables(ck, doc, "portals")))
    return check_venue(VenueSpec(floors=floors, pois=pois, portals=portals, **common), ck)


OVERLAY_FLOOR_KEYS = {"id", "name", "names", "short_name"}
OVERLAY_POI_KEYS = {"id", "name", "names", "category", "aliases", "kiosk", "facing"}


def _overlay(ck: _Checker, spec: VenueSpec, doc: dict) -> VenueSpec:
    """What venue.toml adds to an IMDF venue: floor names, POIs renamed or made kiosks (by
    id), new POIs (with floor and cell) and portals, checked like those of any venue."""
    floors = {f.id: f for f in spec.floors}
    for i, t in enumerate(_tables(ck, doc, "floors")):
        where = f"floors[{i}]"
        ck.keys(t, OVERLAY_FLOOR_KEYS, where)
        fid = ck.ident(t, where)
        if fid not in floors:
            ck.fail(f"{where}.id", fid, f"no such IMDF level (have {', '.join(map(repr, floors))})")
        f = floors[fid]
        floors[fid] = replace(f, name=ck.get(t, "name", where, str, f.name), names=ck.names(t, where) or f.names,
                              short_name=ck.get(t, "short_name", where, str, f.short_name))
    pois = {p.id: p for p in spec.pois}
    for i, t in enumerate(_tables(ck, doc, "pois")):
        where = f"pois[{i}]"
        pid = ck.ident(t, where)
        if pid not in pois:                       # a new POI, given like any venue's
            pois[pid] = _poi(ck, t, i)
            continue
        ck.keys(t, OVERLAY_POI_KEYS, where)
        p = pois[pid]
        given = _poi(ck, {"floor": p.floor, "cell": list(p.cell), "name": p.name, **t}, i)
        pois[pid] = replace(p, **{k: getattr(given, k) for k in t if k != "id"})
    portals = spec.portals + tuple(_portal(ck, t, i) for i, t in enumerate(_tables(ck, doc, "portals")))
    return replace(spec, floors=tuple(floors.values()), pois=tuple(pois.values()), portals=portals)


def _tables(ck: _Checker, doc: dict, key: str) -> list:
    tables = doc.get(key, [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        ck.fail(key, "...", f"expected [[{key}]] tables")
    return tables


def _floor(ck: _Checker, t: dict, i: int, root: Path) -> FloorSpec:
    where = f"floors[{i}]"
    ck.keys(t, FLOOR_KEYS, where)
    fid = ck.ident(t, where)
    image = inside(ck, f"{where}.image", ck.get(t, "image", where, str, required=True), root)
    rows, cols = ck.ints(ck.get(t, "grid", where, list, required=True), 2, f"{where}.grid")
    if not (2 <= rows <= 8192 and 2 <= cols <= 8192):
        ck.fail(f"{where}.grid", [rows, cols], "rows and cols must be 2 to 8192")
    if rows * cols > limits.MAX_FLOOR_CELLS:
        ck.fail(f"{where}.grid", [rows, cols], f"{rows * cols} cells: at most {limits.MAX_FLOOR_CELLS} a floor")
    rule = ck.get(t, "rule", where, str, "majority")
    if rule not in RULES:
        ck.fail(f"{where}.rule", rule, f"expected one of {', '.join(RULES)}")
    threshold = float(ck.get(t, "threshold", where, (int, float), 0.5 if rule != "any" else 0.0))
    if not 0 <= threshold < 1:
        ck.fail(f"{where}.threshold", threshold, "expected a fraction in [0, 1)")
    crop = t.get("crop")
    if crop is not None:
        crop = ck.ints(crop, 4, f"{where}.crop")
        if crop[0] < 0 or crop[1] < 0 or crop[2] <= crop[0] or crop[3] <= crop[1]:
            ck.fail(f"{where}.crop", list(crop), "expected [x0, y0, x1, y1] with x0 < x1, y0 < y1")
    masks = tuple(ck.ints(m, 4, f"{where}.mask[{j}]")
                  for j, m in enumerate(ck.get(t, "mask", where, list, [])))
    return FloorSpec(id=fid, name=ck.get(t, "name", where, str, fid), names=ck.names(t, where),
                     short_name=ck.get(t, "short_name", where, str, ""), image=image,
                     grid=(rows, cols), rule=rule, threshold=threshold,
                     ink_below=ck.get(t, "ink_below", where, int, 128), crop=crop, masks=masks,
                     ordinal=ck.get(t, "ordinal", where, int, i))


def _poi(ck: _Checker, t: dict, i: int) -> PoiSpec:
    where = f"pois[{i}]"
    ck.keys(t, POI_KEYS, where)
    aliases = ck.get(t, "aliases", where, list, [])
    if not all(isinstance(a, str) for a in aliases):
        ck.fail(f"{where}.aliases", aliases, "expected a list of strings")
    for j, a in enumerate(aliases):
        ck.text(f"{where}.aliases[{j}]", a)
    name = ck.get(t, "name", where, str, required=True)
    if not name.strip():
        ck.fail(f"{where}.name", name, "must not be empty")
    kiosk = ck.get(t, "kiosk", where, bool, False)
    facing = ck.get(t, "facing", where, (int, float))
    if facing is not None and not (kiosk and 0 <= facing < 360):
        ck.fail(f"{where}.facing", facing, "a kiosk's compass bearing in degrees, 0 to 360 (0 = up on the plan)"
                if kiosk else "only a kiosk (kiosk = true) has a facing")
    return PoiSpec(id=ck.ident(t, where), name=name, names=ck.names(t, where),
                   facing=None if facing is None else float(facing),
                   category=ck.get(t, "category", where, str, "other"),
                   floor=ck.get(t, "floor", where, str, required=True),
                   cell=ck.ints(ck.get(t, "cell", where, list, required=True), 2, f"{where}.cell"),
                   aliases=tuple(aliases), kiosk=kiosk,
                   snap=ck.get(t, "snap", where, bool, False))


def _portal(ck: _Checker, t: dict, i: int) -> PortalSpec:
    where = f"portals[{i}]"
    ck.keys(t, PORTAL_KEYS, where)
    kind = ck.get(t, "kind", where, str, required=True)
    if kind not in PORTAL_KINDS:
        ck.fail(f"{where}.kind", kind, f"expected one of {', '.join(PORTAL_KINDS)}")
    raw = ck.get(t, "cells", where, list, required=True)
    cells = []
    for j, c in enumerate(raw):
        if (not isinstance(c, list) or len(c) != 3 or not isinstance(c[0], str)
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in c[1:])):
            ck.fail(f"{where}.cells[{j}]", c, "expected [floor, row, col]")
        if cells and cells[-1] == (c[0], c[1], c[2]):
            ck.fail(f"{where}.cells[{j}]", c, "the same cell as the one before: a portal joins two places")
        cells.append((c[0], c[1], c[2]))
    if len(cells) < 2:
        ck.fail(f"{where}.cells", raw, "a portal joins at least two cells")
    cost = float(ck.get(t, "cost_m", where, (int, float), 10.0))
    if not 0 < cost <= 1000:
        ck.fail(f"{where}.cost_m", cost, "expected a positive number of metres")
    pid = ck.ident(t, where)
    return PortalSpec(id=pid, kind=kind, cells=tuple(cells), one_way=ck.get(t, "one_way", where, bool, False),
                      cost_m=cost, name=ck.get(t, "name", where, str, ""),
                      same_floor=ck.get(t, "same_floor", where, bool, False))


def inside(ck: _Checker, field: str, rel: str, root: Path) -> Path:
    """``root / rel`` as a file that is inside the venue folder once symlinks are resolved."""
    path = Path(root) / rel
    if Path(rel).is_absolute() or ".." in Path(rel).parts:
        ck.fail(field, rel, "must be a path inside the venue folder")
    if not path.is_file():
        ck.fail(field, rel, f"file not found in {root}")
    if not path.resolve().is_relative_to(Path(root).resolve()):
        ck.fail(field, rel, f"resolves to {path.resolve()}, outside the venue folder")
    if path.stat().st_size > limits.MAX_FILE_BYTES:
        ck.fail(field, rel, f"{path.stat().st_size} bytes: at most {limits.MAX_FILE_BYTES}")
    return path


def _languages(ck: _Checker, langs: list) -> tuple[str, ...]:
    """Names of phrase files shipped with the tool (never a path)."""
    from g2g_build.phrasing import available_languages
    have = available_languages()
    if not langs:
        ck.fail("languages", langs, f"expected at least one of {', '.join(map(repr, have))}")
    for j, lang in enumerate(langs):
        if not isinstance(lang, str) or lang not in have:
            ck.fail(f"languages[{j}]", lang, f"no such language (have {', '.join(map(repr, have))})")
    if len(set(langs)) != len(langs):
        ck.fail("languages", langs, "a language is listed twice")
    return tuple(langs)


def _public_url(ck: _Checker, url: str) -> str:
    from urllib.parse import urlsplit
    if not url:
        return url
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.netloc or any(ch.isspace() for ch in url):
        ck.fail("public_url", url, "expected an http:// or https:// address")
    return url


def check_venue(spec: VenueSpec, ck: _Checker) -> VenueSpec:
    """Cross-field checks: counts, unique ids (ignoring case: the ids name files), known
    floors, distinct ordinals, cells inside their grids, portals within one floor only when
    declared. Floors come back in ordinal order."""
    for group, items, most in (("floors", spec.floors, limits.MAX_FLOORS), ("pois", spec.pois, limits.MAX_POIS),
                               ("portals", spec.portals, limits.MAX_PORTALS)):
        if len(items) > most:
            ck.fail(group, f"{len(items)} entries", f"at most {most}")
    if len(spec.pois) < 2:
        ck.fail("pois", f"{len(spec.pois)} entries", "a venue needs at least two [[pois]] to route between")
    cells = sum(f.grid[0] * f.grid[1] for f in spec.floors)
    if cells > limits.MAX_VENUE_CELLS:
        ck.fail("floors", f"{cells} cells", f"at most {limits.MAX_VENUE_CELLS} over all floors")
    ordinals = {}
    for i, f in enumerate(spec.floors):
        if f.ordinal in ordinals:
            ck.fail(f"floors[{i}].ordinal", f.ordinal,
                    f"the same as floors[{ordinals[f.ordinal]}]: floors need distinct ordinals for up and down")
        ordinals[f.ordinal] = i
    spec = replace(spec, floors=tuple(sorted(spec.floors, key=lambda f: f.ordinal)))   # tabs, lists, up/down
    floors = {f.id: f for f in spec.floors}
    ck.text("title", spec.title)
    for group, items in (("floors", spec.floors), ("pois", spec.pois)):      # IMDF names too
        for i, item in enumerate(items):
            ck.text(f"{group}[{i}].name", item.name)
    for group, items in (("floors", spec.floors), ("pois", spec.pois), ("portals", spec.portals)):
        seen = {}
        for i, item in enumerate(items):
            if item.id.lower() in seen:
                ck.fail(f"{group}[{i}].id", item.id, f"duplicate id, ignoring case (also {group}[{seen[item.id.lower()]}])")
            seen[item.id.lower()] = i
    have = ", ".join(repr(f) for f in floors)

    def cell_ok(field, fid, r, c):
        if fid not in floors:
            ck.fail(field, fid, f"no such floor (have {have})")
        rows, cols = floors[fid].grid
        if not (0 <= r < rows and 0 <= c < cols):
            ck.fail(field, [fid, r, c] if field.endswith("]") else [r, c],
                    f"outside floor '{fid}' grid of {rows} x {cols}")

    for i, p in enumerate(spec.pois):
        if p.floor not in floors:
            ck.fail(f"pois[{i}].floor", p.floor, f"no such floor (have {have})")
        cell_ok(f"pois[{i}].cell", p.floor, *p.cell)
    for i, portal in enumerate(spec.portals):
        for j, (fid, r, c) in enumerate(portal.cells):
            cell_ok(f"portals[{i}].cells[{j}]", fid, r, c)
            if j and fid == portal.cells[j - 1][0] and not portal.same_floor:
                ck.fail(f"portals[{i}].cells[{j}]", [fid, r, c],
                        f"'{portal.id}' joins two cells of floor '{fid}': set same_floor = true if it should "
                        "(stairs to a mezzanine drawn on one plan, a lift through a wall)")
    return spec


def place_pois(spec: VenueSpec, grids: dict[str, Grid], path: Path) -> VenueSpec:
    """Check that POIs and portals stand on walkable cells; snap POIs that ask for it.

    A POI with ``snap = true`` in a wall moves to the nearest free cell, with a warning.
    """
    ck = _Checker(path)
    pois = []
    for i, p in enumerate(spec.pois):
        free = grids[p.floor].free
        if free[p.cell]:
            pois.append(p)
            continue
        if not p.snap:
            ck.fail(f"pois[{i}].cell", list(p.cell),
                    f"'{p.id}' is on a blocked cell of floor '{p.floor}' (set snap = true to move it)")
        rr, cc = np.nonzero(free)
        if not len(rr):
            ck.fail(f"pois[{i}].floor", p.floor, "floor has no walkable cell")
        k = int(np.argmin((rr - p.cell[0]) ** 2 + (cc - p.cell[1]) ** 2))
        cell = (int(rr[k]), int(cc[k]))
        log.warning("%s: pois[%d] '%s' snapped from %s to free cell %s", path, i, p.id, list(p.cell), list(cell))
        pois.append(replace(p, cell=cell))
    where = {}
    for i, p in enumerate(pois):
        at = (p.floor, *p.cell)
        if at in where:
            ck.fail(f"pois[{i}].cell", list(p.cell), f"'{p.id}' stands on the cell of pois[{where[at]}] "
                    f"'{pois[where[at]].id}' (after snapping): give each POI its own cell")
        where[at] = i
    for i, portal in enumerate(spec.portals):
        for j, (fid, r, c) in enumerate(portal.cells):
            if not grids[fid].free[r, c]:
                ck.fail(f"portals[{i}].cells[{j}]", [fid, r, c], f"'{portal.id}' is on a blocked cell")
    return replace(spec, pois=tuple(pois))
