"""Names and kinds of places, written once for every format.

- ``clean``: a name as one line, no padding ("  Room  12 " -> "Room 12").
- ``is_name``: a placeholder is no name: empty, punctuation only, or a category word alone
  ("Classroom ", "Classroom -", "-", "Unnamed"), in any language of the phrase files or as
  the source's own category.
- ``names_of``: a source's language map cleaned; a map one of whose texts is a placeholder
  is no name at all (its other languages are the same placeholder translated).
- ``made_up``: a place without a name is called by its category in each language, from the
  phrase files' ``places`` section ("Classroom", "Aula", "Salle de classe"), numbered only
  where two of one category share a floor. Such a name is never said as a landmark.
- ``kind_of``: the one-tap kind (``schema.CATEGORIES``) of a source's category.
- ``landmark_flags``: which POIs may be said as a landmark: not a made-up name, and no name
  (in any language) that another POI of its floor has.
- ``near``: for a POI with a namesake on its floor, a POI near it with a name of its own, so
  that the kiosk's search tells them apart ("Restroom · Level 2, near Stairs 3").
"""

from __future__ import annotations

import math
import re
import unicodedata
from functools import lru_cache

from g2g_build.schema import CATEGORIES, CATEGORY_ALIASES
from g2g_build.text.phrasing import available_languages, load_phrases

PLACEHOLDERS = {"unnamed", "untitled", "noname", "no name", "none", "null", "n/a", "na", "tbd", "unknown", "room",
                "unit", "space"}
# source categories that mean one of the phrase files' (OSM, MLIT and others write them so)
SYNONYMS = {"toilets": "restroom", "toilet": "restroom", "wc": "restroom", "restrooms": "restroom",
            "cafe": "foodservice.coffee", "coffee": "foodservice.coffee", "restaurant": "foodservice",
            "fast_food": "foodservice", "food_court": "foodservice", "eatingdrinking": "foodservice",
            "first_aid": "firstaid", "lift": "elevator", "steps": "stairs", "entry": "entrance", "exit": "entrance",
            "retail": "shop", "vending_machine": "vendingmachine", "coinlocker": "lockers", "locker": "lockers",
            "lost_property": "lostandfound", "info": "information", "conference": "conferenceroom",
            "meetingroom": "conferenceroom", "huddleroom": "conferenceroom", "movietheater": "theater",
            "boardinggate": "gate", "mothersroom": "babychanging", "baby_changing": "babychanging",
            "checkin.desk": "checkin", "ticket": "ticketing"}
# categories whose POIs are the kiosk's one-tap kinds, beyond the kinds' own names and schema's aliases
KINDS = {"firstaid": "first_aid", "foodservice": "food", "foodservice.coffee": "food", "cafe": "food",
         "restaurant": "food", "fast_food": "food", "eatingdrinking": "food", "entrance": "exit", "entry": "exit"}


_SPACES = re.compile(r"[ \t\u00a0\u2000-\u200a\u202f\u205f\u3000]+")


def clean(text) -> str:
    """A name without padding: runs of spaces made one, the ends stripped. Line breaks and
    control characters stay, for the venue's checks to refuse (``limits.not_one_line``)."""
    return _SPACES.sub(" ", str(text or "")).strip(" ")


def _bare(text: str) -> str:
    """Letters and digits only, folded: what a placeholder test compares."""
    return " ".join("".join(ch if ch.isalnum() else " " for ch in unicodedata.normalize("NFKC", text).casefold()).split())


# a label whose value is missing: words, no digit, then a dash, "#", "№", ":" or "/" ("Lab -", "Room #")
_LABEL_ONLY = re.compile(r"^\s*[^\W\d_][^\d]*?\s*[\-\u2010-\u2015#\u2116:/]+\s*$")


def is_name(text: str, category: str = "") -> bool:
    """Is ``text`` (as the source writes it) a name a sign would show, not a placeholder?

    >>> [is_name(t, "classroom") for t in ("Classroom ", "Classroom -", "-", "Classroom 104", "Aula", "Café Nero")]
    [False, False, False, True, False, True]
    >>> [is_name(t, "laboratory") for t in ("Lab -", "Lab 186a", "Кабинет -", "Restroom female", " Café  Nero ")]
    [False, True, False, True, True]
    """
    if _LABEL_ONLY.match(str(text)):
        return False
    bare = _bare(text)
    if not bare:
        return False
    words = category_words() | {_bare(category.replace("_", " ").replace(".", " "))} | \
        {_bare(p) for p in category.split(".")}
    return bare not in words and bare not in PLACEHOLDERS


def names_of(value, category: str = "") -> tuple[tuple[str, str], ...]:
    """A source's names (a language map {tag: text}, or one text under tag "") cleaned and
    sorted; () when one of them is a placeholder (``is_name``)."""
    items = [(str(tag), text) for tag, text in (value.items() if isinstance(value, dict) else
                                                [("", value)] if value else []) if isinstance(text, str) and clean(text)]
    if not items or any(not is_name(text, category) for _, text in items):
        return ()
    return tuple(sorted((tag, clean(text)) for tag, text in items))


def normal(category: str) -> str:
    """A source category as the phrase files key it: lower case, synonyms resolved."""
    cat = str(category or "").strip().lower().replace(" ", "")
    return SYNONYMS.get(cat, cat)


