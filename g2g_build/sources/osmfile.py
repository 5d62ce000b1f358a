"""An OpenStreetMap file (.osm XML or .osm.pbf, read with pyosmium) -> its elements, the
part of it that is the building, and the local plane its metres are in.

Everything here that goes wrong is the file's fault and says so once, naming the file,
the element and the problem (``VenueError``, exit 2): a way that references a node the
file lacks, coordinates out of range, a relation that is its own member, a file over
``limits.MAX_OSM_BYTES`` or ``limits.MAX_OSM_ELEMENTS``, a building spread over more than
``limits.MAX_OSM_EXTENT_M``.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import linemerge, polygonize, unary_union
from shapely.validation import explain_validity

from g2g_build import limits
from g2g_build.errors import VenueError
from g2g_build.sources.plane import Plane
from g2g_build.sources import read_bytes

KIND_NAMES = {"n": "node", "w": "way", "r": "relation"}
NEAR_DEG = 2e-5                      # about 2 m: what lies on a building's outline is in it
MIN_AREA_M2 = 0.01                   # an area smaller than this is none


@dataclass
class Elements:
    """What a file holds: tagged nodes (tags, lon, lat), every way (tags, node refs, the
    nodes' (lon, lat) or None where the file lacks the node), every relation (tags,
    members as (type, ref, role)), and the nodes whose coordinates are out of range."""
    path: Path
    nodes: dict = field(default_factory=dict)
    ways: dict = field(default_factory=dict)
    relations: dict = field(default_factory=dict)
    bad: set = field(default_factory=set)

    def where(self, eid: str) -> str:
        return f"{KIND_NAMES[eid[0]]} {eid[1:]}"

    def fail(self, eid: str, why: str):
        raise VenueError(f"{self.path}: {self.where(eid)}: {why}")


def scan(path: Path) -> Elements:
    """Every element of the file, in one pass (node locations kept by osmium's index)."""
    import osmium
    path = Path(path)
    if not path.is_file():
        raise VenueError(f"{path}: file not found")
    data = read_bytes(path, limits.MAX_OSM_BYTES, "an OSM file (cut the building out first, e.g. osmium extract)")
    els, count = Elements(path), 0
    try:
        for o in osmium.FileProcessor(osmium.io.FileBuffer(data, _format(path))).with_locations():
            count += 1
            if count > limits.MAX_OSM_ELEMENTS:
                raise VenueError(f"{path}: more than {limits.MAX_OSM_ELEMENTS} elements: cut the building out "
                                 "first (e.g. osmium extract)")
            _keep(els, o)
    except VenueError:
        raise
    except Exception as exc:                 # osmium's parse errors (RuntimeError, InvalidLocationError)
        raise VenueError(f"{path}: not a readable OSM file: {exc}") from None
    return els


def _format(path: Path) -> str:
    """osmium's name of the file's format, from its suffixes ("x.osm.pbf": "osm.pbf")."""
    suffixes = [x.lstrip(".") for x in path.suffixes[-2:]]
    return ".".join(suffixes[suffixes.index("osm"):] if "osm" in suffixes else suffixes[-1:]) or "osm"


def _keep(els: Elements, o) -> None:
    if o.is_node():
        if not o.location.valid():
            els.bad.add(o.id)
        elif len(o.tags):
            els.nodes[o.id] = (dict(o.tags), o.location.lon, o.location.lat)
    elif o.is_way():
        els.ways[o.id] = (dict(o.tags), tuple(n.ref for n in o.nodes),
                          tuple((n.lon, n.lat) if n.location.valid() else None for n in o.nodes))
    elif o.is_relation():
        els.relations[o.id] = (dict(o.tags), tuple((m.type, m.ref, m.role) for m in o.members))


def no_relation_loop(els: Elements) -> None:
    """Exit 2 when a relation is its own member, directly or through others."""
    state: dict[int, int] = {}                       # 1: on the path, 2: done
    for start in els.relations:
        if state.get(start):
            continue
        stack = [(start, iter(_sub(els, start)))]
        state[start] = 1
        while stack:
            rid, members = stack[-1]
            nxt = next(members, None)
            if nxt is None:
                state[rid] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                chain = [r for r, _ in stack][[r for r, _ in stack].index(nxt):] + [nxt]
                els.fail(f"r{nxt}", "a relation loop: " + " -> ".join(f"relation {r}" for r in chain)
                         + " (a relation may not be its own member)")
            elif not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, iter(_sub(els, nxt))))


