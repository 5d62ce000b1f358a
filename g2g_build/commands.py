"""A route's corner cells -> the paper's terse commands and structured human steps.

Turn thresholds (degrees of heading change, left positive), after Valhalla's:
``< 20`` straight, ``20-45`` slight, ``45-135`` plain, ``135-170`` sharp, ``>= 170`` u-turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from g2g_build import _sight
from g2g_build.model import PoiSpec, Route, Step, VenueSpec
from g2g_build.routing import expand_corners

COMPASS = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")
TERSE_DIR = ("East", "North-East", "North", "North-West", "West", "South-West", "South", "South-East")


def spoken_metres(m: float) -> int:
    """Round as people speak: 1 m under 10 m, 5 m under 50 m, 10 m under 200 m, else 50 m.

    >>> [spoken_metres(x) for x in (0.4, 7.6, 23, 117, 260)]
    [1, 8, 25, 120, 250]
    """
    unit = 1 if m < 10 else 5 if m < 50 else 10 if m < 200 else 50
    return max(1, int(unit * math.floor(m / unit + 0.5)))


def _dir_index(dr: int, dc: int) -> int:
    return int(round(math.degrees(math.atan2(-dr, dc)) / 45.0)) % 8


def terse_commands(corners: np.ndarray, floor_names: list[str], portal_kind) -> list[str]:
    """The paper's compressed commands: run-length moves, diagonal collapse, floor changes.

    Parameters
    ----------
    corners : (K, 3) int array of (floor index, row, col)
    floor_names : names by floor index
    portal_kind : callable (a, b) -> kind for a floor change between corners a and b

    Examples
    --------
    >>> terse_commands(np.array([[0, 0, 0], [0, 0, 3], [0, 2, 5], [1, 2, 5]]),
    ...                ["Floor 0", "Floor 1"], lambda a, b: "escalator")
    ['Go East 3 steps', 'Go South-East 2 steps', 'Take the escalator from Floor 0 to Floor 1']
    """
    runs: list[list] = []                   # [direction index or ("portal", a, b), count]
    for a, b in zip(corners[:-1], corners[1:]):
        if a[0] != b[0]:
            runs.append([("portal", tuple(a), tuple(b)), 1])
            continue
        dr, dc = int(b[1] - a[1]), int(b[2] - a[2])
        d = _dir_index(dr, dc)
        n = max(abs(dr), abs(dc))
        if runs and runs[-1][0] == d:
            runs[-1][1] += n
        else:
            runs.append([d, n])
    runs = _collapse_diagonals(runs)
    out = []
    for d, n in runs:
        if isinstance(d, tuple):
            a, b = d[1], d[2]
            out.append(f"Take the {portal_kind(a, b)} from {floor_names[a[0]]} to {floor_names[b[0]]}")
        else:
            out.append(f"Go {TERSE_DIR[d]} {n} step{'s' if n != 1 else ''}")
    return out


def _collapse_diagonals(runs):
    """The paper's pass: unit moves alternating between two orthogonal directions 90 degrees
    apart (E 1, N 1, E 1, N 1) become one diagonal run (NE 2)."""
    out, i = [], 0
    while i < len(runs):
        d, n = runs[i]
        j = i
        if isinstance(d, int) and d % 2 == 0 and n == 1:
            while (j + 1 < len(runs) and isinstance(runs[j + 1][0], int) and runs[j + 1][1] == 1
                   and runs[j + 1][0] == (runs[i][0] if (j - i) % 2 else runs[i + 1][0])
                   and (runs[i + 1][0] - d) % 8 in (2, 6)):
                j += 1
        if j - i >= 1:
            d2 = runs[i + 1][0]
            diag = (d + 1) % 8 if (d2 - d) % 8 == 2 else (d - 1) % 8
            out.append([diag, (j - i + 1) // 2])
            if (j - i + 1) % 2:
                out.append([runs[j][0], 1])
            i = j + 1
        else:
            out.append([d, n])
            i += 1
    return out


def smooth_leg(free: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Straighten a grid staircase into segments whose ends see each other on free cells.

    Parameters
    ----------
    free : (H, W) bool ndarray
    corners : (K, 2) int array of [row, col]

    Returns
    -------
    (M, 2) int ndarray of corner cells, first and last kept.
    """
    cells = expand_corners(corners)
    if len(cells) <= 2:
        return cells
    keep = _sight.string_pull(np.ascontiguousarray(free, np.uint8), np.ascontiguousarray(cells, np.int64))
    return cells[keep]


