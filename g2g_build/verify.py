"""Independent checks of one text line against its structured step (for SLM output).

A line passes when it says what the step says and nothing else: the same distance and no
other number, the same compass word or turn (side and size), the portal kind, direction and
floor, the landmark, the POI passed, the origin left or destination, no POI that is not on
the route, no floor the step does not go to, no early arrival, one sentence on one line.
"""

from __future__ import annotations

import re
from functools import lru_cache

from g2g_build.model import Step

COMPASS_WORDS = ("north-east", "north-west", "south-east", "south-west", "north", "south", "east", "west")
PORTAL_WORDS = {"escalator": ("escalator",), "elevator": ("elevator", "lift"), "stairs": ("stairs", "staircase"),
                "ramp": ("ramp",)}
ARRIVAL = re.compile(r"\b(destination|arriv\w*)\b|\byou('ll| will) (reach|get to|find)\b", re.I)
_NUM = re.compile(r"\d+(?:[.,]\d+)?")
# an instruction says what to do: a verb of its kind
VERBS = {
    "depart": r"walk|head|go|set off|start|leave|come out|step out|exit|continue|carry on|make your way|proceed",
    "continue": r"walk|head|go|leave|step out|get off|come off|off the|exit|continue|carry on|make your way|proceed",
    "turn": r"turn|bear|go|keep|head|veer",
    "portal": r"take|ride|use|go|head|climb|step on",
    "arrive": r"arriv|reach|find|see|you.ll|is|are|will be|be there",
}
# each name a step carries, in its role: the words that may come just before it
ROLES = {"origin": r"leave|out of|from|exit|exiting|leaving",
         "towards": r"towards?|to|for|in the direction of|heading for",
         "at": r"at|by|near|reach|reaching|beside|after",
         "past": r"past|passing|pass|by|beside|alongside"}
# the words a line may use besides its names and number: the English templates' own and these
# plain synonyms; anything else ("the top floor", "over your shoulder") is content the step
# does not have
SYNONYMS = """a about after ahead along alongside an and approximately are around arrive arrived arriving as
at away be bear bearing by carry come coming continue continuing destination direction down end exit exiting
far find follow following for from get go going goal have head heading here in into is it just keep
keeping leave leaving left look make metre metres meter meters more move near now of off on once onto
or out over pass passing past proceed reach reaching ride riding right roughly see set sharp sharply short
slight slightly start starting step stop straight take taking that the then there this through to toward
towards turn turning until up use using veer walk walking way when will with within you you'll your""".split()
# in a summary, after its last floor: words that put the destination at the portal or next in line
NEAR = re.compile(r"\b(then|there|here|just|right away|immediately|directly|outside|next to)\b", re.I)
_CAPITAL = re.compile(r"(?<![:.!?]\s)(?<!^)\b[A-Z][\w'-]*")


