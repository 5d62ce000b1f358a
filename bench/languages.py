"""What a language costs the kiosk: the generated scale venue built with one language, two and
seven (the grids and pieces come from the cache; routes carry line ids, so only the
phrasebook, the summaries and the venue's names grow). Target: at most 10 % of the site per
added language at 1,000 POIs."""

from bench.common import table
from bench.scale import build

LANGS = ("en", "it", "es", "fr", "de", "zh-Hans", "ar")


def _sizes(vout):
    files = [p for p in (vout / "site").resolve().rglob("*") if p.is_file()]
    text = sum(p.stat().st_size for p in files if p.name in ("phrases.js", "summaries.js", "venue.js"))
    return sum(p.stat().st_size for p in files), text


def run(quick=False):
    n = 250 if quick else 1000
    rows, base = [], None
    for langs in (LANGS[:1], LANGS[:2], LANGS):
        vout, secs, _ = build(n, languages=langs, clean=langs == LANGS[:1])
        site, text = _sizes(vout)
        base = base or site
        per = (site - base) / base / (len(langs) - 1) if len(langs) > 1 else 0.0
        rows.append([", ".join(langs), f"{site / 1e6:.2f} MB", f"{text / 1e6:.2f} MB",
                     f"{(site - base) / 1e6:+.2f} MB", f"{100 * per:.2f} %", f"{secs:.0f} s"])
    return [table(f"Languages: the scale venue at {n} POIs, --render template, same run",
                  ["languages", "site", "of it: phrases, summaries, venue", "against one language",
                   "growth per added language (target 10 %)", "build (the first clean, then the cache warm)"], rows)]
