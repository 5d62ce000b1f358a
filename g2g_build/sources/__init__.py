"""Where venues come from: the venue folder (``venue``: venue.toml checked and parsed, with
``checker``, ``places``, ``zone_tables``, ``overrides`` and ``checks``; the floor-plan images
gridded by ``images``, and the POIs placed on the grids by ``placement``), the walking speeds
(``walking``), opening hours (``hours``), and for
the model formats one indoor model that every importer fills, and everything after it
written once.

- ``model``: the records (buildings, levels, spaces, openings, walls, walkways, connectors,
  POIs, links), in metres in a local plane;
- ``plane``: WGS84 -> that plane (pyproj);
- ``<format>.py`` (``FORMATS``): one reader per format, ``read(path, options) -> IndoorModel``,
  with the ``OPTIONS`` it takes from venue.toml's ``[import]`` table, and ``MAX_BYTES`` (a
  ``limits`` value: the most a file of it may hold, ``MAX_FILE_BYTES`` if it gives none); it
  reads each file with ``read_bytes`` (the build's ``Inputs``: read once, and the bytes the
  bundle key covers) and parses those bytes;
- ``raster``: a level -> walkable cells; ``cells``: where POIs, doors and stops stand;
- ``naming``: names, placeholders, made-up names and kinds;
- ``convert``: a model -> the floors, POIs and portals the build takes;
- ``read`` here: a format's model of a file, read once per version of the file.

A reader for a new format is a module ``g2g_build/sources/<format>.py`` with ``read`` and
``OPTIONS``, and a line in ``FORMATS``.

Rooms it may import: base, disk, text.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from g2g_build.errors import VenueError
from g2g_build.disk.inputs import Inputs, read_file
from g2g_build import limits

# venue.toml's source = "<format>", its file under the key of that name, and its reader
FORMATS = {"imdf": "g2g_build.sources.imdf", "osm": "g2g_build.sources.osm", "mlit": "g2g_build.sources.mlit"}
# [import] options of every format: (type, default, what it is)
OPTIONS = {"door_width_m": ((int, float), 0.9, "metres: the width of an opening that gives none")}
MAX_FILES = 200                           # in an archive folder
MAX_TREE_FILES = 12000                    # in a source folder and its subfolders (MLIT: layers x 5 files)


def reader(fmt: str):
    """The reader module of ``fmt`` (``FORMATS``)."""
    if fmt not in FORMATS:
        raise VenueError(f"source = {fmt!r}: expected one of 'images', {', '.join(map(repr, FORMATS))}")
    try:
        return importlib.import_module(FORMATS[fmt])
    except ModuleNotFoundError as exc:
        if exc.name != FORMATS[fmt]:
            raise
        raise VenueError(f"source = {fmt!r}: this version of the tool has no {fmt} reader") from None


def options_of(fmt: str) -> dict:
    """Every [import] option a format takes: the common ones and its reader's."""
    return {**OPTIONS, **getattr(reader(fmt), "OPTIONS", {})}


_models: dict = {}                        # (format, path, options) -> (version, IndoorModel): the last read
_reading: list = []                       # the build's inputs (``inputs.Inputs``) while a reader runs


def read_bytes(path: Path, limit: int, what: str = "") -> bytes:
    """A source file's bytes: the one function readers read a file with. Through the build's
    ``Inputs`` while ``read`` runs (each file read once, bounded, a regular file, its bytes
    the ones the bundle key covers), else ``inputs.read_file``."""
    if _reading:
        return _reading[-1].read(path, limit, what)
    return read_file(path, limit, what).data


def read(fmt: str, path: Path, options: dict, inputs=None):
    """The model of ``path`` (a file, or an archive folder), every file of it read through
    ``inputs`` (the build's; a fresh ``Inputs`` without one), parsed again only when the bytes
    of one changed (their sha256)."""
    path, inputs = Path(path), inputs if inputs is not None else Inputs()
    limit = getattr(reader(fmt), "MAX_BYTES", limits.MAX_IMDF_FOLDER_FILE_BYTES if path.is_dir() else
                    limits.MAX_FILE_BYTES)
    files = files_of(path, getattr(reader(fmt), "TREE", False))
    for p in files:
        inputs.read(p, limit, fmt)
    key = _key(fmt, path, options)
    version = tuple(inputs.sha(p) for p in files)
    if key not in _models or _models[key][0] != version:
        for other in [k for k in _models if k[:2] == key[:2] or len(_models) > 4]:
            del _models[other]
        _reading.append(inputs)
        try:
            _models[key] = version, reader(fmt).read(path, dict(options))
        finally:
            _reading.pop()
    return _models[key][1]


def last_read(fmt: str, path: Path, options: dict):
    """The model ``read`` made last of ``path`` (what the build parsed), or a new read."""
    key = _key(fmt, path, options)
    return _models[key][1] if key in _models else read(fmt, path, options)


def _key(fmt: str, path: Path, options: dict) -> tuple:
    return fmt, str(Path(path).resolve()), json.dumps(options, sort_keys=True, default=str)    # a bbox is a list


def files_of(path: Path, tree: bool = False) -> list[Path]:
    """The files of a source: itself, or an archive folder's files (``tree``: its subfolders'
    too, as an MLIT venue's per-terminal folders of Shapefiles)."""
    path = Path(path)
    if not path.is_dir():
        return [path]
    most = MAX_TREE_FILES if tree else MAX_FILES
    files = sorted(p for p in (path.rglob("*") if tree else path.iterdir()) if p.is_file())
    if len(files) > most:
        raise VenueError(f"{path}: {len(files)} files: a source folder holds at most {most}")
    return files
