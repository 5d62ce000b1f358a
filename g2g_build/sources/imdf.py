"""Apple IMDF -> the indoor model (``source = "imdf"``).

Reads an IMDF archive as Apple's Venue Map Program delivers it: a folder of per-type files
(``unit.geojson``, ``level.geojson``, …, with ``manifest.json``), the same zipped, or one
FeatureCollection whose features carry their ``feature_type``.

- Levels are floors of their building (the first of ``building_ids``); ordinals order the
  levels of a building. Units are spaces: blocked, corridor, open area, a connector's
  footprint or a room by category (``imdf_spec``); openings are doors (a door line's length
  is its width).
- A room is a POI. An occupant's name goes on its anchor's unit and wins over the unit's;
  names are language maps (``name``, ``alt_name`` as search aliases). Amenities are POIs of
  their kind (a restroom amenity inside a restroom unit names that unit's POI instead).
- Connectors: units of category elevator, escalator, stairs (or steps) and ramp stack into one
  connector where their footprints overlap (by half the smaller one's area) on consecutive
  ordinals of one building; amenities of those categories outside such units stack by a
  shared ``correlation_id``. An elevator amenity is also a POI (the kiosk's "nearest lift").
- Said once each, then read on: feature types outside IMDF 1.0 (ignored), properties it does
  not list (a misspelt ``shortName``), categories it does not list, geometry that shapely
  repairs (``make_valid``). Geometry that cannot be used is exit 2 naming the file, the
  feature and the property.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point, shape

from g2g_build.errors import VenueError
from g2g_build.sources import imdf_files, imdf_spec, naming
from g2g_build.sources.model import Building, Connector, IndoorModel, Level, Opening, Poi, Space, Stop
from g2g_build.sources.plane import Plane

log = logging.getLogger(__name__)
OPTIONS: dict = {}                       # [import] options of IMDF beyond the common ones


def read(path: Path, options: dict) -> IndoorModel:
    """The model of an IMDF archive folder, zip or FeatureCollection at ``path``."""
    notes = imdf_files.Notes(path)
    features = imdf_files.features(path, notes)
    by_type = {t: [f for f in features if f.feature_type == t] for t in imdf_files.READ}
    levels_raw = by_type["level"]
    if not levels_raw:
        raise VenueError(f"{path}: no IMDF level features")
    plane = _plane(features, path)
    for f in features:
        f.project(plane, notes)
    buildings, levels = _levels(by_type, notes)
    level_ids = {lv.id for lv in levels}
    spaces = _spaces(by_type["unit"], level_ids, by_type["fixture"])
    openings = tuple(Opening(id=f.id, level=f.props["level_id"], geometry=f.geom, kind="door", where=f.where)
                     for f in by_type["opening"] if f.geom is not None and f.props.get("level_id") in level_ids)
    pois = _pois(by_type, spaces, level_ids, notes)
    connectors = _connectors(by_type, spaces, levels, notes)
    venue = by_type["venue"][0].props if by_type["venue"] else {}
    title_names = _labels(venue.get("name"))
    notes.ignored(features)
    return IndoorModel(source="imdf", path=Path(path), plane=plane.label, title=_default(title_names),
                       titles=title_names, buildings=buildings, levels=levels, spaces=tuple(spaces.values()),
                       openings=openings, connectors=connectors, pois=pois,
                       languages=tuple(sorted({tag for p in pois for tag, _ in p.names} | {t for t, _ in title_names})),
                       notes=tuple(notes.lines), ignored=notes.counts)


# --- features -> records ----------------------------------------------------------------------

def _labels(value) -> tuple[tuple[str, str], ...]:
    """An IMDF LABELS map as (tag, text) pairs (a plain string under tag "")."""
    if isinstance(value, dict):
        return tuple(sorted((str(k), v) for k, v in value.items() if isinstance(v, str) and v.strip()))
    return (("", value),) if isinstance(value, str) and value.strip() else ()


def _default(names) -> str:
    d = dict(names)
    return d.get("en") or d.get("") or (names[0][1] if names else "")


def _plane(features, path) -> Plane:
    """The local plane around the mean of every unit and level vertex."""
    pts = [np.asarray(shapely.get_coordinates(shape(f.raw)), float) for f in features
           if f.feature_type in ("unit", "level") and f.raw and f.raw.get("coordinates")]
    pts = [p for p in pts if len(p)]
    if not pts:
        raise VenueError(f"{path}: no unit or level has a geometry")
    lon0, lat0 = np.concatenate(pts).mean(axis=0)
    return Plane.around(float(lon0), float(lat0))


def _levels(by_type, notes) -> tuple[tuple[Building, ...], tuple[Level, ...]]:
    """Buildings that have levels (in the file's order; levels of none in one of their own)
    and the levels, each in the first of its buildings."""
    feats = {f.id: f for f in by_type["building"]}
    levels, used = [], []
    for f in by_type["level"]:
        ids = [b for b in (f.props.get("building_ids") or []) if isinstance(b, str)]
        bid = next((b for b in ids if b in feats), "")
        if len([b for b in ids if b in feats]) > 1:
            notes.add(f"{f.where}: level in buildings {', '.join(ids)}: read as a level of the first")
        names = _labels(f.props.get("name"))
        levels.append(Level(id=f.id, building=bid, ordinal=f.props["ordinal"], name=_default(names), names=names,
                            short_name=_default(_labels(f.props.get("short_name"))), outline=f.geom))
        if bid not in used:
            used.append(bid)
    venue = by_type["venue"][0].props if by_type["venue"] else {}
    buildings = []
    for f in by_type["building"]:
        if f.id in used:
            names = _labels(f.props.get("name"))
            buildings.append(Building(id=f.id, name=_default(names), names=names))
    if "" in used:
        names = _labels(venue.get("name"))
        buildings.append(Building(id="", name=_default(names), names=names))
    return tuple(buildings), tuple(levels)


def _point(f) -> Point:
    """A feature's display point (some exports keep it as JSON text), else the mean of its
    first ring's vertices."""
    dp = f.props.get("display_point")
    if isinstance(dp, str):
        try:
            dp = json.loads(dp)
        except ValueError:
            dp = None
    if isinstance(dp, dict) and isinstance(dp.get("coordinates"), list) and len(dp["coordinates"]) >= 2:
        try:
            return f.plane.geometry(Point(float(dp["coordinates"][0]), float(dp["coordinates"][1])))
        except (TypeError, ValueError):
            raise VenueError(f"{f.where}.properties.display_point = {str(dp)[:60]!r}: not a point") from None
    ring = np.asarray(shapely.get_coordinates(f.geom.geoms[0].exterior if f.geom.geom_type == "MultiPolygon"
                                              else f.geom.exterior if f.geom.geom_type == "Polygon" else f.geom))
    return Point(ring.mean(axis=0))


def _spaces(units, level_ids, fixtures=()) -> dict:
    """Units as spaces by category; fixtures (furniture, counters, kiosks: what stands in the
    way) as blocked spaces."""
    out = {}
    for f in fixtures:
        if f.geom is not None and f.geom.geom_type in ("Polygon", "MultiPolygon") and f.props.get("level_id") in level_ids:
            out[f.id] = Space(id=f.id, level=f.props["level_id"], kind="blocked", geometry=f.geom,
                              category=str(f.props.get("category") or "fixture").lower(), where=f.where)
    for f in units:
        if f.geom is None or f.props.get("level_id") not in level_ids:
            continue
        cat = str(f.props.get("category") or "unspecified").lower()
        names = _labels(f.props.get("name"))
        out[f.id] = Space(id=f.id, level=f.props["level_id"], kind=imdf_spec.kind_of(cat), geometry=f.geom, category=cat,
                          name=_default(names), names=names, point=_point(f), where=f.where)
    return out


def _pois(by_type, spaces: dict, level_ids, notes) -> tuple[Poi, ...]:
    """A POI per room (named by its first occupant, else by itself), per occupant of a space
    that is no room, and per amenity but connectors (an elevator amenity is one too)."""
    anchors = {f.id: f for f in by_type["anchor"]}
    occupants = {}
    for o in by_type["occupant"]:
        a = anchors.get(o.props.get("anchor_id"))
        unit = a.props.get("unit_id") if a is not None else None
        if unit in spaces:
            occupants.setdefault(unit, []).append(o)
        else:
            notes.count("occupant (no anchor on a unit)", f"{o.where}: occupant whose anchor is on no unit of a level: "
                        "ignored")
    pois, of_unit = [], {}
    for f in by_type["unit"]:
        s, occs = spaces.get(f.id), occupants.get(f.id, [])
        if s is None or (s.kind != "room" and not occs):
            continue
        names = next((_labels(o.props.get("name")) for o in occs if _labels(o.props.get("name"))), ()) or s.names
        category = next((str(o.props.get("category")).lower() for o in occs if o.props.get("category")), s.category)
        aliases = [_default(_labels(o.props.get("name"))) for o in occs[1:]] + [_default(_labels(f.props.get("alt_name")))]
        if names is not s.names:
            aliases.append(s.name)
        point = s.point
        if s.kind != "room" and anchors[occs[0].props["anchor_id"]].raw:
            a = anchors[occs[0].props["anchor_id"]]
            point = a.geom if a.geom is not None and a.geom.geom_type == "Point" else s.point
        of_unit[f.id] = len(pois)
        hours = next((str(o.props["hours"]) for o in occs if isinstance(o.props.get("hours"), str)), "")
        pois.append(Poi(id=f.id, level=s.level, point=point, category=category, name=_default(names), names=names,
                        space=s.id, detail=naming.detail_of(category), aliases=tuple(a for a in aliases if a),
                        hours=hours, where=f.where))
    for f in by_type["amenity"]:
        _amenity(f, spaces, level_ids, pois, of_unit, notes)
    return tuple(pois)


def _amenity(f, spaces, level_ids, pois: list, of_unit: dict, notes) -> None:
    """An amenity's POI, or its name and kind on its room's POI (a restroom amenity in a
    restroom unit); none for stairs, escalators and ramps (they are connectors)."""
    from dataclasses import replace
    cat = str(f.props.get("category") or "unspecified").lower()
    units = [u for u in (f.props.get("unit_ids") or []) if isinstance(u, str) and u in spaces]
    level = spaces[units[0]].level if units else f.props.get("level_id")
    if f.geom is None or f.geom.geom_type != "Point" or level not in level_ids:
        notes.count("amenity (not on a level)", f"{f.where}: amenity without a point on a unit of a level: ignored")
        return
    if cat in ("stairs", "escalator", "ramp", "movingwalkway"):
        return
    names = _labels(f.props.get("name"))
    k = of_unit.get(units[0]) if units else None
    if k is not None and naming.kind_of(cat) and naming.kind_of(cat) == naming.kind_of(pois[k].category):
        if not naming.names_of(dict(pois[k].names) or pois[k].name, pois[k].category) and names:
            pois[k] = replace(pois[k], name=_default(names), names=names)
        return
    alt = _default(_labels(f.props.get("alt_name")))
    hours = f.props.get("hours") if isinstance(f.props.get("hours"), str) else ""
    pois.append(Poi(id=f.id, level=level, point=f.geom, category=cat, name=_default(names), names=names,
                    detail=naming.detail_of(cat), aliases=(alt,) if alt and alt != _default(names) else (),
                    hours=hours, where=f.where))


def _connectors(by_type, spaces: dict, levels, notes) -> tuple[Connector, ...]:
    """Connector units stacked by footprint within each building, then connector amenities
    (outside such units) by their correlation_id."""
    lv = {x.id: x for x in levels}
    order = {x.id: k for k, x in enumerate(sorted(levels, key=lambda x: (x.ordinal, x.id)))}
    units = [s for f in by_type["unit"] for s in [spaces.get(f.id)] if s is not None and s.kind == "shaft"]
    units.sort(key=lambda s: order[s.level])                    # stable: the file's order within a level
    out = []
    for building in dict.fromkeys(lv[s.level].building for s in units):
        mine = [s for s in units if lv[s.level].building == building]
        for chain in _stacks(mine, lv):
            kind = imdf_spec.SHAFTS[chain[0].category]
            out.append(Connector(id=f"stack-{len(out) + 1}", kind=kind, stops=tuple(
                Stop(level=s.level, geometry=s.geometry, point=s.point, where=s.where) for s in chain),
                where=chain[0].where))
    groups = {}
    for f in by_type["amenity"]:
        cat = str(f.props.get("category") or "").lower()
        units_of = [u for u in (f.props.get("unit_ids") or []) if u in spaces]
        in_shaft = any(spaces[u].kind == "shaft" for u in units_of)
        level = spaces[units_of[0]].level if units_of else f.props.get("level_id")
        if cat in imdf_spec.SHAFTS and not in_shaft and f.props.get("correlation_id") and level in lv and f.geom:
            groups.setdefault((imdf_spec.SHAFTS[cat], f.props["correlation_id"]), []).append((lv[level], f))
    for (kind, _), members in groups.items():
        members.sort(key=lambda m: (m[0].ordinal, m[0].id))
        if len({m[0].id for m in members}) >= 2:
            out.append(Connector(id=f"stack-{len(out) + 1}", kind=kind, stops=tuple(
                Stop(level=m[0].id, geometry=m[1].geom, where=m[1].where) for m in members), where=members[0][1].where))
    return tuple(out)


def _stacks(units, lv) -> list[list]:
    """Chains of connector units of one kind whose footprints overlap by half the smaller
    one's area, each on the next ordinal (of those the building's connector units are on)."""
    ordinals = sorted({lv[s.level].ordinal for s in units})
    kind = lambda s: imdf_spec.SHAFTS[s.category]
    used, chains = set(), []
    for i, s in enumerate(units):
        if i in used:
            continue
        chain, cur = [i], s
        while True:
            nxt = next((o for o in ordinals if o > lv[cur.level].ordinal), None)
            match = next((j for j, t in enumerate(units) if j not in used and j not in chain
                          and lv[t.level].ordinal == nxt and kind(t) == kind(cur)
                          and t.geometry.intersection(cur.geometry).area
                          >= 0.5 * min(t.geometry.area, cur.geometry.area)), None)
            if match is None:
                break
            chain.append(match)
            cur = units[match]
        if len(chain) >= 2:
            used.update(chain)
            chains.append([units[j] for j in chain])
    return chains