def _turn_word(delta: float) -> str:
    a = abs(delta)
    if a < 20:
        return "straight"
    side = "left" if delta > 0 else "right"
    if a < 45:
        return f"slight_{side}"
    if a < 135:
        return side
    if a < 170:
        return f"sharp_{side}"
    return "uturn"


def _heading(p, q) -> float:
    return math.degrees(math.atan2(-(q[0] - p[0]), q[1] - p[1]))


def _compass(angle: float) -> str:
    return COMPASS[int(round(angle / 45.0)) % 8]


def _delta(a: float, b: float) -> float:
    return (b - a + 180.0) % 360.0 - 180.0


def landmark_at(free, cell, pois: list[PoiSpec], cells: np.ndarray, exclude: set,
                radius_cells: float) -> str | None:
    """The nearest POI within ``radius_cells`` that can be seen from ``cell``.

    ``cells`` is the (P, 2) array of the ``pois`` cells (vectorised distance filter first,
    then line of sight from the nearest outwards).
    """
    if not len(pois):
        return None
    d = np.hypot(cells[:, 0] - cell[0], cells[:, 1] - cell[1])
    near = np.flatnonzero(d <= radius_cells)
    for k in near[np.argsort(d[near], kind="stable")]:
        p = pois[k]
        if p.id not in exclude and _sight.line_of_sight(free, int(cell[0]), int(cell[1]), p.cell[0], p.cell[1]):
            return p.id
    return None


@dataclass(frozen=True)
class RouteContext:
    """What every route of a venue shares, computed once per build."""

    spec: VenueSpec
    free: dict                  # floor id -> (H, W) bool
    portal_of: Callable         # (corner a, corner b) -> PortalSpec of that floor change
    floors: list
    names: list
    ordinal: dict
    pois_on: dict
    poi_cells: dict


def route_context(spec: VenueSpec, free_by_floor: dict, portal_of) -> RouteContext:
    floors = [f.id for f in spec.floors]
    pois_on = {f: [p for p in spec.pois if p.floor == f] for f in floors}
    return RouteContext(spec=spec, free={f: np.ascontiguousarray(free_by_floor[f], np.uint8) for f in floors},
                        portal_of=portal_of, floors=floors, names=[f.name for f in spec.floors],
                        ordinal={f.id: f.ordinal for f in spec.floors}, pois_on=pois_on,
                        poi_cells={f: np.array([p.cell for p in pois_on[f]], np.int64).reshape(-1, 2) for f in floors})


