"""The first level of the route graph: per floor, the pieces between its POIs and portal ends.

For each floor, one search per *source*, restricted to the floor: its POIs (a piece from a
POI starts with the departure) and its *exits*, the ways out on foot from a portal end (one
per kind of portal that arrives there: the piece starts with "Leave the escalator …"). Each
search reaches every *node* of the floor: its POIs (the piece ends with the arrival) and its
portal ends. One set of pieces serves both profiles, which differ only in their hops
(``overlay``). The unit of work is a batch of one floor's sources (``source_batch``), in
this process or on Dask; a floor's pieces are cached by what they are made of, so an edit of
one floor recomputes only that floor's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from g2g_build.routing import _kernels, _pieces
from g2g_build.text import phrasebook
from g2g_build.schema import Grid, VenueSpec
from g2g_build.routing.search import floor_grid
from g2g_build.sources import naming


@dataclass(frozen=True, slots=True, eq=False)
class FloorPieces:
    """Every piece of one floor, piece (source s, node n) at s * T + n of each table.

    ============  ================  ==========================================================
    moves         (S*T, 3) int32    horizontal, vertical, diagonal moves; -1 where unreachable
    turns         (S*T,) int32      direction changes of the search's path
    corner_ptr    (S*T+1,) int64    into corners
    corners       (K, 2) int16      the search's corner cells (row, col)
    point_ptr     (S*T+1,) int64    into points
    points        (M, 2) int16      the drawn leg (row, col)
    step_ptr      (S*T+1,) int64    into steps
    steps         (R, NCOL) int32   structured steps (``schema.STEP_COLUMNS``), spans within the piece
    line_keys     (U, 12) int64     the distinct lines the steps say (``phrasebook.line_keys``)
    line_of       (R,) int32        the line of each step, into line_keys
    ============  ================  ==========================================================
    """

    moves: np.ndarray
    turns: np.ndarray
    corner_ptr: np.ndarray
    corners: np.ndarray
    point_ptr: np.ndarray
    points: np.ndarray
    step_ptr: np.ndarray
    steps: np.ndarray
    line_keys: np.ndarray | None = None         # (not kept in the HDF5 file, which has each step's line id)
    line_of: np.ndarray | None = None

    FIELDS = ("moves", "turns", "corner_ptr", "corners", "point_ptr", "points", "step_ptr", "steps", "line_keys",
              "line_of")

    def arrays(self) -> dict:
        return {f: getattr(self, f) for f in self.FIELDS}


class LastBuild(NamedTuple):
    """A floor's pieces from the last build, when only its cells changed since (its POIs,
    portal ends and parameters are as they were): a piece whose path is as it was and which
    reads no changed cell keeps its drawn points and steps (``_pieces.reusable``)."""

    pieces: FloorPieces
    changed: np.ndarray               # (H+1, W+1) int32: summed-area table of the changed cells


class FloorTask(NamedTuple):
    """What every batch of one floor shares (sent once to Dask workers: ``cluster.Runner.share``)."""

    grid: _kernels.SearchGrid
    plan: np.ndarray                  # (H+2, W+2) uint8: the padded floor, for sight lines
    pois: _pieces.FloorPois
    params: _pieces.StepParams
    source_cells: np.ndarray          # (S,) int64 flat padded node of each source
    source_legs: np.ndarray           # (S, 2) int64: the POI a source leaves (-1) and the portal kind (-1)
    facing: np.ndarray                # (S,) float64: the heading a kiosk's reader faces, NaN elsewhere
    node_cells: np.ndarray            # (T,) int64 flat padded node of each node
    node_pois: np.ndarray             # (T,) int64 the POI a node is, -1 for a portal end
    last: LastBuild | None = None


def floor_task(grid: Grid, spec: VenueSpec, layout, k: int, last: LastBuild | None = None) -> FloorTask:
    """The searches of floor ``k`` (``layout``: ``overlay.Layout``). POIs are numbered within
    the floor and the floor is 0, so the pieces depend on nothing but the floor itself
    (``globalize`` gives them the venue's numbers); ``last``, its pieces of the last build."""
    sgrid = floor_grid(grid.free, spec.cell_shape)
    width = grid.free.shape[1] + 2
    pois = [spec.pois[i] for i in layout.floor_pois[k]]
    ends, exits = layout.floor_ends[k], layout.floor_exits[k]
    cell = lambda r, c: (int(r) + 1) * width + int(c) + 1
    anchors = np.array([p.anchor or p.cell for p in pois], np.float64).reshape(-1, 2)
    fpois = _pieces.FloorPois(np.arange(len(pois), dtype=np.int64), np.array([p.cell[0] for p in pois], np.int64),
                              np.array([p.cell[1] for p in pois], np.int64), anchors[:, 0].copy(), anchors[:, 1].copy(),
                              np.array(landmarks(spec, pois), np.bool_).reshape(-1))
    # a bearing (clockwise from north, up on the plan) as the kernel's heading (anticlockwise from east)
    facing = [np.nan if p.facing is None else 90.0 - p.facing for p in pois] + [np.nan] * len(exits)
    sources = [cell(*p.cell) for p in pois] + [cell(*layout.ends[layout.exits[x][0]][1:]) for x in exits]
    legs = [(i, -1) for i in range(len(pois))] + [(-1, layout.exits[x][1]) for x in exits]
    nodes = [cell(*p.cell) for p in pois] + [cell(*layout.ends[e][1:]) for e in ends]
    params = _pieces.StepParams(0, spec.cell_size_m, *map(float, spec.cell_shape), spec.min_segment_m,
                                spec.landmark_radius_m / spec.cell_size_m)
    return FloorTask(sgrid, grid_plan(grid.free), fpois, params, np.array(sources, np.int64),
                     np.array(legs, np.int64).reshape(-1, 2), np.array(facing, np.float64),
                     np.array(nodes, np.int64), np.array(list(range(len(pois))) + [-1] * len(ends), np.int64), last)


def last_build(fp: FloorPieces, old_free: np.ndarray, free: np.ndarray) -> LastBuild | None:
    """What a floor's last pieces offer a search of its edited cells (None when its shape
    changed: nothing is kept)."""
    if old_free.shape != free.shape:
        return None
    changed = np.zeros((free.shape[0] + 1, free.shape[1] + 1), np.int32)
    np.cumsum(np.cumsum(old_free != free, axis=0, dtype=np.int32), axis=1, out=changed[1:, 1:])
    return LastBuild(fp, changed)


def landmarks(spec: VenueSpec, pois) -> list[bool]:
    """Per POI of one floor: may a step name it? (``sources.naming.landmark_flags``)"""
    return naming.landmark_flags(pois, spec.languages)


def task_params(spec: VenueSpec, layout, k: int) -> dict:
    """Everything of the venue a floor's pieces depend on besides its grid (their cache key)."""
    pois = [spec.pois[i] for i in layout.floor_pois[k]]
    return {"pois": [[list(p.cell), list(p.anchor or p.cell), p.facing] + ([] if ok else [False])
                     for p, ok in zip(pois, landmarks(spec, pois))],
            "ends": [layout.ends[e][1:].tolist() for e in layout.floor_ends[k]],
            "exits": [[layout.ends[layout.exits[x][0]][1:].tolist(), int(layout.exits[x][1])] for x in layout.floor_exits[k]],
            "cell": [spec.cell_size_m, list(spec.cell_shape)], "min_segment_m": spec.min_segment_m,
            "landmark_radius_m": spec.landmark_radius_m}


def globalize(fp: FloorPieces, floor_pois: np.ndarray, k: int) -> FloorPieces:
    """A floor's pieces with the venue's POI numbers and floor ``k`` in their steps."""
    steps, keys = fp.steps.copy(), fp.line_keys.copy()      # (a floor from the cache: it has its lines)
    number = np.append(np.asarray(floor_pois, np.int64), -1)           # -1 stays -1
    for col in (_pieces.LANDMARK, _pieces.PAST, _pieces.ORIGIN):
        steps[:, col] = number[steps[:, col]]
    for col in phrasebook.POI_COLUMNS:
        keys[:, col] = number[keys[:, col]]
    steps[:, _pieces.FLOOR] = k
    return FloorPieces(**{**fp.arrays(), "steps": steps, "line_keys": keys})


def grid_plan(free: np.ndarray) -> np.ndarray:
    """A floor padded with one blocked cell all round, as the step kernels read it."""
    out = np.zeros((free.shape[0] + 2, free.shape[1] + 2), np.uint8)
    out[1:-1, 1:-1] = free
    return out


def source_batch(task: FloorTask, first: int, last: int) -> tuple[dict, float, float, int]:
    """The pieces of sources ``first`` .. ``last - 1`` of one floor to all its nodes: one
    search per source, then each piece's drawn leg and steps (or the last build's, where
    ``task.last`` keeps them). Returns the arrays (sources one after another) with the
    seconds of the searches and of the steps and the pieces kept (a task's result on a
    cluster)."""
    width = task.plan.shape[1]
    parts = {f: [] for f in ("moves", "turns", "corner_n", "corners", "point_n", "points", "step_n", "steps")}
    search_s = steps_s = 0.0
    kept = 0
    for s in range(first, last):
        t0 = time.perf_counter()
        _, turns, flat, ptr, _ = _kernels.sssp_routes(task.grid, task.source_cells[s], task.node_cells, False)
        corners = np.stack(np.divmod(flat, width), axis=1).astype(np.int64) - 1
        t1 = time.perf_counter()
        origin, kind = task.source_legs[s]
        leg = _pieces.Leg(int(origin), int(kind), -1, float(task.facing[s]))
        known = _known(task, s, corners, ptr)
        points, point_ptr, steps, step_ptr = _pieces.source_pieces(task.plan, task.pois, task.params, corners, ptr,
                                                                   leg, task.node_pois, known)
        kept += int(known.reuse.sum())
        steps_s += time.perf_counter() - t1
        search_s += t1 - t0
        parts["moves"].append(_kernels.path_moves(corners, ptr).astype(np.int32))
        parts["turns"].append(np.where(np.diff(ptr) > 0, turns, 0).astype(np.int32))
        parts["corner_n"].append(np.diff(ptr))
        parts["corners"].append(corners.astype(np.int16))
        parts["point_n"].append(np.diff(point_ptr))
        parts["points"].append(points)
        parts["step_n"].append(np.diff(step_ptr))
        parts["steps"].append(steps)
    out = {f: np.concatenate(v) if v else np.zeros(0) for f, v in parts.items()}
    return out, search_s, steps_s, kept


def _known(task: FloorTask, s: int, corners: np.ndarray, ptr: np.ndarray) -> _pieces.KeptPieces:
    """Source ``s``'s pieces of the last build that it keeps as they were."""
    n = len(task.node_cells)
    if task.last is None:
        return _pieces.nothing_kept(n)
    fp = task.last.pieces
    cp, pp, sp = (p[s * n:(s + 1) * n + 1] for p in (fp.corner_ptr, fp.point_ptr, fp.step_ptr))
    reuse = _pieces.reusable(corners, ptr, fp.corners[cp[0]:cp[-1]], cp - cp[0], task.last.changed,
                             _pieces.read_margin(task.params))
    return _pieces.KeptPieces(reuse, pp - pp[0], fp.points[pp[0]:pp[-1]], sp - sp[0], fp.steps[sp[0]:sp[-1]])


def join(batches: list[dict]) -> FloorPieces:
    """One floor's pieces from its batches, in source order."""
    cat = {f: np.concatenate([b[f] for b in batches]) for f in batches[0]}

    def ptr(counts):
        out = np.zeros(len(counts) + 1, np.int64)
        np.cumsum(counts, out=out[1:])
        return out
    steps = cat["steps"].reshape(-1, _pieces.NCOL).astype(np.int32)
    keys, line_of = phrasebook.distinct(steps)
    return FloorPieces(moves=cat["moves"].reshape(-1, 3).astype(np.int32), turns=cat["turns"].astype(np.int32),
                       corner_ptr=ptr(cat["corner_n"]), corners=cat["corners"].reshape(-1, 2).astype(np.int16),
                       point_ptr=ptr(cat["point_n"]), points=cat["points"].reshape(-1, 2).astype(np.int16),
                       step_ptr=ptr(cat["step_n"]), steps=steps, line_keys=keys, line_of=line_of)


def batches(n_sources: int, slots: int) -> list[tuple[int, int]]:
    """A floor's sources in batches small enough to keep every slot busy to the end (about
    twelve a slot: the last ones to finish leave the other slots idle), at most 16 sources
    each."""
    size = max(1, min(16, -(-n_sources // (12 * max(1, slots)))))
    return [(a, min(a + size, n_sources)) for a in range(0, n_sources, size)]
