"""The indoor model -> what the build takes: floors, POIs placed on cells and portals, for
every format (``source = "imdf" | "osm" | "mlit"`` in venue.toml).

A floor is a (building, level). Each building has one grid frame (``raster.Frame``) over all
its levels. Floors go by building (in the model's order), then by ordinal; their ids are the
level's short name (or ``L<ordinal>``), prefixed with the building's code when the venue has
several buildings ("MAB-2"), and their names then carry the building's ("Main academic
building · Level 2").

POIs are the model's, placed on their level (``cells.place``), numbered ``<floor>-<k>`` in
floor order; named as ``naming`` says. Connectors become portals between the cells of their
stops, links (the model's, and where two buildings' levels of one ordinal touch: at an
opening on both outlines, or where their corridors meet) portals of their kind (a walkway:
step-free, said without up or down).
"""

from __future__ import annotations

import hashlib
import logging
import re
from dataclasses import dataclass, field, replace

import numpy as np
import shapely
import shapely.ops

from g2g_build import limits, sources
from g2g_build.errors import VenueError
from g2g_build.schema import FloorSpec, Grid, PoiSpec, PortalSpec
from g2g_build.sources import cells as cellsmod, naming, OPTIONS, raster
from g2g_build.sources.model import IndoorModel, Link, Stop
from g2g_build.text.phrasing import language_of

log = logging.getLogger(__name__)
RULES = 1                                       # the rasteriser's rules (``raster``): their digest
DEFAULT_COST_M = {"elevator": 20.0, "escalator": 15.0, "stairs": 12.0, "ramp": 15.0, "walkway": 10.0}
DEFAULT_DOOR_WIDTH_M = OPTIONS["door_width_m"][1]     # an opening's width when the source gives none
SEP = " · "


@dataclass(frozen=True)
class Plan:
    """A model level as a floor of the venue."""
    floor: str                          # its FloorSpec id
    level: object                       # model.Level
    building: object                    # model.Building
    frame: raster.Frame


@dataclass(frozen=True)
class Parts:
    floors: tuple
    pois: tuple
    portals: tuple
    categories: tuple                   # (source category, one-tap kind) for VenueSpec.categories
    report: dict = field(default_factory=dict)


def plans(model: IndoorModel, cell_m: tuple[float, float]) -> list[Plan]:
    """The floors of a model, in order, each with its level, building and frame."""
    order = {b.id: k for k, b in enumerate(model.buildings)}
    levels = sorted(model.levels, key=lambda lv: (order.get(lv.building, len(order)), lv.ordinal, lv.id))
    buildings = {b.id: b for b in model.buildings}
    several = len({lv.building for lv in levels}) > 1
    codes, used, out = {}, set(), []
    for lv in levels:
        b = buildings.get(lv.building)
        if lv.building not in codes:
            codes[lv.building] = naming.code(b.name if b else "", codes.values()) or f"B{len(codes) + 1}"
        fid = _ident(lv.short_name or f"L{lv.ordinal}")
        fid = f"{codes[lv.building]}-{fid}" if several else fid
        base, k = fid, 2
        while fid.lower() in used:
            fid, k = f"{base}-{k}", k + 1
        used.add(fid.lower())
        out.append(Plan(fid, lv, b, None))
    frames = {bid: _frame(model, bid, cell_m) for bid in {p.level.building for p in out}}
    return [replace(p, frame=frames[p.level.building]) for p in out]


WORDY_REF = re.compile(r"[^\W\d_]{3,}")   # three letters in a row: a ref that says more than a number
GAP_M = 0.5                             # spaces of one zone this close are one area (IMDF units leave slivers)