def _sub(els: Elements, rid: int) -> list[int]:
    return [ref for t, ref, _ in els.relations[rid][1] if t == "r" and ref in els.relations]


# ---- geometry in lon/lat ------------------------------------------------------------

def way_coords(els: Elements, wid: int) -> list[tuple[float, float]]:
    """The way's (lon, lat) points; exit 2 naming the way and the node it lacks."""
    tags, refs, coords = els.ways[wid]
    for ref, xy in zip(refs, coords):
        if xy is None:
            why = "has coordinates out of range" if ref in els.bad else "is not in the file"
            els.fail(f"w{wid}", f"references node {ref}, which {why}")
    return list(coords)


def way_line(els: Elements, wid: int) -> LineString:
    pts = way_coords(els, wid)
    if len(pts) < 2:
        els.fail(f"w{wid}", f"has {len(pts)} node: a way needs at least two")
    return LineString(pts)


def way_area(els: Elements, wid: int) -> Polygon:
    """A closed way as a polygon (in lon/lat, not yet checked for validity)."""
    refs, pts = els.ways[wid][1], way_coords(els, wid)
    if len(refs) < 4 or refs[0] != refs[-1]:
        els.fail(f"w{wid}", f"an area must be a closed way of at least 3 nodes (it has {len(refs)} refs, "
                            f"first {refs[0] if refs else None}, last {refs[-1] if refs else None})")
    return Polygon(pts)


def relation_area(els: Elements, rid: int) -> BaseGeometry:
    """A multipolygon relation's area: its outer ways' rings less its inner ways' rings."""
    tags, members = els.relations[rid]
    rings = {"outer": [], "inner": []}
    for t, ref, role in members:
        if t != "w":
            continue
        if ref not in els.ways:
            els.fail(f"r{rid}", f"its member way {ref} is not in the file")
        rings["inner" if role == "inner" else "outer"].append(way_line(els, ref))
    if not rings["outer"]:
        els.fail(f"r{rid}", "a multipolygon without an outer way")
    outer = list(polygonize(linemerge(rings["outer"])))
    if not outer:
        els.fail(f"r{rid}", "its outer ways do not close into a ring")
    area = unary_union(outer)
    inner = list(polygonize(linemerge(rings["inner"]))) if rings["inner"] else []
    return area.difference(unary_union(inner)) if inner else area


def element_area(els: Elements, eid: str) -> BaseGeometry:
    return way_area(els, int(eid[1:])) if eid[0] == "w" else relation_area(els, int(eid[1:]))


def closed(els: Elements, wid: int) -> bool:
    refs = els.ways[wid][1]
    return len(refs) >= 4 and refs[0] == refs[-1]


# ---- which part is the building ---------------------------------------------------------

def selection(els: Elements, building: str, bbox) -> tuple[BaseGeometry | None, str]:
    """The lon/lat area that ``--building`` (a way or multipolygon id: ``123``, ``w123``,
    ``r45``) or ``bbox`` ([west, south, east, north]) picks, with the building's element id
    ("" for a bbox or neither); None when neither is given."""
    if building:
        eid = building_id(els.path, building)
        known = els.ways if eid[0] == "w" else els.relations
        if int(eid[1:]) not in known:
            raise VenueError(f"{els.path}: --building {building}: no such {KIND_NAMES[eid[0]]} in the file")
        return element_area(els, eid).buffer(NEAR_DEG), eid
    if bbox is not None:
        return box(*bbox), ""
    return None, ""


