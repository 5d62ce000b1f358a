"""Independent checks of one text line against its structured step (for SLM output).

A line passes when it says what the step says and nothing else: the same distance and no
other number, the same compass word or turn (side and size), the portal kind, direction and
floor, the landmark, the POI passed, the origin left or destination, no POI that is not on
the route, no floor the step does not go to, no early arrival, one sentence on one line.
"""

from __future__ import annotations

import re
from functools import lru_cache

from g2g_build.text import languages
from g2g_build.schema import Step
from g2g_build.text.phrasing import digest, load_phrases

_NUM = re.compile(r"\d+(?:[.,]\d+)?")
_CAPITAL = re.compile(r"(?<![:.!?]\s)(?<!^)\b[A-Z][\w'-]*")
_LETTERS = re.compile(r"[^\W\d_]+")
# what the lines of a language may say besides the facts: the phrase file's own words, not
# the language check's reasons, the kiosk's words or the verifier's patterns
_NOT_LINES = ("language", "avoid", "agree", "kinds", "verify", "terse", "prompt", "grammar", "articles")


class Lexicon:
    """The verifier's knowledge of one language, from the ``verify`` part of its phrase file:
    its words for sides, up and down, portals and compass points, its patterns (compiled,
    case-insensitive, each match bounded in time: ``languages.pattern``) and the vocabulary
    its lines may use."""

    def __init__(self, lang: str):
        phrases = load_phrases(lang)
        v = phrases["verify"]
        self.by_character = v["tokens"] == "characters"
        self.nouns_capitalised = v["nouns_capitalised"]
        self.sentence_end, self.sentence_break = (languages.pattern(v[k]) for k in ("sentence_end", "sentence_break"))
        self.sides, self.updown, self.portals = v["sides"], v["updown"], v["portals"]
        # (word, key) pairs, longest first (``found``): compass points, portal kinds, up and down
        self.compass, self.portal_forms, self.updown_forms = (
            sorted(((w, k) for k, ws in table.items() for w in ws), key=lambda wk: -len(wk[0]))
            for table in (v["compass"], self.portals, self.updown))
        self.compass_words = {form.lower() for form, _ in self.compass}
        self.compass_parts = {p for w in self.compass_words for p in w.split("-")}
        self.screen = set(v["screen"])
        self.verbs = {k: languages.pattern(p, re.I) for k, p in v["verbs"].items()}
        self.roles = v["roles"]
        self.summary = {k: languages.pattern(p, re.I) if isinstance(p, str) and k != "to_floor" else p
                        for k, p in v["summary"].items()}
        for key in ("slight", "sharp", "around", "soften", "ahead", "arrival", "take", "leave"):
            setattr(self, key, languages.pattern(v[key], re.I))
        words = set(self.words(" ".join(v["synonyms"])))

        def walk(node):
            if isinstance(node, dict):
                for k, val in node.items():
                    if not k.startswith("_"):
                        walk(val)
            elif isinstance(node, list):
                for val in node:
                    walk(val)
            elif isinstance(node, str):
                words.update(self.words(re.sub(r"\{\w+\}", " ", node)))
        walk({k: val for k, val in phrases.items() if k not in _NOT_LINES})
        rules = phrases.get("articles", {})                 # the articles, not their patterns
        walk([a.split("|")[0] for table in ("forms", "bare") for pairs in rules.get(table, {}).values()
              for _, a in pairs] + [a for table in rules.get("contract", {}).values() for a in table.values()])
        self.vocabulary = frozenset(words)
        self.summary_vocabulary = self.vocabulary | set(self.words(" ".join(v["summary"]["words"])))

    def words(self, text: str) -> list[str]:
        """The words of ``text``, lower case: runs of letters, or each letter of a script
        written without spaces."""
        runs = _LETTERS.findall(text.lower())
        return [c for r in runs for c in r] if self.by_character else runs

    def _word(self, word: str) -> str:
        return re.escape(word) if self.by_character else rf"(?<![\w-]){re.escape(word)}(?![\w-])"

    def has(self, text: str, word: str) -> bool:
        return re.search(self._word(word), text, re.I) is not None

    def has_any(self, text: str, words) -> bool:
        return any(self.has(text, w) for w in words)

    def found(self, text: str, forms) -> list:
        """The keys of ``forms`` ((word, key) pairs, longest word first) that ``text`` says,
        in the text's order, each place taken once: "scala mobile" is not also "scala"."""
        hits = []
        for word, key in forms:
            hits += [(m.start(), key) for m in re.finditer(self._word(word), text, re.I)]
            text = re.sub(self._word(word), lambda m: " " * len(m.group(0)), text, flags=re.I)
        return [k for _, k in sorted(hits)]

    def role(self, role: str, name: str, text: str) -> bool:
        return languages.pattern(self.roles[role], re.I, name=re.escape(name)).search(text) is not None


