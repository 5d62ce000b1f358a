"""GIS layer files (GeoJSON, Shapefile) as features in a known CRS: what an importer of a
folder of layers (MLIT) reads before it knows what the features mean.

A GeoJSON file states its CRS in its ``crs`` member (the ogr2ogr form,
``"urn:ogc:def:crs:EPSG::6677"``) or is WGS84 (RFC 7946); a Shapefile in its ``.prj``. A
file that states none takes ``crs`` from the caller (venue.toml ``[import] crs``); a
Shapefile without either is refused. Shapefiles are read with pyshp (pure Python), their
attributes in the ``.cpg``'s encoding, else UTF-8, else CP932 (Shift_JIS, as Japanese
open data often is), or the caller's ``encoding``.

Nothing here projects: ``to_plane`` does, once the importer has chosen its plane.
"""

from __future__ import annotations

import io
import json
import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyproj
import shapely
from shapely.geometry import shape
from shapely.geometry.base import BaseGeometry

from g2g_build import limits
from g2g_build.errors import VenueError
from g2g_build.sources import read_bytes

SUFFIXES = (".geojson", ".json", ".shp")
WGS84 = "EPSG:4326"


@dataclass(frozen=True, slots=True)
class Feature:
    props: dict
    geometry: BaseGeometry | None      # None: the feature has no geometry
    where: str                         # "NRT2_3_Space.geojson features[12] (id 5657aa…)"


@dataclass(frozen=True, slots=True)
class Layer:
    path: Path
    crs: pyproj.CRS
    features: tuple[Feature, ...]


