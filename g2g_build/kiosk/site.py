"""Routes + templates -> the static bundle as {relative path: bytes}.

The kiosk's data is compact: a phrasebook of unique lines per language, one ``.js`` piece
file per origin (a POI or a portal exit) holding its pieces as strings of variable-length
integers (``_encode``), which the page decodes and composes into routes (``routes.js``).
The page's own code is ``SCRIPTS``: classic scripts (file:// has no modules) that share one
namespace, ``window.G2GPage`` (``templates/page.js`` says what each one owns).
"""

from __future__ import annotations

import json
import os
import traceback
from collections import Counter
from importlib import resources
from pathlib import Path

import cv2
import jinja2
import jinja2.nodes
import numpy as np
from jinja2.sandbox import SandboxedEnvironment

from g2g_build import limits
from g2g_build.kiosk import _encode, status
from g2g_build.sources import hours, naming, walking
from g2g_build.text import phrasing, summary
from g2g_build.errors import VenueError
from g2g_build.disk.inputs import Inputs
from g2g_build.schema import CATEGORIES, PROFILES, VenueSpec
from g2g_build.routing import zones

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


def venue_json(spec: VenueSpec, grids: dict, profiles: list[str], ov, rides) -> dict:
    """``data/venue.js``: the venue, its floors, POIs, portals and zones, the overlay the page
    searches (``overlay_json``) and the compiled opening hours (``hours.table``: the page
    evaluates them on its own clock; each item with hours names its table). A POI with a
    namesake on its floor has ``near``: the POI that tells it apart in the search list
    (``sources.naming.near``)."""
    near = naming.near(spec.pois, spec.languages, spec.cell_m)
    table = hours.table(spec)
    timed = lambda group, i: {"hours": table[group][i]} if table and table[group][i] >= 0 else {}
    return {
        "name": spec.name, "title": spec.title, "attribution": spec.attribution, "public_url": spec.public_url,
        "help": {lang: spec.help_in(lang) for lang in spec.languages},
        "languages": list(spec.languages), "profiles": profiles, "idle_reset_s": spec.idle_reset_s,
        # each language's name in itself, direction, speech code and the page's own words
        "language": {lang: phrasing.language(lang) for lang in spec.languages},
        "speed_mps": {p: walking.speed(spec, p) for p in profiles},
        "profile_kinds": {p: list(PROFILES[p]) for p in profiles},
        "cell_size_m": spec.cell_size_m,
        "cell_shape": list(spec.cell_shape),          # a cell's height and width (the map's units)
        # the one-tap kinds the venue has, in schema.CATEGORIES order, and their words per language
        "kinds": [k for k in CATEGORIES if any(spec.kind(p) == k for p in spec.pois)],
        "kind_words": {lang: _kind_words(lang) for lang in spec.languages},
        "floors": [{"id": f.id, "name": f.name, "names": _names(spec, f), "short_name": f.short_name,
                    **({"building": f.building} if f.building else {}),
                    "to": {lang: _to_floor(lang, f.name_in(lang)) for lang in spec.languages},
                    "image": f"floors/{f.id}.png", "ordinal": f.ordinal,
                    "rows": int(grids[f.id].free.shape[0]), "cols": int(grids[f.id].free.shape[1])}
                   for f in spec.floors],
        "pois": [{"id": p.id, "name": p.name, "names": _names(spec, p), "category": p.category, "kind": spec.kind(p),
                  "lift": spec.lift_of(p), "floor": p.floor, **({"near": near[p.id]} if p.id in near else {}),
                  "cell": list(p.cell), "aliases": list(p.aliases), "kiosk": p.kiosk, "facing": p.facing,
                  "said": {lang: summary.subject(lang, p.name_in(lang), p.name_in(lang).grammar)
                           for lang in spec.languages if p.name_in(lang).grammar}, **timed("pois", i)}
                 for i, p in enumerate(spec.pois)],
        "portals": [{"id": p.id, "kind": p.kind, "name": p.name, "names": dict(p.names), "one_way": p.one_way,
                     "cells": [list(c) for c in p.cells], **timed("portals", i)} for i, p in enumerate(spec.portals)],
        "zones": [{"id": z.id, "name": z.name, "names": _names(spec, z), "floor": z.floor,
                   "polygon": [[round(r, 3), round(c, 3)] for r, c in z.polygon],
                   "pois": _pois_in(spec, z, grids), **timed("zones", i)} for i, z in enumerate(spec.zones)],
        **({"hours": {"timezone": table["timezone"], "tables": table["tables"]}} if table else {}),
        "overlay": overlay_json(ov, rides),
        "status": status.grammar(),              # how data/status.js is checked (schemas/status.json)
    }


