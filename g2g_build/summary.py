"""Route summaries: one or two sentences above the steps ("Take the escalator up to First
Floor. Cinema Orio is about 40 m and 1 min away in all, on your left at the end.").

A summary is identified by what it says besides the destination and the numbers: each
portal that changes floor (kind, up or down, floor) in order, and the destination's side.
Its entries keep ``{destination}``, ``{distance}`` and ``{minutes}`` as placeholders that the
page and the export fill per route, so the book grows with route shapes, not routes. Ids are
kept from the previous build like the phrasebook's.
"""

from __future__ import annotations

import math
import re

import numpy as np

from g2g_build import _steps, phrasing
from g2g_build.phrasebook import KeyBook
from g2g_build.model import STEP_COLUMNS, STEP_ENUMS

_C = {c: i for i, c in enumerate(STEP_COLUMNS)}
_PORTAL, _ARRIVE = STEP_ENUMS["kind"].index("portal"), STEP_ENUMS["kind"].index("arrive")


def minutes(time_s: float) -> int:
    """Whole minutes as the page shows them (at least one)."""
    return max(1, math.floor(time_s / 60 + 0.5))


def key_of(rows: np.ndarray) -> tuple:
    """((portal kind, up/down, floor) of each floor-changing portal, ..., side) of one route's
    step rows."""
    portals = tuple((int(r[_C["portal_kind"]]), int(r[_C["updown"]]), int(r[_C["to_floor"]]))
                    for r in rows if r[_C["kind"]] == _PORTAL and r[_C["updown"]] >= 0)
    return portals + (int(rows[-1][_C["side"]]),)


class SummaryBook(KeyBook):
    """Summary keys in id order; ``ids`` maps one origin's routes to summary ids."""

    def ids(self, steps: np.ndarray, step_ptr: np.ndarray, reach: np.ndarray) -> np.ndarray:
        out = np.full(reach.size, -1, np.int32)
        for j in np.flatnonzero(reach):
            out[j] = self.id(key_of(steps[step_ptr[j]:step_ptr[j + 1]]))
        return out

    def templates(self, lang: str, floor_names: dict[str, str], floors: list[str]) -> list[str]:
        """Every used entry as the templates of ``lang`` write it, placeholders kept; "" for
        unused ones. ``floors`` are the floor ids by index, ``floor_names`` in ``lang``."""
        phrases = phrasing.load_phrases(lang)
        s, w = phrases["summary"], phrases["words"]
        out = [""] * len(self.keys)
        for i in sorted(self._used):
            *portals, side = self.keys[i]
            parts = []
            for kind, updown, to in portals:
                name = floor_names[floors[to]]
                parts.append(s["portal"].format(portal=w["portal"][STEP_ENUMS["portal_kind"][kind]],
                                                updown=w["updown"][STEP_ENUMS["updown"][updown]], to_floor=name,
                                                a_to_floor=phrasing.with_article(phrases, "a", name)))
            where = s["side"][STEP_ENUMS["side"][side]]
            text = (s["travel"].replace("{portals}", s["then"].join(parts)) if parts else s["walk"])
            text = text.replace("{side}", where)
            out[i] = text[0].upper() + text[1:]
        return out


def fill(entry: str, destination: str, distance_m: float, time_s: float) -> str:
    """An entry for one route: its destination, spoken distance and minutes."""
    values = {"destination": destination, "distance": str(_steps.spoken(distance_m)), "minutes": str(minutes(time_s))}
    return re.sub(r"\{(destination|distance|minutes)\}", lambda m: values[m.group(1)], entry)
