"""Numba kernel: one origin's router paths -> drawn legs and structured steps, all targets.

Strategy: per target, split the corner path into legs at portal hops, expand each leg to its
cells and string-pull it by line of sight (``_sight``), then walk the drawn segments once:
a short bend is folded into the next step, a straight continuation lengthens the current
one, any other change of heading is a turn (graded by ``_turn``) named after the nearest
POI in sight. The thresholds and words are ``commands``' (its module docstring); the step
rows are ``model.STEP_COLUMNS`` with the enums of ``model.STEP_ENUMS``.

Cells are (floor index, row, col); ``grid`` is the stacked padded grid (``model.Graph``) as
a 2-D (rows, width) uint8 array, bit 0 walkable, so floor k's cell (r, c) is at
(row0[k] + r, c + 1) and a sight line can never leave its floor.
"""

import math

import numba
import numpy as np

from g2g_build._sight import line_of_sight, string_pull

# step columns and enum values (model.STEP_COLUMNS / STEP_ENUMS)
KIND, TURN, HEADING, DIST, EXACT, LANDMARK, FROM, TO, PORTAL, PKIND, UPDOWN, SIDE, FLOOR = range(13)
DEPART, TURN_STEP, CONTINUE, PORTAL_STEP, ARRIVE = range(5)
STRAIGHT, SLIGHT_LEFT, LEFT, SHARP_LEFT, SLIGHT_RIGHT, RIGHT, SHARP_RIGHT, UTURN = range(8)
SIDE_LEFT, SIDE_RIGHT, SIDE_AHEAD = range(3)
NORTH = 2


@numba.njit(cache=True)
def spoken(m):
    """Metres as people say them: 1 m under 10 m, 5 under 50, 10 under 200, else 50."""
    unit = 1.0 if m < 10 else 5.0 if m < 50 else 10.0 if m < 200 else 50.0
    return max(1, int(unit * math.floor(m / unit + 0.5)))


@numba.njit(cache=True)
def _heading(p0, p1, q0, q1):
    return math.degrees(math.atan2(-(q0 - p0), q1 - p1))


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
def _landmark(grid, row0, k, r, c, by_floor, floor_ptr, poi_r, poi_c, skip_a, skip_b, radius):
    """The nearest POI on floor k within ``radius`` cells in sight of (r, c), or -1 (first
    in POI order on equal distance). ``by_floor[floor_ptr[k]:floor_ptr[k + 1]]`` are floor
    k's POIs in POI order."""
    best, best_d = -1, radius
    for q in range(floor_ptr[k], floor_ptr[k + 1]):
        p = by_floor[q]
        if p == skip_a or p == skip_b:
            continue
        d = math.hypot(poi_r[p] - r, poi_c[p] - c)
        if d > best_d or (d == best_d and best >= 0):
            continue
        if line_of_sight(grid, row0[k] + r, c + 1, row0[k] + poi_r[p], poi_c[p] + 1):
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
def _hop(hop_src, hop_dst, hop_portal, u, v):
    for h in range(hop_src.size):
        if hop_src[h] == u and hop_dst[h] == v:
            return hop_portal[h]
    return -1


@numba.njit(cache=True)
def _grow(arr, need):
    if need <= arr.shape[0]:
        return arr
    out = np.empty((max(need, 2 * arr.shape[0]), arr.shape[1]), arr.dtype)
    out[:arr.shape[0]] = arr
    return out


