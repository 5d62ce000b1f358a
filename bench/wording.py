"""Wording benchmark (issue 25): what a visitor reads, over every route of both profiles of
orio, the hospital and vegalsa, built with the default model: hidden turns, summaries that
imply more than the route, the language check, the model's share and landmarks.

``python -m bench wording`` builds into build/bench-wording (the pattern cache makes a
second run quick); ``measure(build_dir)`` reads any built venue."""

import json
import re
import statistics
import sys

from bench.common import ROOT, table
from g2g_build.verify import lexicon

NEAR = lexicon("en").summary["near"]  # after the last floor, words that place the destination at the portal

sys.path.insert(0, str(ROOT / "tests"))
from instructions import hidden_turn  # noqa: E402  (the tests' own independent check)



def _after_last_portal(route) -> list:
    steps = route["steps"]
    last = max((i for i, s in enumerate(steps) if s["kind"] == "portal"), default=-1)
    return steps[last + 1:]


def summary_faults(route, floor_names) -> tuple[bool, bool]:
    """(says "then / there" of the destination while a turn follows the last portal, gives
    a side without "at the end" while steps follow it) for the route's English summary."""
    text = route["summary"]["en"]
    tail_at = max((text.rfind(f) + len(f) for f in floor_names if f in text), default=0)
    after = _after_last_portal(route)
    turns = any(s["kind"] == "turn" or s["turn"] not in (None, "straight") for s in after)
    walks = any(s["exact_m"] > 0 for s in after)
    near = bool(NEAR.search(text[tail_at:])) and turns
    no_end = walks and bool(re.search(r"\b(left|right|ahead)\b", text)) and "at the end" not in text
    return near, no_end


def measure(build_dir):
    """The wording figures of one built venue (``build/<venue>``)."""
    from g2g_build import export, phrasing
    out = {"routes": 0, "hidden60": 0, "hidden45": 0, "steps": [], "turns": 0, "turns_named": 0, "near": 0,
           "no_end": 0, "lines": 0, "model_lines": 0, "model_summaries": 0,
           "awkward": {"en": set(), "it": set()}, "unique": {"en": set(), "it": set()}}
    with export.Routes(build_dir) as routes:
        cell_m = routes.cell_size_m
        floors = set(routes.floor_names)
        for line in routes.lines(("default", "step_free")):
            r = json.loads(line)
            out["routes"] += 1
            worst = hidden_turn(r, cell_m)
            out["hidden60"] += worst >= 60
            out["hidden45"] += worst >= 45
            out["steps"].append(len(r["steps"]))
            turns = [s for s in r["steps"] if s["kind"] == "turn"]
            out["turns"] += len(turns)
            out["turns_named"] += sum(s["landmark"] is not None for s in turns)
            near, no_end = summary_faults(r, floors)
            out["near"] += near
            out["no_end"] += no_end
            for lang in out["unique"]:
                if lang in r["text"]:
                    out["unique"][lang].update(t.split(". ", 1)[1] for t in r["text"][lang])
                    out["unique"][lang].add(r["summary"][lang])
            en = [t.split(". ", 1)[1] for t in r["text"]["en"]]
            out["lines"] += len(en)
            out["model_lines"] += sum(s == "slm_rephrased" for s in r["source"])
            out["model_summaries"] += r["summary_source"]["en"] == "slm"
    for lang, texts in out["unique"].items():
        out["awkward"][lang] = {t for t in texts if phrasing.awkward(t, lang)}
    return out


def run(quick=False):
    from g2g_build import pipeline
    rows = []
    for v in ("orio",) if quick else ("orio", "hospital", "vegalsa"):
        dst = ROOT / "build" / "bench-wording"
        pipeline.build_venue(ROOT / "venues" / v, dst, render="slm")
        m = measure(dst / v)
        n = m["routes"]
        pct = lambda a, b: f"{100 * a / max(b, 1):.1f} %"
        rows.append([v, n, f"**{m['hidden60']}**", f"**{m['hidden45']}** ({pct(m['hidden45'], n)})",
                     statistics.median(m["steps"]), f"**{m['near']}**", f"**{m['no_end']}**",
                     " / ".join(f"{len(m['unique'][l]) - len(m['awkward'][l])} of {len(m['unique'][l])}"
                                for l in ("en", "it")),
                     f"**{pct(m['model_lines'], m['lines'])}**",
                     f"**{pct(m['model_summaries'], n)}**",
                     f"**{pct(m['turns_named'], m['turns'])}**"])
    return [table("Wording: every route of both profiles, default model (targets: 0 hidden turns of 60 degrees, "
                  "at most 0.5 % of 45, median steps at most 5 on vegalsa, 0 misleading summaries, the language "
                  "check on 100 % of lines, at least 60 % of English lines and 80 % of summaries the model's, "
                  "40 % of vegalsa turns with a landmark)",
                  ["venue", "routes", "hidden turns >= 60 deg", ">= 45 deg", "median steps",
                   "summaries: then/there with a turn after the last portal", "side without 'at the end'",
                   "unique texts passing the language check (en / it)", "English lines the model's",
                   "routes whose summary is the model's", "turns naming a landmark"], rows)]
