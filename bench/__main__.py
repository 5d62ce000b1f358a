"""`python -m bench [router] [slm] [kiosk] [scale]`: run benchmarks, print and save tables."""

import sys

from bench.common import ROOT


def main(argv):
    parts = argv or ["router", "slm", "kiosk", "scale"]
    quick = "--quick" in parts
    parts = [p for p in parts if not p.startswith("--")]
    out = ["# Benchmark results (`make bench`)", "",
           "Medians of repeated runs on this 2-core machine; peers measured in the same run.", ""]
    for name in parts:
        mod = __import__(f"bench.{name}", fromlist=["run"])
        for t in mod.run(quick=quick):
            print(t, flush=True)
            out.append(t)
    dest = ROOT / "build" / "bench.md"
    dest.parent.mkdir(exist_ok=True)
    dest.write_text("\n".join(out))
    print(f"written to {dest.relative_to(ROOT)}")


main(sys.argv[1:])
