"""``venues/<name>/venue.toml`` -> VenueSpec, validated up front: the file's own keys, its
floors of plan images, and the order of the parts that read the rest (``places``: POIs and
portals; ``zone_tables``: zones; ``overrides``: a venue read from a model source; ``checks``:
the checks across fields). The kiosk's templates are checked by the build (``kiosk.site``),
and where POIs stand on the grids once they are made (``placement``).

Every error names the file, the field and the value, e.g.
``venues/orio/venue.toml: pois[3].floor = 'L9': no such floor (have 'L0', 'L1')``.
"""

from __future__ import annotations

import dataclasses

import logging
import re
import tomllib
from pathlib import Path
from urllib.parse import urlsplit

from g2g_build import limits
from g2g_build.disk.inputs import Inputs
from g2g_build.errors import VenueError
from g2g_build.schema import CATEGORIES, FloorSpec, VenueSpec
from g2g_build.sources import FORMATS, hours, overrides, places, zone_tables
from g2g_build.sources.checker import Checker, inside, tables
from g2g_build.sources.checks import check_venue
from g2g_build.text.phrasing import available_languages, load_phrases

log = logging.getLogger(__name__)

RULES = ("majority", "any", "fraction")
SQUARE_TOLERANCE = 0.02           # cells wider than tall (or taller) by more: exit 2


TOP_KEYS = {"name", "title", "attribution", "cell_size_m", "public_url", "walking_speed_mps", "step_free_speed_mps",
            "min_segment_m", "landmark_radius_m", "languages", "source", "imdf", "osm", "mlit", "import", "floors",
            "pois", "portals", "links", "theme", "help", "wording", "categories", "zones", "timezone", "country", "idle_reset_s"}
_DEFAULT = {f.name: f.default for f in dataclasses.fields(VenueSpec)}     # each key's default, in one place
IDLE_RESET_S = (_DEFAULT["idle_reset_s"], 15, 3600)   # a kiosk's idle reset: the default, the least, the most seconds
# the positive numbers of the top table and their defaults: the speeds, and two distances
NUMBERS = tuple((key, _DEFAULT[key]) for key in ("walking_speed_mps", "step_free_speed_mps", "min_segment_m",
                                                  "landmark_radius_m"))
THEME_KEYS = {"logo", "accent"}
LOGO_TYPES = (".png", ".jpg", ".jpeg", ".webp", ".svg")
_COLOUR = re.compile(r"^#[0-9a-fA-F]{3}([0-9a-fA-F]{3})?$")
FLOOR_KEYS = {"id", "name", "names", "grammar", "short_name", "image", "grid", "rule", "threshold", "ink_below", "crop",
              "mask", "ordinal"}


