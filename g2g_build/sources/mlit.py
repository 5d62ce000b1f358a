"""Japan's MLIT indoor map data (屋内地図オープンデータ) -> IndoorModel.

A venue is a folder of per-floor layers, one file each, named ``<building>_<floor>[out]_<Layer>``
(``NRT2_3_Space.geojson``, ``Parking_NRT2_B1out_Floor.shp``) as the 階層別屋内地理空間情報
データ仕様書 lays them out, plus the pedestrian network (歩行空間ネットワークデータ,
``*_node`` and ``*_link``, one pair for the venue or one per floor). Files may sit in
sub-folders; GeoJSON and Shapefiles are read alike (``layers``).

What is read (docs/source-mlit.md says the same):

- ``Floor``: the walkable footprint of a level (``Level.outline``). A level is a
  (building, floor): the floors of one building with one short name are one level, so
  ``X_4out`` (the open-air part of 4F) and ``X_0`` when its short name is ``1F屋外`` (the
  ground outside 1F, where the network puts its nodes at ordinal 1) join 4F and 1F.
- ``Space``: by ``category`` (``SPACE_CODES``): shops, offices, toilets, waiting rooms are
  rooms; corridors, concourses and ramps are free; stairs, lifts and escalators are shafts
  (their links in the network are the connectors); ``nonpublic = 1`` is blocked.
- ``Opening``: doors and gates (a line across the outline it opens).
- ``Facility``: points by ``category`` (``FACILITY_CODES``) become POIs.
- The network (``network``): its vertical links are the connectors, its other links
  walkways, and links from one building's level into another's are ``links``.

Ignored, counted in ``IndoorModel.ignored``: Fixture, Drawing, TWSI_Line/TWSI_Point, and any
other layer. Names are Japanese (``[import] language``), with other languages where a
feature has ``name_<lang>``/``name:<lang>`` properties.
"""

from __future__ import annotations

import math
import re
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import pyproj
import shapely
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from g2g_build import limits
from g2g_build.errors import VenueError
from g2g_build.sources import layers as gis, mlit_network, OPTIONS as COMMON
from g2g_build.sources.model import Building, IndoorModel, Level, Opening, Poi, Space

# venue.toml [import] options of this reader: (type, default, what it is)
TREE = True                               # its layers may sit in subfolders (Terminal1/, nw/, …)
MAX_BYTES = limits.MAX_LAYER_BYTES
# the credit the Government of Japan Standard Terms of Use 2.0 ask for, saying the data was modified
ATTRIBUTION = "出典：国土交通省 屋内地図オープンデータを加工して作成 (MLIT indoor map open data, modified)"
OPTIONS = {"crs": (str, "", "the CRS of layer files that state none (\"EPSG:6677\"; a GeoJSON without one is WGS84)"),
           "encoding": (str, "", "of Shapefile attributes (default: the .cpg, else UTF-8, else CP932)"),
           "language": (str, "ja", "the language of the names (BCP 47)")}
READ = ("Floor", "Space", "Opening", "Facility")
NETWORK = ("node", "link")
KNOWN = READ + ("Fixture", "Drawing", "TWSI_Line", "TWSI_Point", "Building", "Site", "Build_Connect",
                "Floor_Connect")
OUTDOOR = "屋外"                     # a short name's mark of the open-air part of a floor ("1F屋外")
FLOOR_OUTDOOR = "2"                  # Floor.category: 1 indoor, 2 outdoor