def build_route(ctx: RouteContext, corners: np.ndarray, origin: PoiSpec, target: PoiSpec,
                profile: str, cost_cells: float) -> Route:
    """One POI-to-POI route: legs (smoothed polylines per floor), terse commands, steps.

    Parameters
    ----------
    ctx : RouteContext
    corners : (K, 3) int array of (floor index, row, col), the router's corner cells
    origin, target : PoiSpec
    profile : str
    cost_cells : float
        The route's cost in cells (portal costs included).
    """
    spec, floors, portal_of = ctx.spec, ctx.floors, ctx.portal_of
    cell_m = spec.cell_size_m
    terse = terse_commands(corners, ctx.names, lambda a, b: portal_of(a, b).kind)
    legs, start = [], 0
    for i in range(1, len(corners) + 1):
        if i == len(corners) or corners[i][0] != corners[i - 1][0]:
            k = int(corners[start][0])
            legs.append((k, smooth_leg(ctx.free[floors[k]], corners[start:i, 1:])))
            start = i
    exclude = {origin.id, target.id}
    radius = spec.landmark_radius_m / cell_m
    steps: list[Step] = []
    heading = None
    for li, (k, poly) in enumerate(legs):
        fid = floors[k]
        if li > 0:
            prev_k, prev_poly = legs[li - 1]
            portal = portal_of((prev_k, *prev_poly[-1]), (k, *poly[0]))
            if steps and steps[-1].kind == "portal" and steps[-1].portal == portal.id:
                first = steps.pop()            # one elevator ride over several floors
                from_floor = first.from_floor
            else:
                from_floor = floors[prev_k]
            up = ctx.ordinal[fid] > ctx.ordinal[from_floor]
            steps.append(Step(kind="portal", portal=portal.id, portal_kind=portal.kind,
                              from_floor=from_floor, to_floor=fid, updown="up" if up else "down",
                              floor=from_floor))
            heading = None
        # walking segments, short ones merged into the next
        segs = [(poly[i], poly[i + 1]) for i in range(len(poly) - 1)]
        pending_m = 0.0
        for si, (p, q) in enumerate(segs):
            length = math.hypot(q[0] - p[0], q[1] - p[1]) * cell_m
            h = _heading(p, q)
            last = si == len(segs) - 1
            if length < spec.min_segment_m and heading is not None:
                if not last:
                    pending_m += length          # folded into the next segment's step
                    continue
                steps[-1] = _longer(steps[-1], length + pending_m)   # the last few metres
                continue
            length += pending_m
            pending_m = 0.0
            if heading is None:
                kind = "depart" if not steps else "continue"
                steps.append(Step(kind=kind, heading=_compass(h), distance_m=spoken_metres(length),
                                  exact_m=round(length, 2), floor=fid, turn="straight"))
            else:
                turn = _turn_word(_delta(heading, h))
                prev = steps[-1]
                if turn == "straight" and prev.kind in ("depart", "continue", "turn"):
                    steps[-1] = _longer(prev, length)
                else:
                    lm = landmark_at(ctx.free[fid], p, ctx.pois_on[fid], ctx.poi_cells[fid], exclude, radius)
                    steps.append(Step(kind="turn", turn=turn, heading=_compass(h), floor=fid,
                                      distance_m=spoken_metres(length), exact_m=round(length, 2),
                                      landmark=lm))
            heading = h
    steps.append(Step(kind="arrive", landmark=target.id, side=_arrive_side(legs),
                      floor=target.floor))
    if len(steps) == 1:                      # origin and target share a cell
        steps.insert(0, Step(kind="depart", heading="north", distance_m=0, exact_m=0.0,
                             floor=origin.floor, turn="straight"))
    speed = spec.step_free_speed_mps if profile == "step_free" else spec.walking_speed_mps
    metres = round(cost_cells * cell_m, 1)
    return Route(origin=origin.id, target=target.id, profile=profile,
                 distance_m=metres, time_s=round(metres / speed, 1),
                 legs=tuple((floors[k], tuple((int(r), int(c)) for r, c in poly)) for k, poly in legs),
                 terse=tuple(terse), steps=tuple(steps))


def _longer(step: Step, metres: float) -> Step:
    merged = (step.exact_m or 0.0) + metres
    return Step(**{**step.as_json(), "exact_m": round(merged, 2), "distance_m": spoken_metres(merged)})


def _arrive_side(legs) -> str:
    """Which side the destination is on, from the last segment long enough to give a heading."""
    poly = legs[-1][1]
    if len(poly) < 3:
        return "ahead"
    p, q = poly[-3], poly[-2]
    h = _heading(p, q)
    to = _heading(q, poly[-1])
    d = _delta(h, to)
    if abs(d) < 30:
        return "ahead"
    return "left" if d > 0 else "right"