def parse_venue(text: str, path: Path, root: Path, inputs: Inputs | None = None, min_pois: int = 2) -> VenueSpec:
    """Parse and validate a venue.toml.

    Parameters
    ----------
    text : str
        The TOML text.
    path : Path
        How to name the file in messages (``venues/orio/venue.toml``).
    root : Path
        The venue folder; image paths are relative to it.
    inputs : Inputs, optional
        Where every file it names is read (once, bounded: ``inputs.Inputs``); a build passes
        its own, so its stages and its key use the very bytes parsed here.
    min_pois : int, optional: 2 to route between; ``check`` draws with fewer

    Returns
    -------
    VenueSpec
    """
    ck = Checker(path, inputs)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise VenueError(f"{path}: TOML syntax error: {exc}") from None
    field = ck.read                                   # every field is read, its problem noted
    ck.keys(doc, TOP_KEYS | set(FORMATS), "")
    name = field(lambda: ck.get(doc, "name", "", str, required=True), "")
    cell, shape, oblong = field(lambda: _cell_size(ck, doc), (1.0, (1.0, 1.0), None))
    source = field(lambda: _source(ck, doc), "images")
    langs = field(lambda: _languages(ck, ck.get(doc, "languages", "", list, list(_DEFAULT["languages"]))), ("en",))
    speeds = {key: field(lambda: _positive(ck, doc, key, default), default) for key, default in NUMBERS}
    logo, accent = field(lambda: _theme(ck, doc, root), (None, ""))
    common = dict(name=name, root=root, cell_size_m=cell, cell_shape=shape, theme_logo=logo, theme_accent=accent,
                  public_url=field(lambda: _public_url(ck, ck.get(doc, "public_url", "", str, "",
                                                                  limit=limits.MAX_URL)), ""),
                  title=field(lambda: ck.get(doc, "title", "", str, name), name), languages=tuple(langs),
                  help=field(lambda: ck.help(doc), ()), attribution=field(lambda: _attribution(ck, doc), ""),
                  idle_reset_s=field(lambda: _idle_reset(ck, doc), IDLE_RESET_S[0]),
                  **speeds, **field(lambda: _clock(ck, doc), {}),
                  **field(lambda: _wording(ck, doc, root), {}), **field(lambda: _categories(ck, doc), {}))
    if source != "images":
        return check_venue(overrides.model_venue(ck, doc, source, root, common), ck, min_pois=min_pois)
    field(lambda: _no_model_keys(ck, doc))
    floor_tables = field(lambda: tables(ck, doc, "floors"), [])
    floors = tuple(f for f in (field(lambda: _floor(ck, t, i, root, oblong)) for i, t in enumerate(floor_tables)) if f is not None)
    if not floors and not ck.errors:
        field(lambda: ck.fail("floors", [], "a venue needs at least one [[floors]] table"))
    place = places.Placer(ck, floors, (cell * shape[0], cell * shape[1]), {t.get("id") for t in floor_tables})
    pois = [field(lambda: places.poi(ck, t, i, place)) for i, t in enumerate(field(lambda: tables(ck, doc, "pois"), []))]
    portals = [field(lambda: places.portal(ck, t, i, place))
               for i, t in enumerate(field(lambda: tables(ck, doc, "portals"), []))]
    areas = zone_tables.parse(ck, field(lambda: tables(ck, doc, "zones"), []), place)
    # the cross-field checks run on what could be read, so one run reports every problem
    partial = any(x is None for x in pois + portals)
    pois, portals = tuple(p for p in pois if p is not None), tuple(p for p in portals if p is not None)
    return check_venue(VenueSpec(floors=floors, pois=pois, portals=portals, zones=areas, **common), ck, partial, min_pois)


def _no_model_keys(ck: Checker, doc: dict) -> None:
    """A venue of images has no [import], [[links]] or a model source's file."""
    for key in ("import", "links", *FORMATS):
        if key in doc:
            ck.read(lambda: ck.fail(key, "…", f"only for a venue read from a model source (source = "
                                    f"{' | '.join(map(repr, FORMATS))})"))


def _idle_reset(ck: Checker, doc: dict) -> int:
    """``idle_reset_s = 120``: the seconds without a touch after which a kiosk goes back to how
    its URL set it up (no route; its language, profile and modes), whole seconds within
    ``IDLE_RESET_S``."""
    default, least, most = IDLE_RESET_S
    value = ck.get(doc, "idle_reset_s", "", int, default)
    if not least <= value <= most:
        ck.fail("idle_reset_s", value, f"expected whole seconds from {least} to {most}")
    return value


def _attribution(ck: Checker, doc: dict) -> str:
    """``attribution = "© OpenStreetMap contributors"``: the credit the venue's data asks for
    (its licence's words), shown small on every view of the kiosk page; "" for none."""
    text = ck.get(doc, "attribution", "", str, "", limit=limits.MAX_CREDIT)
    if text and not text.strip():
        ck.fail("attribution", text, "expected the credit the data's licence asks for, or no attribution key")
    return text.strip()


def _categories(ck: Checker, doc: dict) -> dict:
    """``[categories] wc = "restroom"``: the venue's own category names as the kiosk's kinds
    (``schema.CATEGORIES``), for its one-tap "nearest" buttons."""
    table = ck.get(doc, "categories", "", dict, {})
    for own, kind in table.items():
        if kind not in CATEGORIES:
            ck.fail(f"categories.{own}", kind, f"expected one of {', '.join(CATEGORIES)}")
    return {"categories": tuple(sorted((own.lower(), kind) for own, kind in table.items()))}


def _clock(ck: Checker, doc: dict) -> dict:
    """``timezone = "Europe/Rome"`` (IANA: the clock of every ``hours``) and ``country =
    "IT"`` (ISO 3166: whose public holidays ``PH`` means)."""
    tz = ck.get(doc, "timezone", "", str, "")
    if tz:
        hours.zone(tz, f"{ck.path}: timezone")
    country = ck.get(doc, "country", "", str, "")
    if country and not re.fullmatch(r"[A-Z]{2}", country):
        ck.fail("country", country, "expected a two-letter ISO 3166 code, e.g. 'IT'")
    return {"timezone": tz, "country": country}


