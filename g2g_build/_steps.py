"""Numba kernel: one origin's router paths -> drawn legs and structured steps, all targets.

Per target, the corner path is split into legs at every portal hop (same floor or not), each
leg is expanded to its cells and string-pulled by line of sight (``_sight``): that is what
the kiosk draws. The steps are read off a simplified copy of each drawn leg
(Douglas-Peucker, tolerance ``min_segment_m / 2``), as a person would give them:

- a turn is announced when the heading has changed by ``BEND_DEG`` or more since the last
  announced heading, so gentle pieces add up; a slight one (under 45 degrees) only where
  the way straight on is open too (a fork), else it folds into its step;
- a piece shorter than ``min_segment_m`` never makes a step of its own: inside a bend it
  joins the turn after it; the first and the last piece of a route, under ``END_FOLD`` x
  ``min_segment_m``, fold into the departure ("leave X and turn left") and the arrival
  ("turn right: X is there");
- a turn names the nearest POI in sight of the bend, a departure or the walk out of a
  portal the nearest POI in sight ahead (``TOWARDS_DEG``), and a walk over ``PAST_M`` the
  POI in sight closest to it ("past X");
- the arrival side is where the POI (its anchor: the cell, or an IMDF unit's centre) lies
  from the end of the last straight piece of at least ``min_segment_m``, against its
  direction: ``ahead`` within ``AHEAD_DEG`` (or within a cell), else left or right by the
  sign of the cross product.

Turn grades follow Valhalla: ``< 45`` slight, ``45-135`` plain, ``135-170`` sharp,
``>= 170`` u-turn. The step rows are ``model.STEP_COLUMNS`` with the enums of
``model.STEP_ENUMS``.

Cells are (floor index, row, col), ``ky`` x ``kx`` units of ``cell_m`` metres (both 1 but
for oblong cells); every length and angle here is measured in those units, not in cells.
``grid`` is the stacked padded grid (``model.Graph``) as
a 2-D (rows, width) uint8 array, bit 0 walkable, so floor k's cell (r, c) is at
(row0[k] + r, c + 1) and a sight line can never leave its floor.
"""

import math

import numba
import numpy as np

from g2g_build._sight import line_of_sight, string_pull

# step columns and enum values (model.STEP_COLUMNS / STEP_ENUMS)
(KIND, TURN, HEADING, DIST, EXACT, LANDMARK, FROM, TO, PORTAL, PKIND, UPDOWN, SIDE, FLOOR, PAST, REF,
 ORIGIN, PT0, PT1) = range(18)
NCOL = 18
DEPART, TURN_STEP, CONTINUE, PORTAL_STEP, ARRIVE = range(5)
STRAIGHT, SLIGHT_LEFT, LEFT, SHARP_LEFT, SLIGHT_RIGHT, RIGHT, SHARP_RIGHT, UTURN = range(8)
SIDE_LEFT, SIDE_RIGHT, SIDE_AHEAD = range(3)
REF_LEAVE, REF_SCREEN = range(2)
NORTH = 2

BEND_DEG = 40.0        # heading change since the last announced one that makes a turn
AHEAD_DEG = 30.0       # a destination within this angle of the walking direction is ahead
TOWARDS_DEG = 30.0     # "towards X": X within this angle of the way out
PAST_M = 30.0          # walks at least this long name a POI they pass
SIMPLIFY = 0.75        # the steps read a copy of each leg simplified to SIMPLIFY x min_segment_m
END_FOLD = 2.0         # the first and last pieces fold into departure / arrival under END_FOLD x min_segment_m


@numba.njit(cache=True)
def spoken(m):
    """Metres as people say them: 1 m under 10 m, 5 under 50, 10 under 200, else 50."""
    unit = 1.0 if m < 10 else 5.0 if m < 50 else 10.0 if m < 200 else 50.0
    return max(1, int(unit * math.floor(m / unit + 0.5)))


@numba.njit(cache=True)
def _heading(p0, p1, q0, q1, ky, kx):
    """Degrees anticlockwise from east of the move (p0, p1) -> (q0, q1) (rows grow south)."""
    return math.degrees(math.atan2(-(q0 - p0) * ky, (q1 - p1) * kx))