# Space.category -> (normalised category, model kind). The codes whose meaning the data shows
# (names, the network's links inside them) are marked so; the others as the specification
# lists them. A code not here is read as a room named by its code, with a note.
SPACE_CODES = {
    "B001": ("shop", "room"),
    "B002": ("office", "room"),
    "B004": ("waiting_room", "room"),                  # data: 待合室, 有料待合室
    "B007": ("restroom.male", "room"),                 # data: 男子トイレ
    "B008": ("restroom.female", "room"),               # data: 女子トイレ
    "B009": ("restroom.unisex", "room"),
    "B010": ("restroom", "room"),                      # data: トイレ
    "B011": ("restroom.wheelchair", "room"),           # data: 多目的トイレ
    "B021": ("stairs", "shaft"),                       # data: the network's stairs links
    "B022": ("elevator", "shaft"),                     # data: its elevator links
    "B023": ("escalator", "shaft"),                    # data: its escalator links
    "B024": ("corridor", "corridor"),                  # data: the network runs in each
    "B025": ("ramp", "corridor"),                      # data: its steep (vtcl_slope 2) links
    "B029": ("corridor", "corridor"),                  # data: concourses, the network's main lines
    "B030": ("hall", "corridor"),                      # data: the network runs through
}
# Facility.category -> (normalised category, one-tap kind)
FACILITY_CODES = {
    "F011": ("stairs", ""),                            # data: inside B021 stairs
    "F012": ("elevator", "elevator"),                  # data: inside B022 lifts
    "F013": ("escalator", ""),                         # data: inside B023 escalators
    "F014": ("ramp", ""),                              # data: inside B025 ramps
    "F017": ("entrance", "exit"),                      # data: 出入口, 北口 N3
}
RESTROOM_DETAIL = {"restroom.male": "male", "restroom.female": "female", "restroom.unisex": "unisex",
                   "restroom.wheelchair": "wheelchair"}
AMENITY_ROOMS = {"restroom", "waiting_room"}          # a POI even without a name (named by its kind)
NAME_LANG = re.compile(r"^name[_:]([a-z]{2,3}(?:-[A-Za-z0-9]+)?)$")
GATE_GROUP_M = 20.0                  # door leaves of one name within this are one gate
GATE_FACILITY_M = 30.0               # a Facility of the gate's name within this is the gate's POI
ON_OUTLINE_M = 0.5
CLEAR_M = 3.0                        # a walkway this far from every wall changes no cell


@dataclass
class Notes:
    """What the reader says once each (``IndoorModel.notes``) and what it did not read."""
    lines: list = field(default_factory=list)
    ignored: Counter = field(default_factory=Counter)

    def add(self, line: str) -> None:
        if line not in self.lines:
            self.lines.append(line)


@dataclass(frozen=True, slots=True)
class LayerFile:
    path: Path
    building: str
    token: str                       # the floor in the file name ("3", "B1", "4out"), "" for a venue-wide file
    layer: str                       # "Floor", ..., "node", "link"


def read(path: Path, options: dict | None = None) -> IndoorModel:
    """An MLIT folder as the indoor model.

    Parameters
    ----------
    path : the folder of layer files
    options : venue.toml ``[import]``: ``crs`` (of files that state none), ``encoding`` (of
        Shapefile attributes), ``language`` of the names (default ``"ja"``)

    Returns
    -------
    IndoorModel in the files' plane when it is in metres (EPSG:6677 for Narita), else in a
    transverse Mercator plane centred on the venue.
    """
    folder = Path(path)
    opts = _options(folder, options or {})
    notes = Notes()
    files = _catalogue(folder, notes)
    read_ = {f.path: gis.read_layer(f.path, opts["crs"], opts["encoding"],
                                    "node_id" if f.layer == "node" else "link_id" if f.layer == "link" else "id")
             for f in files}
    plane, read_ = _project(folder, read_)
    by = defaultdict(list)
    for f in files:
        by[f.layer].append((f, read_[f.path]))
    if not by["Floor"]:
        raise VenueError(f"{folder}: no Floor layer (files named <building>_<floor>_Floor.geojson or .shp)")
    buildings, levels, floor_of, ordinals = _levels(folder, by["Floor"], opts["language"], notes)
    spaces = _spaces(by["Space"], floor_of, opts["language"], notes)
    openings = _openings(by["Opening"], floor_of, opts["language"], levels, notes)
    net = mlit_network.read(by["node"], by["link"], levels, ordinals, spaces, notes)
    spaces = _doors(spaces, openings, net.walkways) + _free_floor(levels, spaces)
    pois = _pois(spaces, by["Facility"], openings, floor_of, levels, opts["language"], notes)
    return IndoorModel(source="mlit", path=folder, plane=plane, buildings=buildings, levels=levels,
                       spaces=tuple(spaces), openings=tuple(openings), walkways=_needed(net.walkways, levels, spaces),
                       connectors=net.connectors, pois=tuple(pois), links=net.links,
                       languages=_languages(spaces, pois, opts["language"]), notes=tuple(notes.lines),
                       ignored=dict(sorted(notes.ignored.items())))


