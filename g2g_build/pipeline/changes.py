"""What an edit changed: the routes of this build against the published generation's.

The published HDF5 file holds a 64-bit hash of every route and which pairs were reachable;
a build compares each origin's routes with them as it writes the origin, so the counts are
those of the generation that is actually published (a failed build records nothing).
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np

from g2g_build.disk import artefacts
from g2g_build.text.phrasebook import Known, TEXT_COLUMNS


class Previous:
    """The published generation's routes, by POI id: ``hash`` and ``reachable`` per profile,
    the phrasebook's line keys (ids are kept while most of them are still used), the
    summary keys, and what its floors' pieces were made of (``floor``)."""

    def __init__(self, ids: list[str], profiles: dict, keys: list, summary_keys: list, templates=None,
                 path: Path | None = None):
        self.ids, self.profiles, self.keys, self.summary_keys = ids, profiles, keys, summary_keys
        self.templates = templates             # phrasebook.Known, or None
        self.path = path                       # the HDF5 file (its unchanged floors' pieces are copied)
        self.pos = {pid: k for k, pid in enumerate(ids)}

    @classmethod
    def read(cls, current: Path | None, name: str) -> "Previous | None":
        if current is None:
            _known.clear()
            return None
        try:
            path = current / f"{name}.h5"
            with h5py.File(path, "r") as f:
                ids = [x.decode() for x in f[artefacts.POIS]["id"]]
                profiles = {p: {"hash": g["hash"][()], "reachable": np.isfinite(g["dist_m"][()])}
                            for p, g in f[artefacts.ROUTES].items()}
                keys = f[artefacts.LINE_KEYS][()]            # (L, len(TEXT_COLUMNS)) int32
                used = int(f[artefacts.LINE_USED][()].sum())
                summary_keys = [json.loads(k) for k in f[artefacts.SUMMARY_KEYS].asstr()[()]]
                afresh = used * 2 < len(keys) or keys.ndim != 2 or (len(keys) and keys.shape[1] != len(TEXT_COLUMNS))
                templates = _templates(f, path, by_id=not afresh)
        except (OSError, KeyError):
            return None
        if afresh:
            keys = []                      # mostly unused lines, or an older key layout: number afresh
        return cls(ids, profiles, keys, summary_keys, templates, path)

    def floor(self, fid: str, searches: str) -> tuple[str, np.ndarray] | None:
        """(the cache key of floor ``fid``'s pieces, its cells) in the published build, when
        its searches had the key ``searches`` (the same but for the cells); else None."""
        if self.path is None:
            return None
        try:
            with h5py.File(self.path, "r") as f:
                group = f.get(artefacts.pieces(fid))
                if group is None or group.attrs.get(artefacts.SEARCHES_KEY) != searches:
                    return None
                return str(group.attrs[artefacts.PIECES_KEY]), f[f"{artefacts.floor(fid)}/free"][()].astype(bool)
        except (OSError, KeyError):
            return None

    def changed(self, profile: str, ids: list[str], hashes: np.ndarray, reached: np.ndarray):
        """(routes changed, [origin, target] pairs newly unreachable, origin by origin) of a
        profile's whole N x N tables (the routes whose hash is not the published one's; each one of a new origin or target)."""
        prof = self.profiles.get(profile)
        if prof is None:
            return int(reached.sum()), []
        js = self._positions(ids)
        kk = np.flatnonzero(js >= 0)
        old = np.zeros(hashes.shape, np.uint64)
        was = np.zeros(hashes.shape, bool)
        old[np.ix_(kk, kk)] = prof["hash"][np.ix_(js[kk], js[kk])]
        was[np.ix_(kk, kk)] = prof["reachable"][np.ix_(js[kk], js[kk])]
        np.fill_diagonal(was, False)
        return int((old != hashes).sum()), [[ids[i], ids[j]] for i, j in np.argwhere(was & ~reached).tolist()]

    def _positions(self, ids: list[str]) -> np.ndarray:
        """Each POI's index in the published generation, -1 for a new one (once a build)."""
        if getattr(self, "_for", None) is not ids:
            self._for, self._js = ids, np.array([self.pos.get(pid, -1) for pid in ids], np.int64)
        return self._js

    def gone(self, profile: str, ids: list[str]) -> int:
        """Routes from or to POIs that are no longer in the venue."""
        prof = self.profiles.get(profile)
        gone = [self.pos[pid] for pid in self.ids if pid not in set(ids)]
        if prof is None or not gone:
            return 0
        r = prof["reachable"] & ~np.eye(len(self.ids), dtype=bool)
        return int(r[gone, :].sum() + r[:, gone].sum() - r[np.ix_(gone, gone)].sum())


_known: dict = {}          # a file's template text by its identity: what a resident build (``watch``) wrote


def _identity(path: Path) -> tuple:
    st = os.stat(path)
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def remember(path: Path, digest: tuple[str, str], signatures: list, parts: dict) -> None:
    """The template text a build just committed in ``path`` (as ``route_file.fill_phrasebook_h5``
    wrote it), so the next build of this process need not read it back (``watch``). A
    generation's file is never rewritten; its inode, size and mtime say it is the same."""
    _known.clear()
    _known[_identity(path)] = Known(digest[0], digest[1], list(signatures), parts, True)


def _templates(f, path: Path, by_id: bool):
    """The template text of a build's HDF5 file (``route_file``) as ``phrasebook.Known``, or None."""
    key = _identity(path)
    if key not in _known:
        _known.clear()
        _known[key] = _read_templates(f)
    got = _known[key]
    return got and replace(got, by_id=by_id)


def _read_templates(f):
    if artefacts.LINE_PARTS not in f or artefacts.LINE_SIGNATURE not in f \
            or any(ds.ndim for ds in f[artefacts.LINE_PARTS].values()):        # a line a row: an older layout
        return None
    attrs = f[artefacts.PHRASEBOOK].attrs
    return Known(attrs.get(artefacts.TEMPLATE_DIGEST, ""), attrs.get(artefacts.NAMES_DIGEST, ""),
                 f[artefacts.LINE_SIGNATURE].asstr()[()].tolist(),
                 {lang: json.loads(ds.asstr()[()]) for lang, ds in f[artefacts.LINE_PARTS].items()}, True)
