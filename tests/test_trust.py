"""Trust, round two (issue 37): what is built is what was read, a watch that never runs deaf,
one grammar for status.js in Python and in the page, bounded and checked language data,
bounded and regular reads, a published generation that repairs itself, names on one line."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from g2g_build import limits
from g2g_build.text import phrasing
from g2g_build import pipeline
from g2g_build.pipeline import generations, watch
from g2g_build.kiosk import site, status
from g2g_build.sources import venue
from g2g_build.sources import imdf_files
from g2g_build.errors import VenueError
from tests.conftest import MINI, ROOT, poll, refused, routes_of
from tests.helpers import tree_digest
from tests.language_files import read_language, write_language
from tests.test_incremental import _edit
from tests.test_robustness import imdf_doc

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _export(vout):
    return sorted(json.dumps(r, sort_keys=True) for *_, r in routes_of(vout))


def _site(vout):
    return {k: v for k, v in tree_digest(vout / "site").items() if k != status.PATH}


def _clean(venue_dir, tmp_path, tag="clean"):
    """A clean build of the venue as it is now: (its site, its export)."""
    pipeline.build_venue(venue_dir, tmp_path / tag, render="template")
    vout = tmp_path / tag / venue_dir.name
    return _site(vout), _export(vout)


@pytest.fixture
def deadline():
    """Fail (not hang) when a call blocks: SIGALRM after the seconds given."""
    def hung(signum, frame):
        raise TimeoutError("blocked: the call never returned")
    old = signal.signal(signal.SIGALRM, hung)
    yield lambda seconds: signal.alarm(seconds)
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


# --- 1. hash what was read -------------------------------------------------------------------------

def test_a_venue_toml_saved_while_it_is_parsed_is_built_again_from_the_saved_file(good, monkeypatch, tmp_path):
    """A save between the read of venue.toml and the end of its parse: that build publishes
    what it read, under the key of what it read; the next build sees the saved file and
    publishes a clean build's site and export of it; the one after keeps it."""
    mini, out, _ = good
    toml = mini / "venue.toml"
    before = toml.read_text()
    after = before.replace('title = "Mini Mall"', 'title = "Mini Mall East"').replace('"Shop B"', '"Shop Bee"')
    real = tomllib.loads

    def saved_meanwhile(text, *a, **k):
        doc = real(text, *a, **k)
        if text == before:
            toml.write_text(after)
        return doc
    monkeypatch.setattr(venue.tomllib, "loads", saved_meanwhile)
    pipeline.build_venue(mini, out, render="template")
    monkeypatch.undo()
    assert "Mini Mall East" not in (out / "mini" / "site" / "index.html").read_text()   # what it read
    r = pipeline.build_venue(mini, out, render="template")
    assert r["stages"]["site"] == "run"
    assert (_site(out / "mini"), _export(out / "mini")) == _clean(mini, tmp_path)
    again = pipeline.build_venue(mini, out, render="template")
    assert {s for s, v in again["stages"].items() if v == "run"} == {"venue"}


def test_an_image_saved_while_it_is_decoded_never_keys_its_old_pixels(good, monkeypatch, tmp_path):
    """A floor image saved while it is decoded: no grid made of the old pixels is ever kept
    under the new file's key, so the next build has the routes and plans of a clean build of
    the saved image."""
    mini, out, _ = good
    old = (mini / "a.png").read_bytes()
    img = cv2.imread(str(mini / "a.png"), cv2.IMREAD_GRAYSCALE)
    img[10, 15:18] = 0                                          # the corridor door on floor A closes
    new = cv2.imencode(".png", img)[1].tobytes()
    real = cv2.imdecode

    def saved_meanwhile(buf, flags):
        if bytes(np.asarray(buf).tobytes()) == old:
            (mini / "a.png").write_bytes(new)
        return real(buf, flags)
    monkeypatch.setattr(cv2, "imdecode", saved_meanwhile)
    _edit(mini, 'title = "Mini Mall"', 'title = "Mini Mall 2"')       # so this build is not a no-op
    pipeline.build_venue(mini, out, render="template")
    monkeypatch.undo()
    pipeline.build_venue(mini, out, render="template")
    site, export = _clean(mini, tmp_path)            # (line ids persist across rebuilds: the words and the plans)
    assert _export(out / "mini") == export
    assert {k: v for k, v in _site(out / "mini").items() if k.startswith("floors/")} == \
        {k: v for k, v in site.items() if k.startswith("floors/")}


def test_an_imdf_file_saved_while_it_is_parsed_is_built_again(tmp_path, monkeypatch):
    venue_dir = tmp_path / "venues" / "tiny"
    venue_dir.mkdir(parents=True)
    (venue_dir / "venue.toml").write_text('name = "tiny"\nsource = "imdf"\nimdf = "m.geojson"\ncell_size_m = 0.5\n')
    (venue_dir / "m.geojson").write_text(json.dumps(imdf_doc()))
    renamed = json.dumps(imdf_doc()).replace('"Desk"', '"Front desk"')
    real = imdf_files.features

    def saved_meanwhile(path, notes):
        out = real(path, notes)
        (venue_dir / "m.geojson").write_text(renamed)
        return out
    monkeypatch.setattr(imdf_files, "features", saved_meanwhile)
    pipeline.build_venue(venue_dir, tmp_path / "b", render="template")
    monkeypatch.undo()
    r = pipeline.build_venue(venue_dir, tmp_path / "b", render="template")
    assert r["stages"]["site"] == "run" and "Front desk" in (tmp_path / "b/tiny/site/data/venue.js").read_text()
    assert (_site(tmp_path / "b" / "tiny"), _export(tmp_path / "b" / "tiny")) == _clean(venue_dir, tmp_path)


_OPENED = None            # the files opened while a test looks (an audit hook, added once)


def _audit(event, args):
    if _OPENED is not None and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        _OPENED.append(os.path.realpath(os.fsdecode(args[0])))


