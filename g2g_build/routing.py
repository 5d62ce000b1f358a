"""Shortest routes on occupancy grids: 8-connected, cost 1 / sqrt(2), no corner cutting
(a venue's graph may have oblong cells: ``step_costs``).

Public wrappers over ``_kernels``: they validate and coerce inputs, call a kernel and wrap
the result. Among optimal paths the one with the fewest direction changes is returned.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from g2g_build import _kernels
from g2g_build.model import Graph, RouteTable


_work = threading.local()


def _workspace(n: int):
    """Per-thread A* work arrays for grids of up to n cells, reused across queries: entries
    count only where their stamp is the query's, so nothing is cleared per query."""
    ws = getattr(_work, "arrays", None)
    if ws is None or ws[0].size < n:
        ws = [np.empty(n), np.zeros(n, np.int32), np.zeros(n, np.uint16), np.zeros(n, np.int32), 0]
        _work.arrays = ws
    ws[4] += 1
    if ws[4] == 2**31 - 1:
        ws[3][:] = 0
        ws[4] = 1
    return ws[0], ws[1], ws[2], ws[3], ws[4]


def _threads() -> int:
    env = os.environ.get("G2G_THREADS")
    return max(1, int(env)) if env else max(1, min(2, len(os.sched_getaffinity(0))))


def _offsets(width: int) -> np.ndarray:
    return np.array([1, -width + 1, -width, -width - 1, -1, width - 1, width, width + 1], np.int64)


def step_costs(shape=(1.0, 1.0)) -> np.ndarray:
    """The length of a move in each of the eight directions (0 = east, anticlockwise) on
    cells ``shape`` = (height, width) units tall and wide.

    Examples
    --------
    >>> step_costs((1.0, 2.0)).round(3).tolist()
    [2.0, 2.236, 1.0, 2.236, 2.0, 2.236, 1.0, 2.236]
    """
    h, w = shape
    return np.array([w, np.sqrt(h * h + w * w), h, np.sqrt(h * h + w * w)] * 2)


def _pad(free) -> np.ndarray:
    free = np.asarray(free)
    if free.ndim != 2 or free.shape[0] < 1 or free.shape[1] < 1:
        raise ValueError(f"free must be a 2-D array, got shape {free.shape}")
    padded = np.zeros((free.shape[0] + 2, free.shape[1] + 2), np.uint8)
    padded[1:-1, 1:-1] = free.astype(bool)
    return padded


def _check_cell(free, cell, what):
    r, c = int(cell[0]), int(cell[1])
    if not (0 <= r < free.shape[0] and 0 <= c < free.shape[1]):
        raise ValueError(f"{what} {tuple(cell)} is outside the {free.shape[0]} x {free.shape[1]} grid")
    return r, c


def _csr(n, src, dst, cost):
    order = np.argsort(src, kind="stable")
    ptr = np.zeros(n + 1, np.int64)
    np.add.at(ptr, src + 1, 1)
    return np.cumsum(ptr), np.ascontiguousarray(dst[order]), np.ascontiguousarray(cost[order])


def shortest_path(free, start, goal, *, corner_cutting=False):
    """One shortest path by A* with the octile heuristic.

    Parameters
    ----------
    free : (H, W) bool ndarray
        True where walkable.
    start, goal : (row, col)
    corner_cutting : bool
        Allow a diagonal step past a blocked orthogonal neighbour (default: no).

    Returns
    -------
    length : float
        In cells (orthogonal step 1, diagonal sqrt(2)); inf when unreachable.
    cells : (L, 2) int ndarray
        Every [row, col] from start to goal; empty (0, 2) when unreachable.

    Examples
    --------
    >>> free = np.array([[1, 1, 1], [0, 0, 1], [1, 1, 1]], bool)
    >>> length, cells = shortest_path(free, (0, 0), (2, 0))
    >>> round(length, 3), cells.tolist()
    (6.0, [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [2, 1], [2, 0]])
    """
    padded = _pad(free)
    (sr, sc), (gr, gc) = _check_cell(free, start, "start"), _check_cell(free, goal, "goal")
    width = padded.shape[1]
    if not (padded[sr + 1, sc + 1] and padded[gr + 1, gc + 1]):
        return np.inf, np.empty((0, 2), np.int64)
    length, corners, _ = _kernels.astar_path(padded.ravel(), _offsets(width), width,
                                             (sr + 1) * width + sc + 1, (gr + 1) * width + gc + 1,
                                             corner_cutting, *_workspace(padded.size))
    if not np.isfinite(length):
        return np.inf, np.empty((0, 2), np.int64)
    rc = np.stack(np.divmod(corners, width), axis=1) - 1
    return float(length), expand_corners(rc)