def space_zone(model: IndoorModel, cell_m, floor: str, ids: list[str], field: str) -> tuple:
    """The corners, fractional floor cells (row, col), of the area the spaces ``ids`` of
    floor ``floor`` cover together (a zone's ``spaces``): a space is named by its id in the
    source (an IMDF unit's, an OSM way's ``w123``, an MLIT Space's); exit 2 naming ``field``
    for an id the floor does not have, or for spaces that do not touch (one zone each)."""
    plan = next((p for p in plans(model, cell_m) if p.floor == floor), None)
    if plan is None:
        raise VenueError(f"{model.path}: {field}: floor '{floor}' is not a level of the source")
    mine = [s for s in model.spaces if s.level == plan.level.id]
    found = []
    for x in ids:
        hit = [s for s in mine if s.id == x or s.id.split("@")[0] == x]
        if not hit:
            raise VenueError(f"{field} = {x!r}: no space of floor '{floor}' has this id "
                             f"(e.g. {', '.join(repr(s.id) for s in mine[:3])})")
        found += hit
    area = shapely.union_all([s.geometry.buffer(GAP_M / 2) for s in found]).buffer(-GAP_M / 2)
    if area.geom_type != "Polygon":
        raise VenueError(f"{field} = {ids!r}: these spaces do not touch: declare a zone for each part")
    corners = plan.frame.cells(np.asarray(area.exterior.coords)[:-1])
    return tuple((round(float(r), 3), round(float(c), 3)) for r, c in corners)


def _ident(text: str) -> str:
    out = "".join(ch if ch.isascii() and (ch.isalnum() or ch in "_.:-") else "_" for ch in naming.clean(text))
    return out.lstrip("_.:-")[:40] or "L"


def _frame(model: IndoorModel, building: str, cell_m) -> raster.Frame:
    """One building's frame over its levels' outlines and spaces; a building too large is
    bad input."""
    mine = {lv.id for lv in model.levels if lv.building == building}
    geoms = [lv.outline for lv in model.levels if lv.id in mine and lv.outline is not None]
    geoms += [s.geometry for s in model.spaces if s.level in mine]
    if not geoms:
        geoms = [p.point for p in model.pois if p.level in mine] or [shapely.Point(0, 0)]
    frame = raster.Frame.around(shapely.GeometryCollection(geoms).bounds, cell_m)
    (cy, cx), (rows, cols) = cell_m, (frame.rows, frame.cols)
    if max(rows * cy, cols * cx) > limits.MAX_IMDF_EXTENT_M or rows * cols > limits.MAX_FLOOR_CELLS:
        name = next((b.name for b in model.buildings if b.id == building), "") or building
        raise VenueError(f"{model.path}: building {name!r} spans {cols * cx:.0f} x {rows * cy:.0f} m ({rows} x {cols} "
                         f"cells of {cy:g} x {cx:g} m): at most {limits.MAX_IMDF_EXTENT_M:.0f} m and "
                         f"{limits.MAX_FLOOR_CELLS} cells a level (a coordinate far from the rest?)")
    return frame


# --- a level's cells, made again only when what they read changed ---------------------------

_cells: dict = {}          # (model path, cell, level id) -> (digest, cells.LevelCells): one venue's levels


_digests: dict = {}        # (model, level id, door width) -> its digest: the last model's


def level_digest(model: IndoorModel, plan: Plan, door_width_m: float) -> str:
    """A digest of what a level's cells read: its frame, the rules, its outline and every
    record on it, so that an edit of one level leaves the others' grids as they were (made
    once per model read)."""
    key = (id(model), plan.level.id, plan.frame, door_width_m)
    if key not in _digests or _digests[key][0] is not model:
        if any(v[0] is not model for v in _digests.values()):
            _digests.clear()
        _digests[key] = model, _level_digest(model, plan, door_width_m)
    return _digests[key][1]


def _level_digest(model: IndoorModel, plan: Plan, door_width_m: float) -> str:
    h = hashlib.sha256(repr((plan.frame, RULES, door_width_m, plan.level.id, plan.level.ordinal)).encode())
    lid = plan.level.id
    if plan.level.outline is not None:
        h.update(shapely.to_wkb(plan.level.outline))
    for group in (model.spaces, model.openings, model.walls, model.walkways):
        for x in group:
            if x.level == lid:
                h.update(repr((type(x).__name__, getattr(x, "id", ""), getattr(x, "kind", ""),
                               getattr(x, "door_by_side", False), getattr(x, "width_m", 0.0))).encode())
                h.update(shapely.to_wkb(x.geometry))
    return h.hexdigest()[:32]