WORDING_MODES = ("verified", "approved")
_PATTERN_KEY = re.compile(r"^[0-9a-f]{10}$")


def _wording(ck: Checker, doc: dict, root: Path) -> dict:
    """``[wording] mode`` and the operator's decisions in ``wording.toml`` beside venue.toml
    (``approve = [key, …]``, ``reject = [key, …]``, keys as ``review`` shows them)."""
    table = ck.get(doc, "wording", "", dict, {})
    ck.keys(table, {"mode"}, "wording")
    mode = ck.get(table, "mode", "wording", str, "verified")
    if mode not in WORDING_MODES:
        ck.fail("wording.mode", mode, f"expected one of {', '.join(WORDING_MODES)}")
    path, wck = root / "wording.toml", Checker(ck.path.with_name("wording.toml"))
    if path.is_symlink():
        wck.fail("file", str(path), "is a symlink: the venue's own files only")
    if not path.exists():
        return {"wording_mode": mode}
    text = ck.inputs.text(path, limits.MAX_WORDING_BYTES)       # a folder or a FIFO: exit 2
    try:
        decisions = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise VenueError(f"{wck.path}: not readable TOML: {exc}") from None
    wck.keys(decisions, {"approve", "reject"}, "")
    out = {}
    for field in ("approve", "reject"):
        keys = wck.get(decisions, field, "", list, [])
        for i, key in enumerate(keys):
            if not isinstance(key, str) or not _PATTERN_KEY.match(key):
                wck.fail(f"{field}[{i}]", key, "expected a pattern key of 10 hex digits, as `review` shows it")
        out[field] = frozenset(keys)
    both = sorted(out["approve"] & out["reject"])
    if both:
        wck.fail("reject", both[0], "is approved too: give each pattern one decision")
    wck.done()
    return {"wording_mode": mode, "wording_approve": out["approve"], "wording_reject": out["reject"]}


def _theme(ck: Checker, doc: dict, root: Path) -> tuple[Path | None, str]:
    """``[theme] logo = "logo.png", accent = "#0b5cad"``: branding for the kiosk page."""
    theme = ck.get(doc, "theme", "", dict, {})
    ck.keys(theme, THEME_KEYS, "theme")
    logo = ck.get(theme, "logo", "theme", str)
    if logo is not None:
        if Path(logo).suffix.lower() not in LOGO_TYPES:
            ck.fail("theme.logo", logo, f"expected an image ({', '.join(LOGO_TYPES)})")
        logo = inside(ck, "theme.logo", logo, root)
        ck.inputs.read(logo, limits.MAX_FILE_BYTES, "theme.logo")      # read now: the site ships these bytes
    accent = ck.get(theme, "accent", "theme", str, "")
    if accent and not _COLOUR.match(accent):
        ck.fail("theme.accent", accent, "expected a colour as #rgb or #rrggbb")
    return logo, accent


def _cell_size(ck: Checker, doc: dict):
    """``cell_size_m = 0.5`` (square cells) or ``[y, x]`` (a cell's height and width):
    (the shorter side, the cell's shape in units of it, the pair or None)."""
    given = ck.get(doc, "cell_size_m", "", (int, float, list), required=True)
    pair = given if isinstance(given, list) else [given, given]
    if (len(pair) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)
            or not all(0.05 <= v <= 10 for v in pair)):
        ck.fail("cell_size_m", given, "expected 0.05 to 10 metres per cell, or [y, x]: a cell's height and width "
                "in metres, each 0.05 to 10")
    y, x = map(float, pair)
    unit = min(y, x)
    return unit, (y / unit, x / unit), ((y, x) if isinstance(given, list) and y != x else None)


def _source(ck: Checker, doc: dict) -> str:
    source = ck.get(doc, "source", "", str, "images")
    if source not in ("images", *FORMATS):
        ck.fail("source", source, f"expected one of 'images', {', '.join(map(repr, FORMATS))}")
    return source


def _positive(ck: Checker, doc: dict, key: str, default: float) -> float:
    value = float(ck.get(doc, key, "", (int, float), default))
    if not 0 < value < 1000:
        ck.fail(key, value, "expected a positive number")
    return value


