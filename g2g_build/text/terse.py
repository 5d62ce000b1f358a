"""A route's corner cells -> the paper's terse commands ("Go East 3 steps"), in the words of a
language file's ``terse`` part.

The runs are made by one kernel (``_kernels.terse_runs``: run-length moves and the diagonal
collapse), for one route here and for every piece of an origin at once in ``routing.route_json``.
"""

from __future__ import annotations

import numpy as np

from g2g_build.text import _kernels, phrasing

COMPASS = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")


def runs(corners: np.ndarray, ptr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The run-length moves of each corner path, diagonals collapsed.

    Parameters
    ----------
    corners : (K, 2) int array of (row, col)
    ptr : (T + 1,) int array: path t is corners[ptr[t]:ptr[t + 1]]

    Returns
    -------
    runs : (R, 2) int64 ndarray of (direction, count), directions indexing ``COMPASS``
    run_ptr : (T + 1,) int64 ndarray: path t's runs are runs[run_ptr[t]:run_ptr[t + 1]]

    Examples
    --------
    >>> r, p = runs(np.array([[0, 0], [0, 3], [2, 5]]), np.array([0, 3]))
    >>> r.tolist(), p.tolist()
    ([[0, 3], [7, 2]], [0, 2])
    """
    return _kernels.terse_runs(np.ascontiguousarray(corners, np.int64).reshape(-1, 2),
                               np.ascontiguousarray(ptr, np.int64))


def terse_commands(corners: np.ndarray, floor_names: list[str], hops: dict[int, str], lang: str = "en") -> list[str]:
    """The paper's compressed commands: run-length moves, diagonal collapse, floor changes,
    in the words of ``lang``'s ``terse`` part.

    Parameters
    ----------
    corners : (K, 3) int array of (floor index, row, col)
    floor_names : names by floor index
    hops : {i: portal kind} where the route takes a portal from corner i to corner i + 1

    Examples
    --------
    >>> terse_commands(np.array([[0, 0, 0], [0, 0, 3], [0, 2, 5], [1, 2, 5]]),
    ...                ["Floor 0", "Floor 1"], {2: "escalator"})
    ['Go East 3 steps', 'Go South-East 2 steps', 'Take the escalator from Floor 0 to Floor 1']
    """
    corners = np.asarray(corners, np.int64).reshape(-1, 3)
    at = sorted(i for i in hops if 0 <= i < len(corners) - 1)
    moved, run_ptr = runs(corners[:, 1:], [0, *(i + 1 for i in at), len(corners)])
    out = []
    for q, (a, b) in enumerate(zip(run_ptr[:-1].tolist(), run_ptr[1:].tolist())):
        out += [terse_move(d, n, lang) for d, n in moved[a:b].tolist()]
        if q < len(at):
            i = at[q]
            out.append(terse_hop(hops[i], floor_names[int(corners[i, 0])], floor_names[int(corners[i + 1, 0])], lang))
    return out


def terse_hop(kind: str, from_floor: str, to_floor: str, lang: str = "en") -> str:
    """One floor change: "Take the escalator from Floor 0 to Floor 1"."""
    return phrasing.load_phrases(lang)["terse"]["portal"].format(portal=kind, from_floor=from_floor, to_floor=to_floor)


def terse_move(d: int, n: int, lang: str = "en") -> str:
    """One run of ``n`` cells in direction ``d`` (an index of ``COMPASS``): "Go East 3 steps"."""
    t = phrasing.load_phrases(lang)["terse"]
    return t["move_one" if n == 1 else "move"].format(direction=t["direction"][COMPASS[d]], count=n)