def level_cells(model: IndoorModel, plan: Plan, door_width_m: float) -> cellsmod.LevelCells:
    digest, key = level_digest(model, plan, door_width_m), (str(model.path), plan.frame.cell, plan.level.id)
    if key not in _cells or _cells[key][0] != digest:
        for other in [k for k in _cells if k[:2] != key[:2]]:          # another venue's
            del _cells[other]
        lid = plan.level.id
        on = lambda items: [x for x in items if x.level == lid]
        _cells[key] = digest, cellsmod.make(plan.frame, plan.level.outline, on(model.spaces), on(model.openings),
                                            on(model.walls), on(model.walkways), door_width_m)
    return _cells[key][1]


def grid(model: IndoorModel, plan: Plan, door_width_m: float) -> Grid:
    free = level_cells(model, plan, door_width_m).free.copy()         # as the conversion made it
    return Grid(floor=plan.floor, free=free, crop=(0, 0, plan.frame.cols, plan.frame.rows), cell_px=(1.0, 1.0))


# --- the venue's floors, POIs and portals -----------------------------------------------------

def venue_parts(model: IndoorModel, cell_m, door_width_m: float, languages) -> Parts:
    """Floors, POIs placed on their cells, and portals of a model."""
    ps = plans(model, cell_m)
    by_level = {p.level.id: p for p in ps}
    floors = tuple(_floor(model, p, len({q.level.building for q in ps}) > 1, languages, cell_m) for p in ps)
    portals = _portals(model, by_level, door_width_m, languages, touching(model, ps))
    reach = _reach(model, ps, portals, door_width_m)
    pois, (left_out, placed), made = _pois(model, ps, door_width_m, languages, reach)
    if not pois:
        raise VenueError(f"{model.path}: no POI could be placed on a walkable cell")
    cats = sorted({(p.category.lower(), naming.kind_of(p.category)) for p in pois if naming.kind_of(p.category)})
    report = {**_report(model, ps, pois, portals, made, left_out), "placed": placed}
    return Parts(floors, tuple(pois), tuple(portals), tuple(cats), report)


def _floor(model, plan: Plan, several: bool, languages, cell_m) -> FloorSpec:
    lv, b = plan.level, plan.building
    level_names = dict(_by_language(lv.names, languages))
    if naming.clean(lv.name):
        name = naming.clean(lv.name.replace("_", " "))
        names = {lang: naming.clean(level_names.get(lang, name).replace("_", " ")) for lang in languages}
    else:                      # a level known by its number only (OSM): "Level 2", "Piano 2"
        number = naming.clean(lv.short_name) or plan.floor
        names = {lang: naming.clean(f"{naming.word('level', lang, space=False)[0]} {number}") for lang in languages}
        name = names.get(languages[0], number) if languages else number
    if several and b is not None:
        b_names = dict(_by_language(b.names, languages))
        bname = naming.clean(b.name) or b.id
        name = f"{bname}{SEP}{name}"
        names = {lang: f"{naming.clean(b_names.get(lang, bname))}{SEP}{text}" for lang, text in names.items()}
    short = naming.clean(lv.short_name)
    if several and short:
        short = f"{plan.floor.rsplit('-', 1)[0]} {short}"
    return FloorSpec(id=plan.floor, name=name, image=None, grid=plan.frame.shape(), rule=model.source, threshold=0.0,
                     ordinal=lv.ordinal, names=tuple(sorted((k, v) for k, v in names.items() if v != name)),
                     short_name=short, building=lv.building if several else "")


def _by_language(names, languages) -> list[tuple[str, str]]:
    """A source's (tag, text) names as (venue language, text): an exact tag first, then by
    language (``phrasing.language_of``), simplified Chinese before traditional."""
    traditional = {"hant", "tw", "hk", "mo"}
    out = {}
    for tag, text in sorted(names, key=lambda kv: (language_of(kv[0]) != kv[0] if kv[0] else True,
                                                   bool(set(kv[0].lower().split("-")) & traditional))):
        lang = language_of(tag) if tag else None
        if lang and lang in languages and lang not in out:
            out[lang] = text
    return sorted(out.items())