def _pois_in(spec: VenueSpec, zone, grids: dict) -> list[str]:
    """The POIs standing in a zone (a closed zone makes them unreachable, with its name)."""
    inside = zones.mask(zone, grids[zone.floor].free.shape)
    return [p.id for p in spec.pois if p.floor == zone.floor and inside[p.cell]]


def overlay_json(ov, rides) -> dict:
    """What the page's search needs of the overlay (``overlay``): the ends, the portal ends
    with their exits, the hops and their costs (exact floats), each floor's nodes (its POIs,
    then its ends), the move costs a piece's length is made of, and the line of each ride."""
    lay = ov.layout
    return {"ends": lay.ends.tolist(), "pe_end": ov.ends.pe_end.tolist(), "pe_exit": ov.ends.pe_exit.tolist(),
            "hops": lay.hops.tolist(), "hop_cost": [float(c) for c in lay.hop_cost], "exits": lay.exits.tolist(),
            "hop_portal": ov.hops.portal.tolist(),
            "floor_pois": [p.tolist() for p in lay.floor_pois], "floor_ends": [e.tolist() for e in lay.floor_ends],
            "floor_exits": [x.tolist() for x in lay.floor_exits],
            "moves": [float(ov.dcost[0]), float(ov.dcost[2]), float(ov.dcost[1])],
            "rides": [[int(p), int(a), int(b), int(line)] for p, a, b, line in rides]}


def phrases_file(text: dict[str, tuple[str, ...]], templates: dict[str, tuple[str, ...]], parts: dict[str, list]) -> bytes:
    """``data/phrases.js``: the phrasebook per language. A language whose every line is its
    template's keeps its variants once (``t``: each one's literal pieces), its values once
    (``v``: names with their articles, numbers, turn words; the most used first) and per line
    the variant's index and its values' (``l``: varints, ``_encode.text``), so each further
    language costs its words, not its lines again; one with other lines (the model's English)
    keeps the lines themselves. ``i18n.js``' ``lineOf`` reads either."""
    out = {}
    for lang, lines in text.items():
        ps = parts[lang]
        if lines != templates[lang]:
            out[lang] = lines
            continue
        values = [v for v, _ in Counter(v for p in ps for v in p[1::2]).most_common()]
        variants = [t for t, _ in Counter(tuple(p[0::2]) for p in ps if p).most_common()]
        vid, tid = {v: k for k, v in enumerate(values)}, {t: k for k, t in enumerate(variants)}
        out[lang] = {"t": [list(t) for t in variants], "v": values,
                     "l": [_encode.text([tid[tuple(p[0::2])]] + [vid[v] for v in p[1::2]]) if p else "" for p in ps]}
    return f"window.G2G_PHRASES={_js_literal(out)};\n".encode()


def _kind_words(lang: str) -> dict:
    """The page's words for its one-tap buttons and floor-change labels in ``lang``."""
    phrases = phrasing.load_phrases(lang)
    return {**phrases["kinds"], "portal": phrases["words"]["portal"], "updown": phrases["words"]["updown"]}