def test_every_input_of_a_build_is_opened_once(tmp_path, mini):
    """venue.toml, the floor images, the logo, wording.toml, the venue's template, the
    shipped templates (every script of the page) and the language files: each opened once in
    a build."""
    global _OPENED
    shutil.copy(MINI / "a.png", mini / "logo.png")
    (mini / "venue.toml").write_text((mini / "venue.toml").read_text() + '\n[theme]\nlogo = "logo.png"\n')
    (mini / "wording.toml").write_text("approve = []\n")
    (mini / "templates").mkdir()
    (mini / "templates" / "style.css").write_text("body { color: #111; }\n")
    pipeline.build_venue(mini, tmp_path / "b", render="template")            # numba and the caches warm
    _edit(mini, 'title = "Mini Mall"', 'title = "Mini Mall 2"')
    if not getattr(_audit, "added", False):
        sys.addaudithook(_audit)
        _audit.added = True
    _OPENED = []
    try:
        pipeline.build_venue(mini, tmp_path / "b", render="template")
    finally:
        opened, _OPENED = _OPENED, None
    watched = [str(mini.resolve()), str((ROOT / "templates").resolve()), str((ROOT / "g2g_build" / "phrases").resolve())]
    counts = {p: opened.count(p) for p in set(opened) if any(p.startswith(w + os.sep) for w in watched)}
    scripts = {Path(name).name for name in site.SCRIPTS}
    assert {"venue.toml", "a.png", "b.png", "logo.png", "wording.toml", "style.css", "en/templates.json",
            "en/ui.json", "it/templates.json", "it/grammar.json"} | scripts <= \
        {"/".join(Path(p).parts[-2:]) for p in counts} | {Path(p).name for p in counts}
    assert {p: n for p, n in counts.items() if n != 1} == {}


def _watch(venue_dir, out, *extra):
    """A `watch` process and a function waiting for a line of its output with all words."""
    import queue
    proc = subprocess.Popen([sys.executable, "-m", "g2g_build", "watch", str(venue_dir), "--out", str(out),
                             "--render", "template", *extra], cwd=ROOT, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=ENV)
    lines, seen = queue.Queue(), []
    for stream in (proc.stdout, proc.stderr):
        threading.Thread(target=lambda s=stream: [lines.put(x) for x in s], daemon=True).start()

    def wait_for(*words, timeout=120):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                continue
            if all(w in seen[-1] for w in words):
                return seen[-1]
        raise AssertionError(f"no line with {words} in {timeout} s: {seen[-12:]}")

    def quiet(seconds):
        """Wait until nothing was said for ``seconds``."""
        while True:
            try:
                seen.append(lines.get(timeout=seconds))
            except queue.Empty:
                return
    proc.wait_for, proc.quiet, proc.seen = wait_for, quiet, seen
    return proc


def _until(predicate, timeout=90):
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.1)


@pytest.mark.slow
def test_watch_with_saves_50_ms_apart_ends_as_a_clean_build_of_the_last_save(tmp_path, mini):
    """Saves 50 ms apart of venue.toml and a floor image while `watch` builds: the published
    site and the export always end as a clean build's of the files as last saved."""
    out = tmp_path / "b"
    proc = _watch(mini, out)
    try:
        proc.wait_for("mini: built")
        toml, text = mini / "venue.toml", (mini / "venue.toml").read_text()
        img = cv2.imread(str(mini / "b.png"), cv2.IMREAD_GRAYSCALE)
        for k in range(16):
            (mini / "venue.toml").write_text(text.replace('title = "Mini Mall"', f'title = "Mini Mall {k}"')
                                             .replace('"Shop B"', f'"Shop B{k % 3}"'))
            if k % 5 == 2:
                cv2.imwrite(str(mini / "b.png"), img)          # the same pixels, written again
            time.sleep(0.05)
        _until(lambda: "Mini Mall 15" in (out / "mini" / "site" / "index.html").read_text())
        proc.quiet(4)
        assert proc.poll() is None and toml.read_text().count("Mini Mall 15") == 1
        assert (_site(out / "mini"), _export(out / "mini")) == _clean(mini, tmp_path)
    finally:
        proc.kill()
        proc.wait()


# --- 2. a watch that survives anything in the folder -----------------------------------------------

def _inotify_watches(pid: int) -> int:
    n = 0
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            if os.readlink(f"/proc/{pid}/fd/{fd}") == "anon_inode:inotify":
                n += sum(line.startswith("inotify wd:") for line in open(f"/proc/{pid}/fdinfo/{fd}"))
        except OSError:
            pass
    return n


@pytest.mark.slow
def test_watch_follows_no_link_out_survives_link_loops_and_follows_a_swapped_venue_link(tmp_path):
    """The venue path is a link to a release folder holding a link loop and a link to `/`:
    the watcher watches the release's own two folders only, a loop made after it started
    does not stop it, and when the venue link is swapped to another release it builds and
    watches that one (and no longer the old one)."""
    releases = tmp_path / "releases"
    a, b = releases / "a", releases / "b"
    for r, title in ((a, "Release A"), (b, "Release B")):
        shutil.copytree(MINI, r)
        (r / "venue.toml").write_text((r / "venue.toml").read_text().replace('title = "Mini Mall"', f'title = "{title}"'))
    (a / "loop").symlink_to("loop")
    (a / "up").symlink_to("/")
    (a / "notes").mkdir()
    link = tmp_path / "venues" / "mini"
    link.parent.mkdir()
    link.symlink_to(a)
    out = tmp_path / "b"
    index = out / "mini" / "site" / "index.html"
    proc = _watch(link, out)
    try:
        proc.wait_for("mini: built")
        assert "Release A" in index.read_text()
        assert _inotify_watches(proc.pid) <= 4                 # a/ and a/notes/, not the 22,000 folders under /
        (a / "loop2").symlink_to("loop2")                      # a loop made while it watches
        time.sleep(0.5)
        _edit(a, 'title = "Release A"', 'title = "Release A2"')
        proc.wait_for("venue.toml changed; mini: built")
        assert "Release A2" in index.read_text()
        swap = link.with_name("mini.new")
        swap.symlink_to(b)
        os.replace(swap, link)                                 # the venue link now leads to release b
        _until(lambda: "Release B" in index.read_text())
        _edit(b, 'title = "Release B"', 'title = "Release B2"')
        _until(lambda: "Release B2" in index.read_text())
        _edit(a, 'title = "Release A2"', 'title = "Release A3"')  # the old release: no longer watched
        proc.quiet(3)
        assert "Release B2" in index.read_text() and proc.poll() is None
        assert not [line for line in proc.seen if "error" in line or "Traceback" in line]
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
    finally:
        proc.kill()
        proc.wait()


