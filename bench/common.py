import hashlib
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "data"


def timed(fn, repeat=3):
    """Median wall time of ``repeat`` calls and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def table(title, header, rows):
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def fmt_s(s):
    return f"{s * 1000:.1f} ms" if s < 1 else f"{s:.2f} s"


def tree_digest(site: Path) -> dict:
    """SHA-256 of every file under ``site``, by relative path."""
    return {str(p.relative_to(site)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(site.rglob("*")) if p.is_file()}


def h5_datasets(path) -> dict:
    """Every dataset of an HDF5 file, by name."""
    import h5py
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def same_build(a: Path, b: Path) -> bool:
    """Do two builds of one venue (``<out>/<venue>``) have byte-identical sites and equal
    HDF5 datasets?"""
    if tree_digest(a / "site") != tree_digest(b / "site"):
        return False
    da, db = h5_datasets(a / f"{a.name}.h5"), h5_datasets(b / f"{b.name}.h5")
    return da.keys() == db.keys() and all(np.array_equal(da[k], db[k]) for k in da)
