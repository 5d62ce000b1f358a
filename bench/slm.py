"""SLM benchmark: generated tokens/s batched vs unbatched, fp32 / bf16 / int8, and a cold
SLM build of all of orio."""

import shutil
import time

from bench.common import ROOT, table
from g2g_build import pipeline, slm
from g2g_build.model import Step
from g2g_build.verify import check_line


def orio_lines(limit):
    """A spread of orio's unique English lines (the phrasebook) with the step each states."""
    from g2g_build import export
    out = ROOT / "build" / "bench-slm"
    pipeline.build_venue(ROOT / "venues" / "orio", out, render="template")
    with export.Routes(out / "orio") as routes:
        names = {pid: routes.f["pois"]["name"][i].decode() for i, pid in enumerate(routes.ids)}
        floors = dict(zip(routes.floors, routes.floor_names))
        reqs = {}
        for i in range(len(routes.ids)):
            for _, r in routes.origin_routes("default", i):
                for k, (line, s) in enumerate(zip(r["text"]["en"], r["steps"])):
                    reqs.setdefault(line.split(". ", 1)[1], (Step(**s), k == len(r["steps"]) - 1))
    items = sorted(reqs.items(), key=lambda kv: len(kv[0]))
    step = max(1, len(items) // limit)
    return items[::step][:limit], names, floors


def measure(model, items, names, floors, batch):
    words = slm.DECODING["opening_words"][0]
    t, tokens, ok = time.perf_counter(), 0, 0
    for i in range(0, len(items), batch):
        chunk = items[i:i + batch]
        texts, produced = model.complete([(tmpl, slm.opening(tmpl, words)) for tmpl, _ in chunk],
                                         slm.DECODING["max_new_tokens"])
        tokens += produced
        for (tmpl, (step, last)), text in zip(chunk, texts):
            ok += check_line(slm.repair(text, last), step, names=names, floor_names=floors,
                             route_pois={step.landmark} - {None}, all_pois=names, is_last=last) is None
    secs = time.perf_counter() - t
    return secs, tokens, ok


def run(quick=False):
    items, names, floors = orio_lines(48 if quick else 192)
    cache = __import__("pathlib").Path.home() / ".cache" / "g2g_build" / "models"
    rows = []
    threads = slm.free_cores()
    for dtype in ("bfloat16", "float32", "int8"):
        try:
            model = slm.Model(None, cache, dtype=dtype)
        except Exception as exc:                     # e.g. no int8 kernels in this torch
            rows.append([dtype, "-", f"unavailable: {type(exc).__name__}", "", "", "", ""])
            continue
        configs = [(slm.DECODING["batch"], items)]
        if dtype == "bfloat16":
            configs.append((1, items[:24]))          # the unbatched baseline, same prompt
        for batch, its in configs:
            secs, tokens, ok = measure(model, its, names, floors, batch)
            rows.append([dtype, batch, len(its), f"**{tokens / secs:.0f}**", f"{len(its) / secs:.1f}",
                         f"{100 * ok / len(its):.1f} %", f"{model.load_s:.1f} s"])
    base = next(r for r in rows if r[0] == "bfloat16" and r[1] == 1)
    best = next(r for r in rows if r[0] == "bfloat16" and r[1] != 1)
    out = [table(f"SLM line rendering, SmolLM2-135M-Instruct, {threads} torch threads (generated tokens/s; "
                 f"batched / unbatched = {float(best[3].strip('*')) / float(base[3].strip('*')):.1f}x)",
                 ["dtype", "batch", "lines", "generated tok/s", "lines/s", "verified as generated", "load"], rows)]
    # cold SLM build of all of orio: fresh line cache, converted model reused
    dst = ROOT / "build" / "bench-slm-cold"
    shutil.rmtree(dst, ignore_errors=True)
    t = time.perf_counter()
    report = pipeline.build_venue(ROOT / "venues" / "orio", dst, render="slm")
    secs = time.perf_counter() - t
    lines = report["lines"]
    total_routes = 2 * len(names) * (len(names) - 1) - sum(report["unreachable"].values())
    t = time.perf_counter()
    again = pipeline.build_venue(ROOT / "venues" / "orio", dst, render="slm")
    noop = time.perf_counter() - t
    out.append(table("Cold SLM build of orio (all routes, both profiles) and a no-op rebuild",
                     ["routes", "unique lines requested", "lines rendered", "verified", "fell back", "cold build",
                      "routes/s", "slm stage", "no-op rebuild", "lines rendered on rebuild"],
                     [[total_routes, lines["requested"], lines["rendered"], lines["slm_verified"], lines["fallback"],
                       f"{secs:.1f} s", f"{total_routes / secs:.0f}", f"{report['seconds'].get('slm', 0):.1f} s",
                       f"{noop:.2f} s", again["lines"]["rendered"]]]))
    return out
