"""Structured steps -> text lines from data templates (``phrases/<lang>.json``).

Variant precedence: for each command the variants are tried in file order and the first one
whose ``{tokens}`` all have values is used (``landmark`` before ``default``, and so on), as in
osrm-text-instructions. A new language is one JSON file.
"""

from __future__ import annotations

import json
import re
from functools import lru_cache
from importlib import resources

from g2g_build.errors import VenueError
from g2g_build.model import Step

_TOKEN = re.compile(r"\{(\w+)\}")


@lru_cache(maxsize=None)
def available_languages() -> tuple[str, ...]:
    """The languages the tool has phrase files for (``phrases/<lang>.json``)."""
    folder = resources.files("g2g_build").joinpath("phrases")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


@lru_cache(maxsize=None)
def load_phrases(lang: str) -> dict:
    if lang not in available_languages():           # a name, never a path
        raise VenueError(f"languages = {lang!r}: no such language (have {', '.join(available_languages())})")
    return json.loads(resources.files("g2g_build").joinpath(f"phrases/{lang}.json").read_text("utf-8"))


def step_tokens(step: Step, names: dict[str, str], floor_names: dict[str, str], words: dict,
                is_first_on_floor: bool = False) -> dict:
    """Token values of one step (already translated)."""
    w = words
    tok = {
        "heading": w["heading"].get(step.heading) if step.heading else None,
        "distance": str(step.distance_m) if step.distance_m is not None else None,
        "landmark": names.get(step.landmark) if step.landmark and step.kind != "arrive" else None,
        "turn": w["turn"].get(step.turn) if step.kind == "turn" else None,
        "portal": w["portal"].get(step.portal_kind) if step.portal_kind else None,
        "updown": w["updown"].get(step.updown) if step.updown else None,
        "to_floor": floor_names.get(step.to_floor) if step.to_floor else None,
        "floor": floor_names.get(step.floor) if step.kind == "continue" and is_first_on_floor else None,
        "destination": names.get(step.landmark) if step.kind == "arrive" else None,
        "side": w["side"].get(step.side) if step.side in ("left", "right") else None,
    }
    return {k: v for k, v in tok.items() if v is not None}


def render_step(step: Step, tokens: dict, phrases: dict) -> str:
    """Fill the most specific variant of the step's command whose tokens are all present."""
    for template in phrases[step.kind].values():
        needed = _TOKEN.findall(template)
        if all(t in tokens for t in needed):
            return _TOKEN.sub(lambda m: tokens[m.group(1)], template)
    raise KeyError(f"no variant of {step.kind!r} fits tokens {sorted(tokens)}")


def template_lines(steps: tuple[Step, ...], lang: str, names: dict[str, str],
                   floor_names: dict[str, str]) -> list[str]:
    """Numbered lines, one per step.

    Examples
    --------
    >>> s = (Step("depart", heading="north", distance_m=12), Step("arrive", landmark="p", side="left"))
    >>> template_lines(s, "en", {"p": "Zara"}, {})
    ['1. Start by walking north for about 12 m.', '2. Finally, you will reach your destination, Zara, on your left.']
    """
    phrases = load_phrases(lang)
    lines = []
    prev = None
    for i, step in enumerate(steps):
        tokens = step_tokens(step, names, floor_names, phrases["words"], prev == "portal")
        lines.append(f"{i + 1}. {render_step(step, tokens, phrases)}")
        prev = step.kind
    return lines
