"""Numba kernels for one origin's site file and change hashes (``pipeline._write_origin``).

The route encoding: signed integers as base64url characters (zigzag, then 5 bits a
character, the sixth bit saying another follows: |v| < 16 takes one character, < 512 two).
A route is: distance in decimetres, step count n, n line ids, n step floor indices, leg
count, then per leg its floor index, its point count and its points as row/col deltas from
the previous point (starting at the origin's cell), then the route's summary id. ``app.js``' ``decodeRoute`` reads it.
"""

import numba
import numpy as np

ALPHABET = np.frombuffer(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_", np.uint8)
FLOOR_COLUMN = 12          # model.STEP_COLUMNS.index("floor")


@numba.njit(cache=True)
def _put(buf, n, v):
    z = (v << 1) if v >= 0 else ((-v) << 1) - 1
    while z >= 32:
        buf[n] = ALPHABET[32 | (z & 31)]
        n += 1
        z >>= 5
    buf[n] = ALPHABET[z]
    return n + 1


@numba.njit(cache=True, nogil=True)
def routes_array(decimetres, reach, lines, points, point_ptr, steps, step_ptr, summaries, r0, c0):
    """The body of a JS array of one string per target ("" where ``reach`` is False), as
    ASCII bytes: ``"…","",…``."""
    n = reach.size
    buf = np.empty(64 + 8 * (n + 8 * steps.shape[0] + 2 * points.shape[0]) + 16 * n, np.uint8)
    k = 0
    for j in range(n):
        if j:
            buf[k] = 44                                    # ,
            k += 1
        buf[k] = 34                                        # "
        k += 1
        if reach[j]:
            a, b = step_ptr[j], step_ptr[j + 1]
            k = _put(buf, k, decimetres[j])
            k = _put(buf, k, b - a)
            for s in range(a, b):
                k = _put(buf, k, lines[s])
            for s in range(a, b):
                k = _put(buf, k, steps[s, FLOOR_COLUMN])
            pa, pb = point_ptr[j], point_ptr[j + 1]
            legs = 0
            for p in range(pa, pb):
                if p == pa or points[p, 0] != points[p - 1, 0]:
                    legs += 1
            k = _put(buf, k, legs)
            r, c = r0, c0
            p = pa
            while p < pb:
                q = p
                while q < pb and points[q, 0] == points[p, 0]:
                    q += 1
                k = _put(buf, k, points[p, 1])
                k = _put(buf, k, q - p)
                for x in range(p, q):
                    k = _put(buf, k, points[x, 2] - r)
                    k = _put(buf, k, points[x, 3] - c)
                    r, c = points[x, 2], points[x, 3]
                p = q
            k = _put(buf, k, summaries[j])
        buf[k] = 34
        k += 1
    return buf[:k].copy()


@numba.njit(cache=True, nogil=True)
def route_hashes(decimetres, reach, points, point_ptr, steps, step_ptr):
    """FNV-1a (64 bit) of each route's distance, drawn points and step rows; 0 where
    ``reach`` is False. Used only to count the routes an edit changed."""
    n = reach.size
    out = np.zeros(n, np.uint64)
    prime = np.uint64(1099511628211)
    for j in range(n):
        if not reach[j]:
            continue
        h = np.uint64(14695981039346656037)
        h = (h ^ np.uint64(decimetres[j] & 0xFFFFFFFF)) * prime
        for p in range(point_ptr[j], point_ptr[j + 1]):
            for c in range(4):
                h = (h ^ np.uint64(points[p, c] & 0xFFFF)) * prime
        for s in range(step_ptr[j], step_ptr[j + 1]):
            for c in range(steps.shape[1]):
                h = (h ^ np.uint64(steps[s, c] & 0xFFFFFFFF)) * prime
        out[j] = h | np.uint64(1)
    return out