def building_id(path: Path, value) -> str:
    text = str(value).strip().lower().replace("way/", "w").replace("relation/", "r")
    if text.isdigit():
        text = "w" + text
    if len(text) < 2 or text[0] not in "wr" or not text[1:].isdigit():
        raise VenueError(f"{path}: building = {value!r}: expected a way or relation id (123, w123 or r45)")
    return text


def check_bbox(path: Path, bbox) -> tuple[float, float, float, float] | None:
    if bbox is None:
        return None
    try:
        w, s, e, n = (float(x) for x in bbox)
    except (TypeError, ValueError):
        raise VenueError(f"{path}: bbox = {bbox!r}: expected [west, south, east, north] in degrees") from None
    if not (-180 <= w < e <= 180 and -90 <= s < n <= 90):
        raise VenueError(f"{path}: bbox = {list(bbox)!r}: expected west < east in -180..180 and south < north in "
                         "-90..90")
    return w, s, e, n


# ---- the local plane ------------------------------------------------------------------------

def plane_for(points: np.ndarray) -> Plane:
    """The venue's plane (``plane.Plane.around``: a transverse Mercator) centred on the
    median of ``points`` ((N, 2) lon, lat), rounded to 1e-5 degrees so that an edit far from
    the centre leaves it where it was."""
    lon, lat = np.median(points[:, 0]), np.median(points[:, 1])
    return Plane.around(round(float(lon), 5), round(float(lat), 5))


def check_extent(path: Path, where: list[str], geoms: list[BaseGeometry]) -> None:
    """Exit 2 when the venue spans more than ``limits.MAX_OSM_EXTENT_M`` (the plane's origin
    is its median), naming the element farthest from its middle."""
    bounds = np.array([g.bounds for g in geoms], float)
    far = np.where(np.isfinite(bounds).all(axis=1), np.abs(bounds).max(axis=1), np.inf)
    span = max(bounds[:, 2].max() - bounds[:, 0].min(), bounds[:, 3].max() - bounds[:, 1].min())
    if not math.isfinite(span) or span > limits.MAX_OSM_EXTENT_M:
        k = int(np.argmax(far))
        raise VenueError(f"{path}: {where[k]} lies {far[k] / 1000:,.0f} km from the middle of the others: a venue "
                         f"spans at most {limits.MAX_OSM_EXTENT_M:.0f} m (a stray node? or pick the building with "
                         "--building or --bbox)")


def valid_area(path: Path, where: str, geom: BaseGeometry, notes: list) -> BaseGeometry:
    """``geom`` as a valid (Multi)Polygon: repaired (``make_valid``) with a note naming
    the element, or exit 2 when nothing of it is an area."""
    if geom.is_valid and geom.area >= MIN_AREA_M2:
        return geom
    why = explain_validity(geom) if not geom.is_valid else f"{geom.area:.2g} m²: it has no area"
    fixed = shapely.make_valid(geom) if not geom.is_valid else geom
    parts = [g for g in getattr(fixed, "geoms", [fixed]) if isinstance(g, (Polygon, MultiPolygon))]
    fixed = unary_union(parts) if parts else Polygon()
    if fixed.is_empty or fixed.area < MIN_AREA_M2:
        raise VenueError(f"{path}: {where}: the outline cannot be used as an area ({why})")
    notes.append(f"{where}: the outline is not a valid polygon ({why}); repaired, {fixed.area:.1f} m² kept")
    return fixed


VERTEX_KEYS = {"level", "repeat_on", "point:lowest", "point:highest", "check_date", "note", "fixme", "FIXME",
               "source", "created_by", "ele", "height"}


def counted(counter: Counter, tags: dict) -> None:
    """Counts an element left out, by its main tag (not a vertex that only says its
    level: it is part of the ways it is a node of)."""
    if set(tags) <= VERTEX_KEYS:
        return
    for key in ("amenity", "tourism", "shop", "highway", "indoor", "building", "building:part", "type", "barrier"):
        if key in tags:
            counter[f"{key}={tags[key]}"] += 1
            return
    counter["other tagged elements"] += 1