@numba.njit(cache=True)
def _delta(a, b):
    return (b - a + 180.0) % 360.0 - 180.0


@numba.njit(cache=True)
def _compass(angle):
    return int(round(angle / 45.0)) % 8


@numba.njit(cache=True)
def _turn(delta):
    a = abs(delta)
    if a < 20:
        return STRAIGHT
    left = delta > 0
    if a < 45:
        return SLIGHT_LEFT if left else SLIGHT_RIGHT
    if a < 135:
        return LEFT if left else RIGHT
    if a < 170:
        return SHARP_LEFT if left else SHARP_RIGHT
    return UTURN


@numba.njit(cache=True)
def _nearest_in_sight(grid, row0, k, r, c, h, cone, by_floor, floor_ptr, poi_r, poi_c, skip_a, skip_b, reach,
                      ky, kx):
    """The nearest POI on floor k within ``reach`` units, in sight of (r, c) and within
    ``cone`` degrees of heading ``h`` (180: any way), or -1; the first in POI order on equal
    distance. ``by_floor[floor_ptr[k]:floor_ptr[k + 1]]`` are floor k's POIs in POI order."""
    best, best_d = -1, reach
    for q in range(floor_ptr[k], floor_ptr[k + 1]):
        p = by_floor[q]
        if p == skip_a or p == skip_b:
            continue
        d = math.hypot((poi_r[p] - r) * ky, (poi_c[p] - c) * kx)
        if d > best_d or (d == best_d and best >= 0):
            continue
        if cone < 180 and (d < 1 or abs(_delta(h, _heading(r, c, poi_r[p], poi_c[p], ky, kx))) > cone):
            continue
        if line_of_sight(grid, row0[k] + r, c + 1, row0[k] + poi_r[p], poi_c[p] + 1):
            best, best_d = p, d
    return best


@numba.njit(cache=True)
def _past(grid, row0, k, poly, i0, i1, by_floor, floor_ptr, poi_r, poi_c, skip_a, skip_b, skip_c, radius, ky, kx):
    """The POI on floor k in sight of the walk poly[i0..i1] (stacked cells) and closest to it,
    within ``radius`` units, or -1. The walk is sampled at its vertices and every
    ``radius / 4`` units between them."""
    spacing = max(1.0, radius / 4)
    rmin, rmax = poly[i0:i1 + 1, 0].min(), poly[i0:i1 + 1, 0].max()     # every sample lies in this box
    cmin, cmax = poly[i0:i1 + 1, 1].min(), poly[i0:i1 + 1, 1].max()
    best, best_d = -1, radius
    for q in range(floor_ptr[k], floor_ptr[k + 1]):
        p = by_floor[q]
        if p == skip_a or p == skip_b or p == skip_c:
            continue
        pr, pc = row0[k] + poi_r[p], poi_c[p] + 1
        if math.hypot(max(rmin - pr, 0, pr - rmax) * ky, max(cmin - pc, 0, pc - cmax) * kx) >= best_d:
            continue                                   # no sample of the walk comes nearer
        for s in range(i0, i1 + 1):
            n = 1
            if s < i1:
                n = max(1, int(math.hypot((poly[s + 1, 0] - poly[s, 0]) * ky, (poly[s + 1, 1] - poly[s, 1]) * kx)
                               / spacing))
            for t in range(n):
                sr = int(round(poly[s, 0] + (poly[s + 1, 0] - poly[s, 0]) * t / n)) if s < i1 else poly[s, 0]
                sc = int(round(poly[s, 1] + (poly[s + 1, 1] - poly[s, 1]) * t / n)) if s < i1 else poly[s, 1]
                d = math.hypot((pr - sr) * ky, (pc - sc) * kx)
                if d < best_d and line_of_sight(grid, sr, sc, pr, pc):
                    best, best_d = p, d
    return best


