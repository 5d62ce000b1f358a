"""The second level of the route graph: portal ends joined by hops and by the floors' pieces.

This is OSRM's partition / customize / query with the floors as the cells: ``pieces`` makes
every walk between the nodes of a floor, the overlay joins them by the hops a profile may
use (less any closed portal), and a route is the best chain of pieces and hops (``_overlay``).
Every path between floors passes portal ends, so the overlay's lengths equal a search over
the whole venue (the tests compare the two). Routes are assembled from their pieces on
demand: for the HDF5 tables, ``route`` and ``export`` here, and in the kiosk by ``routes.js``,
which runs the same search over the same numbers.

The layout (who the nodes are) is plain arrays, stored in the HDF5 file, so ``export`` can
rebuild the overlay without the venue's files:

==========  ============  ============================================================
ends        (E, 3) int64  (floor, row, col) of each distinct portal cell, by floor
pe          (PE, 3) int64 (portal, cell index, end) of each portal end, portal by portal
hops        (H, 2) int64  (portal end left, portal end reached), by the end left
hop_cost    (H,) float64  in units of the shorter cell side (at least one cell)
exits       (X, 2) int64  (end, portal kind) of each way out on foot of a portal end
poi_floor   (N,) int64    each POI's floor
==========  ============  ============================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from g2g_build.routing import _overlay
from g2g_build.schema import PORTAL_KINDS, PROFILES, VenueSpec
from g2g_build.routing.search import step_costs
from g2g_build.text.summary import key_of


@dataclass(frozen=True, slots=True, eq=False)
class Layout:
    """The overlay's nodes and hops as arrays (the module docstring's table)."""

    ends: np.ndarray
    pe: np.ndarray
    hops: np.ndarray
    hop_cost: np.ndarray
    exits: np.ndarray
    poi_floor: np.ndarray
    n_floors: int

    FIELDS = ("ends", "pe", "hops", "hop_cost", "exits", "poi_floor")

    def arrays(self) -> dict:
        return {f: getattr(self, f) for f in self.FIELDS}

    @property
    def floor_pois(self) -> list[np.ndarray]:
        return [np.flatnonzero(self.poi_floor == k) for k in range(self.n_floors)]

    @property
    def floor_ends(self) -> list[np.ndarray]:
        return [np.flatnonzero(self.ends[:, 0] == k) for k in range(self.n_floors)]

    @property
    def floor_exits(self) -> list[np.ndarray]:
        floor = self.ends[self.exits[:, 0], 0] if len(self.exits) else np.zeros(0, np.int64)
        return [np.flatnonzero(floor == k) for k in range(self.n_floors)]

    def floor_shape(self, k: int) -> tuple[int, int]:
        """(sources, nodes) of floor k's pieces."""
        pois = int((self.poi_floor == k).sum())
        return pois + len(self.floor_exits[k]), pois + len(self.floor_ends[k])


def make_layout(spec: VenueSpec) -> Layout:
    """The layout of a venue: portal cells become ends (in floor order, then as the portals
    list them), each portal's consecutive cells are joined by a hop (both ways unless
    ``one_way``) costing ``cost_m``, at least one cell, and each end gets one exit per kind of
    portal that arrives there."""
    floors = {f.id: k for k, f in enumerate(spec.floors)}
    seen: dict[tuple, int] = {}
    for p in spec.portals:
        for fl, r, c in p.cells:
            seen.setdefault((floors[fl], r, c), len(seen))
    cells = sorted(seen, key=lambda cell: (cell[0], seen[cell]))
    end = {cell: e for e, cell in enumerate(cells)}
    pe, hops, cost = [], [], []
    for i, p in enumerate(spec.portals):
        first = len(pe)
        pe += [(i, k, end[(floors[fl], r, c)]) for k, (fl, r, c) in enumerate(p.cells)]
        hop = max(p.cost_m / spec.cell_size_m, 1.0)
        for k in range(len(p.cells) - 1):
            for a, b in ((k, k + 1),) if p.one_way else ((k, k + 1), (k + 1, k)):
                hops.append((first + a, first + b))
                cost.append(hop)
    pe = np.array(pe, np.int64).reshape(-1, 3)
    hops = np.array(hops, np.int64).reshape(-1, 2)
    order = np.argsort(pe[hops[:, 0], 2], kind="stable") if len(hops) else np.zeros(0, np.int64)
    kinds = np.array([PORTAL_KINDS.index(p.kind) for p in spec.portals], np.int64)
    arriving = sorted({(int(pe[b, 2]), int(kinds[pe[b, 0]])) for _, b in hops})
    return Layout(ends=np.array(cells, np.int64).reshape(-1, 3), pe=pe, hops=hops[order],
                  hop_cost=np.array(cost, np.float64)[order], exits=np.array(arriving, np.int64).reshape(-1, 2),
                  poi_floor=np.array([floors[p.floor] for p in spec.pois], np.int64), n_floors=len(spec.floors))


