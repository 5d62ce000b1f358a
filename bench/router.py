"""Router benchmark: correctness on every Moving AI scenario, all-pairs and per-query speed."""

import heapq
import math
import os
import subprocess
import sys
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from bench.common import ROOT, SHARED, fmt_s, table, timed
from g2g_build.routing import search as routing
from tests import movingai, reference

MAPS = ["arena.map", "den312d.map", "Boston_0_256.map", "Paris_1_512.map", "den602d.map",
        "Boston_0_1024.map", "orz900d.map"]
S2 = math.sqrt(2)


def scipy_graph(free):
    h, w = free.shape
    ids = -np.ones(free.shape, np.int64)
    ids[free] = np.arange(free.sum())
    pad = np.pad(free, 1)
    src, dst, wt = [], [], []
    for dr, dc in [(0, 1), (1, 0), (1, 1), (1, -1), (0, -1), (-1, 0), (-1, -1), (-1, 1)]:
        ok = free & pad[1 + dr:1 + dr + h, 1 + dc:1 + dc + w]
        if dr and dc:
            ok &= pad[1 + dr:1 + dr + h, 1:1 + w] & pad[1:1 + h, 1 + dc:1 + dc + w]
        r, c = np.nonzero(ok)
        src.append(ids[r, c]); dst.append(ids[r + dr, c + dc]); wt.append(np.full(len(r), S2 if dr and dc else 1.0))
    n = int(free.sum())
    return coo_matrix((np.concatenate(wt), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)).tocsr(), ids


def paper_astar(free, start, goal):
    """The paper's baseline: pure-Python heapq A* with the Chebyshev heuristic."""
    h, w = free.shape
    gr, gc = goal
    g = {start: 0.0}
    heap = [(max(abs(start[0] - gr), abs(start[1] - gc)), start)]
    closed = set()
    while heap:
        _, u = heapq.heappop(heap)
        if u == goal:
            return g[u]
        if u in closed:
            continue
        closed.add(u)
        r, c = u
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr or dc) and 0 <= rr < h and 0 <= cc < w and free[rr, cc]:
                    if dr and dc and not (free[r, cc] and free[rr, c]):
                        continue
                    nd = g[u] + (S2 if dr and dc else 1.0)
                    if nd < g.get((rr, cc), math.inf):
                        g[(rr, cc)] = nd
                        heapq.heappush(heap, (nd + max(abs(rr - gr), abs(cc - gc)), (rr, cc)))
    return math.inf


def orio_grids():
    _, grids = reference.load(ROOT / "venues" / "orio")
    return {f"orio {k}": g.free for k, g in grids.items()}


def grids():
    out = orio_grids()
    for name in MAPS:
        out[name.removesuffix(".map")] = movingai.read_map(SHARED / "movingai-grid-benchmarks" / name)
    return out


def check_all_scenarios():
    worst, count, bad = 0.0, 0, 0
    t = time.perf_counter()
    for m in sorted((SHARED / "movingai-grid-benchmarks").glob("*.map")):
        free = movingai.read_map(m)
        scen = movingai.read_scen(m.with_suffix(".map.scen"))
        got = routing.query_lengths(free, [s.start for s in scen], [s.goal for s in scen], method="dijkstra")
        err = np.abs(got - np.array([s.optimal for s in scen]))
        worst = max(worst, float(err.max()))
        bad += int((err > np.array([s.tol for s in scen])).sum())
        count += len(scen)
    return count, bad, worst, time.perf_counter() - t


def compile_time():
    code = ("import time, numpy as np; t=time.perf_counter(); from g2g_build.routing import search as routing; "
            "f=np.ones((8,8),bool); routing.pairwise_lengths(f,[(0,0),(7,7)]); routing.shortest_path(f,(0,0),(7,7)); "
            "print(time.perf_counter()-t)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(ROOT / "build" / ".bench-numba-cache")}
    subprocess.run(["rm", "-rf", env["NUMBA_CACHE_DIR"]])
    cold, warm = (float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                                       check=True).stdout) for _ in range(2))
    return cold, warm


