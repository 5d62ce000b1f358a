"""The JSON text of a route, written by hand, fast (``export`` streams millions): the same
characters as ``json.dumps(route, sort_keys=True, ensure_ascii=False)`` of the route object
``export.Routes`` assembles, made from each piece's text once (``Writer``).
"""

from __future__ import annotations

import json

import numpy as np

from g2g_build.routing import overlay
from g2g_build.schema import PORTAL_KINDS, STEP_COLUMNS, STEP_ENUMS, STEP_IDS
from g2g_build.sources import walking
from g2g_build.text import phrasebook, summary, terse

_COL = {c: i for i, c in enumerate(STEP_COLUMNS)}
# a step's keys as json.dumps(sort_keys=True) orders them, around the distances and the span
_KEYS = sorted(set(STEP_COLUMNS) - {"distance_m", "exact_cm", "point0", "point1"})
_BEFORE_SPAN, _AFTER_SPAN = [_COL[k] for k in _KEYS if k < "span"], [_COL[k] for k in _KEYS if k > "span"]
_STR = json.encoder.py_encode_basestring if json.encoder.c_encode_basestring is None else json.encoder.c_encode_basestring


class Writer:
    """Route objects as JSON text, fast (``export`` streams millions). A route is its chain
    of pieces and hops (``overlay``): each piece's drawn leg, terse commands, lines and step
    text (but for the span) are made once, and a route is their text joined in the key order
    of ``json.dumps(sort_keys=True, ensure_ascii=False)``: the same characters as ``route``'s
    dictionary dumped (the tests compare the two)."""

    def __init__(self, routes, view=None):
        self.r = routes
        self.ov, self.lines = view or (routes.overlay, routes.piece_lines)     # (the closed zones' pieces in)
        self._pieces: dict = {}                # piece -> (leg, terse, [(head, tail)], line ids)
        self._rows: dict = {}                  # a portal step row but for its span -> (head, tail, line id)
        self._hops: dict = {}                  # hop -> its terse command
        self._numbered: dict = {}              # (line ids, first number) -> their text
        self._runs: dict = {}                  # (direction, steps) -> its terse command
        self._summaries: dict = {}             # (summary id or key, language) -> its format string
        self._said_by: dict = {}               # summary id -> summary_source's text
        self._langs = sorted(routes.languages)
        self._dest = {lang: [_STR(said or routes.poi_names[lang][pid])[1:-1]
                             for pid, (said, _) in zip(routes.ids, routes.subjects[lang])] for lang in self._langs}
        self._capital = {lang: [d[:1].upper() + d[1:] for d in self._dest[lang]] for lang in self._langs}
        self._named_en = [bool(number) for _, number in routes.subjects.get("en", [("", "")] * len(routes.ids))]
        self._text_format = "{{" + ", ".join(f'"{lang}": [{{}}]' for lang in self._langs) + "}}"
        self._text_format_str = "{{" + ", ".join(f'"{lang}": "{{}}"' for lang in self._langs) + "}}"
        shapes = [routes.overlay.layout.floor_shape(k) for k in range(len(routes.floors))]
        self._nodes = [t for _, t in shapes]   # a floor's pieces: its sources one after another, each to every node
        self._base = np.cumsum([0] + [s * t for s, t in shapes]).tolist()
        self._ends: dict = {}                  # end -> the one-point leg where a second hop leaves
        self._time: dict = {}
        self._keys: dict = {}                  # summary code -> key
        self._tokens = _step_tokens(routes.names)
        self._columns = {c: np.array(v, dtype=object) for c, v in self._tokens.items()}
        self._text = {lang: [_STR(t)[1:-1] for t in lines] for lang, lines in sorted(routes.text.items())}
        self._template = {lang: [_STR(t)[1:-1] for t in lines] for lang, lines in sorted(routes.template.items())}
        # a template build's text is its template: each route's template block is its text block, made once
        self._same = all(routes.text[lang] == routes.template[lang] for lang in self._langs)
        self._source = [_STR(src) for src in routes.source]

    def _step(self, row) -> tuple[str, str]:
        """A step row's JSON (``json.dumps(step_from_row(row).as_json(), sort_keys=True)``)
        as the text before and after its span, from a token per column value."""
        t = self._tokens
        exact, dist = row[_COL["exact_cm"]], row[_COL["distance_m"]]
        before = ", ".join([t[c][row[c] + 1] for c in _BEFORE_SPAN])
        after = ", ".join([t[c][row[c] + 1] for c in _AFTER_SPAN])
        return (f'{{"distance_m": {"null" if dist < 0 else dist}, '
                f'"exact_m": {"null" if exact < 0 else repr(exact / 100)}, {before}, "span": ', f", {after}}}")

    def _piece(self, item: int):
        """Piece ``item``'s leg, terse commands, step texts (before and after the span), line
        ids, and its steps' text as a route's first piece; made for all the pieces of its
        source at once (a route's first piece is one of its origin's, so all of them are
        wanted soon)."""
        if item not in self._pieces:
            k = self.ov.pieces.floor[item]
            first = self._base[k] + (item - self._base[k]) // self._nodes[k] * self._nodes[k]
            self._from_source(first, first + self._nodes[k])
        return self._pieces[item]

    def _from_source(self, a: int, b: int) -> None:
        R, p = self.r, self.ov.pieces
        floor = _STR(R.floors[p.floor[a]])
        cp = p.corner_ptr[a:b + 1]
        runs, run_ptr = terse.runs(p.corners[cp[0]:cp[-1]], cp - cp[0])
        runs, run_ptr = runs.ravel().tolist(), run_ptr.tolist()
        pp, sp = p.point_ptr[a:b + 1].tolist(), p.step_ptr[a:b + 1].tolist()
        points = p.points[pp[0]:pp[-1]].ravel().tolist()
        rows = p.steps[sp[0]:sp[-1]]
        steps = self._steps_text(rows)
        spans = rows[:, -2:].ravel().tolist()
        lines = self.lines[sp[0]:sp[-1]].tolist()
        known = self._runs
        for q in range(b - a):
            pts = points[2 * (pp[q] - pp[0]):2 * (pp[q + 1] - pp[0])]
            s0, s1 = sp[q] - sp[0], sp[q + 1] - sp[0]
            texts = steps[s0:s1]
            first = ", ".join([f"{head}[{spans[2 * k]}, {spans[2 * k + 1]}]{tail}"
                               for k, (head, tail) in enumerate(texts, s0)])          # as a route's first piece
            self._pieces[a + q] = ('{"floor": ' + floor + ', "polyline": ['
                                   + ", ".join([f"[{pts[k]}, {pts[k + 1]}]" for k in range(0, len(pts), 2)]) + "]}",
                                   [known.get((runs[k], runs[k + 1])) or self._run(runs[k], runs[k + 1])
                                    for k in range(2 * run_ptr[q], 2 * run_ptr[q + 1], 2)],
                                   texts, tuple(lines[s0:s1]), first)

    def _steps_text(self, rows: np.ndarray) -> list[tuple[str, str]]:
        """``_step`` of many rows at once (the tokens gathered column by column)."""
        t = self._columns
        dist = np.where(rows[:, _COL["distance_m"]] < 0, "null", rows[:, _COL["distance_m"]].astype(str))
        exact = [("null" if v < 0 else repr(v / 100)) for v in rows[:, _COL["exact_cm"]].tolist()]
        before = [", ".join(x) for x in zip(*[t[c][rows[:, c] + 1] for c in _BEFORE_SPAN])]
        after = [", ".join(x) for x in zip(*[t[c][rows[:, c] + 1] for c in _AFTER_SPAN])]
        return [(f'{{"distance_m": {d}, "exact_m": {e}, {b}, "span": ', f", {a}}}")
                for d, e, b, a in zip(dist.tolist(), exact, before, after)]

    def _run(self, d: int, n: int) -> str:
        text = self._runs.get((d, n))
        if text is None:
            text = self._runs[d, n] = _STR(terse.terse_move(d, n))
        return text

    def _lines(self, key: tuple, ids: tuple, first: int):
        """The text (each language), template (each language) and source of lines ``ids``
        numbered from ``first`` + 1, as JSON list items, under ``key`` (a piece or a portal
        line, and ``first``)."""
        if key not in self._numbered:
            numbers = [f'"{first + n + 1}. ' for n in range(len(ids))]
            text = [", ".join([f'{no}{self._text[lang][k]}"' for no, k in zip(numbers, ids)]) for lang in self._langs]
            template = text if self._same else [", ".join([f'{no}{self._template[lang][k]}"' for no, k in zip(numbers, ids)])
                                                for lang in self._langs]
            self._numbered[key] = (*text, *template, ", ".join([self._source[k] for k in ids]))
        return self._numbered[key]

    def _portal_row(self, row: list):
        key = tuple(row[:-2])
        if key not in self._rows:
            self._rows[key] = (*self._step(row), self.r.line_of[tuple(phrasebook.line_keys(np.array([row]))[0].tolist())])
        return self._rows[key]

    def _hop(self, hop: int) -> str:
        if hop not in self._hops:
            R, ov = self.r, self.r.overlay
            a, b = ov.ends.pe_end[ov.hops.src[hop]], ov.ends.pe_end[ov.hops.dst[hop]]
            kind = PORTAL_KINDS[ov.portal_kind[ov.hops.portal[hop]]]
            self._hops[hop] = _STR(terse.terse_hop(kind, R.floor_names[ov.ends.floor[a]], R.floor_names[ov.ends.floor[b]]))
        return self._hops[hop]

    def _end(self, e: int) -> str:
        if e not in self._ends:
            ov = self.r.overlay
            self._ends[e] = json.dumps({"floor": self.r.floors[ov.ends.floor[e]],
                                        "polyline": [[int(ov.ends.r[e]), int(ov.ends.c[e])]]}, ensure_ascii=False)
        return self._ends[e]

    def _summary(self, sid, key, lang: str, j: int) -> str:
        """Route j's summary entry (``Routes.summary_entry``) as a format string of the
        destination, metres and minutes whose text is already JSON-escaped."""
        number = self.r.subjects[lang][j][1]
        k = (sid if sid is not None and not number else key, lang, number)
        if k not in self._summaries:
            entry = self.r.summary_entry(sid, key, lang, j)
            self._summaries[k] = summary.as_format(entry, lambda part: _STR(part)[1:-1])
        return self._summaries[k]

    def _time_s(self, distance: float, speed: float) -> float:
        if (distance, speed) not in self._time:
            self._time[distance, speed] = walking.time_s(distance, speed)
        return self._time[distance, speed]

    def origin(self, profile: str, i: int, r: overlay.OriginRoutes, targets, extra: bool = False):
        """The JSON text of the routes from origin ``i`` to each of ``targets`` (``r`` from
        ``overlay.origin_routes``), with origin, target and profile when ``extra``."""
        R, ov = self.r, self.ov
        hop_portal, pe_end, hop_src = ov.hops.portal.tolist(), ov.ends.pe_end.tolist(), ov.hops.src.tolist()
        distances = np.round(r.dist * R.cell_size_m, 1).tolist()
        spans = r.steps[:, -2:].ravel().tolist()
        items, item_ptr, step_ptr = r.items.tolist(), r.item_ptr.tolist(), r.step_ptr.tolist()
        codes = overlay.summary_codes(ov, r.items, r.item_ptr).tolist()
        numbered, n_langs = self._numbered, len(self._langs)
        for j in targets:
            distance = distances[j]
            time_s = self._time_s(distance, R.speed[profile])
            legs, terse, steps, blocks = [], [], [], []
            at, after_hop = step_ptr[j], -1                  # the hop just before, if any
            for item in items[item_ptr[j]:item_ptr[j + 1]]:
                if item >= 0:
                    leg, cmds, texts, lines, first = self._piece(item)
                    legs.append(leg)
                    terse += cmds
                    if lines:
                        blocks.append(numbered.get((item, at - step_ptr[j])) or self._lines((item, at - step_ptr[j]),
                                                                                            lines, at - step_ptr[j]))
                    if at == step_ptr[j]:                    # the route's first piece: its spans are its own
                        if texts:
                            steps.append(first)
                        at += len(texts)
                    else:
                        for head, tail in texts:
                            steps.append(f"{head}[{spans[2 * at]}, {spans[2 * at + 1]}]{tail}")
                            at += 1
                    after_hop = -1
                    continue
                hop = -1 - item
                if after_hop >= 0:
                    legs.append(self._end(pe_end[hop_src[hop]]))
                if after_hop < 0 or hop_portal[after_hop] != hop_portal[hop]:     # a new ride: its step
                    head, tail, line = self._portal_row(r.steps[at].tolist())
                    steps.append(f"{head}[{spans[2 * at]}, {spans[2 * at + 1]}]{tail}")
                    blocks.append(self._lines((-1 - line, at - step_ptr[j]), (line,), at - step_ptr[j]))
                    at += 1
                terse.append(self._hop(hop))
                after_hop = hop
            sid, said = self._said(codes[j], r.steps[step_ptr[j]:step_ptr[j + 1]], j, distance, time_s)
            cols = [", ".join(col) for col in zip(*blocks)]
            text = self._text_format.format(*cols[:n_langs])
            template = text if self._same else self._text_format.format(*cols[n_langs:2 * n_langs])
            tail = (f'"source": [{cols[-1]}], "steps": [{", ".join(steps)}], "summary": {said}, '
                    f'"summary_source": {self._summary_source(None if self._named_en[j] else sid)}')
            head = f'{{"distance_m": {distance!r}, "legs": [{", ".join(legs)}], '
            rest = f'"template": {template}, "terse": [{", ".join(terse)}], "text": {text}, "time_s": {time_s!r}}}'
            if extra:
                yield (f'{head}"origin": {_STR(R.ids[i])}, "profile": {_STR(profile)}, {tail}, '
                       f'"target": {_STR(R.ids[j])}, {rest}')
            else:
                yield f"{head}{tail}, {rest}"

    def _said(self, code: int, rows: np.ndarray, j: int, distance: float, time_s: float):
        """(the summary id of a route to ``j`` with summary ``code`` and step ``rows``, its
        summary in every language as a JSON object)."""
        if code not in self._keys:
            self._keys[code] = summary.key_of(rows)
        key = self._keys[code]
        sid = self.r.summary_of.get(key)
        numbers = summary.numbers(distance, time_s)
        said = [self._summary(sid, key, lang, j).format(self._dest[lang][j], *numbers, self._capital[lang][j])
                for lang in self._langs]
        return sid, self._text_format_str.format(*said)

    def _summary_source(self, sid) -> str:
        if sid not in self._said_by:
            R = self.r
            self._said_by[sid] = "{" + ", ".join(f'"{lang}": "' + ("slm" if lang == "en" and sid is not None and
                                                                   R.summary_source[sid].startswith("slm")
                                                                   else "template") + '"' for lang in self._langs) + "}"
        return self._said_by[sid]


def _step_tokens(names: dict) -> dict:
    """Per step column (by index), its ``"key": value`` JSON text by value + 1 (0: -1, null)."""
    values = {**STEP_ENUMS, **{col: names[kind] for col, kind in STEP_IDS.items()}}
    return {_COL[col]: [f'"{col}": null'] + [f'"{col}": {_STR(v)}' for v in vals] for col, vals in values.items()}
