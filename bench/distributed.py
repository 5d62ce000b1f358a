"""Distributed benchmark: the 500-POI scale venue in-process and on LocalClusters of 1 and 2
workers (one thread each), and an SLM build of vegalsa in-process and on 2 workers."""

import shutil
import time

from bench.common import ROOT, table
from bench.scale import make_venue
from g2g_build import cluster, pipeline


def timed_build(venue, out, render, workers):
    shutil.rmtree(out, ignore_errors=True)
    with cluster.runner(workers=workers) as run:
        t = time.perf_counter()
        report = pipeline.build_venue(venue, out, render=render, runner=run)
        return time.perf_counter() - t, report


def run(quick=False):
    n = 100 if quick else 500
    venue = ROOT / "build" / "bench-dist" / "venues" / f"scale{n}"
    make_venue(venue, n)
    out = ROOT / "build" / "bench-dist" / "out"
    times = {w: timed_build(venue, out / f"w{w}", "template", w)[0] for w in (None, 1, 2)}
    rows = [[f"scale, {n} POIs (template)", f"{times[None]:.0f} s", f"{times[1]:.0f} s", f"{times[2]:.0f} s",
             f"**{times[1] / times[2]:.2f}x**", f"{100 * (times[2] / times[None] - 1):+.0f} %"]]
    # SLM: every line pattern of vegalsa written with a fresh pattern cache (the converted model is reused)
    slm_rows = []
    for workers in (None, 2):
        secs, rep = timed_build(ROOT / "venues" / "vegalsa", out / f"slm{workers}", "slm", workers)
        lines = rep["lines"]
        slm_rows.append([workers or "in-process", lines["rendered"], f"{rep['seconds'].get('slm', 0):.0f} s",
                         f"{lines['rendered'] / max(rep['seconds'].get('slm', 1e-9), 1e-9):.2f}", f"{secs:.0f} s"])
    return [table("Distributed: in-process vs LocalCluster (1 thread a worker), same run",
                  ["build", "in-process", "1 worker", "2 workers", "scaling (1 -> 2 workers)",
                   "2 workers vs in-process"], rows),
            table("Distributed: SLM build of vegalsa (fresh line cache)",
                  ["workers", "patterns rendered", "slm stage", "patterns/s", "whole build"], slm_rows)]
