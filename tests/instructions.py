"""Independent checks of a route's structured steps against its drawn legs (pure Python,
no project kernel): shared by the pipeline tests (mini, orio) and the real venues."""

import math

COMPASS = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")


def heading(p, q):
    """Degrees anticlockwise from east of the move p -> q ([row, col], rows grow south)."""
    return math.degrees(math.atan2(-(q[0] - p[0]), q[1] - p[1]))


def delta(a, b):
    return (b - a + 180) % 360 - 180


def arrival_side(last_leg, anchor, min_cells):
    """Where the destination's anchor lies, by the cross product, from the end of the last
    piece of the last leg at least ``min_cells`` long (the first piece if none is), against
    its direction: "ahead" within 30 degrees or a cell, else "left" / "right"."""
    pts = [tuple(map(float, p)) for p in last_leg]
    if len(pts) < 2:
        return "ahead"
    s = len(pts) - 2
    while s > 0 and math.dist(pts[s], pts[s + 1]) < min_cells:
        s -= 1
    (r0, c0), (r1, c1) = pts[s], pts[s + 1]
    x1, y1 = c1 - c0, -(r1 - r0)                     # x east, y north
    x2, y2 = anchor[1] - c1, -(anchor[0] - r1)
    if math.hypot(x2, y2) < 1:
        return "ahead"
    cross, dot = x1 * y2 - y1 * x2, x1 * x2 + y1 * y2
    if abs(math.degrees(math.atan2(cross, dot))) <= 30:
        return "ahead"
    return "left" if cross > 0 else "right"


def check_route(route, anchor, cell_m, min_seg_m):
    """The steps tile the drawn route: each covers the points ``span`` names, from where the
    one before ended to the destination; a walking step's metres (and the arrival's folded
    metres) are the drawn length of its span; a portal goes from the end of one leg to the
    start of a later one; no walking step is shorter than ``min_seg_m`` unless the whole walk
    is; a compass word is within one sector and a half of its step's longest piece or of
    the step's chord; a turn of
    45 to 135 degrees by the longest pieces goes the way the step says; the arrival side is
    ``arrival_side``'s. Returns the number of walking steps shorter than ``min_seg_m``."""
    pts, first_of_leg = [], set()
    for li, leg in enumerate(route["legs"]):
        first_of_leg.add(len(pts))
        pts += [(li, tuple(p)) for p in leg["polyline"]]
    at, prev, short = 0, None, 0
    steps = route["steps"]
    for s in steps:
        a, b = s["span"]
        assert a == at, ("steps leave a gap or overlap", s)
        if s["kind"] == "portal":
            assert b in first_of_leg and b > a and pts[b][0] > pts[a][0] and (a + 1) in first_of_leg, s
            at, prev = b, None
            continue
        assert pts[a][0] == pts[b][0], ("a walking step spans two legs", s)
        pieces = [(math.dist(pts[i][1], pts[i + 1][1]), heading(pts[i][1], pts[i + 1][1])) for i in range(a, b)]
        length = sum(p[0] for p in pieces) * cell_m
        assert abs(length - s["exact_m"]) <= 0.011, (s, length)
        if s["kind"] != "arrive":
            short += s["exact_m"] < min_seg_m
            assert s["distance_m"] >= 0
        main = max(pieces)[1] if pieces else None
        if s["kind"] in ("depart", "continue") and main is not None:
            chord = heading(pts[a][1], pts[b][1])
            word = COMPASS.index(s["heading"]) * 45
            assert min(abs(delta(word, main)), abs(delta(word, chord))) <= 67.5, (s, main, chord)
        if s["kind"] == "turn" and prev is not None and main is not None:
            d = delta(prev, main)
            if 45 <= abs(d) <= 135:
                assert ("left" in s["turn"]) == (d > 0), (s, d)
        if main is not None and s["kind"] != "arrive":
            prev = main
        at = b
    assert at == len(pts) - 1, "the steps stop short of the destination"
    assert steps[-1]["kind"] == "arrive" and steps[-1]["landmark"] == route["target"]
    assert steps[-1]["side"] == arrival_side(route["legs"][-1]["polyline"], anchor, min_seg_m / cell_m)
    return short


def hidden_turn(route, cell_m, min_m=5.0):
    """The largest change of heading, in degrees, between two drawn pieces of at least
    ``min_m`` inside one walking step (shorter pieces between them skipped): a bend the
    visitor meets that no step announces. 0 when no step has two such pieces."""
    pts = [tuple(p) for leg in route["legs"] for p in leg["polyline"]]
    worst = 0.0
    for s in route["steps"]:
        if s["kind"] == "portal":
            continue
        a, b = s["span"]
        prev = None
        for i in range(a, b):
            if math.dist(pts[i], pts[i + 1]) * cell_m < min_m:
                continue
            h = heading(pts[i], pts[i + 1])
            if prev is not None:
                worst = max(worst, abs(delta(prev, h)))
            prev = h
    return worst


def unverified(vout, routes):
    """(language, text, why) for each line and summary of ``routes`` ((profile, origin,
    target, route) of the build in ``vout``) that the verifier refuses in its own language:
    the templates of every language must say what their steps say, by the language's data."""
    from g2g_build import export, summary
    from g2g_build.schema import Step
    from g2g_build.verify import check_line, check_summary
    with export.Routes(vout) as r:
        names = {lang: dict(r.poi_names[lang]) for lang in r.languages}
        floors = {lang: dict(zip(r.floors, r.floor_names_in(lang))) for lang in r.languages}
        langs = list(r.languages)
    seen = set()
    for _, origin, target, route in routes:
        steps = route["steps"]
        own = {origin, target} | {s[k] for s in steps for k in ("landmark", "past", "origin") if s[k]}
        portals = [(s["portal_kind"], s["updown"], s["to_floor"]) for s in steps if s["kind"] == "portal" and s["updown"]]
        distance, minutes = summary.numbers(route["distance_m"], route["time_s"])
        for lang in langs:
            for line, s in zip(route["text"][lang], steps):
                body = line.split(". ", 1)[1]
                step = Step(**{k: (tuple(v) if k == "span" and v else v) for k, v in s.items()})
                if (lang, body, step) in seen:
                    continue
                seen.add((lang, body, step))
                why = check_line(body, step, names=names[lang], floor_names=floors[lang], route_pois=own,
                                 all_pois=names[lang], is_last=s["kind"] == "arrive", lang=lang)
                if why:
                    yield lang, body, why
            text = route["summary"][lang]
            if (lang, text) not in seen:
                seen.add((lang, text))
                why = check_summary(text, portals=[(k, u, floors[lang][f]) for k, u, f in portals],
                                    destination=names[lang][target], side=steps[-1]["side"] or "ahead",
                                    distance=distance, minutes=minutes, all_pois=names[lang],
                                    floor_names=floors[lang], lang=lang)
                if why:
                    yield lang, text, why
