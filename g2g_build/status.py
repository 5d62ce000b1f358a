"""Closures without a rebuild: ``site/data/status.js``, what is out of service now.

The kiosk reads the file on load and every 60 s and routes around the closed portals; the
``status`` command writes it (atomically, touching nothing else), and a facility's own
system may write it instead, in this format::

    window.G2G_STATUS = {"version": 1, "closed": [
      {"portal": "lift-a", "reason": "Maintenance", "until": "2026-12-18T18:00:00+01:00"}]};

``portal`` is a portal id of the venue, once; ``reason`` (optional) is shown as text;
``until`` (optional) is a time ``YYYY-MM-DDTHH:MM[:SS[.fff]]`` with its offset (``Z`` or
``±HH:MM``), after which the closure counts as open. The page checks the file by the same
rules (``app.js``' ``validStatus``), so what ``status`` accepts every kiosk honours. The
build carries the file over from one generation to the next, so a rebuild keeps the
closures (less any portal the venue no longer has). Writers take a lock on the build's
folder, so two at once lose nothing.
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import re
import unicodedata
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

from g2g_build import limits
from g2g_build.errors import VenueError

log = logging.getLogger(__name__)
PATH = "data/status.js"
_WRAP = re.compile(r"^\s*window\.G2G_STATUS\s*=\s*(.*?);?\s*$", re.S)
# the times both this module and the page read alike (``app.js``' TIME): ISO-8601's extended
# calendar form to the minute, second or millisecond, with an offset of whole minutes
TIME = re.compile(r"[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}(:[0-9]{2}(\.[0-9]{1,3})?)?(Z|[+-][0-9]{2}:[0-9]{2})?")
# what a reason may not hold: control characters, and the bidirectional embeddings, overrides
# and isolates (the page isolates the reason itself); joiners and marks are text
_BIDI = {chr(c) for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A))}


def text(closed: list[dict]) -> bytes:
    """The file for ``closed`` (closures as dicts: portal, reason, until)."""
    body = json.dumps({"version": 1, "closed": closed}, ensure_ascii=False, sort_keys=True, separators=(",", ":"))
    return f"window.G2G_STATUS={body.replace('<', chr(92) + 'u003c')};\n".encode()


def parse(data: bytes, where: str, portals: list[str]) -> list[dict]:
    """The closures of a status file, checked like venue.toml: bad JSON, unknown portals,
    bad times and bad text are exit 2 naming the file, field and value."""
    try:
        m = _WRAP.match(data.decode("utf-8-sig"))
        doc = json.loads(m.group(1)) if m else None
    except (UnicodeDecodeError, ValueError) as exc:
        raise VenueError(f"{where}: not a status file (window.G2G_STATUS = {{…}}): {str(exc)[:80]}") from None
    version = doc.get("version") if isinstance(doc, dict) else None
    if not isinstance(doc, dict) or isinstance(version, bool) or version != 1 or not isinstance(doc.get("closed"), list) \
            or set(doc) - {"version", "closed"}:
        raise VenueError(f"{where}: not a status file: expected window.G2G_STATUS = {{\"version\": 1, \"closed\": [...]}}")
    out, seen = [], set()
    for i, c in enumerate(doc["closed"]):
        field = f"closed[{i}]"
        if not isinstance(c, dict) or set(c) - {"portal", "reason", "until"}:
            raise VenueError(f"{where}: {field} = {str(c)[:60]!r}: expected {{portal, reason, until}}")
        if not isinstance(c.get("portal"), str) or c["portal"] not in portals:
            raise VenueError(f"{where}: {field}.portal = {c.get('portal')!r}: no such portal (have "
                             f"{', '.join(portals[:8])}{', …' if len(portals) > 8 else ''})")
        if c["portal"] in seen:
            raise VenueError(f"{where}: {field}.portal = {c['portal']!r}: closed twice (one entry a portal)")
        seen.add(c["portal"])
        if "reason" in c:
            check_reason(c["reason"], f"{where}: {field}.reason")
        if "until" in c:
            when(c["until"], f"{where}: {field}.until", need_offset=True)
        out.append(c)
    return out


def check_reason(value, field: str) -> str:
    """A reason the banner shows: text of at most ``limits.MAX_NAME`` characters, one line,
    without control characters or bidirectional controls (``_BIDI``)."""
    if not isinstance(value, str) or not value or len(value) > limits.MAX_NAME:
        raise VenueError(f"{field} = {str(value)[:40]!r}: expected text of 1 to {limits.MAX_NAME} characters")
    bad = next((ch for ch in value if unicodedata.category(ch) in ("Cc", "Cs", "Zl", "Zp") or ch in _BIDI), None)
    if bad is not None:
        what = "not text" if unicodedata.category(bad) == "Cs" else "a control character"
        raise VenueError(f"{field} = {value[:40]!r}: {what} (U+{ord(bad):04X})")
    return value


def when(value, field: str, need_offset: bool = False) -> datetime:
    """A time as ``TIME`` writes it; without an offset (only from the command line) it is this
    machine's local time, refused where a clock change makes it ambiguous or skips it."""
    t = None
    if isinstance(value, str) and TIME.fullmatch(value):
        try:
            t = datetime.fromisoformat(value.replace("Z", "+00:00"))
        except ValueError:
            pass
    if t is None:
        raise VenueError(f"{field} = {str(value)[:40]!r}: expected an ISO-8601 time YYYY-MM-DDTHH:MM[:SS] and "
                         "its offset, e.g. 2026-12-18T18:00:00+01:00 or 2026-12-18T17:00Z")
    if t.tzinfo is None:
        if need_offset:
            raise VenueError(f"{field} = {value!r}: give its offset (…+01:00 or …Z): a kiosk may be in another zone")
        try:
            t, later = t.astimezone(), t.replace(fold=1).astimezone()
            back = t.replace(tzinfo=None)
        except (OverflowError, ValueError, OSError):
            raise VenueError(f"{field} = {value!r}: out of range") from None
        if back != datetime.fromisoformat(value) or later.utcoffset() != t.utcoffset():
            raise VenueError(f"{field} = {value!r}: this local time "
                             f"{'comes twice' if back == datetime.fromisoformat(value) else 'does not exist'} "
                             "at a clock change: give its offset")
    return t


