"""A build that stays resident: ``python -m g2g_build watch venues/<name>`` builds the venue,
then rebuilds it each time a file in its folder changes.

Each rebuild is ``pipeline.build_venue``, the same as ``build``: the same caches, the same
report and the same atomic publish, so the site it leaves equals a clean build's. What staying
resident saves what every new process pays again: the imports, numba's compiled kernels
loaded from its cache, the previous build's phrasebook read back (``changes.remember``), the
IMDF levels an edit left as they were (``imdf._level_cells``). Those are most of a one-floor
rebuild of a small venue. A rebuild that fails on bad input leaves the published bundle as it was and the watch
goes on: the operator fixes the file and saves again.

File events come from ``watchfiles`` (Rust ``notify``: inotify here, polling where there is
none). Changes that arrive while a build runs are gathered and start the next one.
"""

from __future__ import annotations

import queue
import threading
from pathlib import Path
from typing import Callable

from g2g_build.errors import G2GError


class Saves:
    """The venue folder's changed files, gathered by a thread from the moment this is made
    (so nothing saved during a build is missed); the build folder ``out`` is left out when it
    lies inside. A batch ends once the folder has been quiet for 50 ms."""

    def __init__(self, venue_dir: Path, out: Path, stop: threading.Event):
        import watchfiles
        self.root, self._batches = Path(venue_dir).resolve(), queue.Queue()
        ignore = watchfiles.DefaultFilter(ignore_paths=[str(Path(out).resolve())])
        ready = threading.Event()

        def run():
            for batch in watchfiles.watch(self.root, watch_filter=ignore, stop_event=stop, step=50,
                                          raise_interrupt=False, yield_on_timeout=True, rust_timeout=200):
                ready.set()
                if batch:
                    self._batches.put(batch)
            self._batches.put(None)
        threading.Thread(target=run, name="g2g-watch", daemon=True).start()
        ready.wait(2.0)                  # the first timeout: the watcher is in place

    def next(self) -> list[str] | None:
        """The files changed since the last call (relative paths, sorted), waiting for one;
        None once ``stop`` is set."""
        got, batch = set(), self._batches.get()
        while batch is not None:
            got |= batch
            if self._batches.empty():
                return sorted({self._relative(path) for _, path in got})
            batch = self._batches.get_nowait()            # what else came meanwhile
        return None

    def _relative(self, path: str) -> str:
        p = Path(path)
        return str(p.relative_to(self.root)) if p.is_relative_to(self.root) else str(p)


def watch(venue_dir: Path, build: Callable[[], dict], on_report: Callable[[dict, list[str]], None],
          on_error: Callable[[G2GError, list[str]], None], out: Path, stop: threading.Event) -> None:
    """Build once, then again after each batch of changes, until ``stop`` is set; after each
    build ``on_report(report, files)`` when it published, ``on_error(exc, files)`` when bad
    input stopped it (the published bundle stays)."""
    saves = Saves(venue_dir, out, stop)
    files = []
    while files is not None:
        try:
            report = build()
        except G2GError as exc:
            on_error(exc, files)
        else:
            on_report(report, files)
        files = saves.next()
