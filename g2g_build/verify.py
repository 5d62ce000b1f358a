"""Independent checks of one text line against its structured step (for SLM output).

A line passes when it says what the step says and nothing else: the same distance and no
other number, the same compass word or turn (side and size), the portal kind, direction and
floor, the landmark or destination, no POI that is not on the route, no early arrival, one
sentence on one line.
"""

from __future__ import annotations

import re

from g2g_build.model import Step

COMPASS_WORDS = ("north-east", "north-west", "south-east", "south-west", "north", "south", "east", "west")
PORTAL_WORDS = {"escalator": ("escalator",), "elevator": ("elevator", "lift"), "stairs": ("stairs", "staircase"),
                "ramp": ("ramp",)}
ARRIVAL = re.compile(r"\b(destination|arriv\w*)\b|\byou('ll| will) (reach|get to|find)\b", re.I)
_NUM = re.compile(r"\d+(?:[.,]\d+)?")


def _has(text: str, word: str) -> bool:
    return re.search(rf"(?<![\w-]){re.escape(word)}(?![\w-])", text, re.I) is not None


def _compass_in(text: str) -> set[str]:
    found, rest = set(), text.lower()
    for w in COMPASS_WORDS:                       # longest first: "north-east" before "north"
        if _has(rest, w):
            found.add(w)
            rest = re.sub(rf"(?<![\w-]){re.escape(w)}(?![\w-])", " ", rest)
    return found


def check_line(line: str, step: Step, *, names: dict[str, str], floor_names: dict[str, str],
               route_pois: set[str], all_pois: dict[str, str], is_last: bool) -> str | None:
    """None when ``line`` states ``step`` faithfully, else the reason it does not.

    Parameters
    ----------
    line : the sentence, without its "N. " number
    step : the structured step
    names : POI id -> name, floor_names : floor id -> name
    route_pois : ids of the POIs this route may mention (origin, landmarks, destination)
    all_pois : every POI id -> name of the venue
    is_last : whether this is the route's last line
    """
    text = line.strip()
    if not text or "\n" in text or len(text) > 220:
        return "not one line of sensible length"
    if re.match(r"^\d+[.)]", text):
        return "carries its own number"
    if re.search(r"[.!?]\s+\S", text.rstrip(".!? ")):
        return "more than one sentence"
    # names: what must appear and what must not
    allowed_names = [all_pois[p] for p in route_pois if p in all_pois] + list(floor_names.values())
    residue = text
    for nm in sorted(allowed_names, key=len, reverse=True):
        residue = residue.replace(nm, " ")
    for pid, nm in all_pois.items():
        if pid not in route_pois and len(nm) > 2 and nm in residue:
            return f"names {nm!r}, which is not on this route"
    numbers = set(_NUM.findall(residue))
    want = {str(step.distance_m)} if step.distance_m is not None else set()
    if numbers != want:
        return f"numbers {sorted(numbers)} but the step says {sorted(want)}"
    if not is_last and step.kind != "arrive" and ARRIVAL.search(text):
        return "claims arrival before the last line"
    compass = _compass_in(residue)
    heading = step.heading if step.kind in ("depart", "continue") else None    # turns speak relative
    if compass != ({heading} if heading else set()):
        return f"direction words {sorted(compass)} but the step says {heading or 'none'}"
    turn_side = None
    if step.turn and step.turn != "straight":
        turn_side = "left" if "left" in step.turn else "right" if "right" in step.turn else None
        if turn_side and not _has(residue, turn_side):
            return f"does not say {turn_side}"
        if step.turn.startswith("slight") and not re.search(r"\bslight", residue, re.I):
            return "drops 'slightly'"
        if step.turn.startswith("sharp") and not re.search(r"\bsharp", residue, re.I):
            return "drops 'sharply'"
        if step.turn == "uturn" and not re.search(r"\b(around|u-turn)\b", residue, re.I):
            return "does not say to turn around"
    dest_side = step.side if step.side in ("left", "right") else None
    if dest_side and not _has(residue, dest_side):
        return f"destination side is not {dest_side}"
    sides = {turn_side, dest_side} - {None}
    wrong = [w for w in ("left", "right") if w not in sides and _has(residue, w)]
    if wrong:
        return "says both left and right" if sides else f"mentions a side ({wrong[0]}) the step does not have"
    if step.kind == "portal":
        if not any(_has(text, w) for w in PORTAL_WORDS[step.portal_kind]):
            return f"does not name the {step.portal_kind}"
        others = [w for k, ws in PORTAL_WORDS.items() if k != step.portal_kind for w in ws]
        if any(_has(text, w) for w in others):
            return "names another kind of portal"
        if step.updown and not _has(text, step.updown):
            return f"does not say {step.updown}"
        if step.updown and floor_names[step.to_floor] not in text:
            return f"does not name {floor_names[step.to_floor]!r}"
    for poi in (step.landmark, step.past, step.origin):
        if poi and names[poi] not in text:
            return f"does not name {names[poi]!r}"
    return None