def test_an_unreadable_subfolder_is_said_once_and_the_rest_is_watched(deadline):
    """A subfolder the watch cannot read (root reads everything, so the watcher runs as
    nobody here while it starts): one line names it, and a save elsewhere is seen."""
    deadline(90)                                          # (a deaf watch would wait for ever)
    top = Path(tempfile.mkdtemp(prefix="g2g-unreadable-"))     # (pytest's tmp_path is root's own, 0700)
    venue_dir = top / "venue"
    (venue_dir / "private").mkdir(parents=True)
    (venue_dir / "open").mkdir()
    for d in (top, venue_dir, venue_dir / "open"):
        d.chmod(0o755)
    (venue_dir / "private").chmod(0o000)
    lines, stop = [], threading.Event()
    root = os.geteuid() == 0
    try:
        if root:
            os.setegid(65534)
            os.seteuid(65534)
        try:
            saves = watch.Saves(venue_dir, top / "build", stop, lines.append)
        finally:
            if root:
                os.seteuid(0)
                os.setegid(0)
        (venue_dir / "open" / "plan.txt").write_text("x")
        assert saves.next() == ["open/plan.txt"]
        assert len(lines) == 1 and "private: not watched: Permission denied" in lines[0], lines
    finally:
        stop.set()
        (venue_dir / "private").chmod(0o755)
        shutil.rmtree(top, ignore_errors=True)


def test_a_watcher_that_fails_says_so_in_one_line_and_watches_again(deadline, tmp_path, monkeypatch):
    deadline(90)                                          # (a deaf watch would wait for ever)
    import watchfiles
    real, calls = watchfiles.watch, []

    def flaky(*a, **k):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("Symlink loop from '/x/loop'")
        return real(*a, **k)
    monkeypatch.setattr(watchfiles, "watch", flaky)
    lines, stop = [], threading.Event()
    saves = watch.Saves(tmp_path, tmp_path / "build", stop, lines.append)
    try:
        assert saves.next() == ["."]                           # it built again: saves may have been missed
        assert len(lines) == 1 and "the watcher failed (RuntimeError: Symlink loop" in lines[0] and \
            "watching again" in lines[0]
        time.sleep(0.5)
        (tmp_path / "venue.toml").write_text("x")
        assert saves.next() == ["venue.toml"]
    finally:
        stop.set()


def test_a_watcher_that_keeps_failing_stops_the_watch_with_exit_1(deadline, tmp_path, mini, monkeypatch):
    deadline(90)                                          # (a deaf watch would wait for ever)
    import watchfiles
    from click.testing import CliRunner
    from g2g_build import cli

    def broken(*a, **k):
        raise OSError(28, "inotify watch limit reached")
    monkeypatch.setattr(watchfiles, "watch", broken)
    monkeypatch.setattr(watch, "FAILURES", 2, raising=False)
    r = CliRunner().invoke(cli.cli, ["watch", str(mini), "--out", str(tmp_path / "b"), "--render", "template"])
    assert r.exit_code == 1, r.output
    assert "watch stopped: " in r.output and "inotify watch limit reached" in r.output and "the watch stops" in r.output


def test_an_internal_error_of_one_build_is_one_line_and_the_watch_goes_on(deadline, tmp_path):
    deadline(90)                                          # (a deaf watch would wait for ever)
    runs, errors, reports, stop = [], [], [], threading.Event()

    def build():
        runs.append(1)
        if len(runs) == 1:
            raise json.JSONDecodeError("Expecting value", "{", 0)
        stop.set()
        (tmp_path / "x").write_text("wake")                   # (so the watch sees the stop)
        return {"ok": True}

    def first_save():
        _until(lambda: errors, 30)
        (tmp_path / "venue.toml").write_text("saved")
    threading.Thread(target=first_save, daemon=True).start()
    watch.watch(tmp_path, tmp_path / "build", build, lambda r, f: reports.append(f), lambda e, f: errors.append(str(e)),
                stop)
    assert errors == ["internal error: JSONDecodeError: Expecting value: line 1 column 1 (char 0)"]
    assert reports == [["venue.toml"]]


# --- 3. one grammar for status.js --------------------------------------------------------------------