def _to_floor(lang: str, name: str) -> str:
    """"to First Floor", "al Primo piano": where a floor change on the map goes."""
    phrases = phrasing.load_phrases(lang)
    return phrases["kinds"]["to"].format(**phrasing.floor_forms(phrases, name))


def _names(spec: VenueSpec, item) -> dict:
    """The item's name in each of the venue's languages."""
    return {lang: item.name_in(lang) for lang in spec.languages}


def piece_file(key: str, body: bytes) -> bytes:
    """A piece file: an array of the pieces from one source to each node of its floor, in
    node order, under ``key`` (``_encode.pieces_array`` makes ``body``)."""
    return f"(window.G2G_DATA=window.G2G_DATA||{{}})[{_js_literal(key)}]=[".encode() + body + b"];\n"


def piece_files(spec: VenueSpec, ov, floors: list, lines: list):
    """(path, bytes) of every piece file: ``data/pieces/pois/<poi-id>.js`` for the pieces
    leaving a POI, ``data/pieces/exits/<n>.js`` for those leaving portal exit n."""
    lay = ov.layout
    for k, (fp, line) in enumerate(zip(floors, lines)):
        pois, exits = lay.floor_pois[k], lay.floor_exits[k]
        n_nodes = lay.floor_shape(k)[1]
        sources = [(f"p/{spec.pois[i].id}", f"data/pieces/pois/{spec.pois[i].id}.js", spec.pois[i].cell) for i in pois]
        sources += [(f"x/{x}", f"data/pieces/exits/{x}.js", tuple(lay.ends[lay.exits[x][0]][1:])) for x in exits]
        table = _encode.PieceTable(fp.moves, fp.turns, line, fp.steps, fp.step_ptr, fp.points, fp.point_ptr)
        for s, (key, rel, (r0, c0)) in enumerate(sources):
            body = _encode.pieces_array(table, s * n_nodes, n_nodes, int(r0), int(c0))
            yield rel, piece_file(key, body.tobytes())


def zone_files(spec: VenueSpec, ov, tables: list, lines: list):
    """(path, bytes) of each zone's file, ``data/zones/<k>.js``: the pieces it replaces as
    [source key, node, the piece (as in a piece file: "" for none), the other zones it
    enters], the kiosk's ``routes.js`` swapping them in while the zone is closed."""
    lay = ov.layout
    for z, (zp, line) in enumerate(zip(tables, lines)):
        k = zp.floor
        pois, exits = lay.floor_pois[k], lay.floor_exits[k]
        n_nodes = lay.floor_shape(k)[1]
        fp = zp.pieces
        table = _encode.PieceTable(fp.moves, fp.turns, np.asarray(line, np.int32), fp.steps, fp.step_ptr, fp.points,
                                   fp.point_ptr)
        rows = []
        for r, q in enumerate(zp.piece.tolist()):
            s, node = divmod(q, n_nodes)
            if s < len(pois):
                key, (r0, c0) = f"p/{spec.pois[pois[s]].id}", spec.pois[pois[s]].cell
            else:
                x = int(exits[s - len(pois)])
                key, (r0, c0) = f"x/{x}", lay.ends[lay.exits[x][0]][1:]
            body = _encode.pieces_array(table, r, 1, int(r0), int(c0)).tobytes().decode()[1:-1]
            rows.append([key, node, body, zp.enters[zp.enter_ptr[r]:zp.enter_ptr[r + 1]].tolist()])
        yield f"data/zones/{z}.js", piece_file(f"z/{z}", _js_literal(rows)[1:-1].encode())


def overlay_file(ov, floors: list) -> bytes:
    """``data/overlay.js``: per exit, the moves and turns of its pieces to each node of its
    floor (``_encode.lengths_string``): what the page's search walks on from a portal."""
    lay = ov.layout
    rows = []
    for k, fp in enumerate(floors):
        n_nodes = lay.floor_shape(k)[1]
        n_pois = len(lay.floor_pois[k])
        for s, x in enumerate(lay.floor_exits[k]):
            rows.append((int(x), _encode.lengths_string(fp.moves, fp.turns, (n_pois + s) * n_nodes,
                                                        n_nodes).tobytes().decode()))
    return f"window.G2G_OVERLAY={_js_literal([text for _, text in sorted(rows)])};\n".encode()