def lexicon(lang: str) -> Lexicon:
    """``lang``'s Lexicon, made once per version of its files (by their sha256, ``phrasing.digest``)."""
    return _lexicon(lang, digest(lang))


@lru_cache(maxsize=32)
def _lexicon(lang: str, sha: str) -> Lexicon:
    return Lexicon(lang)


def check_line(line: str, step: Step, *, names: dict[str, str], floor_names: dict[str, str],
               route_pois: set[str], all_pois: dict[str, str], is_last: bool, lang: str = "en") -> str | None:
    """None when ``line`` states ``step`` faithfully in ``lang``, else the reason it does not.

    Parameters
    ----------
    line : the sentence, without its "N. " number
    step : the structured step
    names : POI id -> name, floor_names : floor id -> name (``lang``'s)
    route_pois : ids of the POIs this route may mention (origin, landmarks, destination)
    all_pois : every POI id -> name of the venue
    is_last : whether this is the route's last line
    """
    lex = lexicon(lang)
    text = line.strip()
    if not text or "\n" in text or len(text) > 220:
        return "not one line of sensible length"
    if re.match(r"^\d+[.)]", text):
        return "carries its own number"
    floor = floor_names.get(step.to_floor) if step.kind == "portal" and (step.updown or step.portal_kind == "walkway") \
        else None
    residue, why = _names(text, step, floor, floor_names, route_pois, all_pois)
    if lex.sentence_break.search(re.sub(r"(?:[.!?。！？]|\s)+$", "", residue)):   # "1. Obergeschoss" is a name
        return "more than one sentence"
    for check in (_words, _turn, _portal):
        why = why or check(lex, text, residue, step, names, floor_names, is_last)
    return why


def _names(text, step, floor, floor_names, route_pois, all_pois):
    """(the line without the names it may say, why it names what it must not, or None)."""
    allowed = [all_pois[p] for p in route_pois if p in all_pois]
    residue = text
    for nm in sorted(allowed + ([floor] if floor else []), key=len, reverse=True):
        residue = residue.replace(nm, " ")
    for pid, nm in all_pois.items():
        if pid not in route_pois and len(nm) > 2 and nm in residue:
            return residue, f"names {nm!r}, which is not on this route"
    for nm in floor_names.values():
        if nm.lower() in residue.lower():
            return residue, f"names the floor {nm!r}, which the step does not go to"
    numbers = set(_NUM.findall(residue))
    want = {str(step.distance_m)} if step.distance_m is not None else set()
    if numbers != want:
        return residue, f"numbers {sorted(numbers)} but the step says {sorted(want)}"
    return residue, None


