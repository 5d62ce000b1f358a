"""Content keys and the artefact cache under ``build/<venue>/cache/<stage>/<key>.*``."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import h5py
import numpy as np

from g2g_build import store


def key(stage: str, version: int, params, inputs=()) -> str:
    """sha256 of (stage, version, canonical JSON params, input keys), as doit's config_changed.

    >>> key("grid", 1, {"b": 1, "a": 2}) == key("grid", 1, {"a": 2, "b": 1})
    True
    """
    blob = json.dumps([stage, version, params, list(inputs)], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


class FileHashes:
    """doit's cheap-first check for raw inputs: same (mtime, size) -> stored hash, else rehash."""

    def __init__(self, path: Path):
        self.path = path
        self.known = store.read_json(path) if path.is_file() else {}

    def __call__(self, file: Path) -> str:
        st = os.stat(file)
        sig = [st.st_mtime_ns, st.st_size]
        entry = self.known.get(str(file))
        if entry and entry[:2] == sig:
            return entry[2]
        digest = hashlib.sha256(Path(file).read_bytes()).hexdigest()
        self.known[str(file)] = [*sig, digest]
        return digest

    def save(self):
        store.write_json(self.path, self.known)


class Cache:
    def __init__(self, root: Path):
        self.root = root

    def _path(self, stage, k, ext):
        return self.root / stage / f"{k}.{ext}"

    def get_json(self, stage, k):
        p = self._path(stage, k, "json")
        return store.read_json(p) if p.is_file() else None

    def put_json(self, stage, k, obj):
        store.write_json(self._path(stage, k, "json"), obj)

    def get_arrays(self, stage, k) -> dict | None:
        p = self._path(stage, k, "h5")
        if not p.is_file():
            return None
        with h5py.File(p, "r") as f:
            return {name: f[name][()] for name in f}

    def put_arrays(self, stage, k, arrays: dict):
        def fill(f):
            for name, arr in arrays.items():
                f.create_dataset(name, data=np.asarray(arr), compression="gzip" if np.asarray(arr).size > 64 else None)
        store.write_h5(self._path(stage, k, "h5"), fill)

    def get_npz(self, stage, k) -> dict | None:
        p = self._path(stage, k, "npz")
        if not p.is_file():
            return None
        with np.load(p) as z:
            return {name: z[name] for name in z.files}

    def put_npz(self, stage, k, arrays: dict):
        import io
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        store.atomic_write(self._path(stage, k, "npz"), buf.getvalue())
