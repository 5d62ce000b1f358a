"""`python -m bench [router[:scenarios,pairs,query,compile]] [slm] [wording] [kiosk] [scale] [languages] [distributed] [live[:new]]
[venues] [--quick]`:
run benchmarks, print the tables and save them to build/bench.md; the tables of each part run
whole (no ``:subset``, no ``--quick``) replace that part's in docs/benchmarks.md."""

import re
import sys

from bench.common import ROOT

DOCS = ROOT / "docs" / "benchmarks.md"


def write_docs(page: str, part: str, tables: list) -> str:
    """``page`` with the text between ``<!-- bench:part -->`` and ``<!-- /bench:part -->``
    replaced by ``tables``; a page without that part's markers is an error (the page names
    every part it shows)."""
    block = re.compile(rf"(<!-- bench:{re.escape(part)} -->\n).*?(\n<!-- /bench:{re.escape(part)} -->)", re.S)
    if not block.search(page):
        raise SystemExit(f"{DOCS.relative_to(ROOT)}: no <!-- bench:{part} --> block to write the tables into")
    body = "\n\n".join(t.strip("\n") for t in tables)
    return block.sub(lambda m: m.group(1) + body + m.group(2), page, count=1)


def main(argv):
    parts = argv or ["router", "slm", "wording", "kiosk", "scale", "languages", "distributed", "live", "venues"]
    quick = "--quick" in parts
    parts = [p for p in parts if not p.startswith("--")]
    out = ["# Benchmark results (`make bench`)", "",
           "Medians of repeated runs on this 2-core machine; peers measured in the same run.", ""]
    whole = {}
    for name in parts:                    # "router" or "router:query,compile" for some parts
        name, _, sub = name.partition(":")
        mod = __import__(f"bench.{name}", fromlist=["run"])
        tables = list(mod.run(quick=quick, **({"parts": tuple(sub.split(","))} if sub else {})))
        for t in tables:
            print(t, flush=True)
            out.append(t)
        if not quick and not sub:
            whole[name] = tables
    dest = ROOT / "build" / "bench.md"
    dest.parent.mkdir(exist_ok=True)
    dest.write_text("\n".join(out))
    print(f"written to {dest.relative_to(ROOT)}")
    if whole:
        page = DOCS.read_text()
        for name, tables in whole.items():
            page = write_docs(page, name, tables)
        DOCS.write_text(page)
        print(f"{', '.join(whole)} written into {DOCS.relative_to(ROOT)}")


if __name__ == "__main__":
    main(sys.argv[1:])