def query_lengths(free, starts, goals, *, corner_cutting=False, method="astar") -> np.ndarray:
    """Lengths of many single queries on one grid (lengths only, on all free cores).

    ``method`` "astar" (octile heuristic) suits open maps; "dijkstra" (the bucket-queue
    search, stopping at the goal) suits mazes, where the heuristic guides nothing.

    Examples
    --------
    >>> free = np.array([[1, 1, 1], [0, 0, 1], [1, 1, 1]], bool)
    >>> query_lengths(free, [(0, 0), (0, 0)], [(2, 0), (0, 2)]).tolist()
    [6.0, 2.0]
    """
    padded = _pad(free)
    width = padded.shape[1]
    flat, offs = padded.ravel(), _offsets(width)
    starts, goals = np.asarray(starts, np.int64).reshape(-1, 2), np.asarray(goals, np.int64).reshape(-1, 2)
    for a, b in zip(starts, goals):
        _check_cell(free, a, "start"), _check_cell(free, b, "goal")
    s = (starts[:, 0] + 1) * width + starts[:, 1] + 1
    g = (goals[:, 0] + 1) * width + goals[:, 1] + 1

    no_ptr = np.zeros(flat.size + 1, np.int64) if method == "dijkstra" else None
    no_i, no_f = np.empty(0, np.int64), np.empty(0)

    def one(i):
        if not (flat[s[i]] and flat[g[i]]):
            return np.inf
        if method == "dijkstra":
            return _kernels.sssp_lengths(flat, offs, _kernels.SQUARE, no_ptr, no_i, no_f, no_ptr, no_i, no_f,
                                         s[i], g[i:i + 1], corner_cutting)[0][0]
        return _kernels.astar_length(flat, offs, width, s[i], g[i], corner_cutting,
                                     *_workspace(flat.size))[0]

    with ThreadPoolExecutor(_threads()) as pool:
        return np.fromiter(pool.map(one, range(len(s))), np.float64, len(s))


def expand_corners(corners: np.ndarray) -> np.ndarray:
    """Every cell of a path given by its corner cells (straight 8-way runs between them).

    Examples
    --------
    >>> expand_corners(np.array([[0, 0], [0, 2], [2, 4]])).tolist()
    [[0, 0], [0, 1], [0, 2], [1, 3], [2, 4]]
    """
    corners = np.asarray(corners, np.int64).reshape(-1, 2)
    if len(corners) < 2:
        return corners.copy()
    d = np.diff(corners, axis=0)
    n = np.abs(d).max(axis=1)
    seg = np.repeat(np.arange(len(n)), n)                 # segment of each output cell
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + 1
    return np.concatenate([corners[:1], corners[:-1][seg] + np.sign(d)[seg] * k[:, None]])