@numba.njit(cache=True)
def _leg_points(grid, row0, corners, a, b):
    """The string-pulled cells (stacked coordinates) of corners[a:b] on one floor."""
    k = corners[a, 0]
    n = 1
    for i in range(a + 1, b):
        n += max(abs(corners[i, 1] - corners[i - 1, 1]), abs(corners[i, 2] - corners[i - 1, 2]))
    cells = np.empty((n, 2), np.int64)
    cells[0, 0], cells[0, 1] = row0[k] + corners[a, 1], corners[a, 2] + 1
    j = 1
    for i in range(a + 1, b):
        dr, dc = corners[i, 1] - corners[i - 1, 1], corners[i, 2] - corners[i - 1, 2]
        steps = max(abs(dr), abs(dc))
        sr, sc = (dr > 0) - (dr < 0), (dc > 0) - (dc < 0)
        for _ in range(steps):
            cells[j, 0], cells[j, 1] = cells[j - 1, 0] + sr, cells[j - 1, 1] + sc
            j += 1
    if n <= 2:
        return cells
    return cells[string_pull(grid, cells)]


@numba.njit(cache=True)
def _simplify(pts, tol):
    """Douglas-Peucker: the indices of ``pts`` (M, 2) kept at tolerance ``tol``."""
    n = pts.shape[0]
    keep = np.zeros(n, np.bool_)
    keep[0] = True
    keep[n - 1] = True
    stack = np.empty((n + 1, 2), np.int64)
    stack[0, 0], stack[0, 1] = 0, n - 1
    top = 1
    while top:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        if b <= a + 1:
            continue
        ar, ac, br, bc = pts[a, 0], pts[a, 1], pts[b, 0], pts[b, 1]
        length = math.hypot(br - ar, bc - ac)
        far, at = -1.0, -1
        for i in range(a + 1, b):
            if length == 0:
                d = math.hypot(pts[i, 0] - ar, pts[i, 1] - ac)
            else:
                d = abs((br - ar) * (ac - pts[i, 1]) - (ar - pts[i, 0]) * (bc - ac)) / length
            if d > far:
                far, at = d, i
        if far > tol:
            keep[at] = True
            stack[top, 0], stack[top, 1] = a, at
            stack[top + 1, 0], stack[top + 1, 1] = at, b
            top += 2
    return np.nonzero(keep)[0]


@numba.njit(cache=True)
def _hop(hop_src, hop_dst, hop_portal, hop_cost, u, v):
    """The cheapest portal of this profile with a hop u -> v (``hop_src`` sorted), or -1."""
    lo, hi = np.searchsorted(hop_src, u), np.searchsorted(hop_src, u, side="right")
    best, cost = -1, np.inf
    for h in range(lo, hi):
        if hop_dst[h] == v and hop_cost[h] < cost:
            best, cost = hop_portal[h], hop_cost[h]
    return best


@numba.njit(cache=True)
def _grow(arr, need):
    if need <= arr.shape[0]:
        return arr
    out = np.empty((max(need, 2 * arr.shape[0]), arr.shape[1]), arr.dtype)
    out[:arr.shape[0]] = arr
    return out


@numba.njit(cache=True)
def _new_step(steps, nst, kind, k):
    steps = _grow(steps, nst + 1)
    steps[nst, :] = -1
    steps[nst, KIND], steps[nst, FLOOR] = kind, k
    return steps


@numba.njit(cache=True)
def _set_length(steps, i, metres):
    steps[i, DIST] = spoken(metres)
    steps[i, EXACT] = int(math.floor(metres * 100 + 0.5))


@numba.njit(cache=True)
def arrive_side(poly, anchor_r, anchor_c, min_len, ky, kx):
    """SIDE_LEFT / RIGHT / AHEAD of the anchor from the last leg ``poly`` (M, 2 floor cells):
    against the last straight piece of at least ``min_len`` units, from its end (the module
    docstring)."""
    m = poly.shape[0]
    if m < 2:
        return SIDE_AHEAD
    s = m - 2
    while s > 0 and math.hypot((poly[s + 1, 0] - poly[s, 0]) * ky, (poly[s + 1, 1] - poly[s, 1]) * kx) < min_len:
        s -= 1
    dr, dc = (poly[s + 1, 0] - poly[s, 0]) * ky, (poly[s + 1, 1] - poly[s, 1]) * kx
    vr, vc = (anchor_r - poly[s + 1, 0]) * ky, (anchor_c - poly[s + 1, 1]) * kx
    if math.hypot(vr, vc) < 1.0:
        return SIDE_AHEAD
    cross = dc * -vr - -dr * vc                # x = col, y = -row
    dot = dc * vc + dr * vr
    if abs(math.degrees(math.atan2(cross, dot))) <= AHEAD_DEG:
        return SIDE_AHEAD
    return SIDE_LEFT if cross > 0 else SIDE_RIGHT


