"""``python -m g2g_build check venues/<name>``: validate a venue and grid its floors without
routing any pair (seconds), then draw what the grid became in ``build/<name>/check/``: one PNG
per floor (the plan, the grid over it, connected regions coloured, POIs, kiosks and portals
marked, snapped and cut-off POIs flagged) and an ``index.html`` listing every warning with a
thumbnail, and for each POI that cannot reach the others the region it is stuck in.

Regions are the free cells joined by 8-neighbour steps and by portals (taken both ways: a
one-way escalator still joins its floors); the main region of each building is the one with
the most of its POIs (two buildings nothing joins have one each).
"""

from __future__ import annotations

import logging
import os
import shutil
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from g2g_build import pipeline
from g2g_build.pipeline import stages
from g2g_build.kiosk import site
from g2g_build.sources.images import MID_GREY, choose_ink_below, grey_cells, read_gray
from g2g_build.sources import convert, placement, venue
from g2g_build.sources.checker import MAX_ERRORS
from g2g_build import limits
from g2g_build.disk.inputs import Inputs
from g2g_build.errors import VenueError

log = logging.getLogger(__name__)
MAIN = (60, 170, 60)                                  # BGR: the main region
OTHERS = [(0, 140, 255), (200, 60, 200), (220, 180, 0), (60, 60, 230), (160, 110, 40), (0, 200, 200)]
FREE, BLOCKED, UNKNOWN = (230, 200, 120), (40, 40, 40), (170, 120, 170)   # free in no POI's region; grey unknown
POI, KIOSK, PORTAL, SNAPPED, STUCK = (200, 80, 0), (150, 0, 150), (0, 90, 200), (0, 200, 255), (0, 0, 230)
GREY_SHARE = 0.05             # check warns when more of a floor's walkable cells than this are mid-grey
THUMB_PX = 320


