"""Grids + portals -> Graph (floors stacked in one padded grid, a portal edge list)."""

from __future__ import annotations

import numpy as np

from g2g_build.errors import VenueError
from g2g_build.model import PROFILES, Graph, Grid, PortalSpec


def build_graph(grids: list[Grid], portals: tuple[PortalSpec, ...], profile: str,
                cell_size_m: float, cell_shape: tuple[float, float] = (1.0, 1.0)) -> Graph:
    """Stack floors and add the portals that ``profile`` may use.

    A portal with cells [a, b, c] links consecutive cells (a-b, b-c) in both directions, or
    only forwards when ``one_way``; each hop costs ``cost_m`` metres, at least one cell.
    Lengths are in units of ``cell_size_m``, a cell's shorter side when ``cell_shape`` (its
    height and width in those units) is not square.

    Parameters
    ----------
    grids : list of Grid, in floor order
    portals : tuple of PortalSpec
    profile : {"default", "step_free"}
    cell_size_m : float
    cell_shape : (float, float)

    Returns
    -------
    Graph

    Examples
    --------
    >>> from g2g_build.model import Grid
    >>> g = [Grid("A", np.ones((2, 3), bool), (0, 0, 3, 2), (1, 1)),
    ...      Grid("B", np.ones((1, 2), bool), (0, 0, 2, 1), (1, 1))]
    >>> gr = build_graph(g, (), "default", 1.0)
    >>> gr.width, gr.row0, gr.free.reshape(-1, gr.width).sum(axis=1).tolist()
    (5, (1, 4), [0, 3, 3, 0, 2, 0])
    """
    if profile not in PROFILES:
        raise VenueError(f"unknown profile {profile!r} (have {', '.join(PROFILES)})")
    width = max(g.free.shape[1] for g in grids) + 2
    row0, r = [], 1
    for g in grids:
        row0.append(r)
        r += g.free.shape[0] + 1
    free = np.zeros((r, width), np.uint8)
    for g, r0 in zip(grids, row0):
        h, w = g.free.shape
        free[r0:r0 + h, 1:w + 1] = g.free
    floors = tuple(g.floor for g in grids)
    index = {f: i for i, f in enumerate(floors)}
    src, dst, cost, ids = [], [], [], []
    for p in portals:
        if p.kind not in PROFILES[profile]:
            continue
        nodes = [(row0[index[f]] + rr) * width + cc + 1 for f, rr, cc in p.cells]
        hop = max(p.cost_m / cell_size_m, 1.0)
        for a, b in zip(nodes, nodes[1:]):
            pairs = [(a, b)] if p.one_way else [(a, b), (b, a)]
            for s, d in pairs:
                src.append(s)
                dst.append(d)
                cost.append(hop)
                ids.append(p.id)
    return Graph(floors=floors, shapes=tuple(g.free.shape for g in grids), free=free.ravel(),
                 width=width, row0=tuple(row0), portal_src=np.array(src, np.int64),
                 portal_dst=np.array(dst, np.int64), portal_cost=np.array(cost, np.float64),
                 portal_id=tuple(ids), cell_shape=tuple(cell_shape))