def _options(folder: Path, options: dict) -> dict:
    extra = sorted(set(options) - set(OPTIONS) - set(COMMON))
    if extra:
        raise VenueError(f"{folder}: [import] {extra[0]!r} is not an MLIT option ({', '.join(OPTIONS)})")
    out = {key: default for key, (_, default, _) in OPTIONS.items()}
    for key in OPTIONS:
        value = options.get(key, out[key])
        if not isinstance(value, str) or len(value) > limits.MAX_NAME or (key == "language" and not value.strip()):
            raise VenueError(f"{folder}: [import] {key} = {value!r}: expected a short text")
        out[key] = value.strip()
    return out


def _parse_name(path: Path) -> LayerFile | None:
    stem = path.stem
    low = stem.lower()
    for net in NETWORK:
        if low == net or low.endswith("_" + net):
            head = stem[: -len(net)].rstrip("_")
            building, _, token = head.rpartition("_")
            return LayerFile(path, building or head, token if building else "", net)
    layer = next((k for k in sorted(KNOWN, key=len, reverse=True) if stem.endswith("_" + k)), None)
    if layer is None:
        return None
    building, _, token = stem[: -len(layer) - 1].rpartition("_")
    return LayerFile(path, building, token, layer) if building and token else None


def _catalogue(folder: Path, notes: Notes) -> list[LayerFile]:
    if not folder.is_dir():
        raise VenueError(f"{folder}: not a folder (--mlit takes the folder of an MLIT venue's layer files)")
    found = sorted(p for p in folder.rglob("*") if p.suffix.lower() in gis.SUFFIXES and p.is_file())
    if len(found) > limits.MAX_LAYER_FILES:
        raise VenueError(f"{folder}: {len(found):,} layer files, more than the {limits.MAX_LAYER_FILES:,} a venue may have")
    seen, out = {}, []
    for p in found:
        f = _parse_name(p)
        if f is None:
            notes.ignored[f"file {p.relative_to(folder)}"] += 1
        elif f.layer not in READ + NETWORK:
            notes.ignored[f"{f.layer} layer files"] += 1
        elif p.with_suffix("").relative_to(folder) in seen:
            notes.add(f"{p.relative_to(folder)}: the same layer as {seen[p.with_suffix('').relative_to(folder)]}; "
                      "that one is read")
        else:
            seen[p.with_suffix("").relative_to(folder)] = p.relative_to(folder)
            out.append(f)
    return out


def _project(folder: Path, layers: dict) -> tuple[str, dict]:
    """(the plane's name, the layers with their geometry in it). The plane is the first
    layer's CRS when that is projected in metres, else a local transverse Mercator."""
    first = next(iter(layers.values()), None)
    if first is None:
        raise VenueError(f"{folder}: no MLIT layer files (.geojson or .shp) in it")
    crs = first.crs
    metric = crs.is_projected and all((a.unit_name or "").startswith("met") for a in crs.axis_info[:2])
    if not metric:
        lon, lat = _centre(layers)
        crs = gis.local_plane(lon, lat)
    label = crs.to_string() if len(crs.to_string()) <= 40 else crs.name
    plane = label if metric else f"tmerc at {lat:.4f} N {lon:.4f} E"
    out = {}
    for path, layer in layers.items():
        tr = None if layer.crs == crs else pyproj.Transformer.from_crs(layer.crs, crs, always_xy=True)
        feats = tuple(gis.Feature(f.props, gis.to_plane(f.geometry, tr), f.where) for f in layer.features)
        out[path] = gis.Layer(path, crs, feats)
        mlit_network.check_latlon(out[path])
    _extent(folder, out)
    return plane, out


def _centre(layers: dict) -> tuple[float, float]:
    for layer in layers.values():
        tr = pyproj.Transformer.from_crs(layer.crs, gis.WGS84, always_xy=True)
        for f in layer.features:
            if f.geometry is not None and not f.geometry.is_empty:
                c = f.geometry.centroid
                return tr.transform(c.x, c.y)
    raise VenueError("no feature with a geometry in any layer")


