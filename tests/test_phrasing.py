"""Golden files, one per step kind x modifier, as osrm-text-instructions keeps them:
tests/golden/<case>.json = {"steps", "names": {lang: {poi: name}}, "floors": {lang: {floor: name}},
"grammar": {lang: {poi: "m.pl"}} (optional), "expected": {lang: lines}}. Regenerate on purpose with ``UPDATE=1 pytest tests/test_phrasing.py``
and review ``git diff``."""

import json
import os
from pathlib import Path

import pytest

from g2g_build.schema import Name, Step
from g2g_build.phrasing import load_phrases, render_step, template_lines

GOLDEN = Path(__file__).parent / "golden"
CASES = sorted(GOLDEN.glob("*.json"))
LANGS = ("en", "it", "es", "fr", "de", "zh-Hans", "ar")


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_golden(case):
    doc = json.loads(case.read_text())
    steps = tuple(Step(**s) for s in doc["steps"])
    grammar = doc.get("grammar", {})
    names = {lang: {p: Name(n, grammar.get(lang, {}).get(p, "")) for p, n in doc["names"][lang].items()}
             for lang in LANGS}
    got = {lang: template_lines(steps, lang, names[lang], doc["floors"][lang]) for lang in LANGS}
    if os.environ.get("UPDATE"):
        doc["expected"] = got
        case.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
    assert got == doc["expected"]


def test_every_language_has_every_command_and_word():
    en = load_phrases("en")
    for lang in LANGS[1:]:
        other = load_phrases(lang)
        for command in ("depart", "depart_leave", "depart_screen", "continue", "turn", "portal", "arrive"):
            # en's variants, in en's order, and any the language needs besides (a name with grammar)
            assert [v for v in other[command] if v in en[command]] == list(en[command]), (lang, command)
            assert list(other[command])[-1] == "default", (lang, command)
        assert set(other["clauses"]) == set(en["clauses"])
        for group, words in en["words"].items():
            assert set(other["words"][group]) == set(words), (lang, group)


def test_most_specific_variant_wins():
    phrases = load_phrases("en")
    s = Step("arrive", turn="right", landmark="z", side="right")
    assert render_step(s, {"turn": "turn right", "destination": "Zara", "side": "right"}, phrases) == \
        "Then turn right: Zara is there, on your right."
    assert render_step(s, {"destination": "Zara", "side": "right"}, phrases) == \
        "Finally, you will reach your destination, Zara, on your right."
    assert render_step(s, {"destination": "Zara"}, phrases) == \
        "Finally, you will reach your destination, Zara, straight ahead."