class _Warnings(logging.Handler):
    """Collects the warnings the parse and placement log (snaps, cheap portals, IMDF notes)."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.texts: list[str] = []

    def emit(self, record):
        self.texts.append(record.getMessage())


def check(venue_dir: Path, out: Path = Path("build")) -> dict:
    """Validate and grid ``venue_dir``, write ``out/<name>/check/``; returns what was found:
    {"dir", "floors": [png names], "warnings": [{"text", "floor"}], "stuck": [{"poi", "floor",
    "region", "cells"}], "snapped": [poi ids], "pois": n}. It draws from the first POI (or
    none). A venue that cannot be read raises VenueError (exit 2) and removes the pictures of
    an earlier run; POIs or portals on blocked cells are drawn (ringed red), then raised."""
    venue_dir = Path(venue_dir)
    name = pipeline.venue_name(venue_dir)
    dst = Path(out) / name / "check"
    inputs = Inputs()                                        # every file read once, as a build reads them
    try:
        spec, placed, images, grids, caught, errors, walls = _read(venue_dir, inputs)
    except VenueError:
        shutil.rmtree(dst, ignore_errors=True)               # no picture of an earlier run left stale
        raise
    routable = replace(placed, pois=tuple(p for p in placed.pois if p.id not in walls))
    region_of, sizes = _regions(routable, grids)
    poi_region = {p.id: region_of[p.floor][p.cell] for p in routable.pois}
    mains, counts = _mains(routable, poi_region)
    others = sorted({r for r in poi_region.values() if r not in mains})
    colour = {m: MAIN for m in mains} | {r: OTHERS[i % len(OTHERS)] for i, r in enumerate(others)}
    stuck = [{"poi": p.id, "name": p.name, "floor": p.floor, "region": others.index(poi_region[p.id]) + 1,
              "cells": sizes[poi_region[p.id]], "m2": round(sizes[poi_region[p.id]] * spec.cell_m[0] * spec.cell_m[1]),
              "colour": "#%02x%02x%02x" % colour[poi_region[p.id]][::-1]}
             for p in routable.pois if poi_region[p.id] not in mains]
    snapped = {p.id: (before.cell, p.cell) for before, p in zip(spec.pois, placed.pois) if before.cell != p.cell}
    tmp = dst.with_name("check.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    marks = {"snapped": snapped, "stuck": {s["poi"] for s in stuck}, "walls": walls}
    pngs = [_floor_png(tmp, f, grids[f.id], images.get(f.id),
                       _draw(f, grids[f.id], images.get(f.id), region_of[f.id], colour, placed, marks,
                             _source_lines(spec, f)))
            for f in placed.floors]
    warnings = _warnings(placed, caught.texts, stuck, grids, images)
    errors = [{"text": t, "floor": _floor_named(placed, t)} for t in errors]
    (tmp / "index.html").write_text(site.render(
        site.template_files(venue_dir, inputs), "check.html.j2", title=spec.title, venue=name, floors=pngs, warnings=warnings,
        errors=errors, stuck=stuck, pois=len(placed.pois), main_pois=sum(counts[m] for m in mains),
        regions=len(counts)), "utf-8")
    _swap(tmp, dst)
    if errors:
        raise VenueError("\n".join(e["text"] for e in errors[:MAX_ERRORS])
                         + f"\n(drawn in {dst}/index.html: what is on a blocked cell is ringed red)")
    return {"dir": dst, "floors": [p["png"] for p in pngs], "warnings": warnings, "stuck": stuck,
            "snapped": sorted(snapped), "pois": len(placed.pois)}


def _floor_named(spec, text: str) -> str | None:
    """The floor of the first POI or portal a message names ('id'), if any."""
    floor_of = {p.id: p.floor for p in spec.pois} | {pt.id: pt.cells[0][0] for pt in spec.portals}
    return next((floor_of[k] for k in floor_of if f"'{k}'" in text), None)


def _warnings(spec, texts, stuck, grids, images) -> list[dict]:
    """What check warns of: what the parse and placement logged, POIs cut off, floors whose
    walkable cells are largely mid-grey, and a venue with too few POIs to route."""
    out = [{"text": t, "floor": _floor_named(spec, t), "logged": True} for t in texts]
    out += [{"text": f"{s['poi']} ({s['name']}) cannot reach the other POIs: it is in region {s['region']} "
                     f"of {s['cells']} cells ({s['m2']} m²) on floor '{s['floor']}'", "floor": s["floor"]}
            for s in stuck]
    for f in spec.floors:
        if images.get(f.id) is not None and (text := _grey_warning(f, grids[f.id], images[f.id])):
            out.append({"text": text, "floor": f.id})
    if len(spec.pois) < 2:
        out.append({"text": f"routes need two POIs: the venue has {len(spec.pois)}; add [[pois]] (px = [x, y] "
                            "on a floor's picture: pixels of its plan)", "floor": None})
    return out


def _grey_warning(f, grid, image) -> str | None:
    """The warning for a floor whose walkable cells are more than ``GREY_SHARE`` mid-grey
    (a map's unknown areas): how many, which grey, and the ``ink_below`` that blocks them."""
    free = int(grid.free.sum())
    grey = int((grey_cells(image, grid) & grid.free).sum())
    if not free or grey <= GREY_SHARE * free:
        return None
    x0, y0, x1, y1 = grid.crop
    area = image[y0:y1, x0:x1]
    level = int(np.bincount(area[(area >= f.ink_below) & (area < MID_GREY[1])], minlength=256).argmax())
    chosen, _ = choose_ink_below(image)
    value = chosen if chosen > level else (level + 255) // 2 + 1
    return (f"floor '{f.id}': {grey} of {free} walkable cells are mid-grey on the plan (grey {level}: unknown "
            f"areas of a map?); set ink_below = {value} in its [[floors]] table to make them blocked (it is "
            f"{f.ink_below})")


def _mains(spec, poi_region: dict) -> tuple[set, dict]:
    """The main region of each building (the one with most of its POIs: buildings nothing
    joins each have theirs), and the POIs of every region."""
    building = {f.id: f.building for f in spec.floors}
    counts, per = {}, {}
    for p in spec.pois:
        r = poi_region[p.id]
        counts[r] = counts.get(r, 0) + 1
        per.setdefault(building[p.floor], {}).setdefault(r, 0)
        per[building[p.floor]][r] += 1
    return {max(c, key=lambda r: (c[r], -r)) for c in per.values()}, counts


def _read(venue_dir: Path, inputs: Inputs):
    """(the venue, its POIs placed where they could be, the floor images, the grids, the
    warnings they logged, the placement's errors, the POIs left on blocked cells)."""
    toml = venue_dir / "venue.toml"
    caught = _Warnings()
    root = logging.getLogger("g2g_build")
    root.addHandler(caught)
    try:
        spec = venue.parse_venue(inputs.text(toml, limits.MAX_FILE_BYTES), toml, venue_dir, inputs, min_pois=0)
        site.check_own_templates(venue_dir, inputs)
        images = {f.id: read_gray(f.image, field, inputs.read(f.image, limits.MAX_FILE_BYTES, field))
                  for f in spec.floors if f.image is not None for field in [f"floors '{f.id}'.image"]}
        grids = {f.id: stages.make_grid(spec, f, images.get(f.id)) for f in spec.floors}
        placed, errors, walls = placement.try_place(spec, grids, toml, images)
    finally:
        root.removeHandler(caught)
    return spec, placed, images, grids, caught, errors, walls


def _floor_png(folder: Path, f, grid, image, img) -> dict:
    """A floor's drawing and its thumbnail into ``folder``; its row of the report."""
    png = f"floor-{f.id}.png"
    cv2.imwrite(str(folder / png), img)
    scale = THUMB_PX / max(img.shape[:2])
    thumb = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(folder / f"thumb-{f.id}.png"), thumb)
    return {"id": f.id, "name": f.name, "png": png, "thumb": f"thumb-{f.id}.png",
            "free": int(grid.free.sum()), "cells": int(grid.free.size),
            "unknown": int((grey_cells(image, grid) & ~grid.free).sum()) if image is not None else 0}