@dataclass(frozen=True, slots=True, eq=False)
class Overlay:
    """A venue's routes in the making: its layout as kernel tables and every piece."""

    layout: Layout
    ends: _overlay.Ends
    hops: _overlay.Hops
    ids: _overlay.PieceIds
    lengths: _overlay.Lengths
    pieces: _overlay.Pieces
    portal_kind: np.ndarray        # (portals,) int64
    ordinal: np.ndarray            # (floors,) int64
    dcost: np.ndarray              # (8,) float64: the move costs the lengths are made of


def make_overlay(layout: Layout, floors: list, portal_kind, ordinal, cell_shape) -> Overlay:
    """The overlay from a layout and each floor's ``pieces.FloorPieces`` (in floor order);
    ``portal_kind`` per portal (index in ``PORTAL_KINDS``), ``ordinal`` per floor."""
    E, n = len(layout.ends), len(layout.poi_floor)
    pe_exit = np.full(len(layout.pe), -1, np.int64)
    exit_of = {(int(e), int(k)): x for x, (e, k) in enumerate(layout.exits)}
    for i, (p, _, e) in enumerate(layout.pe):
        pe_exit[i] = exit_of.get((int(e), int(portal_kind[p])), -1)
    floor_ptr = np.searchsorted(layout.ends[:, 0], np.arange(layout.n_floors + 1)).astype(np.int64)
    pe_floor = layout.ends[layout.pe[:, 2], 0] if len(layout.pe) else np.zeros(0, np.int64)
    pe_by_floor = np.argsort(pe_floor, kind="stable").astype(np.int64)
    ends = _overlay.Ends(layout.ends[:, 0].copy(), layout.ends[:, 1].copy(), layout.ends[:, 2].copy(), floor_ptr,
                         layout.pe[:, 2].copy(), pe_exit,
                         np.searchsorted(pe_floor[pe_by_floor], np.arange(layout.n_floors + 1)).astype(np.int64),
                         pe_by_floor)
    hop_from = layout.pe[layout.hops[:, 0], 2] if len(layout.hops) else np.zeros(0, np.int64)
    hops = _overlay.Hops(np.searchsorted(hop_from, np.arange(E + 1)).astype(np.int64), layout.hops[:, 0].copy(),
                         layout.hops[:, 1].copy(), layout.pe[layout.hops[:, 0], 0].copy() if len(layout.hops)
                         else np.zeros(0, np.int64), layout.hop_cost.astype(np.float64))
    poi_row, poi_col = np.zeros(n, np.int64), np.zeros(n, np.int64)
    exit_row, end_col = np.zeros(len(layout.exits), np.int64), np.zeros(E, np.int64)
    base = 0
    floor_of = []
    for k, (pois, fends, fexits) in enumerate(zip(layout.floor_pois, layout.floor_ends, layout.floor_exits)):
        n_src, n_node = layout.floor_shape(k)
        poi_row[pois] = base + np.arange(len(pois)) * n_node
        poi_col[pois] = np.arange(len(pois))
        exit_row[fexits] = base + (len(pois) + np.arange(len(fexits))) * n_node
        end_col[fends] = len(pois) + np.arange(len(fends))
        floor_of.append(np.full(n_src * n_node, k, np.int64))
        base += n_src * n_node
    dcost = step_costs(cell_shape)
    pieces = _join(floors, np.concatenate(floor_of) if floor_of else np.zeros(0, np.int64))
    moves = np.concatenate([f.moves for f in floors]).astype(np.float64) if floors else np.zeros((0, 3))
    length = np.where(moves[:, 0] < 0, np.inf, moves[:, 0] * dcost[0] + moves[:, 1] * dcost[2] + moves[:, 2] * dcost[1])
    turns = np.concatenate([f.turns for f in floors]).astype(np.int64) if floors else np.zeros(0, np.int64)
    return Overlay(layout, ends, hops, _overlay.PieceIds(poi_row, exit_row, poi_col, end_col),
                   _overlay.Lengths(length, turns, layout.poi_floor.astype(np.int64)), pieces,
                   np.asarray(portal_kind, np.int64), np.asarray(ordinal, np.int64), dcost)


