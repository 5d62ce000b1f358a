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


TINYLLAMA = dict(vocab_size=32000, hidden_size=2048, intermediate_size=5632, num_hidden_layers=22,
                 num_attention_heads=32, num_key_value_heads=4, max_position_embeddings=2048)


def generate_rate(lm, batch, prompt=120, new=32):
    """Generated tokens/s of ``lm`` (greedy, KV cache, every row runs ``new`` tokens) for
    ``batch`` random prompts of ``prompt`` tokens: the work one pattern batch does."""
    import torch
    ids = torch.randint(3, 3000, (batch, prompt))
    with torch.inference_mode():
        lm.generate(ids[:, :16], max_new_tokens=2, min_new_tokens=2, do_sample=False)          # warm up
        t = time.perf_counter()
        lm.generate(ids, max_new_tokens=new, min_new_tokens=new, do_sample=False, pad_token_id=0)
    return batch * new / (time.perf_counter() - t)


def model_cost(cache):
    """SmolLM2-135M (the bundled model) beside a random-weight model of TinyLlama-1.1B-Chat's
    exact shape (the paper's model), bf16, same prompts and run."""
    import torch
    from transformers import LlamaConfig, LlamaForCausalLM
    rows = []
    smol = slm.Model(None, cache).lm
    default = torch.get_default_dtype()
    torch.set_default_dtype(torch.bfloat16)
    try:
        t = time.perf_counter()
        tiny = LlamaForCausalLM(LlamaConfig(**TINYLLAMA)).eval()
        made = time.perf_counter() - t
    finally:
        torch.set_default_dtype(default)
    for name, lm in (("SmolLM2-135M-Instruct", smol), ("TinyLlama-1.1B shape, random weights", tiny)):
        params = sum(p.numel() for p in lm.parameters()) / 1e6
        r1, r16 = generate_rate(lm, 1), generate_rate(lm, 16)
        rows.append([name, f"{params:.0f} M", f"{r1:.1f}", f"**{r16:.0f}**"])
    ratio = float(rows[0][3].strip("*")) / float(rows[1][3].strip("*"))
    return table(f"Model cost on this machine: generated tok/s, bf16, 120-token prompts, 32 new tokens "
                 f"(the 1.1B model was built in {made:.0f} s; SmolLM2 is {ratio:.1f}x faster batched)",
                 ["model", "parameters", "batch 1", "batch 16"], rows)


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
    out.append(model_cost(cache))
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
        sm = report["summaries"]
        vrows.append([v, ln["requested"], ln["patterns"], pct("slm_rephrased"), pct("slm_copied"), pct("fallback"),
                      pct("template"), f"{sm['en']['slm_rephrased']} of {sm['requested']}",
                      f"{report['seconds'].get('slm', 0):.0f} s", f"{secs:.0f} s", f"{noop:.2f} s",
                      again["lines"]["rendered"]])
    out.append(table("Cold SLM builds (fresh pattern cache, converted model reused) and a no-op rebuild; "
                     "English lines by source",
                     ["venue", "unique lines", "patterns", "slm_rephrased", "slm_copied", "fallback",
                      "template (screen departures)", "summaries the model wrote", "slm stage", "cold build",
                      "no-op rebuild",
                      "patterns rendered on rebuild"], vrows))
    return out