def _reach(model: IndoorModel, ps, portals, door_width_m) -> dict:
    """Per floor, the labels of its concourse's regions: the largest, and each a portal stops in."""
    out = {}
    for p in ps:
        lc = level_cells(model, p, door_width_m)
        stops = {int(lc.comp[r, c]) for q in portals for f, r, c in q.cells if f == p.floor}
        out[p.floor] = frozenset(({lc.main} if lc.main > 0 else set()) | stops) - {0}
    return out


def _pois(model: IndoorModel, ps, door_width_m, languages, reach: dict):
    """The POIs of every floor, named (a made-up name numbered among its floor's places of
    its category, placed or not, so a place that loses its door renames no other), placed;
    the names of those left out (no way to the concourse); how many were named by category."""
    spaces = {s.id: s for s in model.spaces}
    todo = [(p, poi, spaces.get(poi.space)) for p in ps for poi in model.pois if poi.level == p.level.id]
    named = [_names(poi, languages) for _, poi, _ in todo]
    unnamed = [k for k, n in enumerate(named) if n is None]
    taken = {(todo[k][0].floor, naming.fold(text)) for k, n in enumerate(named) if n is not None
             for text in (n[0], *(t for _, t in n[1]))}
    made = naming.made_up([(todo[k][0].floor, todo[k][1].category or (todo[k][2].category if todo[k][2] else ""),
                            todo[k][2] is not None) for k in unnamed], languages, taken)
    for k, m in zip(unnamed, made):
        named[k] = _made_names(m, languages)
    pois, left_out, taken, placed = [], [], {}, []
    for (p, poi, space), (name, names, grammar, aliases, real) in zip(todo, named):
        at = cellsmod.place(p.frame, level_cells(model, p, door_width_m), poi.point,
                            space.geometry if space is not None else None, space is not None and space.kind == "room",
                            taken.setdefault(p.floor, set()), reach[p.floor])
        if at is None:
            left_out.append(f"{name} ({p.floor})")
            continue
        pois.append(PoiSpec(id=f"{p.floor}-{len(pois)}", name=name, names=names, grammar=grammar,
                            category=(poi.category or (space.category if space else "") or "other")[:limits.MAX_NAME],
                            floor=p.floor, cell=at[0], anchor=at[1], aliases=aliases, landmark=real,
                            hours=poi.hours or (space.hours if space is not None else "")))
        placed.append(poi.id)
    if left_out:
        log.warning("%s: %d places have no way to their level's concourse (no door, or walled in) and are left out: "
                    "%s", model.path, len(left_out), ", ".join(left_out[:8]) + (" ..." if len(left_out) > 8 else ""))
    return pois, (left_out, placed), sum(not p.landmark for p in pois)


def _names(poi, languages):
    """(name, names, grammar, aliases, real) from the source, or None for a place to name by
    its category. A ref alone ("3078") is named by its category and the ref in each language."""
    src = naming.names_of(dict(poi.names) if poi.names else poi.name, poi.category)
    if not src and poi.ref and naming.clean(poi.ref):
        ref = naming.clean(poi.ref)
        words = {lang: naming.word(poi.category, lang, bool(poi.space)) for lang in languages}
        if WORDY_REF.search(ref):                 # a ref that is a word ("Aufzug1", "Nord-Ost") is its name
            words = {lang: ("", None) for lang in languages}
        src = tuple(sorted((lang, f"{w} {ref}" if w else ref) for lang, (w, _) in words.items()))
    if not src:
        return None
    by_lang = dict(_by_language(src, languages))
    default = by_lang.get(languages[0]) or by_lang.get("en") or dict(src).get("") or src[0][1]
    names = tuple(sorted((lang, text) for lang, text in by_lang.items() if text != default))
    others = [text for tag, text in src if text not in by_lang.values() and text != default and
              not (tag and language_of(tag) in languages)]
    aliases = tuple(dict.fromkeys([*others, *(naming.clean(a) for a in poi.aliases if naming.clean(a))]))
    return default, names, (), aliases[:20], True