@lru_cache(maxsize=1)
def _vocabulary() -> frozenset:
    from g2g_build.phrasing import load_phrases
    words = set(SYNONYMS)

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if not k.startswith("_"):
                    walk(v)
        elif isinstance(node, str):
            words.update(re.findall(r"[a-z']+", re.sub(r"\{\w+\}", " ", node.lower())))
    # the words of the lines: not the language check's reasons, not the kiosk's buttons
    walk({k: v for k, v in load_phrases("en").items() if k not in ("avoid", "kinds")})
    return frozenset(words)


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
    # names: what must appear and what must not (a floor only where a portal goes to it)
    allowed_names = [all_pois[p] for p in route_pois if p in all_pois]
    floor = floor_names.get(step.to_floor) if step.kind == "portal" and step.updown else None
    residue = text
    for nm in sorted(allowed_names + ([floor] if floor else []), key=len, reverse=True):
        residue = residue.replace(nm, " ")
    for pid, nm in all_pois.items():
        if pid not in route_pois and len(nm) > 2 and nm in residue:
            return f"names {nm!r}, which is not on this route"
    for nm in floor_names.values():
        if nm.lower() in residue.lower():
            return f"names the floor {nm!r}, which the step does not go to"
    numbers = set(_NUM.findall(residue))
    want = {str(step.distance_m)} if step.distance_m is not None else set()
    if numbers != want:
        return f"numbers {sorted(numbers)} but the step says {sorted(want)}"
    if not is_last and step.kind != "arrive" and ARRIVAL.search(text):
        return "claims arrival before the last line"
    vocabulary = _vocabulary() if step.ref == "screen" else _vocabulary() - {"screen", "front"}
    extra = sorted({w for w in re.findall(r"[a-z']+", residue.lower()) if w not in vocabulary})
    if extra:
        return f"says {extra[0]!r}, which is not a fact of the step"
    invented = _CAPITAL.findall(residue.strip())
    if invented:
        return f"names {invented[0]!r}, which is not a fact of the step"
    if not re.search(rf"\b({VERBS[step.kind]})", residue, re.I):
        return f"has no verb a {step.kind} step needs"
    if step.kind != "portal" and re.search(r"\b(take|taking|ride|use|board)\b", residue, re.I):
        return ("tells the visitor to take the portal they are leaving" if step.kind == "continue"
                else "tells the visitor to take something on a walk")
    odd = [w for w in re.findall(r"[a-z]+(?:-[a-z]+)+", residue.lower())
           if set(w.split("-")) & {"north", "south", "east", "west"} and w not in COMPASS_WORDS]
    if odd:
        return f"says {odd[0]!r}, which is not one of the eight compass words"
    if step.kind == "continue" and step.portal_kind and not re.search(r"\b(leave|leaving|off|out of|exit|exiting)\b",
                                                                      residue, re.I):
        return "does not say to leave the portal"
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
        if not step.turn.startswith("slight") and re.search(r"\b(keep|bear|veer)\w*\W+(\w+\W+)?(left|right)\b",
                                                             residue, re.I):
            return "softens the turn to a keep or bear"
        if step.turn == "uturn" and not re.search(r"\b(around|u-turn)\b", residue, re.I):
            return "does not say to turn around"
    if step.kind == "arrive" and turn_side and not re.search(rf"\b({VERBS['turn']})", residue, re.I):
        return "does not say to turn"
    dest_side = step.side if step.side in ("left", "right") else None
    if dest_side and not _has(residue, dest_side):
        return f"destination side is not {dest_side}"
    if step.kind == "arrive":
        ahead = re.search(r"\bahead\b|in front", residue, re.I)
        if dest_side and ahead:
            return f"says ahead, but the destination is on the {dest_side}"
        if not dest_side and not ahead:
            return "does not say the destination is ahead"
    sides = {turn_side, dest_side} - {None}
    wrong = [w for w in ("left", "right") if w not in sides and _has(residue, w)]
    if wrong:
        return "says both left and right" if sides else f"mentions a side ({wrong[0]}) the step does not have"
    roles = [("origin", step.origin), ("past", step.past),
             ("at" if step.kind == "turn" else "towards", step.landmark if step.kind != "arrive" else None)]
    for role, poi in roles:
        if poi and names[poi] in text and not re.search(
                rf"\b({ROLES[role]})\W+(?:\w+\W+){{0,2}}{re.escape(names[poi])}", text, re.I):
            return f"does not put {names[poi]!r} in its place ({role})"
    if step.portal_kind and step.kind in ("portal", "continue"):
        if not any(_has(text, w) for w in PORTAL_WORDS[step.portal_kind]):
            return f"does not name the {step.portal_kind}"
        others = [w for k, ws in PORTAL_WORDS.items() if k != step.portal_kind for w in ws]
        if any(_has(text, w) for w in others):
            return "names another kind of portal"
        if step.updown and not _has(text, step.updown):
            return f"does not say {step.updown}"
        if step.updown and _has(text, "down" if step.updown == "up" else "up"):
            return "says both up and down"
        if step.updown and floor_names[step.to_floor] not in text:
            return f"does not name {floor_names[step.to_floor]!r}"
    for poi in (step.landmark, step.past, step.origin):
        if poi and names[poi] not in text:
            return f"does not name {names[poi]!r}"
    return None