def _floor(ck: Checker, t: dict, i: int, root: Path, oblong) -> FloorSpec:
    """One [[floors]] table. Its cells must be square on the plan unless ``cell_size_m`` is
    a pair (``oblong``, metres y and x), which overrides the plan's shape with a warning
    when the two disagree."""
    where = f"floors[{i}]"
    ck.keys(t, FLOOR_KEYS, where)
    fid = ck.ident(t, where)
    image = inside(ck, f"{where}.image", ck.get(t, "image", where, str, required=True), root)
    rows, cols = ck.ints(ck.get(t, "grid", where, list, required=True), 2, f"{where}.grid")
    if not (2 <= rows <= 8192 and 2 <= cols <= 8192):
        ck.fail(f"{where}.grid", [rows, cols], "rows and cols must be 2 to 8192")
    if rows * cols > limits.MAX_FLOOR_CELLS:
        ck.fail(f"{where}.grid", [rows, cols], f"{rows * cols} cells: at most {limits.MAX_FLOOR_CELLS} a floor")
    rule = ck.get(t, "rule", where, str, "majority")
    if rule not in RULES:
        ck.fail(f"{where}.rule", rule, f"expected one of {', '.join(RULES)}")
    threshold = float(ck.get(t, "threshold", where, (int, float), 0.5 if rule != "any" else 0.0))
    if not 0 <= threshold < 1:
        ck.fail(f"{where}.threshold", threshold, "expected a fraction in [0, 1)")
    ink_below = ck.get(t, "ink_below", where, int, 128)
    if not 1 <= ink_below <= 255:
        ck.fail(f"{where}.ink_below", ink_below, "expected a grey level 1 to 255 (pixels darker than it are walls)")
    size = places.image_size(image, ck.inputs)
    crop = t.get("crop")
    if crop is not None:
        crop = places.box(ck, crop, f"{where}.crop", size)
    masks = tuple(places.box(ck, m, f"{where}.mask[{j}]", size)
                  for j, m in enumerate(ck.get(t, "mask", where, list, [])))
    area = places.image_area(FloorSpec(fid, fid, image, (rows, cols), crop=crop), ck.inputs)
    if area is not None:
        w, h = area[2] - area[0], area[3] - area[1]
        px_x, px_y = w / cols, h / rows
        if oblong and abs((px_x / px_y) / (oblong[1] / oblong[0]) - 1) > SQUARE_TOLERANCE:
            log.warning("%s: %s.grid = %s: cells of %.2f x %.2f px (x, y) on the plan, but cell_size_m = [%g, %g] "
                        "(y, x) makes them %g x %g m: the plan is not to scale, or the pair is swapped",
                        ck.path, where, [rows, cols], px_x, px_y, *oblong, oblong[1], oblong[0])
        elif not oblong and abs(px_x / px_y - 1) > SQUARE_TOLERANCE:
            ck.fail(f"{where}.grid", [rows, cols],
                    f"cells of {px_x:.2f} x {px_y:.2f} px on the {w} x {h} px plan are not square, so one "
                    f"cell_size_m cannot hold along both axes: a square grid is "
                    f"[{max(2, round(h / px_x))}, {cols}] or [{rows}, {max(2, round(w / px_y))}] (or give "
                    f"cell_size_m = [y, x])")
    return FloorSpec(id=fid, name=ck.get(t, "name", where, str, fid), names=ck.names(t, where),
                     grammar=ck.grammar(t, where),
                     short_name=ck.get(t, "short_name", where, str, ""), image=image,
                     grid=(rows, cols), rule=rule, threshold=threshold,
                     ink_below=ink_below, crop=crop, masks=masks,
                     ordinal=ck.get(t, "ordinal", where, int, i))


def _languages(ck: Checker, langs: list) -> tuple[str, ...]:
    """Names of phrase files shipped with the tool (never a path)."""
    have = available_languages()
    if not langs:
        ck.fail("languages", langs, f"expected at least one of {', '.join(map(repr, have))}")
    for j, lang in enumerate(langs):
        with ck.each():                                # every unknown one, and a broken file named now
            if not isinstance(lang, str) or lang not in have:
                ck.fail(f"languages[{j}]", lang, f"no such language (have {', '.join(map(repr, have))})")
            load_phrases(lang)
    named = [lang for lang in langs if isinstance(lang, str)]
    if len(set(named)) != len(named):
        ck.fail("languages", langs, "a language is listed twice")
    return tuple(lang for lang in named if lang in have) or ("en",)


def _public_url(ck: Checker, url: str) -> str:
    if not url:
        return url
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.netloc or any(ch.isspace() for ch in url):
        ck.fail("public_url", url, "expected an http:// or https:// address")
    return url