def _made_names(made: dict, languages):
    default = made.get(languages[0]) or made.get("en") or next(iter(made.values()), ("Place", ""))
    names = tuple(sorted((lang, w) for lang, (w, _) in made.items() if w != default[0]))
    grammar = tuple(sorted((lang, g) for lang, (_, g) in made.items() if g))
    return default[0], names, grammar, (), False


def touching(model: IndoorModel, ps) -> tuple:
    """Links where two buildings' levels of one ordinal touch and the model has none between them: at each
    opening of either level within a cell of both outlines (a door from one building into the
    next), and where their corridors or open areas meet (a shared walkway)."""
    joined = {frozenset((x.a.level, x.b.level)) for x in model.links}
    free = lambda lid: [s.geometry for s in model.spaces if s.level == lid and s.kind in ("corridor", "area")]
    out = []
    for i, p in enumerate(ps):
        for q in ps[i + 1:]:
            a, b = p.level, q.level
            if a.building == b.building or a.ordinal != b.ordinal or frozenset((a.id, b.id)) in joined or \
                    a.outline is None or b.outline is None:
                continue
            near = max(p.frame.cell)
            if a.outline.distance(b.outline) > near:
                continue
            points = [o.geometry.centroid for o in model.openings if o.level in (a.id, b.id)
                      and o.geometry.distance(a.outline.boundary) <= near and o.geometry.distance(b.outline.boundary) <= near]
            for fa in free(a.id):
                for fb in free(b.id):
                    if fa.distance(fb) <= near:
                        points.append(shapely.ops.nearest_points(fa, fb)[0])
            kept = []
            for pt in points:
                if all(pt.distance(k) > 2.0 for k in kept):
                    kept.append(pt)
            out += [Link(f"touch-{a.id}-{b.id}-{k}", Stop(a.id, pt, pt), Stop(b.id, pt, pt), cost_m=near)
                    for k, pt in enumerate(kept)]
    return tuple(out)


def _portals(model: IndoorModel, by_level: dict, door_width_m: float, languages, more_links=()) -> list[PortalSpec]:
    """Each connector (of two stops or more on the venue's floors) and each link (the model's
    and ``more_links``) as a portal."""
    out = []
    for c in model.connectors:
        cells = []
        for s in c.stops:
            p = by_level.get(s.level)
            if p is None:
                continue
            lc = level_cells(model, p, door_width_m)
            point = s.point if s.point is not None else s.geometry.centroid
            at = (p.floor, *cellsmod.stop_cell(p.frame, lc, point, s.geometry))
            if not cells or cells[-1] != at:
                cells.append(at)
        if len(cells) >= 2:
            out.append(_portal(c.kind, cells, c.one_way, c.cost_m, c.name, c.names, _nth(out, c.kind), languages))
    for link in (*model.links, *more_links):
        ends = [(by_level.get(s.level), s) for s in (link.a, link.b)]
        if any(p is None for p, _ in ends):
            continue
        cells = [(p.floor, *cellsmod.stop_cell(p.frame, level_cells(model, p, door_width_m),
                                               s.point if s.point is not None else s.geometry.centroid, None))
                 for p, s in ends]
        cost = link.cost_m or max(link.a.geometry.distance(link.b.geometry), min(ends[0][0].frame.cell))
        out.append(_portal(link.kind, cells, link.one_way, cost, link.name, (), _nth(out, link.kind), languages))
    return out


def _nth(portals, kind: str) -> int:
    return sum(p.kind == kind for p in portals)


