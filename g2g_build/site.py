"""Routes + templates -> the static bundle as {relative path: bytes}.

The kiosk's data is compact: a phrasebook of unique lines per language, and one ``.js`` file
per (profile, origin) whose routes are strings of variable-length integers (``_encode``)
that the page decodes (``app.js``: ``decodeRoute``).
"""

from __future__ import annotations

import json
from decimal import ROUND_HALF_UP, Decimal
from importlib import resources
from pathlib import Path

import cv2
import jinja2
import numpy as np

from g2g_build.model import VenueSpec

MAX_IMAGE_PX = 2000


def _js_literal(obj) -> str:
    """JSON safe to embed in a script: no '</script>', no U+2028/9 surprises."""
    text = json.dumps(obj, ensure_ascii=False, sort_keys=True, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")


def floor_png(image: np.ndarray | None, free: np.ndarray, crop) -> bytes:
    """The picture behind a floor's map: its cropped plan, or the grid drawn when there is none."""
    if image is None:
        pic = np.where(free, 250, 60).astype(np.uint8)
        scale = max(1, min(8, MAX_IMAGE_PX // max(free.shape)))
        pic = cv2.resize(pic, (free.shape[1] * scale, free.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    else:
        x0, y0, x1, y1 = crop
        pic = image[y0:y1, x0:x1]
        big = max(pic.shape[:2])
        if big > MAX_IMAGE_PX:
            f = MAX_IMAGE_PX / big
            pic = cv2.resize(pic, (int(pic.shape[1] * f), int(pic.shape[0] * f)), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".png", pic, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return buf.tobytes()


def venue_json(spec: VenueSpec, grids: dict, profiles: list[str]) -> dict:
    return {
        "name": spec.name, "title": spec.title, "public_url": spec.public_url,
        "languages": list(spec.languages), "profiles": profiles, "idle_reset_s": 90,
        "speed_mps": {p: speed(spec, p) for p in profiles},
        "cell_shape": list(spec.cell_shape),          # a cell's height and width (the map's units)
        "floors": [{"id": f.id, "name": f.name, "names": _names(spec, f), "short_name": f.short_name,
                    "image": f"floors/{f.id}.png", "ordinal": f.ordinal,
                    "rows": int(grids[f.id].free.shape[0]), "cols": int(grids[f.id].free.shape[1])}
                   for f in spec.floors],
        "pois": [{"id": p.id, "name": p.name, "names": _names(spec, p), "category": p.category, "floor": p.floor,
                  "cell": list(p.cell), "aliases": list(p.aliases), "kiosk": p.kiosk, "facing": p.facing}
                 for p in spec.pois],
        "portals": [{"id": p.id, "kind": p.kind, "name": p.name, "one_way": p.one_way,
                     "cells": [list(c) for c in p.cells]} for p in spec.portals],
    }


def _names(spec: VenueSpec, item) -> dict:
    """The item's name in each of the venue's languages."""
    return {lang: item.name_in(lang) for lang in spec.languages}


_ALPHABET = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_"


def speed(spec: VenueSpec, profile: str) -> float:
    return spec.step_free_speed_mps if profile == "step_free" else spec.walking_speed_mps


def time_s(distance_m: float, speed_mps: float) -> float:
    """Walking time to a tenth of a second, rounded as the page's ``toFixed(1)`` rounds (the
    exact binary value, ties up), so the kiosk and the export agree to the digit.

    >>> time_s(25.5, 1.2), time_s(0.5, 2.0)
    (21.3, 0.3)
    """
    return float(Decimal(distance_m / speed_mps).quantize(Decimal("0.1"), ROUND_HALF_UP))


def origin_file(profile: str, origin: str, body: bytes) -> bytes:
    """``data/routes/<profile>/<origin>.js``: an array of the routes to every POI in POI
    order ("" for the origin itself and for unreachable targets), ``body`` being its
    strings (``_encode.routes_array``)."""
    key = _js_literal(f"{profile}/{origin}")
    return f"(window.G2G_DATA=window.G2G_DATA||{{}})[{key}]=[".encode() + body + b"];\n"


TEMPLATE_FILES = ("index.html.j2", "app.js", "style.css", "vendor/qrcode.js", "vendor/qrcode.LICENSE", "check.html.j2")


def template_files(venue_root=None) -> dict[str, bytes]:
    """The kiosk's templates by name: the shipped ones (``templates/``, the package
    ``g2g_templates``), each replaced by the venue's own ``templates/<name>`` where it has one."""
    shipped = resources.files("g2g_templates")
    own = Path(venue_root) / "templates" if venue_root else None
    return {name: (own / name).read_bytes() if own and (own / name).is_file() else shipped.joinpath(name).read_bytes()
            for name in TEMPLATE_FILES}


def render(files: dict[str, bytes], name: str, **values) -> str:
    """A template of ``files`` rendered with autoescaping: every value is text, whatever the
    template (an operator's own override too) does with it."""
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    return env.from_string(files[name].decode("utf-8")).render(**values)


def static_files(spec: VenueSpec, grids: dict, images: dict, profiles: list[str],
                 phrases: dict[str, list[str]], summaries: dict[str, list[str]]) -> dict[str, bytes]:
    """Everything but the origin files: index.html, app.js, style.css (the venue's own where
    it overrides them), the vendored QR encoder and its license, the theme (theme.css, the
    logo), data/venue.js, data/phrases.js, data/summaries.js and floors/<id>.png."""
    tpl = template_files(spec.root)
    theme = {"css": bool(spec.theme_accent),
             "logo": f"theme/logo{spec.theme_logo.suffix.lower()}" if spec.theme_logo else None}
    html = render(tpl, "index.html.j2", title=spec.title, lang=spec.languages[0], languages=spec.languages,
                  theme=theme)
    files = {"index.html": html.encode()}
    for name in ("app.js", "style.css", "vendor/qrcode.js", "vendor/qrcode.LICENSE"):
        files[name] = tpl[name]
    if spec.theme_accent:
        files["theme.css"] = f":root {{ --accent: {spec.theme_accent}; }}\n".encode()
    if spec.theme_logo:
        files[theme["logo"]] = spec.theme_logo.read_bytes()
    venue = venue_json(spec, grids, profiles)
    files["data/venue.js"] = f"window.G2G_VENUE={_js_literal(venue)};\n".encode()
    files["data/phrases.js"] = f"window.G2G_PHRASES={_js_literal(phrases)};\n".encode()
    files["data/summaries.js"] = f"window.G2G_SUMMARIES={_js_literal(summaries)};\n".encode()
    for f in spec.floors:
        files[f"floors/{f.id}.png"] = floor_png(images.get(f.id), grids[f.id].free, grids[f.id].crop)
    return files
