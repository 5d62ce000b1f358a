"""The phrasebook: one list of unique lines per language; routes store line ids.

A line is identified by what its text says (the step's text-relevant columns), so one
rendering serves every route that uses it. Ids are handed out in first-seen order and kept
from the previous build, so an edit leaves the line ids of unchanged routes as they were;
lines no route uses any more are shipped empty, and the ids start afresh once they are
more than half of the book.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from hashlib import sha256

import numpy as np

from g2g_build.disk import artefacts, cache
from g2g_build.text import phrasing
from g2g_build.schema import STEP_COLUMNS, STEP_ENUMS, STEP_IDS, Step, step_from_row

_C = {c: i for i, c in enumerate(STEP_COLUMNS)}
# the columns a line's wording depends on (exact metres, the points, the portal's id and the
# floors it leaves and walks are not spoken)
TEXT_COLUMNS = ("kind", "turn", "heading", "distance_m", "landmark", "to_floor", "portal_kind", "updown",
                "side", "past", "ref", "origin")
_TEXT = [_C[c] for c in TEXT_COLUMNS]
_KIND, _HEADING, _LANDMARK, _REF = _C["kind"], _C["heading"], _C["landmark"], _C["ref"]
_DEPART, _CONTINUE = STEP_ENUMS["kind"].index("depart"), STEP_ENUMS["kind"].index("continue")
_SCREEN = STEP_ENUMS["ref"].index("screen")


def says_heading(kind, ref, landmark):
    """Whether a line says its step's compass word (enum values; arrays work elementwise):
    not on turns, not on a kiosk's screen-relative departure, not on a walk out of a portal
    that has a landmark ahead."""
    return ((kind == _DEPART) & (ref != _SCREEN)) | ((kind == _CONTINUE) & (landmark < 0))


def line_keys(steps: np.ndarray) -> np.ndarray:
    """The text columns of step rows, the compass word dropped where the line does not say it."""
    keys = steps[:, _TEXT].astype(np.int64)
    keys[:, TEXT_COLUMNS.index("heading")] = np.where(
        says_heading(steps[:, _KIND], steps[:, _REF], steps[:, _LANDMARK]), steps[:, _HEADING], -1)
    return keys


# the key columns that name a POI (a floor's pieces number them within the floor)
POI_COLUMNS = tuple(i for i, c in enumerate(TEXT_COLUMNS) if c in ("landmark", "past", "origin"))


_MIX = np.random.default_rng(12).integers(1, 2**63, len(TEXT_COLUMNS), dtype=np.uint64) | np.uint64(1)


def distinct(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the distinct line keys of step rows (U, len(TEXT_COLUMNS)) int64, in the order of
    their bytes, and the key of each row (R,) int32): the rows by a sort of one 64-bit code
    each (checked: a collision falls back to sorting whole rows), then the distinct ones."""
    keys = np.ascontiguousarray(line_keys(steps))
    if not len(keys):
        return np.zeros((0, len(TEXT_COLUMNS)), np.int64), np.zeros(0, np.int32)
    _, first, inverse = np.unique(keys.astype(np.uint64) @ _MIX, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    if not np.array_equal(keys[first][inverse], keys):
        first, inverse = np.arange(len(keys)), np.arange(len(keys))
    found = keys[first]
    _, order, rank = np.unique(_rows(found), return_index=True, return_inverse=True)
    return found[order], rank.reshape(-1)[inverse].astype(np.int32)


def _rows(keys: np.ndarray) -> np.ndarray:
    """Each row of ``keys`` as one opaque value (whole rows sort and compare by their bytes)."""
    keys = np.ascontiguousarray(keys)
    return keys.view(np.dtype((np.void, keys.dtype.itemsize * keys.shape[1]))).reshape(-1)


def said(step: Step) -> Step:
    """``step`` as its line states it (``line_keys`` for one Step)."""
    kind = STEP_ENUMS["kind"].index(step.kind)
    ref = STEP_ENUMS["ref"].index(step.ref) if step.ref else -1
    keep = says_heading(kind, ref, 0 if step.landmark else -1)
    return step if keep or step.heading is None else replace(step, heading=None)


class KeyBook:
    """Keys in id order, the ids kept from the previous build's ``keys``; ``id(key)`` hands
    out the next id to a new key and marks it used by this build."""

    def __init__(self, keys=()):
        if isinstance(keys, np.ndarray):                # a table of integer keys (the line keys): rows as tuples
            self.keys: list[tuple] = list(map(tuple, keys.tolist()))
        else:
            self.keys = [tuple(tuple(v) if isinstance(v, list) else v for v in k) if any(
                isinstance(v, list) for v in k) else tuple(k) for k in keys]
        self._ids = {k: i for i, k in enumerate(self.keys)}
        self._used: set[int] = set()

    @property
    def used(self) -> np.ndarray:
        """(L,) bool: which entries this build's routes use."""
        out = np.zeros(len(self.keys), bool)
        out[list(self._used)] = True
        return out

    def __len__(self):
        return len(self.keys)

    def id(self, key: tuple) -> int:
        i = self._ids.get(key)
        if i is None:
            i = self._ids[key] = len(self.keys)
            self.keys.append(key)
        self._used.add(i)
        return i


class Phrasebook(KeyBook):
    """Line keys in id order; ``ids(steps)`` maps one route's step rows to line ids."""

    def ids(self, steps: np.ndarray) -> np.ndarray:
        """Line ids of step rows."""
        return self.ids_of(*distinct(steps))

    def ids_of(self, keys: np.ndarray, key_of: np.ndarray) -> np.ndarray:
        """Line ids of rows whose keys are ``keys[key_of]`` (``distinct``)."""
        found = np.array([self.id(key) for key in map(tuple, keys.tolist())], np.int32)
        return found[key_of] if len(found) else np.zeros(0, np.int32)

    def step(self, i: int, names: dict):
        """The Step a line states (what it does not say left out)."""
        row = [-1] * len(STEP_COLUMNS)
        for c, v in zip(_TEXT, self.keys[i]):
            row[c] = v
        return step_from_row(row, names)

    def templates(self, langs, names: dict, poi_names: dict, floor_names: dict, known: "Known | None",
                  digests: tuple[str, str]) -> tuple[dict, list, int]:
        """Every line this build uses as the templates of each language of ``langs`` write it
        (no number), as ``phrasing.render_parts``, [] for the lines of earlier builds that no
        route uses now; each line's signature ("" where unused); and how many (line, language)
        parts were kept from ``known``, the previous build's. ``poi_names`` and ``floor_names``
        are by language; ``digests`` are this build's (``template_digest``, ``names_digest``).

        Nothing is kept unless the phrases and code are the same. While every name is too, and
        the ids still name the keys they named, a line keeps its parts by id; otherwise by its
        signature: its step and the names and grammar of what it names."""
        parts = {lang: [[] for _ in self.keys] for lang in langs}
        sigs, reused = [""] * len(self.keys), 0
        same = known is not None and known.digest == digests[0]
        by_id = same and known.by_id and known.names == digests[1]
        by_sig = {lang: dict(zip(known.signatures, known.parts.get(lang, ()))) for lang in langs} \
            if same and not by_id else {}
        named = _name_keys(langs, poi_names, floor_names)
        for i in sorted(self._used):
            if by_id and i < len(known.signatures) and known.signatures[i]:
                sigs[i] = known.signatures[i]
                for lang in langs:
                    parts[lang][i] = known.parts[lang][i]
                reused += len(langs)
                continue
            sig = sigs[i] = _signature(self.keys[i], names, named)
            step = None
            for lang in langs:
                got = by_sig.get(lang, {}).get(sig)
                reused += bool(got)
                if not got:
                    step = step or self.step(i, names)
                parts[lang][i] = got or phrasing.parts(step, lang, poi_names[lang], floor_names[lang])
        return parts, sigs, reused


@dataclass(frozen=True)
class Known:
    """A previous build's template text (``/phrasebook`` of its HDF5 file): the digests it was
    made under, each line's signature and parts (by language) by id, and whether its ids still
    name the keys they named (``by_id``: the book was not numbered afresh)."""
    digest: str
    names: str
    signatures: list
    parts: dict
    by_id: bool


def names_digest(languages, poi_names: dict, floor_names: dict, names: dict) -> str:
    """Every name and its grammar in every language, and the ids the line keys index."""
    blob = repr([(sorted(poi_names[lang].items()), sorted(floor_names[lang].items())) for lang in languages]
                + [sorted(names.items())])
    return sha256(blob.encode()).hexdigest()[:32]


def template_digest(languages) -> str:
    """What the template text of every line depends on besides its ``signature``: the phrase
    files and the code that renders them."""
    blob = [phrasing.digest(lang).encode() for lang in languages]     # the files as this build read them
    blob.append(cache.code_key(artefacts.TEMPLATES).encode())
    return sha256(b"\0".join(blob)).hexdigest()[:32]


# (position in a line key, the kind of id it indexes)
_ID_COLUMNS = tuple((k, STEP_IDS[c]) for k, c in enumerate(TEXT_COLUMNS) if c in STEP_IDS)


def _name_keys(langs, poi_names: dict, floor_names: dict) -> dict:
    """Per id a POI or floor has, its names and grammar in every language of ``langs``, as
    one string (an id may be both a POI's and a floor's)."""
    out = {}
    for kind, by_lang in (("poi", poi_names), ("floor", floor_names)):
        for v in by_lang[langs[0]] if langs else ():
            out[v] = out.get(v, "") + repr((kind, [by_lang[lang][v] for lang in langs]))   # Name: its grammar too
    return out


def _signature(key: tuple, names: dict, named: dict) -> str:
    """What one line's template text depends on besides ``template_digest``: the step its key
    states, each POI and floor it names given by its names and grammar in every language, not
    by its id or index (text never shows an id). A line whose signature is as before keeps its
    text, so an edit that adds, removes or renames one POI, or numbers the POIs afresh, renders
    again only the lines that name a changed name."""
    said = list(key)
    refs = []
    for k, kind in _ID_COLUMNS:
        if key[k] >= 0:
            said[k] = -2
            refs.append(named.get(names[kind][key[k]], ""))
    return sha256(f"{said!r}{refs!r}".encode()).hexdigest()[:16]