def summaries_file(spec: VenueSpec, texts: dict[str, list[str]], sbook) -> bytes:
    """``data/summaries.js``: the summary book's entries per language (placeholders kept), the id of
    each key as the page spells it, and the words to write a summary the summary book lacks."""
    floors = [f.id for f in spec.floors]
    doc = {"text": texts, "ids": {summary.key_text(k): i for i, k in enumerate(sbook.keys) if sbook.used[i]},
           "parts": {lang: summary.parts(lang, {f.id: f.name_in(lang) for f in spec.floors}, floors)
                     for lang in spec.languages}}
    return f"window.G2G_SUMMARIES={_js_literal(doc)};\n".encode()


# the page's scripts in the order index.html loads them (each after the ones it uses at load)
SCRIPTS = ("vendor/qrcode.js", "routes.js", "page.js", "i18n.js", "load.js", "hours.js", "closures.js", "nearest.js",
           "search.js", "map.js", "frame.js", "directions.js", "qr.js", "app.js")
TEMPLATE_FILES = ("index.html.j2", *SCRIPTS, "style.css", "vendor/qrcode.LICENSE", "check.html.j2", "wording.html.j2")
# the values each page template is rendered with, and a sample of each (``check_templates``
# renders a venue's overrides with them before any routing)
TEMPLATE_VALUES = {
    "index.html.j2": {"title": "Venue", "lang": "en", "dir": "ltr", "ui": phrasing.language("en")["ui"],
                      "language_names": [("en", "English"), ("ar", "العربية")],
                      "theme": {"css": True, "logo": "theme/logo.png"}, "attribution": "© Map data contributors",
                      "scripts": list(SCRIPTS)},
    "check.html.j2": {"title": "Venue", "venue": "venue", "pois": 2, "main_pois": 1, "regions": 2,
                      "floors": [{"id": "L0", "name": "Ground", "png": "floor-L0.png", "thumb": "thumb-L0.png",
                                  "free": 10, "cells": 20, "unknown": 2}],
                      "warnings": [{"text": "a warning", "floor": "L0"}, {"text": "another", "floor": None}],
                      "errors": [{"text": "an error", "floor": "L0"}],
                      "stuck": [{"poi": "p", "name": "P", "floor": "L0", "region": 1, "cells": 3, "m2": 1,
                                 "colour": "#ff8800"}]},
    "wording.html.j2": {"venue": "venue", "mode": "verified", "counts": {"approved": 1, "rejected": 0, "not reviewed": 1},
                        "rows": [{"key": "0123456789", "kind": "line", "model": "Go {distance} m.", "template": "Walk.",
                                  "example": "Go 5 m.", "uses": 2, "decision": "not reviewed"}]},
}


def _own(venue_root, name: str) -> Path | None:
    """The venue's override of template ``name``, if it has one (anything by that name: a
    folder or a FIFO there is refused when read); it must resolve (symlinks followed at
    every depth) inside the venue folder."""
    if venue_root is None:
        return None
    root = Path(venue_root)
    path = root / "templates" / name
    if not os.path.lexists(path):
        return None
    if not path.resolve().is_relative_to(root.resolve()):
        raise VenueError(f"{path}: resolves to {path.resolve()}, outside the venue folder")
    return path


def template_files(venue_root=None, inputs: Inputs | None = None) -> dict[str, bytes]:
    """The kiosk's templates by name: the shipped ones (``templates/``, the package
    ``g2g_templates``), each replaced by the venue's own ``templates/<name>`` where it has one;
    read (bounded, regular files only) into ``inputs``, so a build reads each once."""
    shipped = resources.files("g2g_templates")
    inputs = inputs if inputs is not None else Inputs()
    out = {}
    for name in TEMPLATE_FILES:
        own = _own(venue_root, name)
        out[name] = inputs.read(own or shipped.joinpath(name), limits.MAX_TEMPLATE_BYTES, "template")
    return out