def _words(lex, text, residue, step, names, floor_names, is_last):
    """Arrival, the words the language's lines use, a verb of the step's kind, the compass."""
    if not is_last and step.kind != "arrive" and lex.arrival.search(text):
        return "claims arrival before the last line"
    vocabulary = lex.vocabulary if step.ref == "screen" else lex.vocabulary - lex.screen
    extra = sorted({w for w in lex.words(residue) if w not in vocabulary})
    if extra:
        return f"says {extra[0]!r}, which is not a fact of the step"
    invented = [w for w in _CAPITAL.findall(residue.strip())
                if not (lex.nouns_capitalised and w.lower() in lex.vocabulary)]
    if invented:
        return f"names {invented[0]!r}, which is not a fact of the step"
    if not lex.verbs[step.kind].search(residue):
        return f"has no verb a {step.kind} step needs"
    if step.kind != "portal" and lex.take.search(residue):
        return ("tells the visitor to take the portal they are leaving" if step.kind == "continue"
                else "tells the visitor to take something on a walk")
    odd = [w for w in re.findall(r"[^\W\d_]+(?:-[^\W\d_]+)+", residue.lower())
           if set(w.split("-")) & lex.compass_parts and w not in lex.compass_words]
    if odd:
        return f"says {odd[0]!r}, which is not one of the eight compass words"
    if step.kind == "continue" and step.portal_kind and not lex.leave.search(residue):
        return "does not say to leave the portal"
    compass = set(lex.found(residue, lex.compass))
    heading = step.heading if step.kind in ("depart", "continue") else None    # turns speak relative
    # a line may give the way by the screen or by the landmark it heads for instead
    other_way = step.ref == "screen" or (step.landmark and names[step.landmark] in text
                                         and lex.role("towards", names[step.landmark], text))
    if compass != ({heading} if heading else set()) and not (other_way and not compass):
        return f"direction words {sorted(compass)} but the step says {heading or 'none'}"
    return None


def _turn(lex, text, residue, step, names, floor_names, is_last):
    """The turn (side and size), the destination's side, each name in its role."""
    turn_side = None
    if step.turn and step.turn != "straight":
        turn_side = "left" if "left" in step.turn else "right" if "right" in step.turn else None
        if turn_side and not lex.has_any(residue, lex.sides[turn_side]):
            return f"does not say {turn_side}"
        if step.turn.startswith("slight") and not lex.slight.search(residue):
            return "drops 'slightly'"
        if step.turn.startswith("sharp") and not lex.sharp.search(residue):
            return "drops 'sharply'"
        if not step.turn.startswith("slight") and lex.soften.search(residue):
            return "softens the turn to a keep or bear"
        if step.turn == "uturn" and not lex.around.search(residue):
            return "does not say to turn around"
    if step.kind == "arrive" and turn_side and not lex.verbs["turn"].search(residue):
        return "does not say to turn"
    dest_side = step.side if step.side in ("left", "right") else None
    if dest_side and not lex.has_any(residue, lex.sides[dest_side]):
        return f"destination side is not {dest_side}"
    if step.kind == "arrive":
        ahead = lex.ahead.search(residue)
        if dest_side and ahead:
            return f"says ahead, but the destination is on the {dest_side}"
        if not dest_side and not ahead:
            return "does not say the destination is ahead"
    sides = {turn_side, dest_side} - {None}
    wrong = [w for w in ("left", "right") if w not in sides and lex.has_any(residue, lex.sides[w])]
    if wrong:
        return "says both left and right" if sides else f"mentions a side ({wrong[0]}) the step does not have"
    roles = [("origin", step.origin), ("past", step.past),
             ("at" if step.kind == "turn" else "towards", step.landmark if step.kind != "arrive" else None)]
    for role, poi in roles:
        if poi and names[poi] in text and not lex.role(role, names[poi], text):
            return f"does not put {names[poi]!r} in its place ({role})"
    for poi in (step.landmark, step.past, step.origin):
        if poi and names[poi] not in text:
            return f"does not name {names[poi]!r}"
    return None


def _portal(lex, text, residue, step, names, floor_names, is_last):
    """The portal's kind, up or down and floor."""
    if not (step.portal_kind and step.kind in ("portal", "continue")):
        return None
    kinds = lex.found(text, lex.portal_forms)
    if step.portal_kind not in kinds:
        return f"does not name the {step.portal_kind}"
    if set(kinds) - {step.portal_kind}:
        return "names another kind of portal"
    if step.updown:
        other = "down" if step.updown == "up" else "up"
        if not lex.has_any(residue, lex.updown[step.updown]):
            return f"does not say {step.updown}"
        if lex.has_any(residue, lex.updown[other]):
            return "says both up and down"
        if floor_names[step.to_floor] not in text:
            return f"does not name {floor_names[step.to_floor]!r}"
    elif step.kind == "portal" and step.portal_kind == "walkway" and floor_names[step.to_floor] not in text:
        return f"does not name {floor_names[step.to_floor]!r}"              # a walkway into another building
    return None