@numba.njit(cache=True, nogil=True)
def origin_steps(grid, row0, width, corners, ptr, origin, poi_floor, poi_r, poi_c, by_floor, floor_ptr,
                 hop_src, hop_dst, hop_portal, portal_kind, ordinal, cell_m, min_seg, radius):
    """Drawn legs and steps of every route from POI ``origin``.

    ``corners`` (K, 3) / ``ptr`` (N+1,) are the router's paths to each POI (empty where
    unreachable); ``hop_*`` the profile's portal edges as stacked node pairs with their
    portal index; ``portal_kind`` per portal; ``ordinal`` per floor.
    Returns points (M, 4: leg, floor, row, col), point_ptr (N+1,), steps (S, 13), step_ptr.
    """
    n = ptr.size - 1
    points = np.empty((1024, 4), np.int16)
    steps = np.full((256, 13), -1, np.int32)
    point_ptr = np.zeros(n + 1, np.int64)
    step_ptr = np.zeros(n + 1, np.int64)
    npt, nst = 0, 0
    for j in range(n):
        a, b = ptr[j], ptr[j + 1]
        if j == origin or b <= a:
            point_ptr[j + 1], step_ptr[j + 1] = npt, nst
            continue
        first_step = nst
        # legs: runs of corners on one floor
        leg = 0
        start = a
        heading = 0.0
        has_heading = False
        last_len = 0.0                     # unrounded metres of the current walking step
        prev_end = -1                      # stacked node of the previous leg's last cell
        for i in range(a + 1, b + 1):
            if i < b and corners[i, 0] == corners[i - 1, 0]:
                continue
            k = corners[start, 0]
            poly = _leg_points(grid, row0, corners, start, i)
            points = _grow(points, npt + poly.shape[0])
            for q in range(poly.shape[0]):
                points[npt, 0], points[npt, 1] = leg, k
                points[npt, 2], points[npt, 3] = poly[q, 0] - row0[k], poly[q, 1] - 1
                npt += 1
            first = poly[0, 0] * width + poly[0, 1]
            if leg > 0:
                p = _hop(hop_src, hop_dst, hop_portal, prev_end, first)
                steps = _grow(steps, nst + 1)
                from_floor = corners[start - 1, 0]
                if nst > first_step and steps[nst - 1, KIND] == PORTAL_STEP and steps[nst - 1, PORTAL] == p:
                    nst -= 1                       # one lift ride over several floors
                    from_floor = steps[nst, FROM]
                steps[nst, :] = -1
                steps[nst, KIND], steps[nst, PORTAL], steps[nst, PKIND] = PORTAL_STEP, p, portal_kind[p]
                steps[nst, FROM], steps[nst, TO], steps[nst, FLOOR] = from_floor, k, from_floor
                steps[nst, UPDOWN] = 0 if ordinal[k] > ordinal[from_floor] else 1
                nst += 1
                has_heading = False
            prev_end = poly[poly.shape[0] - 1, 0] * width + poly[poly.shape[0] - 1, 1]
            pending = 0.0
            m = poly.shape[0] - 1
            for s in range(m):
                p0, p1, q0, q1 = poly[s, 0], poly[s, 1], poly[s + 1, 0], poly[s + 1, 1]
                length = math.hypot(q0 - p0, q1 - p1) * cell_m
                h = _heading(p0, p1, q0, q1)
                if length < min_seg and has_heading:
                    if s < m - 1:
                        pending += length          # folded into the next segment's step
                        continue
                    last_len += length + pending   # the last few metres
                    steps[nst - 1, DIST] = spoken(last_len)
                    steps[nst - 1, EXACT] = int(math.floor(last_len * 100 + 0.5))
                    continue
                length += pending
                pending = 0.0
                turn = _turn(_delta(heading, h)) if has_heading else STRAIGHT
                if has_heading and turn == STRAIGHT:
                    last_len += length
                    steps[nst - 1, DIST] = spoken(last_len)
                    steps[nst - 1, EXACT] = int(math.floor(last_len * 100 + 0.5))
                else:
                    steps = _grow(steps, nst + 1)
                    steps[nst, :] = -1
                    if has_heading:
                        steps[nst, KIND] = TURN_STEP
                        steps[nst, LANDMARK] = _landmark(grid, row0, k, p0 - row0[k], p1 - 1, by_floor, floor_ptr,
                                                         poi_r, poi_c, origin, j, radius)
                    else:
                        steps[nst, KIND] = DEPART if nst == first_step else CONTINUE
                    steps[nst, TURN], steps[nst, HEADING], steps[nst, FLOOR] = turn, _compass(h), k
                    last_len = length
                    steps[nst, DIST] = spoken(length)
                    steps[nst, EXACT] = int(math.floor(length * 100 + 0.5))
                    nst += 1
                heading = h
                has_heading = True
            leg += 1
            start = i
        # arrival: the side of the last bend
        side = SIDE_AHEAD
        last = npt - 1
        if npt - point_ptr[j] >= 3 and points[last, 0] == points[last - 2, 0]:
            h1 = _heading(points[last - 2, 2], points[last - 2, 3], points[last - 1, 2], points[last - 1, 3])
            h2 = _heading(points[last - 1, 2], points[last - 1, 3], points[last, 2], points[last, 3])
            d = _delta(h1, h2)
            if abs(d) >= 30:
                side = SIDE_LEFT if d > 0 else SIDE_RIGHT
        steps = _grow(steps, nst + 2)
        if nst == first_step:                  # origin and target share a cell
            steps[nst, :] = -1
            steps[nst, KIND], steps[nst, TURN], steps[nst, HEADING] = DEPART, STRAIGHT, NORTH
            steps[nst, DIST], steps[nst, EXACT], steps[nst, FLOOR] = 0, 0, poi_floor[origin]
            nst += 1
        steps[nst, :] = -1
        steps[nst, KIND], steps[nst, LANDMARK], steps[nst, SIDE], steps[nst, FLOOR] = ARRIVE, j, side, poi_floor[j]
        nst += 1
        point_ptr[j + 1], step_ptr[j + 1] = npt, nst
    return points[:npt].copy(), point_ptr, steps[:nst].copy(), step_ptr