SOON = "2030-01-01T18:00"
_TIMES = [
    (SOON + "Z", True), (SOON + "+01:00", True), (SOON + ":00-05:30", True), (SOON + ":00.5Z", True),
    (SOON + ":00.12Z", True), (SOON + ":00.123+14:00", True), (SOON + "+14:59", True), (SOON + "-14:59", True),
    (SOON + "+00:00", True), (SOON + "-00:00", True), (SOON + "+05:45", True), ("2028-02-29T10:00Z", True),
    ("2000-02-29T10:00Z", True), ("2030-12-31T23:59:59.999Z", True), ("1000-01-01T00:00Z", True),
    ("2999-12-31T23:59+14:00", True), ("2030-04-30T00:00:00Z", True),
    (SOON + "+00:60", False), (SOON + "+12:75", False), (SOON + "+15:00", False), (SOON + "+14:60", False),
    (SOON + "-15:00", False), (SOON + "+24:00", False), (SOON + "+1:00", False), (SOON + "+01:0", False),
    (SOON + "+0100", False), (SOON + "+01", False), (SOON + "z", False), ("2030-02-29T10:00Z", False),
    ("1900-02-29T10:00Z", False), ("2030-04-31T10:00Z", False), ("2030-00-10T10:00Z", False),
    ("2030-13-01T18:00Z", False), ("2030-01-00T10:00Z", False), ("2030-01-32T10:00Z", False),
    ("2030-01-01T24:00Z", False), ("2030-01-01T23:60Z", False), (SOON + ":60Z", False), (SOON + ":00.1234Z", False),
    (SOON + ":00.Z", False), ("0999-01-01T00:00Z", False), ("3000-01-01T00:00Z", False),
    ("20301218T180000+0100", False), ("2030-W01-1T10:00Z", False), (SOON, False), ("2030-01-01x18:00:00+01:00", False),
    ("2030-01-01 18:00Z", False), (SOON + ":00+01:00:30", False), (SOON + ":00+01:00:00.5", False),
    (SOON + ":00,5Z", False), (" " + SOON + "Z", False), (SOON + "Z ", False), (SOON + "Z\n", False),
    ("２０３０-01-01T18:00Z", False), ("2030-1-01T18:00Z", False), ("", False), (1893520800, False), (None, False),
]
_REASONS = [
    ("Maintenance", True), ("صيانة\u200f المصعد", True), ("👷\u200d♂️ works", True), ("نیم\u200cفاصله", True),
    ("🛗" * 200, True), ("x" * 200, True), ("\u00a0no-break space", True), ("a\ufeffb", True), ("\u061cmark", True),
    ("x" * 201, False), ("🛗" * 201, False), ("", False), ("two\nlines", False), ("x\n", False), ("tab\there", False),
    ("a\u2028b", False), ("a\u2029b", False), ("a\x85b", False), ("a\x1cb", False), ("a\x7fb", False), ("a\x9fb", False),
    ("a\u202eb", False), ("a\u2066b\u2069", False), ("\ud800", False), ("a\udfffb", False), (5, False), (None, False),
    (["x"], False), ({"t": 1}, False), (True, False),
]
_ALL = [{"portal": p} for p in ("esc-up", "esc-down", "lift", "stairs-west")]
_SHAPES = [
    ({"version": 1, "closed": [{"portal": "lift"}]}, True), ({"version": 1, "closed": []}, True),
    ({"version": 1.0, "closed": []}, True), ({"version": 1, "closed": _ALL}, True),
    ({"version": 1, "closed": [{"portal": "esc-up", "until": SOON + "Z", "reason": "Cleaning"}]}, True),
    ({"version": True, "closed": []}, False), ({"version": 2, "closed": []}, False), ({"closed": []}, False),
    ({"version": "1", "closed": []}, False), ({"version": 1}, False), ({"version": 1, "closed": None}, False),
    ({"version": 1, "closed": [], "note": "x"}, False), ({"version": 1, "closed": {}}, False),
    ({"version": 1, "closed": [{"portal": "lift"}, {"portal": "lift", "reason": "again"}]}, False),
    ({"version": 1, "closed": [{"portal": "lift", "by": "ops"}]}, False), ({"version": 1, "closed": [{"portal": "Lift"}]}, False),
    ({"version": 1, "closed": [{"portal": 5}]}, False), ({"version": 1, "closed": [["lift"]]}, False),
    ({"version": 1, "closed": [{}]}, False), ({"version": 1, "closed": [None]}, False),
    ({"version": 1, "closed": [{"portal": ""}]}, False), ({"version": 1, "closed": [{"portal": "lift-2"}]}, False),
    ({"version": 1, "closed": [{"portal": "lift", "__proto__": {}}]}, False),
    ({"version": 1, "closed": [{"portal": "lift", "reason": None}]}, False), ([], False), (None, False), ("x", False),
    ({"version": 1, "closed": _ALL + [{"portal": "lift"}]}, False),
    # zones (issue 41): orio's corridor; exactly one of portal and zone, each at most once
    ({"version": 1, "closed": [{"zone": "corridor"}]}, True),
    ({"version": 1, "closed": [{"zone": "corridor", "reason": "Works", "until": SOON + "Z"}]}, True),
    ({"version": 1, "closed": [{"zone": "corridor"}, {"portal": "lift"}]}, True),
    ({"version": 1, "closed": _ALL + [{"zone": "corridor"}]}, True),
    ({"version": 1, "closed": [{"zone": "nope"}]}, False), ({"version": 1, "closed": [{"zone": "Corridor"}]}, False),
    ({"version": 1, "closed": [{"zone": "corridor", "portal": "lift"}]}, False),
    ({"version": 1, "closed": [{"zone": 5}]}, False), ({"version": 1, "closed": [{"zone": ""}]}, False),
    ({"version": 1, "closed": [{"zone": None}]}, False), ({"version": 1, "closed": [{"zone": ["corridor"]}]}, False),
    ({"version": 1, "closed": [{"zone": "corridor"}, {"zone": "corridor"}]}, False),
    ({"version": 1, "closed": [{"zone": "lift"}]}, False), ({"version": 1, "closed": [{"portal": "corridor"}]}, False),
    ({"version": 1, "closed": [{"zone": "zone:corridor"}]}, False),
    ({"version": 1, "closed": [{"zone": "corridor", "reason": "a\u2028b"}]}, False),
    ({"version": 1, "closed": [{"zone": "corridor", "until": SOON}]}, False),
    ({"version": 1, "closed": [{"zone": "corridor", "__proto__": {}}]}, False),
]
STATUS_DOCS = ([({"version": 1, "closed": [{"portal": "lift", "until": t}]}, ok) for t, ok in _TIMES]
               + [({"version": 1, "closed": [{"portal": "lift", "reason": r}]}, ok) for r, ok in _REASONS] + _SHAPES)


def _status_file(doc) -> bytes:
    return b"window.G2G_STATUS = " + json.dumps(doc).encode() + b";"       # (ASCII: a lone surrogate as \\ud800)


def _orio_portals(vout):
    return [p["id"] for p in json.loads((vout / "site/data/venue.js").read_text().split("=", 1)[1]
                                        .rstrip().rstrip(";"))["portals"]]


def _python_takes(data: bytes, portals, zones=("corridor",)) -> bool:
    try:
        status.parse(data, "status.js", portals, zones)
        return True
    except VenueError:
        return False