def _environment(files: dict[str, bytes]) -> SandboxedEnvironment:
    """A sandboxed jinja2 environment that loads only the page templates of ``files``:
    autoescaped, strict about undefined names, no attribute a template could reach code by."""
    texts = {name: data.decode("utf-8") for name, data in files.items() if name.endswith(".j2")}
    loader = jinja2.FunctionLoader(lambda name: (texts[name], name, lambda: True) if name in texts else None)
    return SandboxedEnvironment(autoescape=True, undefined=jinja2.StrictUndefined, loader=loader)


def render(files: dict[str, bytes], name: str, **values) -> str:
    """A page template of ``files`` rendered in the sandbox with autoescaping: every value is
    text, whatever the template (an operator's own override too) does with it."""
    if set(values) != set(TEMPLATE_VALUES[name]):
        raise ValueError(f"{name}: rendered with {sorted(values)}, declared {sorted(TEMPLATE_VALUES[name])}")
    return _environment(files).get_template(name).render(**values)


def check_own_templates(venue_root, inputs: Inputs | None = None) -> None:
    """A venue's own ``templates/`` folder, before any routing: every entry, symlinks
    followed at every depth, must resolve inside the venue folder and be one of the kiosk's
    templates (a misspelt name would be ignored without a word); the page templates must then
    compile, name only the values they are given and render in the sandbox
    (``check_templates``). Every problem is one line of one ``VenueError``."""
    root = Path(venue_root)
    own = root / "templates"
    if not (own.exists() or own.is_symlink()):
        return
    problems = _stray_templates(root, own)
    problems = problems or check_templates(root, inputs)
    if problems:
        raise VenueError("\n".join(problems))


def _stray_templates(root: Path, own: Path) -> list[str]:
    """Each entry of ``own`` that leads outside the venue folder, nowhere, or to no template."""
    top, seen, problems = root.resolve(), set(), []

    def walk(folder: Path):
        if folder.resolve() in seen:
            return
        seen.add(folder.resolve())
        for entry in sorted(folder.iterdir()):
            rel = entry.relative_to(own).as_posix()
            if not entry.exists():
                problems.append(f"{entry}: a link to {os.readlink(entry)!r}, which does not exist")
            elif not entry.resolve().is_relative_to(top):
                problems.append(f"{entry}: resolves to {entry.resolve()}, outside the venue folder")
            elif entry.is_dir():
                walk(entry)
            elif rel not in TEMPLATE_FILES:
                problems.append(f"{entry}: not a template of the kiosk (have {', '.join(TEMPLATE_FILES)})")
    if not own.resolve().is_relative_to(top):
        problems.append(f"{own}: resolves to {own.resolve()}, outside the venue folder")
    elif own.is_dir():
        walk(own)
    return problems


