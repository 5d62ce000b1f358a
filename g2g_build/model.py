"""Frozen data shared by all stages. Arrays are copied and made read-only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

PORTAL_KINDS = ("stairs", "escalator", "elevator", "ramp")
PROFILES = {"default": PORTAL_KINDS, "step_free": ("elevator", "ramp")}
# where a published line's wording comes from: the templates; the model, reworded or the
# template's very words; the template because no model wording verified
LINE_SOURCES = ("template", "slm_rephrased", "slm_copied", "fallback")


def _frozen_array(obj, name, dtype):
    arr = np.array(getattr(obj, name), dtype=dtype)
    arr.setflags(write=False)
    object.__setattr__(obj, name, arr)


@dataclass(frozen=True, slots=True)
class FloorSpec:
    id: str
    name: str
    image: Path | None            # absolute path of the floor image (None for IMDF levels)
    grid: tuple[int, int]         # rows, cols
    rule: str = "majority"        # majority | any | fraction
    threshold: float = 0.5        # blocked when blocked fraction > threshold
    ink_below: int = 128          # grey level under which a pixel is ink (blocked)
    crop: tuple[int, int, int, int] | None = None   # x0, y0, x1, y1 in image pixels
    masks: tuple[tuple[int, int, int, int], ...] = ()  # pixel boxes painted free (labels)
    ordinal: int = 0
    names: tuple[tuple[str, str], ...] = ()   # (language, name) where it differs by language
    short_name: str = ""                      # the kiosk's floor tab ("L1"), the name if empty

    def name_in(self, lang: str) -> str:
        return dict(self.names).get(lang, self.name)


@dataclass(frozen=True, slots=True)
class PoiSpec:
    id: str
    name: str
    category: str
    floor: str
    cell: tuple[int, int]
    aliases: tuple[str, ...] = ()
    kiosk: bool = False
    snap: bool = False
    names: tuple[tuple[str, str], ...] = ()   # (language, name) where it differs by language
    anchor: tuple[float, float] | None = None  # where the POI is (row, col cells), if not its cell
    facing: float | None = None               # kiosks: compass bearing a reader faces, degrees

    def name_in(self, lang: str) -> str:
        return dict(self.names).get(lang, self.name)


@dataclass(frozen=True, slots=True)
class PortalSpec:
    id: str
    kind: str
    cells: tuple[tuple[str, int, int], ...]   # (floor id, row, col), in order
    one_way: bool = False                      # only cells[i] -> cells[i+1]
    cost_m: float = 10.0                       # metres-equivalent per hop
    name: str = ""
    same_floor: bool = False                   # may join two cells of one floor


@dataclass(frozen=True, slots=True)
class VenueSpec:
    name: str
    root: Path                   # the venue folder
    cell_size_m: float           # a square cell's side; of an oblong cell, its shorter side
    floors: tuple[FloorSpec, ...]
    pois: tuple[PoiSpec, ...]
    portals: tuple[PortalSpec, ...]
    public_url: str = ""
    walking_speed_mps: float = 1.2
    step_free_speed_mps: float = 0.9
    min_segment_m: float = 2.0
    landmark_radius_m: float = 12.0
    languages: tuple[str, ...] = ("en", "it")
    title: str = ""
    imdf: Path | None = None     # source = "imdf": the GeoJSON / zip it came from
    theme_logo: Path | None = None   # [theme] logo: an image in the venue folder, shown in the header
    theme_accent: str = ""           # [theme] accent: the page's accent colour ("#0b5cad")
    cell_shape: tuple[float, float] = (1.0, 1.0)   # cell_size_m = [y, x]: (y, x) / the shorter

    @property
    def cell_m(self) -> tuple[float, float]:
        """A cell's (height, width) in metres; ``cell_size_m`` is the shorter of the two, the
        unit of lengths in cells."""
        return self.cell_size_m * self.cell_shape[0], self.cell_size_m * self.cell_shape[1]

    def floor(self, floor_id: str) -> FloorSpec:
        return next(f for f in self.floors if f.id == floor_id)


@dataclass(frozen=True, slots=True, eq=False)
class Grid:
    """One floor as walkable cells."""

    floor: str
    free: np.ndarray                           # (H, W) bool, True = walkable
    crop: tuple[int, int, int, int]            # image pixels covered (x0, y0, x1, y1)
    cell_px: tuple[float, float]               # pixels per cell (x, y)

    def __post_init__(self):
        _frozen_array(self, "free", bool)


@dataclass(frozen=True, slots=True, eq=False)
class Graph:
    """Floors stacked into one padded grid plus a portal edge list.

    The stacked grid is ``width`` = max W + 2 columns wide; row 0 is blocked, floor ``k``
    fills rows ``row0[k] .. row0[k] + H_k - 1`` (its cell (r, c) is node
    ``(row0[k] + r) * width + c + 1``) and one blocked row separates floors, so every cell
    has the same eight neighbour offsets and kernels need no bounds checks.
    """

    floors: tuple[str, ...]
    shapes: tuple[tuple[int, int], ...]
    free: np.ndarray           # (n,) uint8 over the stacked padded grid
    width: int
    row0: tuple[int, ...]
    portal_src: np.ndarray     # (P,) int64 node
    portal_dst: np.ndarray     # (P,) int64 node
    portal_cost: np.ndarray    # (P,) float64, in cells
    portal_id: tuple[str, ...]
    cell_shape: tuple[float, float] = (1.0, 1.0)   # a cell's (height, width) in units of its shorter side

    def __post_init__(self):
        _frozen_array(self, "free", np.uint8)
        _frozen_array(self, "portal_src", np.int64)
        _frozen_array(self, "portal_dst", np.int64)
        _frozen_array(self, "portal_cost", np.float64)

    def node(self, floor: str, row: int, col: int) -> int:
        return (self.row0[self.floors.index(floor)] + row) * self.width + col + 1

    def cell(self, node: int) -> tuple[int, int, int]:
        """(floor index, row, col) of a node."""
        r, c = divmod(int(node), self.width)
        k = max(i for i, r0 in enumerate(self.row0) if r0 <= r)
        return k, r - self.row0[k], c - 1


@dataclass(frozen=True, slots=True, eq=False)
class RouteTable:
    """All-pairs routes for one profile, paths as corner cells (run-length form)."""

    profile: str
    dist: np.ndarray            # (N, N) float64, in cells, inf where unreachable
    offsets: np.ndarray         # (N*N+1,) int64 into corners, pair (i, j) at i*N + j
    corners: np.ndarray         # (K, 3) int16 floor index, row, col
    turns: np.ndarray           # (N, N) int32 direction changes of each path

    def __post_init__(self):
        _frozen_array(self, "dist", np.float64)
        _frozen_array(self, "offsets", np.int64)
        _frozen_array(self, "corners", np.int16)
        _frozen_array(self, "turns", np.int32)

    def path(self, i: int, j: int) -> np.ndarray:
        n = self.dist.shape[0]
        return self.corners[self.offsets[i * n + j]: self.offsets[i * n + j + 1]]


@dataclass(frozen=True, slots=True)
class Step:
    """One instruction: the single source of truth for template and SLM text."""

    kind: str                      # depart | turn | continue | portal | arrive
    turn: str | None = None        # straight | slight_left | left | sharp_left | uturn | ...
    heading: str | None = None     # compass word of the walking direction
    distance_m: int | None = None  # spoken (rounded) metres walked in this step
    exact_m: float | None = None   # unrounded metres
    landmark: str | None = None    # POI id
    from_floor: str | None = None
    to_floor: str | None = None
    portal: str | None = None      # portal id
    portal_kind: str | None = None
    updown: str | None = None      # up | down | None
    side: str | None = None        # arrive: left | right | ahead
    floor: str | None = None       # floor the step happens on
    past: str | None = None        # a long walk: the POI it passes
    ref: str | None = None         # depart: leave (the origin's door) | screen (a kiosk's facing)
    origin: str | None = None      # depart with ref "leave": the POI left
    span: tuple[int, int] | None = None   # the route's drawn points this step covers

    def as_json(self) -> dict:
        out = {k: getattr(self, k) for k in self.__slots__}
        out["span"] = list(self.span) if self.span else None
        return out


# A step as one row of small integers (the per-origin arrays, the HDF5 file): the enum
# columns index the tuples below, ids index the venue's POIs, floors and portals, -1 is None.
STEP_COLUMNS = ("kind", "turn", "heading", "distance_m", "exact_cm", "landmark", "from_floor",
                "to_floor", "portal", "portal_kind", "updown", "side", "floor", "past", "ref", "origin",
                "point0", "point1")
STEP_ENUMS = {
    "kind": ("depart", "turn", "continue", "portal", "arrive"),
    "turn": ("straight", "slight_left", "left", "sharp_left", "slight_right", "right", "sharp_right", "uturn"),
    "heading": ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east"),
    "portal_kind": PORTAL_KINDS,
    "updown": ("up", "down"),
    "side": ("left", "right", "ahead"),
    "ref": ("leave", "screen"),
}
STEP_IDS = {"landmark": "poi", "from_floor": "floor", "to_floor": "floor", "floor": "floor", "portal": "portal",
            "past": "poi", "origin": "poi"}


def step_from_row(row, names: dict) -> Step:
    """A step from its integer row; ``names`` maps {"poi"|"floor"|"portal": [id, ...]}."""
    out = {}
    for col, v in zip(STEP_COLUMNS, (int(x) for x in row)):
        if col == "exact_cm":
            out["exact_m"] = None if v < 0 else v / 100
        elif col in ("point0", "point1"):
            out["span"] = None if v < 0 else (*out.get("span", ()), v)
        elif v < 0:
            out[col] = None
        elif col in STEP_ENUMS:
            out[col] = STEP_ENUMS[col][v]
        elif col in STEP_IDS:
            out[col] = names[STEP_IDS[col]][v]
        else:
            out[col] = v
    return Step(**out)