def _swap(tmp: Path, dst: Path) -> None:
    """``tmp`` becomes ``dst`` (the previous one removed after)."""
    old = dst.with_name("check.old")
    shutil.rmtree(old, ignore_errors=True)
    if dst.exists():
        os.replace(dst, old)
    os.replace(tmp, dst)
    shutil.rmtree(old, ignore_errors=True)


def _regions(spec, grids):
    """Per floor, each cell's region (-1 where blocked), regions joined across portals; and
    the size in cells of each region."""
    labels, offset = {}, 0
    for f in spec.floors:
        n, lab = cv2.connectedComponents(grids[f.id].free.astype(np.uint8), connectivity=8)
        labels[f.id] = np.where(lab > 0, lab - 1 + offset, -1)
        offset += n - 1
    parent = list(range(offset))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a
    for portal in spec.portals:
        for (fa, ra, ca), (fb, rb, cb) in zip(portal.cells, portal.cells[1:]):
            a, b = labels[fa][ra, ca], labels[fb][rb, cb]
            if a >= 0 and b >= 0:
                parent[find(a)] = find(b)
    root = np.array([find(a) for a in range(offset)], np.int64)
    out = {fid: np.where(lab >= 0, root[np.maximum(lab, 0)], -1) for fid, lab in labels.items()}
    sizes = {}
    for lab in out.values():
        ids, n = np.unique(lab[lab >= 0], return_counts=True)
        for i, k in zip(ids.tolist(), n.tolist()):
            sizes[i] = sizes.get(i, 0) + k
    return out, sizes


def _grid_lines(base, shape, at, size) -> None:
    (rows, cols), (x0, y0, px_x, px_y), (w, h) = shape, at, size
    for r in range(rows + 1):
        y = int(y0 + r * px_y)
        cv2.line(base, (x0, y), (x0 + w, y), (190, 190, 190), 1)
    for c in range(cols + 1):
        x = int(x0 + c * px_x)
        cv2.line(base, (x, y0), (x, y0 + h), (190, 190, 190), 1)


def _source_lines(spec, floor):
    """A model source's outlines of a floor in cells (``sources.convert.outlines``), or None."""
    if floor.image is not None or spec.source_file is None:
        return None
    return convert.outlines(spec, floor.id)


def _draw_source(base, lines, k: float) -> None:
    """The source over the grid: the level's outline and other spaces thin grey, rooms black
    (their walls), walls red, the openings as carved green, and rooms without a door of their
    own (entered along the side they share with a corridor: ``Space.door_by_side``) orange."""
    for key, colour, width in (("outline", (150, 150, 150), 1), ("spaces", (150, 150, 150), 1), ("rooms", (0, 0, 0), 1),
                               ("by_side", (0, 140, 255), 2), ("walls", (0, 0, 200), 2), ("openings", (0, 170, 0), 3)):
        pts = [np.round(r[:, ::-1] * k * 16).astype(np.int32).reshape(-1, 1, 2) for r in lines.get(key, ()) if len(r)]
        if pts:
            cv2.polylines(base, pts, False, colour, width, cv2.LINE_AA, shift=4)