def check_summary(text: str, *, portals: list[tuple[str, str, str]], destination: str, side: str, distance: str,
                  minutes: str, all_pois: dict[str, str], floor_names: dict[str, str]) -> str | None:
    """None when a route summary says exactly its facts: the floor-changing ``portals``
    ((kind, up/down, floor name), in order), the ``destination`` and its ``side``, the spoken
    ``distance`` and the ``minutes``; else why not. At most two sentences."""
    text = text.strip()
    if not text or "\n" in text or len(text) > 300:
        return "not one line of sensible length"
    if len(re.findall(r"[.!?](\s|$)", text)) > 2:
        return "more than two sentences"
    if destination not in text:
        return f"does not name {destination!r}"
    residue = text.replace(destination, " ")
    for nm in all_pois.values():
        if nm != destination and len(nm) > 2 and nm in residue and nm not in destination:
            return f"names {nm!r}, which is not the destination"
    found = sorted((m.start(), nm) for nm in sorted(set(floor_names.values()), key=len, reverse=True)
                   for m in re.finditer(re.escape(nm), residue))
    said = [nm for _, nm in found]
    if said != [p[2] for p in portals]:
        return f"floors {said} but the route goes to {[p[2] for p in portals]}"
    for _, nm in found:
        if not re.search(rf"\bto\W+(?:the\W+)?{re.escape(nm)}", text):
            return f"does not take the visitor to {nm!r}"
    if found and text.index(destination) < max(text.find(nm) for _, nm in found):
        return "names the destination before the floors on the way"
    for _, nm in found:
        residue = residue.replace(nm, " ")
    if sorted(_NUM.findall(residue)) != sorted([distance, minutes]):
        return f"numbers {_NUM.findall(residue)} but the route is {distance} m and {minutes} min"
    kinds = [k for k in re.findall(r"\b(escalator|elevator|lift|stairs|staircase|ramp)\b", residue, re.I)]
    want = [p[0] for p in portals]
    got = ["elevator" if k.lower() == "lift" else "stairs" if k.lower() == "staircase" else k.lower() for k in kinds]
    if got != want:
        return f"portals {got} but the route takes {want}"
    if re.findall(r"\b(up|down)\b", residue, re.I) != [p[1] for p in portals]:
        return "up and down are not the route's"
    if not re.search(r"\bmin(ute)?s?\b", residue, re.I):
        return "does not give the time in minutes"
    for w in ("left", "right"):
        if (w == side) != _has(residue, w):
            return f"destination side is not {side}"
    if side == "ahead" and len(re.findall(r"\bahead\b", residue, re.I)) != 1:
        return "does not say once that the destination is ahead"
    if portals and not re.search(r"\b(take|ride|use|go|head)\b", residue, re.I):
        return "does not say to take the portals"
    # the route may walk and turn after its last portal: the side is the end's, and nothing
    # after the floors places the destination at the portal ("is then straight ahead")
    if not re.search(r"\bat the end\b", text, re.I):
        return "gives the side without 'at the end'"
    tail = text[max((m.end() for _, nm in found for m in re.finditer(re.escape(nm), text)), default=0):]
    near = NEAR.search(tail)
    if near:
        return f"says {near.group(0)!r} of the destination, which the turns after the last portal may belie"
    extra = sorted({w for w in re.findall(r"[a-z']+", residue.lower())
                    if w not in _vocabulary() | {"min", "mins", "minute", "minutes", "all", "total", "away", "end",
                                                 "time", "foot", "it's"}})
    if extra:
        return f"says {extra[0]!r}, which is not a fact of the route"
    return None
