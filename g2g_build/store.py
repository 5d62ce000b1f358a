"""All file I/O: venue text, images, HDF5, JSON, the site folder. Writes are atomic."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import cv2
import h5py
import numpy as np

from g2g_build.errors import VenueError


def read_text(path: Path) -> str:
    try:
        return Path(path).read_text("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise VenueError(f"{path}: cannot read: {exc.strerror if isinstance(exc, OSError) else exc}") from None


def read_gray(path: Path, field: str) -> np.ndarray:
    """A floor image as 8-bit grey; transparent pixels count as white (free)."""
    data = np.fromfile(str(path), np.uint8) if Path(path).is_file() else None
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data is not None and data.size else None
    if img is None:
        raise VenueError(f"{path}: {field}: not a readable image")
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / max(int(img.max()), 1))
    if img.ndim == 3 and img.shape[2] == 4:
        alpha = img[:, :, 3:4].astype(np.float32) / 255.0
        img = (img[:, :, :3] * alpha + 255 * (1 - alpha)).astype(np.uint8)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return img


def atomic_write(path: Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, obj, pretty: bool = False) -> None:
    """Atomic JSON; ``pretty`` for files people read (an indent makes json use its slow
    pure-Python encoder, so caches are written compact)."""
    text = json.dumps(obj, indent=1 if pretty else None, sort_keys=True, allow_nan=False,
                      separators=None if pretty else (",", ":"))
    atomic_write(path, text.encode())


def read_json(path: Path):
    return json.loads(Path(path).read_text("utf-8"))


def write_h5(path: Path, fill) -> None:
    """Write an HDF5 file through ``fill(h5py.File)`` to a temp name, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            fill(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_site(site_link: Path, files: dict[str, bytes]) -> Path:
    """Write the bundle into a fresh folder, then point ``site`` at it in one rename.

    ``site`` is a symbolic link to ``sites/<n>``; the previous folder is removed after the
    switch, so a kiosk serving ``site/`` sees the old bundle or the new one, never a mix.
    """
    root = site_link.parent / "sites"
    root.mkdir(parents=True, exist_ok=True)
    new = Path(tempfile.mkdtemp(dir=root, prefix="site-"))
    for rel, data in files.items():
        target = new / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    os.chmod(new, 0o755)
    old = site_link.resolve() if site_link.is_symlink() else None
    if site_link.exists() and not site_link.is_symlink():
        shutil.rmtree(site_link)
    tmp_link = site_link.parent / f".site-{os.getpid()}.lnk"
    tmp_link.unlink(missing_ok=True)
    os.symlink(os.path.relpath(new, site_link.parent), tmp_link)
    os.replace(tmp_link, site_link)
    for stale in root.iterdir():
        if stale != new and (old is None or stale == old or stale.name.startswith("site-")):
            shutil.rmtree(stale, ignore_errors=True)
    return new


def read_imdf(path: Path) -> list[dict]:
    """IMDF features from one GeoJSON FeatureCollection or an IMDF zip (unit.geojson, …).

    In a zip, a feature's type comes from its file's name when the feature does not say.
    """
    import zipfile
    path = Path(path)
    try:
        if zipfile.is_zipfile(path):
            features = []
            with zipfile.ZipFile(path) as z:
                for name in z.namelist():
                    if name.endswith(".geojson"):
                        kind = Path(name).stem
                        for f in json.loads(z.read(name)).get("features", []):
                            f.setdefault("feature_type", kind)
                            features.append(f)
            return features
        doc = json.loads(path.read_text("utf-8"))
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise VenueError(f"{path}: not a readable IMDF GeoJSON or zip: {exc}") from None
    if doc.get("type") != "FeatureCollection":
        raise VenueError(f"{path}: type = {doc.get('type')!r}: expected an IMDF FeatureCollection")
    return doc["features"]