def _page(browser, vout, query=""):
    from tests.test_site import url
    pg = browser.new_page()
    pg.goto(f"{url(vout)}/index.html{query}")
    poll(pg, "() => window.G2G !== undefined")
    return pg


@pytest.mark.browser
def test_status_py_and_the_page_take_the_same_documents(browser, orio_site):
    """The one grammar (schemas/status.json): status.parse and the page's validStatus give
    the same verdict on each of 100+ documents, hostile ones included, each as its hand-set
    verdict says; and the page's patterns are the schema's."""
    assert len(STATUS_DOCS) >= 100
    portals = _orio_portals(orio_site)
    pg = _page(browser, orio_site)
    page = pg.evaluate("(docs) => docs.map(t => G2G.validStatus(JSON.parse(t)) === '')",
                       [json.dumps(doc) for doc, _ in STATUS_DOCS])
    wrong = [(doc, ok, py, pv) for (doc, ok), pv in zip(STATUS_DOCS, page)
             if not ok == (py := _python_takes(_status_file(doc), portals)) == pv]
    assert not wrong, wrong
    venue_js = json.loads((orio_site / "site/data/venue.js").read_text().split("=", 1)[1].rstrip().rstrip(";"))
    assert venue_js["status"] == status.grammar() == {"until": status.SCHEMA["$defs"]["closure"]["properties"]["until"]
                                                      ["pattern"], "reason": status.REASON.pattern}
    pg.close()


RAW = [   # (the file, whether status takes it); the page runs it as a script
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift"}]};', True),
    (b'window.G2G_STATUS={"version":1,"closed":[{"portal":"lift"}]}', True),
    (b'\n\t window.G2G_STATUS\r\n=\t{"version": 1, "closed": [{"portal": "lift"}]}\n;\n', True),
    (b'\xef\xbb\xbfwindow.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift"}]};', True),
    (b'window.G2G_STATUS\x1c= {"version": 1, "closed": [{"portal": "lift"}]};', False),
    (b'window.G2G_STATUS =\xc2\x85{"version": 1, "closed": [{"portal": "lift"}]};', False),
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift"}]};\x0b', False),
    (b'window.G2G_STATUS =\xc2\xa0{"version": 1, "closed": [{"portal": "lift"}]};', False),
    (b'window.G2G_STATUS = /* ops */ {"version": 1, "closed": [{"portal": "lift"}]};', False),
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift"}]}; alert(1);', False),
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift", "__proto__": {}}]};', False),
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift"}], "__proto__": null};', False),
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift", "reason": NaN}]};', False),
    (b'window.G2G_STATUS = {"version": 1, "closed": [{"portal": "lift", "until": "2030-01-01T18:00+00:60"}]};', False),
]


@pytest.mark.browser
def test_every_status_file_status_takes_is_honoured_by_the_page(browser, orio_site, tmp_path):
    """Raw files as a facility's system may write them: what status takes, the page honours
    (it shows the closure); JavaScript's wider syntax (comments, more whitespace) the page
    may run, status refuses; a separator around the = or a __proto__ both refuse."""
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    portals = _orio_portals(vout)
    pg = _page(browser, vout, "?kiosk=info&to=f-09")
    pg.wait_for_selector("body[data-route-shown='info>f-09']", state="attached")
    for data, takes in RAW:
        (vout / "site" / status.PATH).write_bytes(data)
        pg.evaluate("G2G.refreshStatus()")
        honoured = pg.evaluate("() => !document.querySelector('#closures').hidden")
        assert _python_takes(data, portals) == takes, data
        assert honoured or not takes, data
        if b"\x1c" in data or b"\xc2\x85" in data or b"__proto__" in data or b"+00:60" in data:
            assert not honoured, data
    pg.close()


def test_one_rule_for_a_reason_in_the_grammar_and_in_the_names_check():
    """The schema's reason pattern and ``limits.not_one_line`` (marks allowed) refuse the very
    same characters, every code point of the BMP and a sample of the others."""
    chars = [chr(c) for c in (*range(0xFFFF + 1), *range(0x10000, 0x110000, 97))]
    by_pattern = {c for c in chars if not status.REASON.fullmatch(c)}
    by_check = {c for c in chars if limits.not_one_line(c, marks=True)}
    assert by_pattern == by_check and "\u2028" in by_check and "\x85" in by_check and "\u200f" not in by_check


def test_status_list_refuses_an_offset_the_page_would_refuse(orio_site, tmp_path):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    path = vout / "site" / status.PATH
    for until in ("2030-01-01T18:00:00+00:60", "2030-01-01T18:00:00+12:75"):
        path.write_bytes(_status_file({"version": 1, "closed": [{"portal": "lift", "until": until}]}))
        r = subprocess.run([sys.executable, "-m", "g2g_build", "status", str(vout), "--list"], capture_output=True,
                           text=True, cwd=ROOT)
        assert r.returncode == 2 and f"closed[0].until = '{until}'" in r.stderr, r.stderr


# --- 4. language data: checked, and bounded --------------------------------------------------------

def _language(tmp_path, monkeypatch, edit, base="en", name="xx"):
    """A language ``name`` made from ``base``'s by ``edit`` (doc -> doc, or bytes: its
    templates.json), in $G2G_LANGUAGES; its folder."""
    folder = tmp_path / "languages"
    folder.mkdir(exist_ok=True)
    doc = read_language(base)
    edited = edit(doc)
    path = write_language(folder, name, doc, {"templates": edited} if isinstance(edited, bytes) else None)
    monkeypatch.setenv(phrasing.EXTRA, str(folder))
    getattr(phrasing, "reread", lambda: None)()        # (a build does this itself)
    return path


def _set(doc, path, value):
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


