"""Routes + templates -> the static bundle as {relative path: bytes}."""

from __future__ import annotations

import json
from importlib import resources

import cv2
import jinja2
import numpy as np
import segno

from g2g_build.model import VenueSpec

MAX_IMAGE_PX = 2000


def _js_literal(obj) -> str:
    """JSON safe to embed in a script: no '</script>', no U+2028/9 surprises."""
    text = json.dumps(obj, ensure_ascii=False, sort_keys=True, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")


def qr_path(url: str) -> dict:
    """A QR code as one SVG path (``d``) over a ``size`` x ``size`` square (segno)."""
    qr = segno.make(url, error="m")
    rows = [list(r) for r in qr.matrix_iter(border=2)]
    parts = []
    for y, row in enumerate(rows):
        x = 0
        while x < len(row):
            if row[x]:
                start = x
                while x < len(row) and row[x]:
                    x += 1
                parts.append(f"M{start} {y}h{x - start}v1h-{x - start}z")
            else:
                x += 1
    return {"size": len(rows), "d": "".join(parts)}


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
        "floors": [{"id": f.id, "name": f.name, "image": f"floors/{f.id}.png", "ordinal": f.ordinal,
                    "rows": int(grids[f.id].free.shape[0]), "cols": int(grids[f.id].free.shape[1])}
                   for f in spec.floors],
        "pois": [{"id": p.id, "name": p.name, "category": p.category, "floor": p.floor,
                  "cell": list(p.cell), "aliases": list(p.aliases), "kiosk": p.kiosk} for p in spec.pois],
        "portals": [{"id": p.id, "kind": p.kind, "name": p.name, "one_way": p.one_way,
                     "cells": [list(c) for c in p.cells]} for p in spec.portals],
    }


def build_site(spec: VenueSpec, grids: dict, images: dict, routes: dict) -> dict[str, bytes]:
    """The whole bundle.

    Parameters
    ----------
    spec : VenueSpec
    grids : {floor id: Grid}
    images : {floor id: (h, w) uint8 ndarray or None}
    routes : {profile: {origin id: {target id: route dict}}}

    Returns
    -------
    {relative path: bytes}: index.html, app.js, style.css, data/venue.json (+ .js),
    data/routes/<profile>/<origin>.json (+ .js), floors/<id>.png
    """
    tpl = resources.files("g2g_build").joinpath("templates")
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    html = env.from_string(tpl.joinpath("index.html.j2").read_text("utf-8")).render(
        title=spec.title, lang=spec.languages[0], languages=spec.languages)
    files = {"index.html": html.encode(),
             "app.js": tpl.joinpath("app.js").read_bytes(),
             "style.css": tpl.joinpath("style.css").read_bytes()}
    venue = venue_json(spec, grids, sorted(routes))
    files["data/venue.json"] = json.dumps(venue, ensure_ascii=False, sort_keys=True).encode()
    files["data/venue.js"] = f"window.G2G_VENUE = {_js_literal(venue)};\n".encode()
    for f in spec.floors:
        files[f"floors/{f.id}.png"] = floor_png(images.get(f.id), grids[f.id].free, grids[f.id].crop)
    base = spec.public_url.rstrip("/")
    kiosks = {p.id for p in spec.pois if p.kiosk}
    for profile, by_origin in routes.items():
        for origin, table in by_origin.items():
            doc = {"origin": origin, "profile": profile, "routes": table}
            if base and origin in kiosks:
                doc["qr"] = {t: qr_path(f"{base}/index.html?from={origin}&to={t}") for t in table}
            stem = f"data/routes/{profile}/{origin}"
            files[f"{stem}.json"] = json.dumps(doc, ensure_ascii=False, sort_keys=True, separators=(",", ":")).encode()
            key = _js_literal(f"{profile}/{origin}")
            files[f"{stem}.js"] = (f"(window.G2G_DATA = window.G2G_DATA || {{}})[{key}] = "
                                   f"{_js_literal(doc)};\n").encode()
    return files