def run(quick=False, parts=("scenarios", "pairs", "query", "compile")):
    import pyastar2d
    from skimage.graph import MCP_Geometric
    out = []
    if "scenarios" in parts:
        count, bad, worst, secs = check_all_scenarios()
        out.append(table("Moving AI ground truth (every scenario of all 13 maps)",
                         ["scenarios", "wrong", "worst error", "time"],
                         [[count, bad, f"{worst:.2e}", fmt_s(secs)]]))
    rng = np.random.default_rng(2026)
    rows, qrows = [], []
    for name, free in grids().items():
        rr, cc = np.nonzero(free)
        cells_free = len(rr)
        for n in (50, 200) if "pairs" in parts else ():
            pick = rng.choice(len(rr), min(n, len(rr)), replace=False)
            pts = np.stack([rr[pick], cc[pick]], 1)
            big = cells_free > 300_000
            reps = 1 if (big and n == 200) or quick else 3
            stats = {}
            ours_t, ours = timed(lambda: routing.pairwise_lengths(free, pts, stats=stats), reps)
            csr, ids = scipy_graph(free)
            src = ids[pts[:, 0], pts[:, 1]]
            sp_t, sp = timed(lambda: dijkstra(csr, indices=src)[:, src], reps)
            diff = float(np.nanmax(np.abs(np.where(np.isinf(sp), 0, sp - ours)))) if np.isfinite(sp).any() else 0.0
            same_inf = bool((np.isinf(sp) == np.isinf(ours)).all())
            k = min(10, n)                    # MCP: 10 sources timed, scaled to n
            cost = np.where(free, 1.0, np.inf)

            def mcp():
                for s in pts[:k]:
                    MCP_Geometric(cost).find_costs([tuple(s)], [tuple(p) for p in pts], find_all_ends=True)
            mcp_t = timed(mcp, 1)[0] * n / k
            rows.append([name, f"{free.shape[0]}x{free.shape[1]}", n, fmt_s(ours_t), fmt_s(sp_t),
                         f"**{sp_t / ours_t:.1f}x**", fmt_s(mcp_t), f"{mcp_t / ours_t:.1f}x",
                         f"{stats['settled'] / ours_t / 1e6:.1f}",
                         f"{ours_t / (n * cells_free) * 1e9:.1f}", f"{diff:.0e}{'' if same_inf else ' INF MISMATCH'}"])
        if "query" not in parts:
            continue
        scen_path = SHARED / "movingai-grid-benchmarks" / f"{name}.map.scen"
        if scen_path.is_file():
            scen = movingai.read_scen(scen_path)
            qs = [scen[i] for i in rng.choice(len(scen), 10, replace=False)]
            pairs = [(s.start, s.goal) for s in qs]
        else:
            pick = rng.choice(len(rr), 20, replace=False)
            pairs = [((rr[a], cc[a]), (rr[b], cc[b])) for a, b in zip(pick[:10], pick[10:])]
        pairs = [(tuple(map(int, a)), tuple(map(int, b))) for a, b in pairs]
        ours_q = timed(lambda: [routing.shortest_path(free, a, b) for a, b in pairs], 3)[0] / len(pairs)
        py_q = timed(lambda: [paper_astar(free, a, b) for a, b in pairs], 1)[0] / len(pairs)
        w = np.where(free, 1.0, np.inf).astype(np.float32)
        pa_q = timed(lambda: [pyastar2d.astar_path(w, a, b, allow_diagonal=True) for a, b in pairs], 3)[0] / len(pairs)
        qrows.append([name, fmt_s(ours_q), fmt_s(py_q), f"**{py_q / ours_q:.0f}x**", fmt_s(pa_q), f"{pa_q / ours_q:.2f}x"])
    if rows:
        out.append(table("All-pairs lengths (pairwise_lengths, 2 threads) vs scipy dijkstra(indices=…) and skimage MCP_Geometric",
                     ["grid", "H x W", "points", "ours", "scipy", "scipy / ours", "MCP (scaled from 10 sources)",
                      "MCP / ours", "M cells settled/s", "ns per point x free cell", "max |ours - scipy|"], rows))
    if qrows:
        out.append(table("Per query: A* (octile, numba) vs the paper's pure-Python heapq A* (Chebyshev) and pyastar2d",
                     ["grid", "ours", "paper's Python A*", "Python / ours", "pyastar2d (diagonal cost 1: speed only)",
                      "pyastar2d / ours"], qrows))
    if "compile" in parts:
        cold, warm = compile_time()
        out.append(table("numba compile (cache=True)", ["first run, empty cache", "next run, cached", "compile share"],
                         [[fmt_s(cold), fmt_s(warm), fmt_s(cold - warm)]]))
    return out
