"""The operator's review of the model's wording, once per pattern.

A venue has few patterns (a line's words with its names, number and compass word as
placeholders), so a person can read them all: ``python -m g2g_build review build/<venue>``
writes ``build/<venue>/check/wording.html``, every model pattern in use beside its template
with an example from a real route, each with its key (``wording.key``), and
``check/wording.toml``, a starter file of every key. The decisions go in
``venues/<name>/wording.toml`` (``approve = [...]``, ``reject = [...]``) and survive rebuilds:
the key is the pattern's hash. With ``[wording] mode = "approved"`` in venue.toml only
approved patterns are published.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from g2g_build.disk import artefacts
from g2g_build.disk.inputs import read_text
from g2g_build.routing import export
from g2g_build.text import phrasebook, summary, wording
from g2g_build.errors import VenueError
from g2g_build.schema import Step
from g2g_build.kiosk.site import render, template_files
from g2g_build.sources import venue as venue_mod


def _template_pattern(text: str, step: Step, names: dict, floors: dict) -> str:
    values = wording.facts(phrasebook.said(step), names, floors)
    return wording.pattern_of(text, values) or text


def patterns(vout: Path) -> list[dict]:
    """Every model pattern the build publishes: {key, kind ("line" or "summary"), model,
    template, example, uses (lines or summary entries)}, lines first, in key order."""
    with export.Routes(vout) as r:
        names_en = r.poi_names["en"] if "en" in r.languages else {}
        floors_en = dict(zip(r.floors, r.floor_names))
        got: dict[str, dict] = {}
        f = r.f
        if artefacts.LINE_PATTERN not in f:
            raise VenueError(f"{r.path}: built before the review existed: rebuild the venue")
        pats = f[artefacts.LINE_PATTERN].asstr()[()].tolist()
        book = phrasebook.Phrasebook([tuple(k) for k in f[artefacts.LINE_KEYS][()].tolist()])
        for i, pat in enumerate(pats):
            if not pat:
                continue
            k = wording.key(pat)
            entry = got.setdefault(k, {"key": k, "kind": "line", "model": pat, "uses": 0, "example": r.text["en"][i],
                                       "template": _template_pattern(r.template["en"][i], book.step(i, r.names),
                                                                     names_en, floors_en)})
            entry["uses"] += 1
        keys = {v: k for k, v in r.summary_of.items()}
        sums = {}
        for sid, (text, source) in enumerate(zip(r.summaries.get("en", []), r.summary_source)):
            if source == "slm_rephrased" and sid in keys:
                k = wording.key(text)
                entry = sums.setdefault(k, {"key": k, "kind": "summary", "model": text, "uses": 0, "sid": sid,
                                            "template": summary.render_key(keys[sid], r.summary_parts["en"])})
                entry["uses"] += 1
        _examples(r, sums)
    return sorted(got.values(), key=lambda e: e["key"]) + sorted(sums.values(), key=lambda e: e["key"])


def _examples(r: export.Routes, sums: dict) -> None:
    """A real route for each summary pattern: the first in a profile's summary table
    (``/routes/<profile>/summary``) whose destination takes the book's entry."""
    plain = np.array([not number for _, number in r.subjects["en"]])
    for profile in r.profiles:
        table = r.f[artefacts.route(profile, "summary")][()]
        for e in sums.values():
            hits = np.argwhere((table == e["sid"]) & plain[None, :]) if "example" not in e else ()
            if len(hits):
                i, j = hits[0].tolist()
                e["example"] = r.route(profile, r.ids[i], r.ids[j])["summary"]["en"]
    for e in sums.values():
        e.setdefault("example", e["model"])


def write(vout: Path, venue_dir: Path | None = None) -> dict:
    """``check/wording.html`` and ``check/wording.toml`` of a built venue; the current
    decisions are read from ``venue_dir``'s wording.toml (default ``venues/<name>``)."""
    vout = Path(vout)
    venue_dir = Path(venue_dir) if venue_dir else Path("venues") / vout.name
    toml = venue_dir / "venue.toml"
    spec = venue_mod.parse_venue(read_text(toml), toml, venue_dir) if toml.is_file() else None
    decisions = wording.Decisions(spec.wording_mode, spec.wording_approve, spec.wording_reject) if spec else \
        wording.Decisions()
    rows = patterns(vout)
    for row in rows:
        row["decision"] = ("approved" if row["key"] in decisions.approve else
                           "rejected" if row["key"] in decisions.reject else "not reviewed")
    counts = {d: sum(r["decision"] == d for r in rows) for d in ("approved", "rejected", "not reviewed")}
    check = vout / "check"
    check.mkdir(parents=True, exist_ok=True)
    html = render(template_files(), "wording.html.j2", venue=vout.name, mode=decisions.mode, rows=rows, counts=counts)
    (check / "wording.html").write_text(html, "utf-8")
    starter = ["# decisions for venues/%s/wording.toml: move each key to approve or reject" % vout.name,
               "approve = [", *[f'  # "{r["key"]}",   # {r["kind"]}: {json.dumps(r["model"], ensure_ascii=False)}'
                                 for r in rows], "]", "reject = [", "]", ""]
    (check / "wording.toml").write_text("\n".join(starter), "utf-8")
    return {"patterns": len(rows), **counts, "html": str(check / "wording.html"), "mode": decisions.mode}