def joined_ptr(tables: list, name: str) -> np.ndarray:
    """The pointer array ``name`` of ``tables`` laid one after another: each table's offsets
    moved on by the rows of the tables before it."""
    parts, base = [np.zeros(1, np.int64)], 0
    for t in tables:
        p = getattr(t, name)
        parts.append(p[1:] + base)
        base += int(p[-1])
    return np.concatenate(parts)


def _join(floors: list, floor_of: np.ndarray) -> _overlay.Pieces:
    """Every floor's pieces as one table, piece ids running on from floor to floor."""
    ptr = lambda name: joined_ptr(floors, name)
    cat = lambda name, shape: (np.concatenate([getattr(f, name) for f in floors]) if floors
                               else np.zeros(shape, np.int16))
    return _overlay.Pieces(floor_of, ptr("corner_ptr"), cat("corners", (0, 2)), ptr("point_ptr"), cat("points", (0, 2)),
                           ptr("step_ptr"), cat("steps", (0, 18)).astype(np.int32))


def hop_open(ov: Overlay, portal_ids: list[str], profile: str, closed=()) -> np.ndarray:
    """(H,) bool: the hops a profile may use, less those of the ``closed`` portals."""
    if not len(ov.hops.portal):
        return np.zeros(0, bool)
    allowed = np.array([PORTAL_KINDS[k] in PROFILES[profile] and pid not in closed
                        for k, pid in zip(ov.portal_kind, portal_ids)], bool)
    return allowed[ov.hops.portal]


@dataclass(frozen=True, slots=True, eq=False)
class OriginRoutes:
    """Every route from one origin, target j at slice ``ptr[j]:ptr[j + 1]`` of each table.

    ============  ===============  ==========================================================
    dist          (N,) float64     length in units of the shorter cell side, inf where unreachable
    turns         (N,) int64       direction changes, summed over the pieces
    items         (I,) int64       the chain: piece ids, and hops as -1 - hop (``_overlay.chains``)
    item_ptr      (N+1,) int64     into items
    corner_ptr    (N+1,) int64     into corners
    corners       (K, 3) int16     the search's corner cells (floor, row, col)
    point_ptr     (N+1,) int64     into points
    points        (M, 4) int16     drawn legs: leg number, floor, row, col
    step_ptr      (N+1,) int64     into steps
    steps         (S, NCOL) int32  structured steps, spans within each route
    ============  ===============  ==========================================================
    """

    dist: np.ndarray
    turns: np.ndarray
    items: np.ndarray
    item_ptr: np.ndarray
    corner_ptr: np.ndarray
    corners: np.ndarray
    point_ptr: np.ndarray
    points: np.ndarray
    step_ptr: np.ndarray
    steps: np.ndarray