def check_summary(text: str, *, portals: list[tuple[str, str, str]], destination: str, side: str, distance: str,
                  minutes: str, all_pois: dict[str, str], floor_names: dict[str, str], lang: str = "en") -> str | None:
    """None when a route summary says exactly its facts in ``lang``: the floor-changing
    ``portals`` ((kind, up/down, floor name), in order), the ``destination`` and its
    ``side``, the spoken ``distance`` and the ``minutes``; else why not. At most two
    sentences."""
    lex, s = lexicon(lang), lexicon(lang).summary
    text = text.strip()
    if not text or "\n" in text or len(text) > 300:
        return "not one line of sensible length"
    if destination not in text:
        return f"does not name {destination!r}"
    residue = text.replace(destination, " ")
    masked = residue
    for nm in sorted(floor_names.values(), key=len, reverse=True):
        masked = masked.replace(nm, " ")
    if len(lex.sentence_end.findall(masked)) > 2:
        return "more than two sentences"
    for nm in all_pois.values():
        if nm != destination and len(nm) > 2 and nm in residue and nm not in destination:
            return f"names {nm!r}, which is not the destination"
    found, rest = [], residue                     # longest first: "Lower Ground Floor" is not also "Ground Floor"
    for nm in sorted(set(floor_names.values()), key=len, reverse=True):
        found += [(m.start(), nm) for m in re.finditer(re.escape(nm), rest)]
        rest = rest.replace(nm, " " * len(nm))
    found.sort()
    said = [nm for _, nm in found]
    if said != [p[2] for p in portals]:
        return f"floors {said} but the route goes to {[p[2] for p in portals]}"
    for _, nm in found:
        if not languages.pattern(s["to_floor"], re.I, floor=re.escape(nm)).search(text):
            return f"does not take the visitor to {nm!r}"
    if found and text.index(destination) < max(text.find(nm) for _, nm in found):
        return "names the destination before the floors on the way"
    for _, nm in found:
        residue = residue.replace(nm, " ")
    return _summary_facts(lex, text, residue, found, portals, side, distance, minutes)


def _summary_facts(lex, text, residue, found, portals, side, distance, minutes):
    s = lex.summary
    if sorted(_NUM.findall(residue)) != sorted([distance, minutes]):
        return f"numbers {_NUM.findall(residue)} but the route is {distance} m and {minutes} min"
    got = lex.found(residue, lex.portal_forms)
    want = [p[0] for p in portals]
    if got != want:
        return f"portals {got} but the route takes {want}"
    updown = lex.found(residue, lex.updown_forms)
    if updown != [p[1] for p in portals]:
        return "up and down are not the route's"
    if not s["minutes"].search(residue):
        return "does not give the time in minutes"
    for w in ("left", "right"):
        if (w == side) != lex.has_any(residue, lex.sides[w]):
            return f"destination side is not {side}"
    if side == "ahead" and len(lex.ahead.findall(residue)) != 1:
        return "does not say once that the destination is ahead"
    if portals and not s["take"].search(residue):
        return "does not say to take the portals"
    # the route may walk and turn after its last portal: the side is the end's, and nothing
    # after the floors places the destination at the portal ("is then straight ahead")
    if not s["at_end"].search(text):
        return "gives the side without 'at the end'"
    tail = text[max((m.end() for _, nm in found for m in re.finditer(re.escape(nm), text)), default=0):]
    near = s["near"].search(tail)
    if near:
        return f"says {near.group(0)!r} of the destination, which the turns after the last portal may belie"
    extra = sorted({w for w in lex.words(residue) if w not in lex.summary_vocabulary})
    if extra:
        return f"says {extra[0]!r}, which is not a fact of the route"
    return None