def read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of ``path``, refused (exit 2) past ``limit`` bytes: through the build's
    ``Inputs`` (``sources.read_bytes``), so the bytes parsed are those the bundle key covers."""
    return read_bytes(path, limit, "layer file")


def read_layer(path: Path, crs: str = "", encoding: str = "", id_field: str = "id") -> Layer:
    """One layer file's features, in the file's own CRS.

    Parameters
    ----------
    path : a ``.geojson``/``.json`` FeatureCollection or a ``.shp`` (with its ``.dbf``)
    crs : the CRS of a file that states none ("EPSG:6677"); "" for none given
    encoding : a Shapefile's attribute encoding; "" to take the ``.cpg`` or guess
    id_field : the property that names a feature in messages

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "a.geojson"
    >>> _ = p.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature",'
    ...                  ' "properties": {"id": "x"}, "geometry": {"type": "Point", "coordinates": [1, 2]}}]}')
    >>> layer = read_layer(p)
    >>> layer.crs.to_string(), layer.features[0].geometry.wkt, layer.features[0].where
    ('EPSG:4326', 'POINT (1 2)', 'a.geojson features[0] (id x)')
    """
    path = Path(path)
    if path.suffix.lower() == ".shp":
        return _read_shapefile(path, crs, encoding, id_field)
    return _read_geojson(path, crs, id_field)


def _crs(path: Path, text: str, what: str) -> pyproj.CRS:
    try:
        return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError:
        raise VenueError(f"{path}: {what} {text[:80]!r} is not a CRS that pyproj knows") from None


def _where(path: Path, i: int, props: dict, id_field: str) -> str:
    fid = props.get(id_field)
    return f"{path.name} features[{i}]" + (f" ({id_field} {str(fid)[:40]})" if fid not in (None, "") else "")


def _geometry(path: Path, where: str, geom) -> BaseGeometry | None:
    if geom is None:
        return None
    try:
        g = shape(geom)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError, shapely.errors.GEOSException):
        raise VenueError(f"{path.parent}/{where}: geometry is not valid GeoJSON") from None
    if not g.is_empty and not np.isfinite(shapely.get_coordinates(g)).all():
        raise VenueError(f"{path.parent}/{where}: geometry has a coordinate that is not a finite number")
    return g


def _read_geojson(path: Path, crs: str, id_field: str) -> Layer:
    try:
        doc = json.loads(read_bounded(path, limits.MAX_LAYER_BYTES))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VenueError(f"{path}: not JSON ({exc})") from None
    feats = doc.get("features") if isinstance(doc, dict) else None
    if not isinstance(feats, list):
        raise VenueError(f"{path}: not a GeoJSON FeatureCollection (no 'features' list)")
    if len(feats) > limits.MAX_LAYER_FEATURES:
        raise VenueError(f"{path}: {len(feats):,} features, more than the {limits.MAX_LAYER_FEATURES:,} a layer may have")
    name = ((doc.get("crs") or {}).get("properties") or {}).get("name") if isinstance(doc.get("crs"), dict) else None
    layer_crs = _crs(path, name, "crs") if name else _crs(path, crs or WGS84, "[import] crs")
    out = []
    for i, f in enumerate(feats):
        if not isinstance(f, dict) or not isinstance(f.get("properties") or {}, dict):
            raise VenueError(f"{path} features[{i}]: not a GeoJSON Feature")
        props = f.get("properties") or {}
        where = _where(path, i, props, id_field)
        out.append(Feature(props, _geometry(path, where, f.get("geometry")), where))
    return Layer(path, layer_crs, tuple(out))


def _shapefile_parts(path: Path, crs: str, encoding: str) -> tuple[pyproj.CRS, str]:
    size = sum(p.stat().st_size for p in (path, path.with_suffix(".dbf")) if p.exists())
    if size > limits.MAX_LAYER_BYTES:
        raise VenueError(f"{path}: {size:,} bytes with its .dbf, more than the {limits.MAX_LAYER_BYTES:,} a layer may have")
    prj = next((p for p in (path.with_suffix(".prj"), path.with_suffix(".PRJ")) if p.exists()), None)
    if prj is not None:
        layer_crs = _crs(prj, read_bounded(prj, 1 << 16).decode("utf-8", "replace"), "projection")
    elif crs:
        layer_crs = _crs(path, crs, "[import] crs")
    else:
        raise VenueError(f"{path}: no .prj beside it, so its coordinates have no known CRS "
                         "(add the .prj, or give venue.toml [import] crs = \"EPSG:6677\")")
    cpg = path.with_suffix(".cpg")
    if not encoding and cpg.exists():
        encoding = read_bounded(cpg, 256).decode("ascii", "replace").strip()
    return layer_crs, encoding


def _shapefile_files(path: Path) -> dict:
    """The .shp, .shx and .dbf of a layer as pyshp takes them, read through ``read_bounded``."""
    parts = {"shp": path, "shx": path.with_suffix(".shx"), "dbf": path.with_suffix(".dbf")}
    parts = {k: next((q for q in (p, p.with_suffix(p.suffix.upper())) if q.exists()), p) for k, p in parts.items()}
    return {k: io.BytesIO(read_bounded(p, limits.MAX_LAYER_BYTES)) for k, p in parts.items() if p.exists() or k == "shp"}


def _read_shapefile(path: Path, crs: str, encoding: str, id_field: str) -> Layer:
    import shapefile                                    # pyshp
    layer_crs, encoding = _shapefile_parts(path, crs, encoding)
    for enc in ([encoding] if encoding else ["utf-8", "cp932"]):
        try:
            with shapefile.Reader(**_shapefile_files(path), encoding=enc) as sf:
                if len(sf) > limits.MAX_LAYER_FEATURES:
                    raise VenueError(f"{path}: {len(sf):,} features, more than the "
                                     f"{limits.MAX_LAYER_FEATURES:,} a layer may have")
                rows = [(rec.as_dict(), shp) for shp, rec in zip(sf.iterShapes(), sf.iterRecords())]
            break
        except UnicodeDecodeError:
            continue
        except LookupError:
            raise VenueError(f"{path}: encoding {enc!r} is not one Python knows") from None
        except (shapefile.ShapefileException, OSError, ValueError, struct.error) as exc:
            if not encoding and _undecodable(exc):
                continue                                # pyshp wraps the UnicodeDecodeError
            raise VenueError(f"{path}: not a readable Shapefile ({str(exc)[:200]})") from None
    else:
        raise VenueError(f"{path.with_suffix('.dbf')}: attributes are neither UTF-8 nor CP932 "
                         "(give venue.toml [import] encoding)")
    out = []
    for i, (props, shp) in enumerate(rows):
        where = _where(path, i, props, id_field)
        geo = None if shp.shapeType == 0 else shp.__geo_interface__
        out.append(Feature(props, _geometry(path, where, geo), where))
    return Layer(path, layer_crs, tuple(out))


def _undecodable(exc: BaseException) -> bool:
    while exc is not None:
        if isinstance(exc, UnicodeDecodeError) or "decode" in str(exc).lower():
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def to_plane(geom: BaseGeometry, transformer: pyproj.Transformer | None) -> BaseGeometry:
    """``geom`` in the plane of ``transformer`` (x, y in its axis order as always_xy gives
    it); ``geom`` itself when there is none (the file is in the plane already)."""
    if transformer is None or geom is None:
        return geom

    def move(xy):
        x, y = transformer.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([x, y])
    return shapely.transform(geom, move)


def local_plane(lon: float, lat: float) -> pyproj.CRS:
    """A transverse Mercator plane in metres centred on (lon, lat): lengths true to well
    under 0.1 % within a few km of the centre."""
    if not (math.isfinite(lon) and math.isfinite(lat) and -180 <= lon <= 180 and -85 <= lat <= 85):
        raise VenueError(f"({lon}, {lat}): not a longitude and latitude")
    return pyproj.CRS.from_proj4(f"+proj=tmerc +lat_0={lat:.6f} +lon_0={lon:.6f} +k=1 +x_0=0 +y_0=0 "
                                 "+ellps=GRS80 +units=m +no_defs")