def origin_routes(ov: Overlay, open_hops: np.ndarray, origin: int) -> OriginRoutes:
    """Every route from POI ``origin`` over the open hops, assembled from its pieces."""
    dist, turns, via, pred, how = _overlay.best_routes(ov.ends, ov.hops, ov.ids, ov.lengths, open_hops, origin)
    items, item_ptr = _overlay.chains(ov.ends, ov.ids, via, pred, how, origin)
    corners, corner_ptr, points, point_ptr, steps, step_ptr = _overlay.assemble(
        ov.pieces, ov.ends, ov.hops, ov.portal_kind, ov.ordinal, items, item_ptr)
    return OriginRoutes(dist=dist, turns=turns, items=items, item_ptr=item_ptr, corner_ptr=corner_ptr, corners=corners,
                        point_ptr=point_ptr, points=points, step_ptr=step_ptr, steps=steps)


def summary_codes(ov: Overlay, items: np.ndarray, item_ptr: np.ndarray) -> np.ndarray:
    """(N,) uint64: a code of each route's summary key, 0 where there is no route."""
    return _overlay.summary_codes(ov.pieces, ov.ends, ov.hops, ov.portal_kind, ov.ordinal, items, item_ptr)


def piece_hashes(ov: Overlay) -> np.ndarray:
    """(P,) uint64: each piece's hash of its floor, drawn points and step rows (``_overlay.piece_hashes``)."""
    return _overlay.piece_hashes(ov.pieces)


def rides(ov: Overlay, portals) -> np.ndarray:
    """(R, 3 + NCOL) int64: every ride a route can take on one portal, from its cell a to its
    cell b (a < b on a one-way portal), with the portal step ``_overlay.assemble`` makes of it:
    (portal, a, b, step row). Their lines go in the phrasebook whether or not a route takes
    them today, so a closure's alternative finds its text written."""
    out = []
    pe = ov.layout.pe
    for i, p in enumerate(portals):
        floors = ov.ends.floor[pe[pe[:, 0] == i, 2]]
        out += [(i, a, b, floors[a], floors[b]) for a in range(len(p.cells)) for b in range(len(p.cells))
                if a != b and not (p.one_way and b < a)]
    out = np.array(out, np.int64).reshape(-1, 5)
    return np.column_stack([out[:, :3], _overlay.ride_steps(out[:, [0, 3, 4]], ov.portal_kind, ov.ordinal)])


@dataclass(frozen=True, slots=True, eq=False)
class Rows:
    """What the HDF5 tables and the summary book need of every route from one origin,
    without assembling them: lengths, turns, the chains, the summary codes, the change
    hashes, and the portals the routes take."""

    dist: np.ndarray
    turns: np.ndarray
    items: np.ndarray
    item_ptr: np.ndarray
    codes: np.ndarray
    hashes: np.ndarray
    portals: np.ndarray        # the portals these routes take, sorted

    def key_of(self, ov: Overlay, j: int) -> tuple:
        """Route j's summary key (assembled on demand: only a new shape needs it)."""
        one = self.items[self.item_ptr[j]:self.item_ptr[j + 1]]
        steps = _overlay.assemble(ov.pieces, ov.ends, ov.hops, ov.portal_kind, ov.ordinal, one,
                                  np.array([0, len(one)], np.int64))[4]
        return key_of(steps)


def rows(ov: Overlay, open_hops: np.ndarray, origin: int, *, piece_hash: np.ndarray | None, cell_size_m: float) -> Rows:
    """``Rows`` of every route from POI ``origin`` over ``open_hops`` (``piece_hash`` from
    ``_overlay.piece_hashes``; None when only the summaries are wanted: no hashes then); the
    kernels release the GIL, so origins run on threads."""
    dist, turns, via, pred, how = _overlay.best_routes(ov.ends, ov.hops, ov.ids, ov.lengths, open_hops, origin)
    items, item_ptr = _overlay.chains(ov.ends, ov.ids, via, pred, how, origin)
    hashes = None
    if piece_hash is not None:
        decimetres = np.where(np.isfinite(dist), np.round(np.round(dist * cell_size_m, 1) * 10), 0).astype(np.int64)
        hashes = _overlay.route_hashes(piece_hash, ov.hops, items, item_ptr, decimetres)
    hops = -1 - items[items < 0]
    return Rows(dist, turns, items, item_ptr, summary_codes(ov, items, item_ptr), hashes,
                np.unique(ov.hops.portal[hops]))
