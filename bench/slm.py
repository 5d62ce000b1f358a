"""SLM benchmark: pattern generation (generated tokens/s and verified share) by dtype and
batch, and cold SLM builds of orio, the hospital and vegalsa with what the model wrote."""

import shutil
import time

from bench.common import ROOT, table
from g2g_build import phrasing, pipeline, slm, wording


def orio_patterns(limit):
    """orio's line patterns, one request each as the build makes them."""
    from g2g_build import export
    out = ROOT / "build" / "bench-slm"
    pipeline.build_venue(ROOT / "venues" / "orio", out, render="template")
    words = phrasing.load_phrases("en")["words"]
    with export.Routes(out / "orio") as routes:
        names = {pid: routes.f["pois"]["name"][i].decode() for i, pid in enumerate(routes.ids)}
        floors = dict(zip(routes.floors, routes.floor_names))
        reqs = {}
        for i in range(len(routes.ids)):
            for _, r in routes.origin_routes("default", i):
                for line, s in zip(r["template"]["en"], r["steps"]):
                    s = slm_step(s)
                    values = wording.facts(s, names, floors)
                    pat = wording.pattern_of(line.split(". ", 1)[1], values)
                    if pat and s.ref != "screen":
                        reqs.setdefault(pat, (pat, pat, wording.describe(s, values, words), s, values))
    return list(reqs.values())[:limit], names, floors


def slm_step(s):
    from g2g_build.model import Step
    return Step(**{k: (tuple(v) if k == "span" and v else v) for k, v in s.items()})


def measure(model, batch, names, floors, size):
    t, tokens, written = time.perf_counter(), 0, 0
    for kind in ("depart", "continue", "turn", "portal", "arrive"):
        mine = [b for b in batch if b[3].kind == kind]
        for i in range(0, len(mine), size):
            got, produced = slm.render_batch(model, (names, floors), mine[i:i + size])
            tokens += produced
            written += sum(1 for g in got.values() if g["variants"])
    return time.perf_counter() - t, tokens, written


def run(quick=False):
    batch, names, floors = orio_patterns(16 if quick else 48)
    cache = __import__("pathlib").Path.home() / ".cache" / "g2g_build" / "models"
    rows = []
    threads = slm.free_cores()
    per_batch = slm.DECODING["batch"] // slm.DECODING["samples"]
    for dtype in ("bfloat16", "float32"):
        model = slm.Model(None, cache, dtype=dtype)
        for size in ([per_batch, 1] if dtype == "bfloat16" else [per_batch]):
            its = batch if size != 1 else batch[:6]
            secs, tokens, written = measure(model, its, names, floors, size)
            rows.append([dtype, size * slm.DECODING["samples"], len(its), f"**{tokens / secs:.0f}**",
                         f"{len(its) / secs:.2f}", f"{100 * written / len(its):.0f} %", f"{model.load_s:.1f} s"])
    out = [table(f"SLM pattern writing, SmolLM2-135M-Instruct, {threads} torch threads, "
                 f"{slm.DECODING['samples']} samples a pattern and one retry round",
                 ["dtype", "rows a batch", "patterns", "generated tok/s", "patterns/s", "patterns with a variant",
                  "load"], rows)]
    venues = ("orio",) if quick else ("orio", "hospital", "vegalsa")
    vrows = []
    for v in venues:
        dst = ROOT / "build" / f"bench-slm-cold-{v}"
        shutil.rmtree(dst, ignore_errors=True)
        t = time.perf_counter()
        report = pipeline.build_venue(ROOT / "venues" / v, dst, render="slm")
        secs = time.perf_counter() - t
        t = time.perf_counter()
        again = pipeline.build_venue(ROOT / "venues" / v, dst, render="slm")
        noop = time.perf_counter() - t
        ln, en = report["lines"], report["lines"]["en"]
        pct = lambda k: f"{100 * en[k] / ln['requested']:.1f} %"
        vrows.append([v, ln["requested"], ln["patterns"], pct("slm_rephrased"), pct("slm_copied"), pct("fallback"),
                      pct("template"), f"{report['seconds'].get('slm', 0):.0f} s", f"{secs:.0f} s",
                      f"{noop:.2f} s", again["lines"]["rendered"]])
    out.append(table("Cold SLM builds (fresh pattern cache, converted model reused) and a no-op rebuild; "
                     "English lines by source",
                     ["venue", "unique lines", "patterns", "slm_rephrased", "slm_copied", "fallback",
                      "template (screen departures)", "slm stage", "cold build", "no-op rebuild",
                      "patterns rendered on rebuild"], vrows))
    return out