@numba.njit(cache=True)
def _fork(grid, r, c, h, reach, ky, kx):
    """Is the way straight on from stacked cell (r, c) at heading ``h`` open for ``reach``
    units? Then a slight bend there is a choice worth announcing; otherwise the walk just
    follows the corridor."""
    a = math.radians(h)
    return line_of_sight(grid, r, c, int(round(r - math.sin(a) * reach / ky)), int(round(c + math.cos(a) * reach / kx)))


@numba.njit(cache=True)
def _name_past(steps, cur, grid, row0, k, poly, leg_pt, by_floor, floor_ptr, poi_r, poi_c, origin, target,
               radius, ky, kx):
    """Name the POI a finished walking step passes, when it is long enough to need one."""
    if cur >= 0 and steps[cur, EXACT] >= PAST_M * 100:
        steps[cur, PAST] = _past(grid, row0, k, poly, steps[cur, PT0] - leg_pt, steps[cur, PT1] - leg_pt,
                                 by_floor, floor_ptr, poi_r, poi_c, origin, target, steps[cur, LANDMARK], radius, ky, kx)


@numba.njit(cache=True)
def _walk_leg(steps, nst, grid, row0, k, poly, leg_pt, first_leg, last_leg, into_kind, origin, target, facing,
              by_floor, floor_ptr, poi_r, poi_c, cell_m, ky, kx, min_seg, radius):
    """Append the walking steps of one drawn leg (stacked cells). Returns the steps, their
    count and what the arrival takes over: its turn (-1 for none), metres and first point."""
    if poly.shape[0] < 2:
        return steps, nst, -1, 0.0, -1
    scaled = poly.astype(np.float64)
    scaled[:, 0] *= ky
    scaled[:, 1] *= kx
    keep = _simplify(scaled, SIMPLIFY * min_seg / cell_m)
    cum = np.zeros(poly.shape[0])                     # drawn metres from the leg's start
    for q in range(1, poly.shape[0]):
        cum[q] = cum[q - 1] + math.hypot(scaled[q, 0] - scaled[q - 1, 0], scaled[q, 1] - scaled[q - 1, 1]) * cell_m
    cur, ref, walked, longest = -1, 0.0, 0.0, 0.0
    pending, pend_at, door_h = 0.0, -1, np.nan
    end_m = END_FOLD * min_seg
    for s in range(keep.size - 1):
        i0, i1 = keep[s], keep[s + 1]
        p0, p1, q0, q1 = poly[i0, 0], poly[i0, 1], poly[i1, 0], poly[i1, 1]
        length = cum[i1] - cum[i0]                      # what is drawn; the heading is the simplified one
        h = _heading(p0, p1, q0, q1, ky, kx)
        last = s == keep.size - 2
        if cur < 0:                                    # the leg's first step
            if (length < min_seg or (first_leg and pending == 0 and length < end_m)) and not last:
                if first_leg and pending == 0:
                    door_h = h                         # the first metres out of the origin
                pending += length
                continue
            if last and last_leg and not first_leg and pending + length < end_m:
                return steps, nst, -1, pending + length, leg_pt
            steps = _new_step(steps, nst, DEPART if first_leg else CONTINUE, k)
            steps[nst, TURN], steps[nst, HEADING] = STRAIGHT, _compass(h)
            if first_leg and not np.isnan(facing):
                steps[nst, REF], steps[nst, TURN] = REF_SCREEN, _turn(_delta(facing, h))
            elif first_leg and not np.isnan(door_h) and _turn(_delta(door_h, h)) != STRAIGHT:
                steps[nst, REF], steps[nst, TURN], steps[nst, ORIGIN] = REF_LEAVE, _turn(_delta(door_h, h)), origin
            elif not first_leg:
                steps[nst, PKIND] = into_kind
            steps[nst, LANDMARK] = _nearest_in_sight(grid, row0, k, p0 - row0[k], p1 - 1, h, TOWARDS_DEG, by_floor,
                                                     floor_ptr, poi_r, poi_c, origin, target, 2 * radius,
                                                     ky, kx)
            walked, longest = pending + length, length
            steps[nst, PT0], steps[nst, PT1] = leg_pt, leg_pt + i1
            cur, ref, pending = nst, h, 0.0
            _set_length(steps, cur, walked)
            nst += 1
            continue
        d = _delta(ref, h)
        if last and last_leg and length < end_m and (abs(d) >= BEND_DEG or pend_at >= 0):
            _name_past(steps, cur, grid, row0, k, poly, leg_pt, by_floor, floor_ptr, poi_r, poi_c, origin,
                       target, radius, ky, kx)
            at = pend_at if pend_at >= 0 else i0
            return steps, nst, _turn(d) if abs(d) >= BEND_DEG else -1, pending + length, leg_pt + at
        slight = abs(d) < 45 and not _fork(grid, poly[i0, 0], poly[i0, 1], ref, 2 * min_seg / cell_m, ky, kx)
        if abs(d) < BEND_DEG or slight or (length < min_seg and last):
            walked += pending + length                 # a bend too slight to announce
            _set_length(steps, cur, walked)
            if length > longest:                       # the compass word: the longest piece's
                longest = length
                steps[cur, HEADING] = _compass(h)
            steps[cur, PT1] = leg_pt + i1
            pending, pend_at = 0.0, -1
            continue
        if length < min_seg:
            if pend_at < 0:
                pend_at = i0
            pending += length                          # part of a bend: joins the turn after it
            continue
        _name_past(steps, cur, grid, row0, k, poly, leg_pt, by_floor, floor_ptr, poi_r, poi_c, origin, target,
                   radius, ky, kx)
        at = pend_at if pend_at >= 0 else i0
        steps = _new_step(steps, nst, TURN_STEP, k)
        steps[nst, TURN], steps[nst, HEADING] = _turn(d), _compass(h)
        steps[nst, LANDMARK] = _nearest_in_sight(grid, row0, k, poly[at, 0] - row0[k], poly[at, 1] - 1, 0.0, 180.0,
                                                 by_floor, floor_ptr, poi_r, poi_c, origin, target, radius, ky, kx)
        walked, longest = pending + length, length
        steps[nst, PT0], steps[nst, PT1] = leg_pt + at, leg_pt + i1
        cur, ref, pending, pend_at = nst, h, 0.0, -1
        _set_length(steps, cur, walked)
        nst += 1
    _name_past(steps, cur, grid, row0, k, poly, leg_pt, by_floor, floor_ptr, poi_r, poi_c, origin, target, radius,
               ky, kx)
    return steps, nst, -1, 0.0, -1


