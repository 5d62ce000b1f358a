"""The unit of work: one (profile, origin) -> routes to every target, as flat arrays.

One single-source search from the origin, then the route to every target (smoothed legs,
structured steps as integer rows). Nothing here holds more than one origin's routes, so a
build's memory is the N x N tables plus one ``OriginRoutes``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from g2g_build import _kernels, commands
from g2g_build.model import STEP_COLUMNS, Graph, step_row
from g2g_build.routing import _csr, _offsets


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
    steps         (S, 13) int32    structured steps, columns ``model.STEP_COLUMNS``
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

    def route_steps(self, j: int) -> np.ndarray:
        return self.steps[self.step_ptr[j]:self.step_ptr[j + 1]]

    def route_points(self, j: int) -> np.ndarray:
        return self.points[self.point_ptr[j]:self.point_ptr[j + 1]]

    def route_corners(self, j: int) -> np.ndarray:
        return self.corners[self.corner_ptr[j]:self.corner_ptr[j + 1]]


@dataclass(frozen=True, slots=True, eq=False)
class Search:
    """What every search of one profile shares: the packed grid and portal tables."""

    graph: Graph
    packed: np.ndarray
    offs: np.ndarray
    csr: tuple
    nodes: np.ndarray          # (N,) int64 POI nodes


def prepare(graph: Graph, poi_nodes) -> Search:
    n = graph.free.size
    pptr, pdst, pcost = _csr(n, graph.portal_src, graph.portal_dst, graph.portal_cost)
    rptr, rsrc, rcost = _csr(n, graph.portal_dst, graph.portal_src, graph.portal_cost)
    packed = graph.free.copy()            # bit 0 walkable, bit 2 has portals (kernel contract)
    packed[graph.portal_src] |= 4
    return Search(graph, packed, _offsets(graph.width), (pptr, pdst, pcost, rptr, rsrc, rcost),
                  np.ascontiguousarray(poi_nodes, np.int64))


def _node_cells(graph: Graph, nodes: np.ndarray) -> np.ndarray:
    r, c = np.divmod(nodes, graph.width)
    k = np.searchsorted(np.array(graph.row0), r, side="right") - 1
    return np.stack([k, r - np.array(graph.row0)[k], c - 1], axis=1).astype(np.int16)


def build_origin(search: Search, ctx: commands.RouteContext, i: int, profile: str,
                 index: dict) -> OriginRoutes:
    """All routes from POI ``i`` (``index``: {"poi"|"floor"|"portal": {id: position}})."""
    dist, turns, flat, ptr, _ = _kernels.sssp_routes(search.packed, search.offs, *search.csr,
                                                     search.nodes[i], search.nodes, False)
    corners = _node_cells(search.graph, flat)
    pois = ctx.spec.pois
    point_ptr, step_ptr = [0], [0]
    points, steps = [], []
    for j, target in enumerate(pois):
        if j != i and np.isfinite(dist[j]):
            r = commands.build_route(ctx, corners[ptr[j]:ptr[j + 1]].astype(np.int64), pois[i], target,
                                     profile, float(dist[j]))
            for leg_no, (floor, poly) in enumerate(r.legs):
                k = index["floor"][floor]
                points.extend((leg_no, k, row, col) for row, col in poly)
            steps.extend(step_row(s, index) for s in r.steps)
        point_ptr.append(len(points))
        step_ptr.append(len(steps))
    return OriginRoutes(dist=dist, turns=turns.astype(np.int32), corner_ptr=ptr.astype(np.int64),
                        corners=corners, point_ptr=np.array(point_ptr, np.int64),
                        points=np.array(points, np.int16).reshape(-1, 4),
                        step_ptr=np.array(step_ptr, np.int64),
                        steps=np.array(steps, np.int32).reshape(-1, len(STEP_COLUMNS)))