def pairwise_lengths(free, cells, *, corner_cutting=False, stats: dict | None = None) -> np.ndarray:
    """Shortest lengths between all pairs of the given cells on one floor.

    One single-source search per cell (a bucket-queue Dijkstra that stops once it has
    reached every given cell), run on as many threads as there are free cores.

    Parameters
    ----------
    free : (H, W) bool ndarray
    cells : (N, 2) int array of [row, col]
    corner_cutting : bool
    stats : dict, optional
        Receives ``settled``, the number of cells the searches settled.

    Returns
    -------
    (N, N) float64 ndarray, inf where unreachable (and for a cell that is blocked).

    Examples
    --------
    >>> free = np.ones((3, 3), bool); free[1, 1] = False
    >>> pairwise_lengths(free, [(0, 0), (2, 2), (1, 1)]).round(3).tolist()
    [[0.0, 4.0, inf], [4.0, 0.0, inf], [inf, inf, inf]]
    """
    padded = _pad(free)
    cells = np.asarray(cells, np.int64).reshape(-1, 2)
    for cell in cells:
        _check_cell(free, cell, "cell")
    width = padded.shape[1]
    nodes = (cells[:, 0] + 1) * width + cells[:, 1] + 1
    flat = padded.ravel()
    no_ptr = np.zeros(flat.size + 1, np.int64)
    no_i, no_f = np.empty(0, np.int64), np.empty(0)
    offs = _offsets(width)

    n = len(nodes)

    def one(i):
        # moves are symmetric, so source i only needs the cells after it; it stops on reaching them
        if not flat[nodes[i]]:
            return np.full(n - i, np.inf), 0
        out = _kernels.sssp_lengths(flat, offs, _kernels.SQUARE, no_ptr, no_i, no_f, no_ptr, no_i, no_f,
                                    nodes[i], nodes[i:], corner_cutting)
        return out[0], out[4]

    out = np.empty((n, n), np.float64)
    settled = 0
    with ThreadPoolExecutor(_threads()) as pool:
        for i, (row, count) in enumerate(pool.map(one, range(n))):
            out[i, i:] = row
            out[i:, i] = row
            settled += count
    if stats is not None:
        stats["settled"] = settled
    return out


def search_tables(graph: Graph):
    """What ``_kernels.sssp_routes`` takes of a graph: the packed grid (bit 0 walkable,
    bit 2 has portals), the eight neighbour offsets and their move costs, and the portal
    edges out of and into each node as CSR (pointers, other end, cost)."""
    n = graph.free.size
    packed = graph.free.copy()
    packed[graph.portal_src] |= 4
    csr = (*_csr(n, graph.portal_src, graph.portal_dst, graph.portal_cost),
           *_csr(n, graph.portal_dst, graph.portal_src, graph.portal_cost))
    return packed, _offsets(graph.width), step_costs(graph.cell_shape), csr


def all_pairs(graph: Graph, poi_nodes, profile: str, *, progress=None) -> RouteTable:
    """Routes between all pairs of POI nodes over stacked floors and portals.

    Parameters
    ----------
    graph : Graph
        From ``graph.build_graph`` for this profile.
    poi_nodes : (N,) int array of graph nodes
    profile : str
        Recorded in the table.
    progress : callable or None
        Called with 1 after each source.

    Returns
    -------
    RouteTable
        ``dist`` in cells (inf where unreachable), fewest-turn optimal paths as corner cells.
    """
    nodes = np.ascontiguousarray(poi_nodes, np.int64)
    packed, offs, dcost, csr = search_tables(graph)

    def one(s):
        out = _kernels.sssp_routes(packed, offs, dcost, *csr, s, nodes, False)
        if progress:
            progress(1)
        return out

    with ThreadPoolExecutor(_threads()) as pool:
        results = list(pool.map(one, nodes))
    count = len(nodes)
    dist = np.array([r[0] for r in results]).reshape(count, count)
    turns = np.array([r[1] for r in results], np.int32).reshape(count, count)
    pieces, offsets = [], [0]
    for d, t, flat, ptr, _ in results:
        for i in range(count):
            seg = flat[ptr[i]:ptr[i + 1]]
            pieces.append(seg)
            offsets.append(offsets[-1] + len(seg))
    allnodes = np.concatenate(pieces) if pieces else np.empty(0, np.int64)
    corners = np.array([graph.cell(int(v)) for v in allnodes], np.int16).reshape(-1, 3)
    return RouteTable(profile=profile, dist=dist, offsets=np.array(offsets, np.int64),
                      corners=corners, turns=turns)