def kind_of(category: str) -> str:
    """The one-tap kind of a category, "" for none; a dotted category by its first part
    ("restroom.female.wheelchair" -> "restroom", "parking.bicycle" -> "parking").

    >>> [kind_of(c) for c in ("restroom.male", "toilets", "firstaid", "parking.ev", "classroom")]
    ['restroom', 'restroom', 'first_aid', 'parking', '']
    """
    cat = normal(category)
    for key in (cat, cat.split(".")[0]):
        kind = KINDS.get(key) or CATEGORY_ALIASES.get(key) or (key if key in CATEGORIES else "")
        if kind:
            return kind
    return ""


def detail_of(category: str) -> str:
    """What a dotted category says beyond its kind ("restroom.female.wheelchair" -> "female
    wheelchair"), for the text and search."""
    return " ".join(normal(category).split(".")[1:])


@lru_cache(maxsize=None)
def _places(lang: str) -> dict:
    return {k: v for k, v in load_phrases(lang).get("places", {}).items() if not k.startswith("_")}


@lru_cache(maxsize=1)
def category_words() -> frozenset:
    """Every category word of every phrase file, as ``_bare`` compares them."""
    return frozenset(_bare(w if isinstance(w, str) else w[0]) for lang in available_languages()
                     for w in _places(lang).values())


def word(category: str, lang: str, space: bool = True) -> tuple[str, str]:
    """(the word, its grammar or "") for a place of ``category`` in ``lang``: the category, else
    its shorter dotted parents, else "room" (a space) or "place"."""
    table, cat = _places(lang), normal(category)
    parts = cat.split(".")
    for key in [".".join(parts[:k]) for k in range(len(parts), 0, -1)] + ["room" if space else "place", "place"]:
        if key in table:
            w = table[key]
            return (w, "") if isinstance(w, str) else (w[0], w[1])
    return ("", "")


def made_up(items, languages, taken=frozenset()) -> list[dict]:
    """Names for places without one: ``items`` are (floor, category, is a space) per place;
    per item {lang: (name, grammar)}, numbered ("Classroom 2") where two items of one
    category share a floor, in item order, skipping a number whose name a real place of the
    floor has (``taken``: (floor, folded name); "Entrance 1" from a ref is not made again).

    >>> [m["en"][0] for m in made_up([("L0", "entrance", False)] * 2, ["en"], {("L0", "entrance 1")})]
    ['Entrance 2', 'Entrance 3']
    """
    seen, total = {}, {}
    for floor, cat, space in items:
        total[floor, normal(cat), space] = total.get((floor, normal(cat), space), 0) + 1
    out = []
    for floor, cat, space in items:
        key = (floor, normal(cat), space)
        words = {lang: word(cat, lang, space) for lang in languages}
        free = lambda n: not any((floor, fold(w + n)) in taken for w, _ in words.values() if w)
        n = ""
        if total[key] > 1 or not free(""):
            seen[key] = seen.get(key, 0) + 1
            while not free(f" {seen[key]}"):
                seen[key] += 1
            n = f" {seen[key]}"
        out.append({lang: (w + n, g) for lang, (w, g) in words.items() if w})
    return out


def fold(text: str) -> str:
    return unicodedata.normalize("NFKC", str(text)).casefold().strip()


def namesakes(pois, languages) -> set[int]:
    """Indices of POIs that share a name, in some language, with another POI of their floor."""
    by = {}
    for i, p in enumerate(pois):
        for lang in languages:
            by.setdefault((p.floor, fold(p.name_in(lang))), []).append(i)
    return {i for group in by.values() if len({*group}) > 1 for i in group}


def landmark_flags(pois, languages) -> list[bool]:
    """Per POI: may a step name it as a landmark? Not a made-up name (``PoiSpec.landmark``
    false), not a name another POI of its floor shares."""
    shared = namesakes(pois, languages)
    return [bool(p.landmark) and i not in shared for i, p in enumerate(pois)]


def near(pois, languages, cell_m=(1.0, 1.0)) -> dict[str, str]:
    """{POI id: the id of a POI near it} for each POI that has a namesake on its floor: among
    the POIs of the floor whose name is its own (a made-up "Stairs 3" too: the list shows it
    with its floor), the nearest, another for each namesake where the floor has enough
    (straight distance between cells), so the search list tells them apart."""
    shared = namesakes(pois, languages)
    groups = {}
    for i in sorted(shared):
        groups.setdefault((pois[i].floor, fold(pois[i].name)), []).append(i)
    out = {}
    for (floor, _), members in groups.items():
        own = [k for k, q in enumerate(pois) if q.floor == floor and k not in shared]
        pairs = sorted((math.hypot((pois[k].cell[0] - pois[i].cell[0]) * cell_m[0],
                                   (pois[k].cell[1] - pois[i].cell[1]) * cell_m[1]), i, k) for i in members for k in own)
        used = set()
        for _, i, k in pairs:
            if pois[i].id not in out and k not in used:
                out[pois[i].id] = pois[k].id
                used.add(k)
        for _, i, k in pairs:                     # more namesakes than places to tell them by
            out.setdefault(pois[i].id, pois[k].id)
    return out


_WORD = re.compile(r"[A-Za-z]+|[0-9]+")


def code(name: str, taken) -> str:
    """A short id for a building from its name, initials and numbers, or "" when that is
    empty or taken.

    >>> code("Main academic building", ()), code("Academic building №3", ()), code("Корпус", ())
    ('MAB', 'ABN3', '')
    """
    words = _WORD.findall(unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode())
    out = "".join(w if w.isdigit() else w[0].upper() for w in words)[:12]
    return out if out and out not in taken else ""
