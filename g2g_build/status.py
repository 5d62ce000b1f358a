"""Closures without a rebuild: ``site/data/status.js``, what is out of service now.

The kiosk reads the file on load and every 60 s and routes around the closed portals; the
``status`` command writes it (atomically, touching nothing else), and a facility's own
system may write it instead, in this format::

    window.G2G_STATUS = {"version": 1, "closed": [
      {"portal": "lift-a", "reason": "Maintenance", "until": "2026-12-18T18:00:00+01:00"}]};

``portal`` is a portal id of the venue; ``reason`` (optional) is shown as text; ``until``
(optional) is an ISO-8601 time with its offset, after which the closure counts as open.
The build carries the file over from one generation to the next, so a rebuild keeps the
closures (less any portal the venue no longer has).
"""

from __future__ import annotations

import json
import logging
import re
import unicodedata
from datetime import datetime, timezone
from pathlib import Path

from g2g_build import limits
from g2g_build.errors import VenueError

log = logging.getLogger(__name__)
PATH = "data/status.js"
_WRAP = re.compile(r"^\s*window\.G2G_STATUS\s*=\s*(.*?);?\s*$", re.S)


def text(closed: list[dict]) -> bytes:
    """The file for ``closed`` (closures as dicts: portal, reason, until)."""
    body = json.dumps({"version": 1, "closed": closed}, ensure_ascii=False, sort_keys=True, separators=(",", ":"))
    return f"window.G2G_STATUS={body.replace('<', chr(92) + 'u003c')};\n".encode()


def parse(data: bytes, where: str, portals: list[str]) -> list[dict]:
    """The closures of a status file, checked like venue.toml: bad JSON, unknown portals,
    bad times and bad text are exit 2 naming the file, field and value."""
    try:
        m = _WRAP.match(data.decode("utf-8"))
        doc = json.loads(m.group(1)) if m else None
    except (UnicodeDecodeError, ValueError) as exc:
        raise VenueError(f"{where}: not a status file (window.G2G_STATUS = {{…}}): {str(exc)[:80]}") from None
    if not isinstance(doc, dict) or doc.get("version") != 1 or not isinstance(doc.get("closed"), list):
        raise VenueError(f"{where}: not a status file: expected window.G2G_STATUS = {{\"version\": 1, \"closed\": [...]}}")
    out = []
    for i, c in enumerate(doc["closed"]):
        field = f"closed[{i}]"
        if not isinstance(c, dict) or set(c) - {"portal", "reason", "until"}:
            raise VenueError(f"{where}: {field} = {str(c)[:60]!r}: expected {{portal, reason, until}}")
        if c.get("portal") not in portals:
            raise VenueError(f"{where}: {field}.portal = {c.get('portal')!r}: no such portal (have "
                             f"{', '.join(portals[:8])}{', …' if len(portals) > 8 else ''})")
        if "reason" in c:
            check_reason(c["reason"], f"{where}: {field}.reason")
        if "until" in c:
            when(c["until"], f"{where}: {field}.until", need_offset=True)
        out.append(c)
    return out


def check_reason(value, field: str) -> str:
    if not isinstance(value, str) or len(value) > limits.MAX_NAME:
        raise VenueError(f"{field} = {str(value)[:40]!r}: expected text of at most {limits.MAX_NAME} characters")
    bad = next((ch for ch in value if unicodedata.category(ch) in ("Cc", "Cf")), None)
    if bad is not None:
        raise VenueError(f"{field} = {value[:40]!r}: control character U+{ord(bad):04X}")
    return value


def when(value, field: str, need_offset: bool = False) -> datetime:
    """An ISO-8601 time; without an offset (only from the command line) it is this machine's
    local time."""
    try:
        t = datetime.fromisoformat(value) if isinstance(value, str) else None
    except ValueError:
        t = None
    if t is None:
        raise VenueError(f"{field} = {str(value)[:40]!r}: expected an ISO-8601 time, e.g. 2026-12-18T18:00:00+01:00")
    if t.tzinfo is None:
        if need_offset:
            raise VenueError(f"{field} = {value!r}: give its offset (…+01:00 or …Z): a kiosk may be in another zone")
        t = t.astimezone()
    return t


def is_active(c: dict, now: datetime | None = None) -> bool:
    return "until" not in c or when(c["until"], "until") > (now or datetime.now(timezone.utc))


def read(site: Path, portals: list[str]) -> list[dict]:
    path = Path(site) / PATH
    if not path.is_file():
        return []
    return parse(path.read_bytes(), str(path), portals)


def carried(previous_site: Path | None, portals: list[str]) -> bytes:
    """The status file a new generation starts with: the published one's, its closures of
    portals the venue no longer has dropped (with a warning); an empty one at first."""
    if previous_site is None or not (Path(previous_site) / PATH).is_file():
        return text([])
    path = Path(previous_site) / PATH
    try:
        doc = json.loads(_WRAP.match(path.read_bytes().decode("utf-8")).group(1))
        closed = [c for c in doc["closed"] if isinstance(c, dict)]
        keep = [c for c in closed if c.get("portal") in portals]
        if len(keep) < len(closed):
            log.warning("%s: %d closures of portals the venue no longer has dropped", path, len(closed) - len(keep))
        return text(keep) if len(keep) < len(closed) else path.read_bytes()
    except (AttributeError, KeyError, TypeError, UnicodeDecodeError, ValueError):
        log.warning("%s: not a status file: carried over as it is (the kiosks ignore it)", path)
        return path.read_bytes()


def update(vout: Path, close: str | None = None, reopen: str | None = None, reason: str | None = None,
           until: str | None = None) -> list[dict]:
    """Close or reopen one portal of a built venue's published site (``build/<venue>``) and
    return the closures now in force; only ``site/data/status.js`` is written (atomically).
    Closures whose ``until`` has passed are dropped."""
    from g2g_build import store
    site = Path(vout) / "site"
    venue_js = site / "data" / "venue.js"
    if not venue_js.is_file():
        raise VenueError(f"{venue_js}: not found (build the venue first)")
    try:
        venue = json.loads(venue_js.read_text("utf-8").split("=", 1)[1].rstrip().rstrip(";"))
        portals = [p["id"] for p in venue["portals"]]
    except (IndexError, KeyError, TypeError, ValueError) as exc:
        raise VenueError(f"{venue_js}: not a kiosk's venue data ({exc}): rebuild the venue") from None
    closed = [c for c in read(site, portals) if is_active(c)]
    for given, option in ((close, "--close"), (reopen, "--open")):
        if given is not None and given not in portals:
            raise VenueError(f"{option} {given!r}: no such portal (have {', '.join(portals[:8])}"
                             f"{', …' if len(portals) > 8 else ''})")
    if (reason is not None or until is not None) and close is None:
        raise VenueError("--reason and --until go with --close")
    if close is not None:
        entry = {"portal": close}
        if reason:
            entry["reason"] = check_reason(reason, "--reason")
        if until:
            t = when(until, "--until")
            if t <= datetime.now(timezone.utc):
                raise VenueError(f"--until {until!r}: already past")
            entry["until"] = t.isoformat(timespec="seconds")
        closed = [c for c in closed if c["portal"] != close] + [entry]
    if reopen is not None:
        closed = [c for c in closed if c["portal"] != reopen]
    if close is not None or reopen is not None:
        store.atomic_write(site / PATH, text(closed))
    return closed