def check_templates(venue_root, inputs: Inputs | None = None) -> list[str]:
    """Every problem of a venue's page templates, before any routing: each must be UTF-8,
    parse, name only the values it is given, include only page templates, and render in the
    sandbox with a sample of its values. One message per problem, naming file and line."""
    root = Path(venue_root)
    try:
        files = template_files(root, inputs)
    except VenueError as exc:
        return [str(exc)]
    problems = []
    for name, data in files.items():
        if name.endswith(".j2"):
            try:
                data.decode("utf-8")
            except UnicodeDecodeError as exc:
                line = data[:exc.start].count(b"\n") + 1
                problems.append(f"{root / 'templates' / name}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x}): "
                                "save it as UTF-8")
    if problems:
        return problems
    env = _environment(files)
    for name, values in TEMPLATE_VALUES.items():
        if _own(root, name) is None:
            continue
        where = f"{root / 'templates' / name}"
        try:
            tree = env.parse(files[name].decode("utf-8"), name)
        except jinja2.TemplateSyntaxError as exc:
            problems.append(f"{where}:{exc.lineno}: template syntax error: {exc.message}")
            continue
        known = set(values) | set(env.globals)
        unknown = [(n.lineno, n.name) for n in tree.find_all(jinja2.nodes.Name)
                   if n.ctx == "load" and n.name not in known and n.name not in _assigned(tree)]
        for line, var in unknown:
            problems.append(f"{where}:{line}: unknown name {var!r}: the page is given {', '.join(sorted(values))}")
        if unknown:
            continue
        try:
            env.get_template(name).render(**values)
        except jinja2.TemplateError as exc:
            frame = next((f for f in reversed(traceback.extract_tb(exc.__traceback__)) if f.filename in files), None)
            at = f"{root / 'templates' / frame.filename}:{frame.lineno}" if frame else where
            pages = ", ".join(n for n in TEMPLATE_FILES if n.endswith(".j2"))
            why = (f"no such template {exc.name!r} (a page may include only {pages})"
                   if isinstance(exc, jinja2.TemplateNotFound) else f"{type(exc).__name__}: {exc}")
            problems.append(f"{at}: {why}")
    return problems


def _assigned(tree) -> set[str]:
    """Names a template binds itself (loop variables, set, macros)."""
    names = {n.name for n in tree.find_all(jinja2.nodes.Name) if n.ctx in ("store", "param")}
    return names | {m.name for m in tree.find_all(jinja2.nodes.Macro)} | {"loop", "caller", "varargs", "kwargs"}


def static_files(spec: VenueSpec, *, grids: dict, pictures: dict, profiles: list[str], phrases: dict[str, tuple[str, ...]],
                 templates: dict[str, tuple[str, ...]], parts: dict[str, list], summaries: dict[str, list[str]], sbook, ov, rides,
                 floors: list, inputs: Inputs | None = None) -> dict[str, bytes]:
    """Everything but the piece files: index.html, the page's scripts (``SCRIPTS``: the
    vendored QR encoder, routes.js, page.js … app.js) and style.css (the venue's own where it
    overrides them), the QR encoder's license, the theme (theme.css, the logo), data/venue.js,
    data/overlay.js, data/phrases.js, data/summaries.js and floors/<id>.png. ``inputs``: the
    files as the build read them."""
    inputs = inputs if inputs is not None else Inputs()
    tpl = template_files(spec.root, inputs)
    theme = {"css": bool(spec.theme_accent),
             "logo": f"theme/logo{spec.theme_logo.suffix.lower()}" if spec.theme_logo else None}
    first = phrasing.language(spec.languages[0])
    html = render(tpl, "index.html.j2", title=spec.title, lang=spec.languages[0], dir=first["dir"], ui=first["ui"],
                  language_names=[(lang, phrasing.language(lang)["name"]) for lang in spec.languages], theme=theme,
                  attribution=spec.attribution, scripts=list(SCRIPTS))
    files = {"index.html": html.encode()}
    for name in (*SCRIPTS, "style.css", "vendor/qrcode.LICENSE"):
        files[name] = tpl[name]
    if spec.theme_accent:
        files["theme.css"] = f":root {{ --accent: {spec.theme_accent}; }}\n".encode()
    if spec.theme_logo:
        files[theme["logo"]] = inputs.read(spec.theme_logo, limits.MAX_FILE_BYTES, "theme.logo")
    venue = venue_json(spec, grids, profiles, ov, rides)
    files["data/venue.js"] = f"window.G2G_VENUE={_js_literal(venue)};\n".encode()
    files["data/overlay.js"] = overlay_file(ov, floors)
    files["data/phrases.js"] = phrases_file(phrases, templates, parts)
    files["data/summaries.js"] = summaries_file(spec, summaries, sbook)
    for f in spec.floors:
        files[f"floors/{f.id}.png"] = pictures[f.id]
    return files