def _extent(folder: Path, layers: dict) -> None:
    """Refuse a venue wider than ``MAX_SOURCE_EXTENT_M``, naming the feature farthest from
    the middle of the rest (a stray vertex, a layer in another CRS)."""
    cents = [(f.geometry.centroid, f.where, layer.path) for layer in layers.values() for f in layer.features
             if f.geometry is not None and not f.geometry.is_empty]
    if not cents:
        return
    xs = sorted(c.x for c, _, _ in cents)
    ys = sorted(c.y for c, _, _ in cents)
    mid = Point(xs[len(xs) // 2], ys[len(ys) // 2])
    lim = limits.MAX_SOURCE_EXTENT_M
    x0, y0, x1, y1 = shapely.total_bounds([f.geometry for layer in layers.values() for f in layer.features
                                           if f.geometry is not None])
    if max(x1 - x0, y1 - y0) <= lim:
        return
    far, where, path = max(((mid.distance(c), w, p) for c, w, p in cents), key=lambda t: t[0])
    if far <= lim / 2:                   # a vertex, not a centroid, strays: name the widest feature
        far, where, path = max(((mid.hausdorff_distance(f.geometry), f.where, layer.path)
                                for layer in layers.values() for f in layer.features if f.geometry is not None),
                               key=lambda t: t[0])
    raise VenueError(f"{path.parent}/{where}: lies {far / 1000:,.1f} km from the middle of the venue; "
                     f"a venue is at most {lim / 1000:g} km across (a stray coordinate, or a file in another CRS?)")


def _text(v) -> str:
    return "" if v is None else str(v).strip()


def _names(props: dict, lang: str, keys=("name",)) -> tuple[str, tuple]:
    name = next((_text(props.get(k)) for k in keys if _text(props.get(k))), "")
    names = {lang: name} if name else {}
    for k, v in props.items():
        m = NAME_LANG.match(str(k))
        if m and _text(v):
            names.setdefault(m.group(1), _text(v)[: limits.MAX_NAME])
    return name[: limits.MAX_NAME], tuple(sorted(names.items()))


def _ordinal(props: dict, where: str) -> int:
    try:
        o = float(props.get("ordinal"))
    except (TypeError, ValueError):
        o = math.nan
    if not math.isfinite(o) or o != round(o) or abs(o) > 200:
        raise VenueError(f"{where}: ordinal = {props.get('ordinal')!r}: expected a whole number of floors")
    return int(o)


def _polygonal(geom: BaseGeometry | None, where: str, notes: Notes) -> BaseGeometry:
    """``geom`` as a valid Polygon or MultiPolygon: repaired (make_valid, with a note naming
    it) when it intersects itself, refused when nothing with an area is left."""
    if geom is None or geom.geom_type not in ("Polygon", "MultiPolygon"):
        raise VenueError(f"{where}: geometry is {geom.geom_type if geom is not None else 'missing'}, "
                         "not a Polygon")
    if geom.is_valid and not geom.is_empty:
        return geom
    reason = shapely.is_valid_reason(geom)
    fixed = shapely.make_valid(geom)
    parts = [g for g in getattr(fixed, "geoms", [fixed]) if g.geom_type in ("Polygon", "MultiPolygon")]
    fixed = shapely.union_all(parts) if parts else None
    if fixed is None or fixed.is_empty or fixed.area <= 0:
        raise VenueError(f"{where}: geometry is not valid ({reason}) and make_valid leaves no area")
    notes.add(f"{where}: {reason}; repaired (make_valid)")
    return fixed


def _levels(folder: Path, floors: list, lang: str, notes: Notes):
    """(buildings, levels, {Floor id or (building, file floor): level id}, {level id: the
    ordinals its Floor features give}: a network may put its nodes on either)."""
    groups = defaultdict(list)                          # (building, key) -> [(props, geom, outdoor, where)]
    floor_of = {}
    for f, layer in floors:
        for feat in layer.features:
            key = _text(feat.props.get("short_name")) or f.token.removesuffix("out")
            key = key.removesuffix(OUTDOOR).strip() or key
            outdoor = f.token.endswith("out") or _text(feat.props.get("category")) == FLOOR_OUTDOOR
            groups[(f.building, key)].append((feat, _polygonal(feat.geometry, feat.where, notes), outdoor))
            lid = f"{f.building}_{key}"
            if _text(feat.props.get("id")):
                floor_of[_text(feat.props.get("id"))] = lid
            floor_of.setdefault((f.building, f.token), lid)
    levels, ordinals = [], {}
    for (building, key), items in groups.items():
        indoor = [x for x in items if not x[2]] or items
        ords = {_ordinal(x[0].props, x[0].where) for x in items}
        ordinal = _ordinal(indoor[0][0].props, indoor[0][0].where)
        if len(ords) > 1:
            notes.add(f"{building} {key}: floors of ordinals {sorted(ords)} share the short name {key!r}: "
                      f"one level, ordinal {ordinal} (network nodes of either ordinal are on it)")
        name, names = _names(indoor[0][0].props, lang)
        levels.append(Level(id=f"{building}_{key}", building=building, ordinal=ordinal, name=name, names=names,
                            short_name=key, outline=shapely.union_all([x[1] for x in items])))
        ordinals[levels[-1].id] = ords | {ordinal}
    if len(levels) > limits.MAX_FLOORS:
        raise VenueError(f"{folder}: {len(levels)} levels, more than the {limits.MAX_FLOORS} a venue may have")
    levels.sort(key=lambda lv: (lv.building, lv.ordinal))
    buildings = tuple(Building(id=b, name=b.replace("_", " ")) for b in sorted({lv.building for lv in levels}))
    return buildings, tuple(levels), floor_of, ordinals


def _level_id(f: LayerFile, feat: gis.Feature, floor_of: dict) -> str:
    fid = _text(feat.props.get("floor_id"))
    lid = floor_of.get(fid) or floor_of.get((f.building, f.token))
    if lid is None:
        raise VenueError(f"{f.path.parent}/{feat.where}: floor_id = {fid!r} is no Floor's id, and there is no "
                         f"{f.building}_{f.token}_Floor layer to take its level from")
    return lid


def _spaces(layers: list, floor_of: dict, lang: str, notes: Notes) -> list[Space]:
    out, unknown = [], Counter()
    for f, layer in layers:
        for feat in layer.features:
            code = _text(feat.props.get("category"))
            category, kind = SPACE_CODES.get(code, (code or "space", "room"))
            if code not in SPACE_CODES:
                unknown[code or "(none)"] += 1
            if _text(feat.props.get("nonpublic")) == "1":
                kind = "blocked"
            name, names = _names(feat.props, lang, ("name", "suite"))
            out.append(Space(id=_text(feat.props.get("id")) or feat.where, level=_level_id(f, feat, floor_of),
                             kind=kind, geometry=_polygonal(feat.geometry, feat.where, notes), category=category,
                             name=name, names=names, where=feat.where))
    for code, n in sorted(unknown.items()):
        notes.add(f"Space category {code} ({n}): not a code the reader knows; read as rooms")
    return out


def _openings(layers: list, floor_of: dict, lang: str, levels: tuple, notes: Notes) -> list[Opening]:
    outline = {lv.id: lv.outline.boundary for lv in levels}
    out = []
    for f, layer in layers:
        for feat in layer.features:
            g = feat.geometry
            if g is None or g.geom_type not in ("LineString", "MultiLineString", "Point") or g.is_empty:
                raise VenueError(f"{f.path.parent}/{feat.where}: geometry is "
                                 f"{g.geom_type if g is not None else 'missing'}, not a line across a wall")
            g = _door_line(g)
            lid = _level_id(f, feat, floor_of)
            name, names = _names(feat.props, lang)
            kind = "entrance" if outline[lid].distance(g) <= ON_OUTLINE_M else "door"
            out.append(Opening(id=_text(feat.props.get("id")) or feat.where, level=lid, geometry=g, kind=kind,
                               width_m=round(g.length, 2), name=name, names=names, where=feat.where))
    return out


def _door_line(g: BaseGeometry) -> BaseGeometry:
    """An opening's line as one straight line across its wall: a line drawn there and back
    (A-B-A, as some files have) or in pieces is the segment between its two points farthest
    apart; a line of no length is the point it is at."""
    from shapely.geometry import LineString
    pts = shapely.get_coordinates(g)
    if g.geom_type == "Point" or len(pts) < 2:
        return g
    if g.geom_type == "LineString" and not g.is_closed and len(pts) == 2:
        return g
    d = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
    i, j = divmod(int(d.argmax()), len(pts))
    return Point(pts[0]) if d[i, j] == 0 else LineString([pts[i], pts[j]])


def _doors(spaces: list[Space], openings: list[Opening], walkways: tuple) -> list[Space]:
    """Rooms without an opening on their outline and no network link across it are
    entered along the sides they share with free space (``door_by_side``)."""
    def trees(items):
        by = defaultdict(list)
        for x in items:
            by[x.level].append(x.geometry)
        return {lid: shapely.STRtree(gs) for lid, gs in by.items()}
    doors, walks = trees(openings), trees(walkways)
    out = []
    for s in spaces:
        entered = False
        if s.kind == "room":
            edge = s.geometry.boundary
            entered = (s.level in doors and len(doors[s.level].query(edge, predicate="dwithin",
                                                                     distance=ON_OUTLINE_M)) > 0) \
                or (s.level in walks and len(walks[s.level].query(s.geometry, predicate="crosses")) > 0)
        out.append(_replace(s, door_by_side=s.kind == "room" and not entered))
    return out


def _needed(walkways: tuple, levels: tuple, spaces: list[Space]) -> tuple:
    """The walkways that make a cell walkable that is not already: those that come within
    ``CLEAR_M`` of a wall (a room's or blocked space's outline, the level's outline) or leave
    the level. A link along the middle of a concourse changes no cell, and each walkway
    costs the rasteriser a pass over its bounding box."""
    walls = defaultdict(list)
    for s in spaces:
        if s.kind in ("room", "blocked"):
            walls[s.level].append(s.geometry.boundary)
    for lv in levels:
        walls[lv.id].extend(getattr(lv.outline.boundary, "geoms", [lv.outline.boundary]))
    trees = {lid: shapely.STRtree(gs) for lid, gs in walls.items()}
    outline = {lv.id: lv.outline for lv in levels}
    out = []
    for w in walkways:
        tree = trees.get(w.level)
        if tree is None or len(tree.query(w.geometry, predicate="dwithin", distance=CLEAR_M)) \
                or not outline[w.level].contains(w.geometry):
            out.append(w)
    return tuple(out)


def _free_floor(levels: tuple, spaces: list[Space]) -> list[Space]:
    """Each level's floor less its rooms, shafts and blocked spaces, as an open area: the
    free space that a room entered by its side opens onto (MLIT maps concourses as Floor,
    most of it in no Space)."""
    taken = defaultdict(list)
    for s in spaces:
        if s.kind in ("room", "shaft", "blocked"):
            taken[s.level].append(s.geometry)
    out = []
    for lv in levels:
        rest = lv.outline.difference(shapely.union_all(taken[lv.id])) if taken[lv.id] else lv.outline
        rest = shapely.union_all([g for g in getattr(rest, "geoms", [rest]) if g.geom_type == "Polygon"
                                  and g.area > 0.25])
        if not rest.is_empty:
            out.append(Space(id=f"{lv.id}:floor", level=lv.id, kind="area", geometry=shapely.make_valid(rest),
                             category="floor", where=f"{lv.id}: its Floor polygons less its rooms"))
    return out


def _replace(obj, **kw):
    from dataclasses import replace
    return replace(obj, **kw)


def _space_at(trees: dict, level: str, pt: BaseGeometry):
    """The smallest space of ``level`` that holds ``pt`` (None for none)."""
    tree, items = trees.get(level, (None, []))
    if tree is None:
        return None
    hits = [items[i] for i in tree.query(pt, predicate="intersects")]
    return min(hits, key=lambda s: s.geometry.area) if hits else None


def _pois(spaces, facilities, openings, floor_of, levels, lang, notes) -> list[Poi]:
    by_level = defaultdict(list)
    for s in spaces:
        by_level[s.level].append(s)
    trees = {lid: (shapely.STRtree([s.geometry for s in ss]), ss) for lid, ss in by_level.items()}
    pois = _room_pois(spaces, notes) + _shaft_names(_facility_pois(facilities, floor_of, trees, lang, notes), spaces)
    pois += _gate_pois(openings, pois, trees)
    seen, out = Counter(), []
    for p in pois:                                      # ids unique across layers
        seen[p.id] += 1
        out.append(p if seen[p.id] == 1 else _replace(p, id=f"{p.id}-{seen[p.id]}"))
    if len(out) > limits.MAX_POIS:
        raise VenueError(f"{len(out)} POIs, more than the {limits.MAX_POIS} a venue may have")
    return out


def _room_pois(spaces, notes: Notes) -> list[Poi]:
    out, unnamed = [], Counter()
    for s in spaces:
        if s.kind in ("shaft", "blocked"):
            continue
        base = s.category.split(".")[0]
        if not s.name and base not in AMENITY_ROOMS:
            if s.kind == "room":
                unnamed[s.category] += 1
            continue
        out.append(Poi(id=s.id, level=s.level, point=s.geometry.representative_point(), category=s.category,
                       kind="restroom" if base == "restroom" else "", name=s.name, names=s.names, space=s.id,
                       detail=RESTROOM_DETAIL.get(s.category, ""), where=s.where))
    for cat, n in sorted(unnamed.items()):
        notes.add(f"{n} {cat} spaces without a name: rooms, not POIs (no sign names them)")
    return out


def _facility_pois(layers, floor_of, trees, lang, notes: Notes) -> list[Poi]:
    out = []
    for f, layer in layers:
        for feat in layer.features:
            g = feat.geometry
            if g is None or g.is_empty:
                raise VenueError(f"{f.path.parent}/{feat.where}: no geometry (a Facility is a point)")
            pt = g if g.geom_type == "Point" else g.representative_point()
            code = _text(feat.props.get("category"))
            name, names = _names(feat.props, lang)
            if code not in FACILITY_CODES and not name:
                notes.ignored[f"Facility {code or '(no category)'} without a name"] += 1
                continue
            category, kind = FACILITY_CODES.get(code, (code.lower(), ""))
            lid = _level_id(f, feat, floor_of)
            space = _space_at(trees, lid, pt)
            out.append(Poi(id=_text(feat.props.get("id")) or feat.where, level=lid, point=pt, category=category,
                           kind=kind, name=name, names=names, space=space.id if space else "", where=feat.where))
    return out


def _shaft_names(pois: list[Poi], spaces: list[Space]) -> list[Poi]:
    """A named stairwell or lift (a Space) names the Facility POI inside it that has no name."""
    named = {s.id: s for s in spaces if s.kind == "shaft" and s.name}
    return [_replace(p, name=named[p.space].name, names=named[p.space].names)
            if not p.name and p.space in named and named[p.space].category == p.category else p for p in pois]


def _gate_pois(openings, pois, trees) -> list[Poi]:
    """Named openings as POIs (a station's ticket gates, 南口2): the door leaves of one name
    close together are one POI, unless a Facility of that name stands there already."""
    groups = defaultdict(list)
    for o in openings:
        if o.name:
            bucket = groups[(o.level, o.name)]
            near = next((g for g in bucket if g[0].centroid.distance(o.geometry) <= GATE_GROUP_M), None)
            if near is None:
                bucket.append([o.geometry, o])
            else:
                near[0] = shapely.union_all([near[0], o.geometry])
    named = defaultdict(list)
    for p in pois:
        if p.name:
            named[(p.level, _key(p.name))].append(p.point)
    out = []
    for (lid, name), bucket in groups.items():
        for geom, first in bucket:
            pt = geom.centroid
            if any(q.distance(pt) <= GATE_FACILITY_M for q in named[(lid, _key(name))]):
                continue
            space = _space_at(trees, lid, pt)
            out.append(Poi(id=first.id, level=lid, point=pt, category="gate",
                           kind="exit" if first.kind == "entrance" else "", name=name, names=first.names,
                           space=space.id if space and space.kind != "room" else "", where=first.where))
    return out


def _key(name: str) -> str:
    """A name as signs match it: NFKC, no spaces ("北口 3" and "北口3", "ＪＲ" and "JR")."""
    import unicodedata
    return "".join(unicodedata.normalize("NFKC", name).split()).casefold()


def _languages(spaces, pois, lang: str) -> tuple[str, ...]:
    langs = {k for item in list(spaces) + list(pois) for k, _ in item.names}
    return tuple([lang] + sorted(langs - {lang}))
