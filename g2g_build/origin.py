"""The unit of work: one (profile, origin) -> routes to every target, as flat arrays.

One single-source search from the origin, then the route to every target (smoothed legs,
structured steps as integer rows). Nothing here holds more than one origin's routes, so a
build's memory is the N x N tables plus one ``OriginRoutes``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from g2g_build import _kernels, _steps
from g2g_build.model import PORTAL_KINDS, Graph, VenueSpec
from g2g_build.routing import search_tables


@dataclass(frozen=True, slots=True, eq=False)
class OriginRoutes:
    """Every route from one origin, target j at slice ``ptr[j]:ptr[j + 1]`` of each table.

    ============  ===============  ==========================================================
    dist          (N,) float64     cost in cells, inf where unreachable
    turns         (N,) int32       direction changes of the router's path
    corner_ptr    (N+1,) int64     into corners
    corners       (K, 3) int16     the router's corner cells (floor index, row, col)
    point_ptr     (N+1,) int64     into points
    points        (M, 4) int16     drawn legs: leg number, floor index, row, col
    step_ptr      (N+1,) int64     into steps
    steps         (S, 18) int32    structured steps, columns ``model.STEP_COLUMNS``
    ============  ===============  ==========================================================
    """

    dist: np.ndarray
    turns: np.ndarray
    corner_ptr: np.ndarray
    corners: np.ndarray
    point_ptr: np.ndarray
    points: np.ndarray
    step_ptr: np.ndarray
    steps: np.ndarray

    FIELDS = ("dist", "turns", "corner_ptr", "corners", "point_ptr", "points", "step_ptr", "steps")

    def arrays(self) -> dict:
        return {f: getattr(self, f) for f in self.FIELDS}


@dataclass(frozen=True, slots=True, eq=False)
class Search:
    """What every origin of one profile shares: the packed grid, the portal tables, the POIs
    and the step parameters, as the kernels take them."""

    graph: Graph
    packed: np.ndarray         # graph.free with bit 2 on portal cells
    offs: np.ndarray
    dcost: np.ndarray          # the eight moves' costs (routing.step_costs)
    csr: tuple                 # portal edges out of and into each node
    nodes: np.ndarray          # (N,) int64 POI nodes
    steps_args: tuple          # the venue half of _steps.origin_steps' arguments


def prepare(graph: Graph, spec: VenueSpec) -> Search:
    """Set up one profile's searches over ``graph`` (from ``graph.build_graph``)."""
    floors = [f.id for f in spec.floors]
    portal_pos = {p.id: i for i, p in enumerate(spec.portals)}
    cell_m = spec.cell_size_m
    poi_floor = np.array([floors.index(p.floor) for p in spec.pois], np.int64)
    by_floor = np.argsort(poi_floor, kind="stable")
    floor_ptr = np.searchsorted(poi_floor[by_floor], np.arange(len(floors) + 1))
    anchors = np.array([p.anchor or p.cell for p in spec.pois], np.float64).reshape(-1, 2)
    # a bearing (clockwise from north, up on the plan) as the kernel's heading (anticlockwise from east)
    facing = np.array([np.nan if p.facing is None else 90.0 - p.facing for p in spec.pois], np.float64)
    hops = np.lexsort((graph.portal_dst, graph.portal_src))
    steps_args = (poi_floor,
                  np.array([p.cell[0] for p in spec.pois], np.int64),
                  np.array([p.cell[1] for p in spec.pois], np.int64),
                  np.ascontiguousarray(anchors[:, 0]), np.ascontiguousarray(anchors[:, 1]), facing,
                  by_floor.astype(np.int64), floor_ptr.astype(np.int64),
                  graph.portal_src[hops], graph.portal_dst[hops],
                  np.array([portal_pos[graph.portal_id[h]] for h in hops], np.int64), graph.portal_cost[hops],
                  np.array([PORTAL_KINDS.index(p.kind) for p in spec.portals], np.int64),
                  np.array([f.ordinal for f in spec.floors], np.int64),
                  cell_m, *spec.cell_shape, spec.min_segment_m, spec.landmark_radius_m / cell_m)
    nodes = [graph.node(p.floor, *p.cell) for p in spec.pois]
    return Search(graph, *search_tables(graph), np.array(nodes, np.int64), steps_args)


def _node_cells(graph: Graph, nodes: np.ndarray) -> np.ndarray:
    r, c = np.divmod(nodes, graph.width)
    row0 = np.array(graph.row0)
    k = np.searchsorted(row0, r, side="right") - 1
    return np.stack([k, r - row0[k], c - 1], axis=1).astype(np.int64).reshape(-1, 3)


def build_origin(search: Search, i: int) -> tuple[OriginRoutes, float, float]:
    """All routes from POI ``i``: one search, then every target's legs and steps. Returns
    them with the seconds of the search and of the steps (a task's result on a cluster)."""
    g = search.graph
    t0 = time.perf_counter()
    dist, turns, flat, ptr, _ = _kernels.sssp_routes(search.packed, search.offs, search.dcost, *search.csr,
                                                     search.nodes[i], search.nodes, False)
    corners = _node_cells(g, flat)
    t1 = time.perf_counter()
    points, point_ptr, steps, step_ptr = _steps.origin_steps(
        g.free.reshape(-1, g.width), np.array(g.row0, np.int64), g.width, corners, ptr, i,
        *search.steps_args)
    res = OriginRoutes(dist=dist, turns=turns.astype(np.int32), corner_ptr=ptr.astype(np.int64),
                       corners=corners.astype(np.int16), point_ptr=point_ptr, points=points,
                       step_ptr=step_ptr, steps=steps)
    return res, t1 - t0, time.perf_counter() - t1