BAD_LANGUAGES = [
    ("ui not text", lambda d: _set(d, ["language", "ui", "wayfinding"], 5),
     r"ui\.json: \$\.language\.ui\.wayfinding = 5: 5 is not"),
    ("language a list", lambda d: _set(d, ["language"], []), r"ui\.json: \$\.language = \[\]: \[\] is not of type 'object'"),
    ("unknown token", lambda d: _set(d, ["depart", "default"], "Walk {heding} {distance} m."),
     r"templates\.json: \$\.depart\.default = \"Walk \{heding\} \{distance\} m\.\": unknown token \{heding\}"),
    ("attribute of a token", lambda d: _set(d, ["kinds", "to"], "to {to_floor.__class__}"),
     r"ui\.json: \$\.kinds\.to = .*unknown token \{to_floor\.__class__\}"),
    ("stray brace", lambda d: _set(d, ["clauses", "at"], " at {name"), r"templates\.json: \$\.clauses\.at = .*a brace that is not around"),
    ("invalid regex", lambda d: _set(d, ["avoid"], [["(?i)\\b(unclosed", "why"]]),
     r"grammar\.json: \$\.avoid\[0\]\[0\] = .*not a pattern"),
    ("regex not text", lambda d: _set(d, ["verify", "slight"], 3), r"verify\.json: \$\.verify\.slight = 3: 3 is not of type 'string'"),
    ("a command without default", lambda d: _set(d, ["turn"], {"left": "Turn {turn}."}),
     r"templates\.json: \$\.turn = .*'default' is a required"),
    ("an unknown section", lambda d: _set(d, ["artciles"], {}), r"grammar\.json: \$\.artciles: unknown key; did you mean 'articles'\?"),
    ("not JSON", lambda d: b"{not json", r"templates\.json: not a language file"),
]


@pytest.mark.parametrize("name, edit, match", BAD_LANGUAGES, ids=[b[0] for b in BAD_LANGUAGES])
def test_a_bad_language_file_is_exit_2_naming_file_path_and_value(tmp_path, monkeypatch, name, edit, match):
    path = _language(tmp_path, monkeypatch, edit)
    with pytest.raises(VenueError, match=match) as err:
        phrasing.load_phrases("xx")
    assert str(err.value).startswith(f"{path}{os.sep}")


def _moved(tmp_path, monkeypatch, move):
    """Language ``xx`` (English's files) with its folder changed by ``move(folder)``."""
    path = _language(tmp_path, monkeypatch, lambda d: d)
    move(path)
    phrasing.reread()
    return path


@pytest.mark.parametrize("move, match", [
    (lambda p: (p / "ui.json").unlink(), r"xx/ui\.json: not found \(every language has templates\.json, ui\.json"),
    (lambda p: (p / "places.json").rename(p / "place.json"), r"xx/place\.json: not a part of a language .*did you mean places\.json\?"),
    (lambda p: (p / "ui.json").write_text(json.dumps({**json.loads((p / "ui.json").read_text()), "verify": {}})),
     r"xx/ui\.json: \$\.verify: unknown key; it belongs in verify\.json"),
], ids=["a file missing", "a file misnamed", "a section in the wrong file"])
def test_a_language_folder_with_a_file_missing_or_misnamed_is_exit_2_naming_it(tmp_path, monkeypatch, move, match):
    _moved(tmp_path, monkeypatch, move)
    with pytest.raises(VenueError, match=match):
        phrasing.load_phrases("xx")


def test_a_language_in_the_old_one_file_layout_is_named_with_the_new_one(tmp_path, monkeypatch):
    folder = tmp_path / "languages"
    folder.mkdir()
    (folder / "xx.json").write_text(json.dumps(read_language("en")), "utf-8")
    monkeypatch.setenv(phrasing.EXTRA, str(folder))
    phrasing.reread()
    with pytest.raises(VenueError, match=r"no such language .*xx\.json is one file, as languages were before: a "
                                         r"language is now a folder xx/ of files by concern \(templates\.json"):
        phrasing.load_phrases("xx")


def test_articles_without_a_catch_all_are_exit_2_before_any_routing(tmp_path, mini, monkeypatch):
    def drop_catch_all(doc):
        doc["articles"]["forms"]["m.sg"] = doc["articles"]["forms"]["m.sg"][:-1]
        return doc
    _language(tmp_path, monkeypatch, drop_catch_all, base="it")
    _edit(mini, 'cell_size_m = 1.0', 'cell_size_m = 1.0\nlanguages = ["xx"]')
    monkeypatch.setattr("g2g_build.pipeline.run._run", lambda *a, **k: pytest.fail("routing started"))
    with pytest.raises(VenueError, match=r"xx/grammar.json: \$\.articles\.forms\['m\.sg'\]\[1\] = .*the last entry must be "
                                         r"the catch-all") as err:
        pipeline.build_venue(mini, tmp_path / "b", render="template")
    assert err.value.exit_code == 2


def test_every_shipped_language_file_follows_the_schema():
    from g2g_build.text import languages
    for lang in ("en", "it", "es", "fr", "de", "zh-Hans", "ar"):
        files = phrasing.phrase_files(lang)
        assert languages.check({c: json.loads(p.read_text("utf-8")) for c, p in files.items()}, files)


HANGS = """
import sys, time
from g2g_build import pipeline
from g2g_build.text import phrasing
t = time.perf_counter()
{body}
print("took", round(time.perf_counter() - t, 2))
"""