def until_text(t: datetime) -> str:
    """``t`` as the file keeps it: to the second, in its own offset when that is whole
    minutes, else in UTC."""
    off = t.utcoffset()
    if off is None or off.total_seconds() % 60:
        t = t.astimezone(timezone.utc)
    text = t.isoformat(timespec="seconds")
    return text[:-6] + "Z" if text.endswith("+00:00") else text


def is_active(c: dict, now: datetime | None = None) -> bool:
    return "until" not in c or when(c["until"], "until") > (now or datetime.now(timezone.utc))


def read(site: Path, portals: list[str]) -> list[dict]:
    path = Path(site) / PATH
    if not path.exists():
        return []
    if not path.is_file():
        raise VenueError(f"{path}: not a file (a status file or nothing)")
    return parse(path.read_bytes(), str(path), portals)


@contextmanager
def writing(vout: Path):
    """Hold the build folder's status lock (``flock`` on the folder itself, so no file is
    made): one writer of the status file at a time, the build's carry-over included."""
    fd = os.open(vout, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def carried(previous_site: Path | None, portals: list[str]) -> bytes:
    """The status file a new generation starts with: the published one's, its closures of
    portals the venue no longer has dropped (with a warning); an empty one at first."""
    if previous_site is None or not (Path(previous_site) / PATH).is_file():
        return text([])
    path = Path(previous_site) / PATH
    try:
        doc = json.loads(_WRAP.match(path.read_bytes().decode("utf-8-sig")).group(1))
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
    for given, option in ((close, "--close"), (reopen, "--open")):
        if given is not None and given not in portals:
            raise VenueError(f"{option} {given!r}: no such portal (have {', '.join(portals[:8])}"
                             f"{', …' if len(portals) > 8 else ''})")
    if close is not None and reopen is not None:
        raise VenueError(f"--close {close!r} and --open {reopen!r}: one at a time")
    if (reason is not None or until is not None) and close is None:
        raise VenueError("--reason and --until go with --close")
    entry = {"portal": close}
    if reason is not None:
        entry["reason"] = check_reason(reason, "--reason")
    if until is not None:
        t = when(until, "--until")
        if t <= datetime.now(timezone.utc):
            raise VenueError(f"--until {until!r}: already past")
        entry["until"] = until_text(t)
    with writing(vout):
        closed = [c for c in read(site, portals) if is_active(c)]
        if close is not None:                  # the closure as given replaces the portal's last one
            closed = [c for c in closed if c["portal"] != close] + [entry]
        if reopen is not None:
            closed = [c for c in closed if c["portal"] != reopen]
        if close is not None or reopen is not None:
            store.atomic_write(site / PATH, text(closed))
    return closed
