"""Content keys and the artefact cache under ``build/<venue>/cache/<stage>/<key>.*``.

Every entry is its sha256 (32 bytes) followed by its payload (compact JSON or an ``.npz``
of arrays), written to a temp name and renamed. An entry whose checksum or format is wrong
(a crash, a full disk, a hand edit) is dropped with one warning and recomputed. The build
records the entries it used in its generation, so ``prune`` can drop the rest.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
from pathlib import Path

import numpy as np

from g2g_build import store

log = logging.getLogger(__name__)


def key(stage: str, version: int, params, inputs=()) -> str:
    """sha256 of (stage, version, canonical JSON params, input keys), as doit's config_changed.

    >>> key("grid", 1, {"b": 1, "a": 2}) == key("grid", 1, {"a": 2, "b": 1})
    True
    """
    blob = json.dumps([stage, version, params, list(inputs)], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def library_versions(names) -> list[str]:
    """``name==version`` of installed distributions (part of the keys of what they shape)."""
    from importlib import metadata
    out = []
    for name in names:
        try:
            out.append(f"{name}=={metadata.version(name)}")
        except metadata.PackageNotFoundError:
            out.append(f"{name} missing")
    return out


class FileHashes:
    """doit's cheap-first check for raw inputs: same (mtime, size) -> stored hash, else rehash."""

    def __init__(self, cache: "Cache"):
        self.cache = cache
        self.known = cache.get_json("files", "hashes") or {}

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
        self.cache.put_json("files", "hashes", self.known)


class Cache:
    def __init__(self, root: Path):
        self.root = Path(root)
        self.used: set[str] = set()        # entries read or written by this build

    def _path(self, stage, k, ext):
        return self.root / stage / f"{k}.{ext}"

    def _read(self, path: Path) -> bytes | None:
        try:
            blob = path.read_bytes()
        except FileNotFoundError:
            return None
        payload = blob[32:]
        if len(blob) < 32 or hashlib.sha256(payload).digest() != blob[:32]:
            self._drop(path, "checksum mismatch")
            return None
        self._use(path)
        return payload

    def _write(self, path: Path, payload: bytes) -> None:
        store.atomic_write(path, hashlib.sha256(payload).digest() + payload)
        self._use(path)

    def _use(self, path: Path) -> None:
        self.used.add(str(path.relative_to(self.root)))

    def _drop(self, path: Path, why: str) -> None:
        log.warning("%s: damaged cache entry (%s): dropped, recomputing", path, why)
        path.unlink(missing_ok=True)

    def get_json(self, stage, k):
        path = self._path(stage, k, "json")
        payload = self._read(path)
        if payload is None:
            return None
        try:
            return json.loads(payload)
        except ValueError as exc:
            self._drop(path, str(exc))
            return None

    def put_json(self, stage, k, obj):
        self._write(self._path(stage, k, "json"),
                    json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode())

    def get_npz(self, stage, k, fields=None) -> dict | None:
        """The arrays of an entry; with ``fields``, only an entry holding exactly those."""
        path = self._path(stage, k, "npz")
        payload = self._read(path)
        if payload is None:
            return None
        try:
            with np.load(io.BytesIO(payload), allow_pickle=False) as z:
                out = {name: z[name] for name in z.files}
        except (ValueError, OSError, EOFError) as exc:
            self._drop(path, str(exc))
            return None
        if fields is not None and set(out) != set(fields):
            self._drop(path, f"holds {sorted(out)}, not {sorted(fields)}")
            return None
        return out

    def put_npz(self, stage, k, arrays: dict):
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        self._write(self._path(stage, k, "npz"), buf.getvalue())


def remove_temp_files(root: Path) -> int:
    """Delete the temp files of writes a crash interrupted; returns how many."""
    n = 0
    for path in Path(root).glob("*/.*.tmp"):
        path.unlink(missing_ok=True)
        n += 1
    return n


def prune(root: Path, keep: set[str]) -> int:
    """Delete every entry not in ``keep`` (paths relative to ``root``); returns how many."""
    n = 0
    for path in Path(root).glob("*/*"):
        rel = str(path.relative_to(root))
        if path.is_file() and rel not in keep and not rel.startswith("files/"):
            path.unlink(missing_ok=True)
            n += 1
    return n