def _portal(kind, cells, one_way, cost_m, name, names, k, languages) -> PortalSpec:
    words = {lang: naming.word(kind, lang)[0] for lang in languages}
    name = naming.clean(name) or f"{words.get('en') or kind.capitalize()} {k + 1}"
    given = dict(_by_language(names, languages))
    names = tuple(sorted((lang, given.get(lang) or (f"{w} {k + 1}" if w else name)) for lang, w in words.items()))
    same = any(a[0] == b[0] for a, b in zip(cells, cells[1:]))
    return PortalSpec(id=f"{kind}-{k + 1}", kind=kind, cells=tuple(cells), one_way=one_way,
                      cost_m=float(cost_m or DEFAULT_COST_M.get(kind, 10.0)), name=name,
                      names=tuple(x for x in names if x[1] != name), same_floor=same)


def _report(model, ps, pois, portals, made, left_out) -> dict:
    """What a model made: per building its levels, per level its spaces by kind, openings,
    POIs by kind and portal stops by kind; names made up, places left out, what was ignored."""
    kinds = {p.id: naming.kind_of(p.category) or "other" for p in pois}
    levels = []
    for p in ps:
        lid = p.level.id
        count = lambda items, key: _count(key(x) for x in items if getattr(x, "level", None) == lid)
        levels.append({"building": (p.building.name if p.building else "") or p.level.building, "floor": p.floor,
                       "ordinal": p.level.ordinal, "spaces": count(model.spaces, lambda s: s.kind),
                       "openings": sum(o.level == lid for o in model.openings),
                       "pois": _count(kinds[q.id] for q in pois if q.floor == p.floor),
                       "portals": _count(q.kind for q in portals for c in q.cells if c[0] == p.floor)})
    return {"levels": levels, "pois": len(pois), "made_up": made, "left_out": list(left_out),
            "portals": _count(q.kind for q in portals), "ignored": dict(model.ignored), "notes": list(model.notes)}


def _count(keys) -> dict:
    out = {}
    for k in keys:
        out[k] = out.get(k, 0) + 1
    return dict(sorted(out.items()))


# --- what the grid stage and check ask of a venue read from a model ---------------------------

_plans: dict = {}          # (model, cell) -> its plans by floor id: the last venue's


def model_of(spec):
    """The model a venue's floors come from: the one its build parsed (``sources.last_read``)."""
    return sources.last_read(spec.source, spec.source_file, dict(spec.import_options))


def plan_of(spec, floor_id: str) -> tuple[IndoorModel, Plan, float]:
    """(the model, the plan of floor ``floor_id``, the door width) of a venue."""
    model = model_of(spec)
    key = (id(model), spec.cell_m)
    if key not in _plans or _plans[key][0] is not model:
        _plans.clear()
        _plans[key] = model, {p.floor: p for p in plans(model, spec.cell_m)}
    return model, _plans[key][1][floor_id], float(dict(spec.import_options).get("door_width_m", DEFAULT_DOOR_WIDTH_M))


def level_key(spec, floor) -> str:
    """A digest of what floor ``floor``'s grid reads (``level_digest``)."""
    model, plan, door = plan_of(spec, floor.id)
    return level_digest(model, plan, door)


def build_grid(spec, floor) -> Grid:
    model, plan, door = plan_of(spec, floor.id)
    return grid(model, plan, door)


def outlines(spec, floor_id: str) -> dict:
    """What ``check`` draws over a floor's grid: the source's outlines in cell units ((N, 2)
    (row, col) arrays): ``rooms``, other ``spaces``, the level's ``outline``, ``walls``, the
    ``openings`` as their doors were carved, and the spaces entered ``by_side`` (no door of
    their own)."""
    model, plan, door = plan_of(spec, floor_id)
    lid, frame = plan.level.id, plan.frame
    cells = lambda g: [frame.cells(r) for r in raster.rings(g)]
    out = {"outline": cells(plan.level.outline), "rooms": [], "spaces": [], "walls": [], "openings": [], "by_side": []}
    for s in model.spaces:
        if s.level == lid:
            out["rooms" if s.kind == "room" else "spaces"] += cells(s.geometry.boundary)
            out["by_side"] += cells(s.geometry.boundary) if s.door_by_side else []
    out["walls"] = [r for w in model.walls if w.level == lid for r in cells(w.geometry)]
    out["openings"] = [r for g in level_cells(model, plan, door).lines for r in cells(g)]
    return out