def _in_time(tmp_path, body, timeout=60):
    """Run ``body`` in a fresh process (with $G2G_LANGUAGES as set), bounded in time."""
    try:
        return subprocess.run([sys.executable, "-c", HANGS.format(body=body)], capture_output=True, text=True,
                              env={**ENV, phrasing.EXTRA: os.environ.get(phrasing.EXTRA, "")}, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running after {timeout} s")


def test_an_article_pattern_that_backtracks_does_not_hang_a_build(tmp_path, mini, monkeypatch):
    """`(a+)+$` as an Italian bare article's pattern and a long name: the build ends (the
    regex module's matcher, each match bounded in time)."""
    def nested(doc):
        doc["articles"]["bare"]["a"].insert(0, ["(a+)+$", "ad"])
        return doc
    _language(tmp_path, monkeypatch, nested, base="it")
    _edit(mini, 'cell_size_m = 1.0', 'cell_size_m = 1.0\nlanguages = ["en", "xx"]')
    _edit(mini, 'name = "Shop B"', f'name = "{"a" * 40}!"')
    r = _in_time(tmp_path, f"pipeline.build_venue({str(mini)!r}, {str(tmp_path / 'b')!r}, render='template')")
    assert r.returncode == 0, r.stderr


def test_an_avoid_pattern_that_backtracks_does_not_hang_the_language_check(tmp_path, monkeypatch):
    def nested(doc):
        doc["avoid"].append(["^(\\w+\\s?)+$", "a nested pattern"])
        doc["avoid"].append(["(a|aa)+$", "an ambiguous one"])
        return doc
    path = _language(tmp_path, monkeypatch, nested)
    r = _in_time(tmp_path, "print(phrasing.awkward('Then turn left at the corner and walk about 20 m.', 'xx'))")
    assert r.returncode == 0 and r.stdout.startswith("None"), r.stderr
    r = _in_time(tmp_path, f"print(phrasing.awkward({'a' * 40 + '!'!r}, 'xx'))")
    assert r.returncode == 1 and f"{path / 'grammar.json'}: $.avoid[12][0] = \"(a|aa)+$\": ran more than 1 s on" in r.stderr, \
        r.stderr


def test_a_changed_language_file_is_published_with_its_new_text(tmp_path, mini, monkeypatch):
    """The same process (as `watch` is) builds, the language file changes (same size), the
    next build publishes the new words, and a fresh build keeps them."""
    path = _language(tmp_path, monkeypatch, lambda d: _set(d, ["arrive", "default"],
                                                           "Finally: {destination}, straight ahead."))
    _edit(mini, 'cell_size_m = 1.0', 'cell_size_m = 1.0\nlanguages = ["xx"]')
    pipeline.build_venue(mini, tmp_path / "b", render="template")
    phrases = tmp_path / "b" / "mini" / "site" / "data" / "phrases.js"
    assert "Finally: " in phrases.read_text()
    path = path / "templates.json"
    path.write_text(path.read_text().replace("Finally: {destination}", "Lastly:  {destination}"))
    r = pipeline.build_venue(mini, tmp_path / "b", render="template")
    assert "Lastly:  " in phrases.read_text() and "Finally: " not in phrases.read_text() and r["stages"]["site"] == "run"
    assert (_site(tmp_path / "b" / "mini"), _export(tmp_path / "b" / "mini")) == _clean(mini, tmp_path)


# --- 5 and 7. bounded, regular reads; names on one line ------------------------------------------

def test_read_file_refuses_what_is_not_a_regular_file_and_reads_at_most_the_limit_plus_one(tmp_path):
    from g2g_build.disk import inputs
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for path, why in ((fifo, "a FIFO (named pipe), not a file"), (tmp_path, "a folder, not a file"),
                      (Path("/dev/zero"), "a character device, not a file"), (tmp_path / "none", "not found")):
        with pytest.raises(VenueError, match=rf"^{path}: {re.escape(why)}"):
            inputs.read_file(path, 100)
    with pytest.raises(VenueError, match=r"/proc/self/maps: more than 10 bytes"):      # its size says 0
        inputs.read_file("/proc/self/maps", 10)
    sparse = tmp_path / "sparse"
    with open(sparse, "wb") as fh:
        fh.truncate(2 * 2**30)
    with pytest.raises(VenueError, match=rf"{sparse}: 2147483648 bytes: at most 4194304"):
        inputs.read_file(sparse, limits.MAX_TEMPLATE_BYTES)


@pytest.mark.parametrize("where", ["wording.toml", "templates/app.js", "language", "a.png", "venue.toml"])
def test_a_fifo_as_an_input_is_exit_2_not_a_hang(good, tmp_path, monkeypatch, deadline, where):
    mini, out, want = good
    if where == "language":
        path = _language(tmp_path, monkeypatch, lambda d: d) / "verify.json"
        path.unlink()
        _edit(mini, 'cell_size_m = 1.0', 'cell_size_m = 1.0\nlanguages = ["en", "xx"]')
    else:
        path = mini / where
        path.parent.mkdir(exist_ok=True)
        path.unlink(missing_ok=True)
    os.mkfifo(path)
    deadline(60)
    refused(mini, out, want, rf"{path}: .*a FIFO \(named pipe\), not a file")


@pytest.mark.parametrize("where, limit", [("wording.toml", "MAX_WORDING_BYTES"), ("templates/app.js", "MAX_TEMPLATE_BYTES"),
                                          ("language", "MAX_LANGUAGE_BYTES")])
def test_inputs_over_their_limit_are_refused_unread(good, tmp_path, monkeypatch, where, limit):
    mini, out, want = good
    path = mini / where
    if where == "language":
        path = _language(tmp_path, monkeypatch, lambda d: d) / "grammar.json"
        _edit(mini, 'cell_size_m = 1.0', 'cell_size_m = 1.0\nlanguages = ["en", "xx"]')
    path.parent.mkdir(exist_ok=True)
    with open(path, "wb") as fh:
        fh.truncate(getattr(limits, limit) + 1)
    refused(mini, out, want, rf"{path}: .*{getattr(limits, limit) + 1} bytes: at most {getattr(limits, limit)}")


def test_a_big_or_fifo_status_file_is_refused_by_status(orio_site, tmp_path, deadline):
    vout = tmp_path / "orio"
    shutil.copytree(orio_site, vout, symlinks=True)
    path = vout / "site" / status.PATH
    path.unlink()
    with open(path, "wb") as fh:
        fh.truncate(300 * 2**20)
    with pytest.raises(VenueError, match=r"bytes: at most 4194304"):
        status.read(vout / "site", ["lift"])
    path.unlink()
    os.mkfifo(path)
    deadline(30)
    with pytest.raises(VenueError, match=r"a FIFO \(named pipe\), not a file"):
        status.update(vout, close="lift")


def test_a_wording_toml_that_is_a_folder_is_exit_2(good):
    mini, out, want = good
    (mini / "wording.toml").mkdir()
    refused(mini, out, want, r"wording.toml: a folder, not a file")


@pytest.mark.parametrize("old, new, field", [
    ('name = "Shop B"', 'name = "Shop\\u2028B"', r"pois\[2\].name = 'Shop\\u2028B': line separator U\+2028"),
    ('name = "Shop B"', 'name = "Shop\\u2029B"', r"pois\[2\].name = .*paragraph separator U\+2029"),
    ('name = "Shop B"', 'name = "Shop\\u0085B"', r"pois\[2\].name = .*control character U\+0085"),
    ('name = "Shop B"', 'name = "Shop B"\naliases = ["B\\u2028shop"]', r"pois\[2\].aliases\[0\] = .*U\+2028"),
    ('name = "Shop B"', 'name = "Shop B"\nnames = {it = "Negozio\\u2029B"}', r"pois\[2\].names.it = .*U\+2029"),
    ('title = "Mini Mall"', 'title = "Mini\\u2028Mall"', r"title = .*line separator U\+2028"),
    ('title = "Mini Mall"', 'title = "Mini Mall"\nhelp = "Ask\\u0085here"', r"help = .*control character U\+0085"),
])
def test_names_are_one_line(good, old, new, field):
    mini, out, want = good
    _edit(mini, old, new)
    refused(mini, out, want, field)


def test_an_imdf_name_with_a_line_separator_is_refused(tmp_path):
    venue_dir = tmp_path / "venues" / "tiny"
    venue_dir.mkdir(parents=True)
    (venue_dir / "venue.toml").write_text('name = "tiny"\nsource = "imdf"\nimdf = "m.geojson"\ncell_size_m = 0.5\n')
    (venue_dir / "m.geojson").write_text(json.dumps(imdf_doc()).replace('"Desk"', '"Front\\u2028desk"'))
    with pytest.raises(VenueError, match=r"pois\[\d\].name = 'Front\\u2028desk': line separator U\+2028"):
        pipeline.build_venue(venue_dir, tmp_path / "b", render="template")


def test_a_status_file_that_is_not_one_is_not_carried_into_the_next_generation(good, caplog):
    """The kiosks run status.js as a script: one that is not a status file (a script of
    anyone's) is not carried over, and the build says so; a good one is."""
    mini, out, want = good
    path = out / "mini" / "site" / status.PATH
    path.write_bytes(b"window.G2G_STATUS = {\"version\": 1, \"closed\": []}; document.title = 'pwned';")
    _edit(mini, 'title = "Mini Mall"', 'title = "Mini Mall 2"')
    with caplog.at_level("WARNING"):
        pipeline.build_venue(mini, out, render="template")
    assert path.read_bytes() == status.text([]) and b"pwned" not in path.read_bytes()
    assert [m for m in caplog.messages if "not carried over into the new generation, which has no closures" in m]
    status.update(out / "mini", close="lift", reason="Repairs")
    _edit(mini, 'title = "Mini Mall 2"', 'title = "Mini Mall 3"')
    pipeline.build_venue(mini, out, render="template")
    assert status.read(out / "mini" / "site", ["lift"]) == [{"portal": "lift", "reason": "Repairs"}]


# --- 6. self-repair -------------------------------------------------------------------------------

def _fifo(path):
    path.unlink()
    os.mkfifo(path)


DAMAGE = [
    ("report.json", lambda p: p.write_text("{not json")),
    ("report.json", lambda p: p.write_text("[]")),
    ("report.json", lambda p: p.write_text('{"bundle_key": 5}')),
    ("report.json", lambda p: (p.unlink(), p.mkdir())),
    ("report.json", _fifo),
    ("report.json", lambda p: p.open("r+b").truncate(200 * 2**20)),
    ("manifest.json", lambda p: p.write_text("{not json")),
    ("manifest.json", lambda p: p.write_text('{"site": []}')),
    ("manifest.json", lambda p: (p.unlink(), p.mkdir())),
]


@pytest.mark.parametrize("name, damage", DAMAGE, ids=[f"{d[0]}-{i}" for i, d in enumerate(DAMAGE)])
def test_a_damaged_report_or_manifest_is_noticed_and_the_venue_published_whole(good, caplog, deadline, name, damage):
    mini, out, want = good
    export = _export(out / "mini")
    status.update(out / "mini", close="lift", reason="Inspection")
    damage((out / "mini" / "current").resolve() / name)
    deadline(120)
    with caplog.at_level("WARNING"):
        r = pipeline.build_venue(mini, out, render="template")
    said = [m for m in caplog.messages if f"{name} is damaged" in m or "leads to no generation" in m]
    assert len(said) == 1 and "building the venue again and publishing it whole" in said[0], caplog.messages
    assert "\n" not in said[0] and r["stages"]["site"] == "run"
    assert _site(out / "mini") == {k: v for k, v in want.items() if k != status.PATH} and _export(out / "mini") == export
    assert status.read(out / "mini" / "site", ["lift"]) == [{"portal": "lift", "reason": "Inspection"}]
    caplog.clear()
    again = pipeline.build_venue(mini, out, render="template")
    assert {s for s, v in again["stages"].items() if v == "run"} == {"venue"} and not caplog.messages


@pytest.mark.parametrize("damage", ["garbage", "empty folder", "link", "other venue"])
def test_a_damaged_marker_is_written_again_saying_so(good, caplog, tmp_path, damage):
    mini, out, want = good
    marker = out / "mini" / generations.MARKER
    outside = tmp_path / "elsewhere.json"
    outside.write_text("the operator's own file")
    marker.unlink()
    if damage == "garbage":
        marker.write_bytes(b"\x00garbage")
    elif damage == "empty folder":
        marker.mkdir()
    elif damage == "link":
        marker.symlink_to(outside)
    else:
        marker.write_text(json.dumps({"tool": "g2g_build", "layout": 1, "venue": "orio"}))
    _edit(mini, 'title = "Mini Mall"', 'title = "Mini Mall 2"')
    with caplog.at_level("WARNING"):
        pipeline.build_venue(mini, out, render="template")
    assert [m for m in caplog.messages if "marker was damaged: written again" in m]
    assert generations.read_marker(out / "mini") == "mini" and not marker.is_symlink()
    assert outside.read_text() == "the operator's own file"