@numba.njit(cache=True, nogil=True)
def origin_steps(grid, row0, width, corners, ptr, origin, poi_floor, poi_r, poi_c, anchor_r, anchor_c, facing,
                 by_floor, floor_ptr, hop_src, hop_dst, hop_portal, hop_cost, portal_kind, ordinal, cell_m,
                 ky, kx, min_seg, radius):
    """Drawn legs and steps of every route from POI ``origin``.

    ``corners`` (K, 3) / ``ptr`` (N+1,) are the router's paths to each POI (empty where
    unreachable); ``anchor_*`` where each POI is (float cells), ``facing`` the heading
    (degrees anticlockwise from east) a visitor faces at each kiosk, NaN elsewhere;
    ``hop_*`` the profile's portal edges as stacked node pairs sorted by source, with their
    portal index and cost; ``portal_kind`` per portal; ``ordinal`` per floor; ``radius``
    the landmark radius in units.
    Returns points (M, 4: leg, floor, row, col), point_ptr (N+1,), steps (S, NCOL), step_ptr.
    """
    n = ptr.size - 1
    points = np.empty((1024, 4), np.int16)
    steps = np.full((256, NCOL), -1, np.int32)
    point_ptr = np.zeros(n + 1, np.int64)
    step_ptr = np.zeros(n + 1, np.int64)
    npt, nst = 0, 0
    for j in range(n):
        a, b = ptr[j], ptr[j + 1]
        if j == origin or b <= a:
            point_ptr[j + 1], step_ptr[j + 1] = npt, nst
            continue
        first_step = nst
        leg, start, hop, prev_end = 0, a, -1, -1
        a_turn, a_len, a_pt0 = -1, 0.0, -1
        last_poly = np.empty((0, 2), np.int64)
        for i in range(a + 1, b + 1):
            nxt = -1
            if i < b:
                u = (row0[corners[i - 1, 0]] + corners[i - 1, 1]) * width + corners[i - 1, 2] + 1
                v = (row0[corners[i, 0]] + corners[i, 1]) * width + corners[i, 2] + 1
                nxt = _hop(hop_src, hop_dst, hop_portal, hop_cost, u, v)
                if nxt < 0:
                    continue
            k = corners[start, 0]
            poly = _leg_points(grid, row0, corners, start, i)
            leg_pt = npt
            points = _grow(points, npt + poly.shape[0])
            for q in range(poly.shape[0]):
                points[npt, 0], points[npt, 1] = leg, k
                points[npt, 2], points[npt, 3] = poly[q, 0] - row0[k], poly[q, 1] - 1
                npt += 1
            if leg > 0:
                from_floor, pt0 = corners[start - 1, 0], prev_end
                if nst > first_step and steps[nst - 1, KIND] == PORTAL_STEP and steps[nst - 1, PORTAL] == hop:
                    nst -= 1                           # one lift ride over several floors
                    from_floor, pt0 = steps[nst, FROM], steps[nst, PT0]
                steps = _new_step(steps, nst, PORTAL_STEP, from_floor)
                steps[nst, PORTAL], steps[nst, PKIND] = hop, portal_kind[hop]
                steps[nst, FROM], steps[nst, TO] = from_floor, k
                if ordinal[k] != ordinal[from_floor]:
                    steps[nst, UPDOWN] = 0 if ordinal[k] > ordinal[from_floor] else 1
                steps[nst, PT0], steps[nst, PT1] = pt0, leg_pt
                nst += 1
            steps, nst, a_turn, a_len, a_pt0 = _walk_leg(
                steps, nst, grid, row0, k, poly, leg_pt, leg == 0, i == b, portal_kind[hop] if hop >= 0 else -1,
                origin, j, facing[origin], by_floor, floor_ptr, poi_r, poi_c, cell_m, ky, kx, min_seg, radius)
            prev_end = npt - 1
            last_poly = poly
            leg, start, hop = leg + 1, i, nxt
        steps = _grow(steps, nst + 2)
        if nst == first_step:                  # origin and target share a cell
            steps = _new_step(steps, nst, DEPART, poi_floor[origin])
            steps[nst, TURN], steps[nst, HEADING], steps[nst, DIST], steps[nst, EXACT] = STRAIGHT, NORTH, 0, 0
            steps[nst, PT0], steps[nst, PT1] = point_ptr[j], point_ptr[j]
            nst += 1
        k = corners[b - 1, 0]
        floor_poly = np.empty((last_poly.shape[0], 2), np.float64)
        floor_poly[:, 0] = last_poly[:, 0] - row0[k]
        floor_poly[:, 1] = last_poly[:, 1] - 1
        steps = _new_step(steps, nst, ARRIVE, poi_floor[j])
        steps[nst, LANDMARK], steps[nst, TURN] = j, a_turn
        steps[nst, SIDE] = arrive_side(floor_poly, anchor_r[j], anchor_c[j], min_seg / cell_m, ky, kx)
        steps[nst, EXACT] = int(math.floor(a_len * 100 + 0.5))
        steps[nst, PT0], steps[nst, PT1] = (a_pt0 if a_pt0 >= 0 else npt - 1), npt - 1
        nst += 1
        steps[first_step:nst, PT0] -= point_ptr[j]     # point indices within the route
        steps[first_step:nst, PT1] -= point_ptr[j]
        point_ptr[j + 1], step_ptr[j + 1] = npt, nst
    return points[:npt].copy(), point_ptr, steps[:nst].copy(), step_ptr