def _tint(grid, image, regions, colour):
    """(rows, cols, 3) colours and (rows, cols) opacities of the cells: blocked dark, unknown
    (blocked mid-grey of the plan) mauve, free pale blue, a POI's region its colour."""
    rows, cols = grid.free.shape
    tint = np.zeros((rows, cols, 3), np.uint8)
    alpha = np.zeros((rows, cols), np.float32)
    tint[grid.free], alpha[grid.free] = FREE, 0.35
    tint[~grid.free], alpha[~grid.free] = BLOCKED, 0.45
    if image is not None:
        unknown = grey_cells(image, grid) & ~grid.free
        tint[unknown], alpha[unknown] = UNKNOWN, 0.75
    for r, c in colour.items():
        sel = regions == r
        tint[sel], alpha[sel] = c, 0.30 if c == MAIN else 0.55
    return tint, alpha


def _draw(f, grid, image, regions, colour, spec, marks, source=None):
    """The plan with the grid over it: cells coloured (``_tint``), grid lines where cells are
    big enough to see, the model source's outlines and openings (a venue read from one),
    then POIs (kiosks square), portals (diamonds), snaps (a yellow line from where the POI
    was), POIs cut off (a red ring) and POIs on blocked cells (a red ring and cross).
    ``marks``: {"snapped": {id: (from, to)}, "stuck": ids, "walls": ids}."""
    rows, cols = grid.free.shape
    if image is None:                                  # a model source: no plan, a white canvas
        k = max(2, 1400 // max(rows, cols))
        base = np.full((rows * k, cols * k, 3), 255, np.uint8)
        x0, y0, px_x, px_y = 0, 0, float(k), float(k)
    else:
        base = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        (x0, y0, _, _), (px_x, px_y) = grid.crop, grid.cell_px
    tint, alpha = _tint(grid, image, regions, colour)
    h, w = int(round(rows * px_y)), int(round(cols * px_x))
    area = base[y0:y0 + h, x0:x0 + w]
    big_t = cv2.resize(tint, (area.shape[1], area.shape[0]), interpolation=cv2.INTER_NEAREST)
    big_a = cv2.resize(alpha, (area.shape[1], area.shape[0]), interpolation=cv2.INTER_NEAREST)[..., None]
    area[:] = (area * (1 - big_a) + big_t * big_a).astype(np.uint8)
    if min(px_x, px_y) >= 4:
        _grid_lines(base, (rows, cols), (x0, y0, px_x, px_y), (w, h))
    if source is not None:
        _draw_source(base, source, px_x)
    at = lambda cell: (int(x0 + (cell[1] + 0.5) * px_x), int(y0 + (cell[0] + 0.5) * px_y))
    rad = max(4, int(min(px_x, px_y)))
    font = max(0.35, min(px_x, px_y) / 12)
    for portal in spec.portals:
        for fid, r, c in portal.cells:
            if fid == f.id:
                x, y = at((r, c))
                pts = np.array([(x, y - rad - 2), (x + rad + 2, y), (x, y + rad + 2), (x - rad - 2, y)], np.int32)
                cv2.fillPoly(base, [pts], PORTAL)
                cv2.putText(base, portal.id, (x + rad + 3, y + rad + 3), cv2.FONT_HERSHEY_SIMPLEX, font, PORTAL, 1,
                            cv2.LINE_AA)
                if not grid.free[r, c]:
                    cv2.circle(base, (x, y), rad + 7, STUCK, 3, cv2.LINE_AA)
    for p in spec.pois:
        if p.floor == f.id:
            _draw_poi(base, p, at, rad, font, marks)
    return base


def _draw_poi(base, p, at, rad: int, font: float, marks: dict) -> None:
    x, y = at(p.cell)
    if p.id in marks["snapped"]:
        cv2.line(base, at(marks["snapped"][p.id][0]), (x, y), SNAPPED, 2, cv2.LINE_AA)
        cv2.circle(base, (x, y), rad + 4, SNAPPED, 2, cv2.LINE_AA)
    if p.kiosk:
        cv2.rectangle(base, (x - rad, y - rad), (x + rad, y + rad), KIOSK, -1)
    else:
        cv2.circle(base, (x, y), rad, POI, -1, cv2.LINE_AA)
    if p.id in marks["stuck"] or p.id in marks["walls"]:
        cv2.circle(base, (x, y), rad + 7, STUCK, 3, cv2.LINE_AA)
    if p.id in marks["walls"]:
        d = rad + 5
        cv2.line(base, (x - d, y - d), (x + d, y + d), STUCK, 2, cv2.LINE_AA)
        cv2.line(base, (x - d, y + d), (x + d, y - d), STUCK, 2, cv2.LINE_AA)
    cv2.putText(base, p.id, (x + rad + 2, y - rad - 2), cv2.FONT_HERSHEY_SIMPLEX, font, (0, 0, 0), 1, cv2.LINE_AA)
