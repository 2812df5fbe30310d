"""Digital elevation models of the seafloor: readers, NoData handling, local-frame grid, queries.

Everything here is pure numpy/scipy (no Drake): the range sensors and SceneGraph tiles are built
on top of a :class:`LocalDem`, the seafloor resampled once onto a regular grid in the mission's
local tangent plane (true metres, through :class:`augdrake.geo.LocalFrame`, never Web-Mercator).

Conventions (environment.md section 7):

* inside, the seafloor is ``depth`` below the sea-surface datum, **positive down**, on nodes
  ``north[i]``, ``east[j]`` (ascending, constant spacing), array ``depth[i, j]``;
* NaN means "unknown bottom" (NoData that was too large to fill, or outside the source); no
  other sentinel ever survives a reader, so no mesh vertex or query can carry -9999 or 3e38;
* files name their sign (``positive`` attribute, variable name) or the config says ``z_positive``.

Readers: NetCDF (CF/COARDS/GMT and ocean-model grids such as GETM's ``latc``/``lonc``: lat/lon or
projected x/y, found by name or by their CF attributes or named in the config, 1-D or 2-D on a
regular lattice; NetCDF3 through scipy, NetCDF4 through the netCDF4 package), GeoTIFF (rasterio,
optional extra ``augdrake[geotiff]``), XYZ ASCII grids and NumPy ``.npz``/``.npy`` grids.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import check
from ..errors import InputError, read_input_text

# Sentinel magnitudes that real DEMs use for NoData (+-3.4e38, -9999, -32768, 32767 ...): nothing
# on Earth is 12 km above or below the sea surface.
SENTINEL_ABS_M = 12_000.0
_SENTINELS = (-9999.0, -32768.0, 32767.0, -99999.0)

MAX_RADIUS_M = 150_000.0
MAX_NODES = 60_000_000          # ~0.5 GB of float64: beyond that the user must choose
# The default local grid is never finer than the source by more than this factor. Resampling
# only interpolates, it adds no relief: the local grid needs a few nodes per source cell so its
# own bilinear surface (and the triangle mesh the sensors see) follows the source's bilinear
# surface where the two lattices do not line up (the kinks at source cell edges are smeared
# over one local cell, an error of about slope change x local spacing / 4: 1/16 of a source
# cell's relief at 4 nodes per cell). Finer than that costs memory and time quadratically for
# nothing: a 1 km ocean-model grid refined to the 10 m default of fine DEMs was 8074 x 6610
# nodes, 83 s and 4.9 GB for `scenario check`; at source / 4 it is 250 m.
MAX_DEFAULT_REFINEMENT = 4.0
FINEST_DEFAULT_M = 10.0         # finer sources (survey grids) are used at their own spacing
DEFAULT_DEM_RESOURCE = "woods_hole_buzzbay_9m.nc"
# Origin of the default scenario: the centre of the shipped Woods Hole grid.
DEFAULT_ORIGIN = (41.53, -70.675)


def default_dem_path() -> Path:
    """The DEM shipped with the package (Woods Hole / Buzzards Bay, 9 m, see data/README)."""
    return Path(str(resources.files("augdrake.environment") / "data" / DEFAULT_DEM_RESOURCE))


@dataclass
class DemConfig:
    """The ``bathymetry`` section of a scenario."""
    # DEM file; None = the shipped Woods Hole grid. Ignored when flat_depth_m is set.
    file: Path | None = None
    format: Literal["auto", "netcdf", "geotiff", "xyz", "npz"] = "auto"
    variable: str | None = None          # NetCDF variable; default: first of the usual names
    # NetCDF coordinate variables: longitude and latitude (or, with crs, projected x and y), e.g.
    # GETM's lonc / latc. None = found by name (lon/longitude, lat/latitude, x/y) or by CF
    # attributes (standard_name, units degrees_east/north, axis). 1-D, or 2-D on a regular grid.
    x_variable: str | None = None
    y_variable: str | None = None
    z_positive: Literal["up", "down"] | None = None   # None = from the file (attribute / name)
    crs: str | None = None               # CRS of projected x/y grids (e.g. "EPSG:32619")
    datum_offset_m: float = 0.0          # added to depth (chart datum -> sea-surface datum)
    # Local grid spacing; None = the source's, refined to 10 m for coarser sources but never by
    # more than MAX_DEFAULT_REFINEMENT (a 1 km grid -> 250 m), and at most tile_m / 4.
    resolution_m: float | None = field(default=None, metadata=check(gt=0.0))
    fill_max_cells: int = field(default=4, metadata=check(min=0))
    # Tiles (tiles.py)
    tile_m: float = field(default=1500.0, metadata=check(gt=0.0))
    overlap_m: float = field(default=50.0, metadata=check(min=0.0))
    keep_tiles: int = field(default=16, metadata=check(min=1))
    prefetch_m: float = field(default=300.0, metadata=check(min=0.0))
    pin_margin_m: float = field(default=100.0, metadata=check(min=0.0))
    update_period_s: float = field(default=1.0, metadata=check(gt=0.0))
    chunk_m: float = field(default=375.0, metadata=check(gt=0.0))   # render chunk (tile / k)
    cache_dir: Path | None = None        # None = ~/.cache/augdrake/tiles
    # Flat analytic bottom instead of a file (tests, deep-water scenarios).
    flat_depth_m: float | None = field(default=None, metadata=check(gt=0.0))
    # When the DEM does not cover the mission area: error (default) or this flat depth + warning.
    fallback_depth_m: float | None = field(default=None, metadata=check(gt=0.0))
    # Only the source within this distance of the mission's points (start positions and
    # waypoints, their bounding box) is read, so a regional or global DEM needs no cropping by
    # hand; the window never reaches past MAX_RADIUS_M from the origin.
    window_margin_m: float = field(default=25_000.0, metadata=check(gt=0.0))

    def validate(self):
        if (self.x_variable is None) != (self.y_variable is None):
            raise InputError("name both coordinate variables, x_variable and y_variable",
                             field="x_variable" if self.x_variable is None else "y_variable")
        if self.overlap_m * 2 >= self.tile_m:
            raise InputError("overlap_m must be less than half of tile_m", field="overlap_m")
        if self.resolution_m is not None and self.resolution_m > self.tile_m / 4:
            raise InputError("resolution_m must be at most tile_m / 4", field="resolution_m")


# --------------------------------------------------------------------------------------------
# Source grids (as read, before projection)


@dataclass
class SourceGrid:
    """A DEM as read: node coordinates and depth (positive down, NaN = NoData)."""
    x: np.ndarray            # lon (deg) or projected x (m), ascending
    y: np.ndarray            # lat (deg) or projected y (m), ascending
    depth: np.ndarray        # [len(y), len(x)], positive down
    geographic: bool         # True: x=lon, y=lat in WGS84 degrees
    crs: str | None = None   # projected grids: their CRS
    source: str = ""
    checksum: str = ""


def _sha1(path: Path) -> str:
    """A fingerprint of the file: SHA-1 of its bytes, or for files over 64 MB (regional and
    global DEMs, read through a window) of its size and first and last megabyte, so opening a
    10 GB grid does not cost a minute of hashing."""
    h = hashlib.sha1()
    size = path.stat().st_size
    with open(path, "rb") as f:
        if size > 64 << 20:
            h.update(str(size).encode())
            h.update(f.read(1 << 20))
            f.seek(size - (1 << 20))
            h.update(f.read(1 << 20))
        else:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()


def mask_nodata(z: np.ndarray, nodata=None) -> np.ndarray:
    """Float64 copy of z with every NoData form (declared value, NaN, sentinels) set to NaN."""
    z = np.array(z, dtype=np.float64)
    bad = ~np.isfinite(z) | (np.abs(z) > SENTINEL_ABS_M)
    if nodata is not None and np.isfinite(nodata):
        bad |= np.isclose(z, float(nodata), rtol=0, atol=1e-6 * max(1.0, abs(float(nodata))))
    for s in _SENTINELS:
        bad |= z == s
    z[bad] = np.nan
    return z


def fill_small_holes(z: np.ndarray, max_cells: int) -> np.ndarray:
    """Fill NaN holes of at most ``max_cells`` nodes by inverse-distance weighting of the valid
    nodes around them; larger holes (and holes touching the border, which may be the edge of the
    data rather than a hole) stay NaN = unknown bottom."""
    if max_cells <= 0 or not np.isnan(z).any():
        return z
    from scipy import ndimage
    labels, n = ndimage.label(np.isnan(z))
    if n == 0:
        return z
    out = z.copy()
    sizes = ndimage.sum_labels(np.ones_like(z), labels, index=np.arange(1, n + 1))
    slices = ndimage.find_objects(labels)
    H, W = z.shape
    for k, (sl, size) in enumerate(zip(slices, sizes), start=1):
        if size > max_cells:
            continue
        r0, r1, c0, c1 = sl[0].start, sl[0].stop, sl[1].start, sl[1].stop
        if r0 == 0 or c0 == 0 or r1 == H or c1 == W:
            continue
        pad = 2
        R0, R1, C0, C1 = max(r0 - pad, 0), min(r1 + pad, H), max(c0 - pad, 0), min(c1 + pad, W)
        win = z[R0:R1, C0:C1]
        rr, cc = np.mgrid[R0:R1, C0:C1]
        valid = np.isfinite(win)
        holes = np.argwhere(labels[R0:R1, C0:C1] == k)
        for (a, b) in holes:
            d2 = (rr[valid] - (a + R0)) ** 2 + (cc[valid] - (b + C0)) ** 2
            w = 1.0 / d2
            out[a + R0, b + C0] = np.sum(w * win[valid]) / np.sum(w)
    return out


def _sign_from(name: str, attrs: dict, z_positive: str | None, path: str) -> float:
    if z_positive is not None:
        return 1.0 if z_positive == "down" else -1.0
    pos = attrs.get("positive")
    if isinstance(pos, bytes):
        pos = pos.decode()
    if isinstance(pos, str) and pos.strip().lower() in ("up", "down"):
        return 1.0 if pos.strip().lower() == "down" else -1.0
    if attrs.get("standard_name") in _CF_DEPTH:
        return 1.0
    if attrs.get("standard_name") in _CF_HEIGHT:
        return -1.0
    lname = name.lower()
    if lname in ("depth", "bathymetry_depth", "h"):
        return 1.0
    if lname in ("elevation", "z", "band1", "topo", "height", "altitude", "elev"):
        return -1.0
    raise InputError(f"cannot tell the sign of variable '{name}': set bathymetry.z_positive",
                     file=path, field="z_positive")


_ZNAMES = ("elevation", "z", "Band1", "depth", "topo", "bathymetry", "height", "elev", "h")
_LAT = ("lat", "latitude", "y_lat")
_LON = ("lon", "longitude", "x_lon")
# CF conventions section 4.1 (latitude/longitude coordinates: units, standard_name, axis) and
# 4.4 / appendix A (projection_x/y_coordinate); the unit spellings are the ones CF lists.
_CF_LAT_UNITS = ("degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn")
_CF_LON_UNITS = ("degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese")
# CF standard names of the seafloor that carry their sign (standard name table).
_CF_DEPTH = ("sea_floor_depth_below_sea_surface", "sea_floor_depth_below_geoid",
             "sea_floor_depth_below_mean_sea_level", "sea_floor_depth_below_reference_ellipsoid")
_CF_HEIGHT = ("altitude", "surface_altitude", "height_above_mean_sea_level",
              "height_above_reference_ellipsoid", "height_above_geoid", "bedrock_altitude")


def _attr(v, key):
    a = getattr(v, "_attributes", None)
    if a is None:  # netCDF4 variable
        return getattr(v, key, None) if key in v.ncattrs() else None
    return a.get(key)


def _text_attr(v, key) -> str:
    a = _attr(v, key)
    if isinstance(a, bytes):
        a = a.decode(errors="replace")
    return a.strip().lower() if isinstance(a, str) else ""


def _cf_role(v) -> str | None:
    """'lat', 'lon', 'x' or 'y' from a variable's CF attributes (None: not a coordinate)."""
    if len(getattr(v, "shape", ())) not in (1, 2):
        return None
    sn, units, axis = _text_attr(v, "standard_name"), _text_attr(v, "units"), \
        _text_attr(v, "axis")
    degrees = units in ("degrees", "degree")      # plain degrees: the axis says which
    if sn in ("latitude", "grid_latitude") or units in _CF_LAT_UNITS or (degrees and axis == "y"):
        return "lat"
    if sn in ("longitude", "grid_longitude") or units in _CF_LON_UNITS or (degrees and axis == "x"):
        return "lon"
    if sn == "projection_y_coordinate" or (axis == "y" and units in ("m", "metre", "meter")):
        return "y"
    if sn == "projection_x_coordinate" or (axis == "x" and units in ("m", "metre", "meter")):
        return "x"
    return None


def _coordinate_names(variables, cfg_x, cfg_y, crs, path, z_dims=()) -> tuple[str, str, bool]:
    """(x variable, y variable, geographic): named in the config, else by the usual names, else
    by CF attributes, preferring coordinates on the depth variable's own dimensions ``z_dims``
    (GETM files also carry cell-corner latx/lonx, one node larger)."""
    if cfg_x is not None or cfg_y is not None:
        if cfg_x is None or cfg_y is None:
            raise InputError("name both coordinate variables, x_variable and y_variable",
                             field="bathymetry.x_variable")
        for key, name in (("x_variable", cfg_x), ("y_variable", cfg_y)):
            if name not in variables:
                # no file: the caller locates it at the scenario line that named it
                raise InputError(f"'{name}' is not a variable of {Path(path).name} (it has "
                                 f"{', '.join(sorted(variables))})", field=f"bathymetry.{key}")
        roles = {_cf_role(variables[cfg_x]), _cf_role(variables[cfg_y])}
        geographic = crs is None and not roles & {"x", "y"}
        if crs is None and not geographic:
            raise InputError("projected x/y coordinates (metres): set bathymetry.crs",
                             file=str(path), field="crs")
        return cfg_x, cfg_y, geographic
    names = {k.lower(): k for k in variables}
    lat = next((names[n] for n in _LAT if n in names), None)
    lon = next((names[n] for n in _LON if n in names), None)
    if lat is None or lon is None:
        def off_z(k):
            return not set(getattr(variables[k], "dimensions", ())) <= set(z_dims)

        roles = {}
        for k in sorted(variables, key=off_z):
            roles.setdefault(_cf_role(variables[k]), k)
        lat, lon = lat or roles.get("lat"), lon or roles.get("lon")
        if lat is None or lon is None:
            y, x = names.get("y") or roles.get("y"), names.get("x") or roles.get("x")
            if x is None or y is None:
                raise InputError("no lat/lon or x/y coordinate variables (by name or CF "
                                 "standard_name/units/axis): name them with bathymetry."
                                 "x_variable and y_variable", file=str(path))
            if crs is None:
                raise InputError("projected x/y grid: set bathymetry.crs (e.g. EPSG:32619)",
                                 file=str(path), field="crs")
            return x, y, False
    return lon, lat, True


def _axis(v, along: int, name: str, path) -> tuple[np.ndarray, str | None]:
    """A coordinate variable as 1-D values and the dimension they run along. 2-D coordinates
    (ocean-model files store lon/lat on every node) must be constant across one axis, i.e. a
    regular grid (a curvilinear grid would need scattered interpolation); ``along`` is the axis
    tried first (1 for x, which usually runs along columns, 0 for y)."""
    c = np.array(v[:], dtype=np.float64)
    dims = tuple(getattr(v, "dimensions", ()))
    if c.ndim == 1:
        return c, (dims[0] if dims else None)
    if c.ndim != 2:
        raise InputError(f"coordinate '{name}' must be 1-D or 2-D, has shape {c.shape}",
                         file=str(path))
    # float32 coordinates (common in model output) round at ~1e-7 of their magnitude
    dtype = np.dtype(getattr(v, "dtype", np.float64))
    rounding = 8 * np.finfo(dtype if dtype.kind == "f" else np.float64).eps * np.abs(c).max()
    for ax in (along, 1 - along):
        line = c[0, :] if ax == 1 else c[:, 0]
        step = np.abs(np.diff(line))
        spread = np.ptp(c, axis=1 - ax)      # variation across the other axis
        if step.size and step.min() > 0 and spread.max() <= max(1e-3 * step.min(), rounding):
            return line, (dims[ax] if len(dims) == 2 else None)
    raise InputError(f"2-D coordinate '{name}' varies along both grid axes (a curvilinear "
                     "grid): regrid the DEM onto a regular lon/lat or x/y grid first",
                     file=str(path))


@dataclass(frozen=True)
class Window:
    """The part of a source grid to read: x and y bounds in the source's own coordinates
    (lon/lat degrees for geographic grids, CRS metres for projected ones)."""
    x_lo: float
    x_hi: float
    y_lo: float
    y_hi: float

    def indices(self, x: np.ndarray, y: np.ndarray, path) -> tuple[slice, slice]:
        """(row slice over y, column slice over x) of the nodes inside, one node padded on
        every side (so bilinear interpolation at the window's edge still has its cell)."""
        lo, hi = self.x_lo, self.x_hi
        if np.nanmax(x) > 180.0 and hi < 0.0:      # 0..360 E longitudes
            lo, hi = lo + 360.0, hi + 360.0
        cols = _padded_range(x, lo, hi)
        rows = _padded_range(y, self.y_lo, self.y_hi)
        if cols is None or rows is None:
            raise InputError(f"DEM does not cover the mission area (x {self.x_lo:.4f}.."
                             f"{self.x_hi:.4f}, y {self.y_lo:.4f}..{self.y_hi:.4f} in the file's "
                             "coordinates)", file=str(path))
        return rows, cols


def _padded_range(c: np.ndarray, lo: float, hi: float) -> slice | None:
    inside = np.flatnonzero((c >= lo) & (c <= hi))
    if len(inside) == 0:
        # a window narrower than one cell: the two nodes around it
        k = int(np.searchsorted(np.sort(c), lo))
        if not (0 < k < len(c)) or not (min(c[0], c[-1]) <= lo <= max(c[0], c[-1])):
            return None
        order = np.argsort(c)
        inside = np.sort(order[[k - 1, k]])
    return slice(max(int(inside[0]) - 1, 0), min(int(inside[-1]) + 2, len(c)))


def mission_window(frame, points_ne, margin_m: float, geographic: bool,
                   crs: str | None = None) -> Window:
    """The source-coordinate bounds of the local rectangle around ``points_ne`` (their bounding
    box plus ``margin_m``, clipped to MAX_RADIUS_M around the origin). The rectangle's edges are
    sampled densely because straight local edges are curves in lon/lat or a UTM grid."""
    pts = np.atleast_2d(np.asarray(points_ne, float))
    n_lo, n_hi = (max(float(pts[:, 0].min()) - margin_m, -MAX_RADIUS_M),
                  min(float(pts[:, 0].max()) + margin_m, MAX_RADIUS_M))
    e_lo, e_hi = (max(float(pts[:, 1].min()) - margin_m, -MAX_RADIUS_M),
                  min(float(pts[:, 1].max()) + margin_m, MAX_RADIUS_M))
    t = np.linspace(0.0, 1.0, 129)
    bn = np.concatenate([n_lo + (n_hi - n_lo) * t, np.full_like(t, n_hi),
                         n_hi - (n_hi - n_lo) * t, np.full_like(t, n_lo)])
    be = np.concatenate([np.full_like(t, e_lo), e_lo + (e_hi - e_lo) * t,
                         np.full_like(t, e_hi), e_hi - (e_hi - e_lo) * t])
    lat, lon = frame.to_latlon(bn, be)
    if geographic:
        x, y = np.asarray(lon), np.asarray(lat)
    else:
        from pyproj import Transformer
        x, y = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon, lat)
    return Window(float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y)))


def read_netcdf(path: str | Path, *, variable: str | None = None, z_positive: str | None = None,
                crs: str | None = None, window=None, x_variable: str | None = None,
                y_variable: str | None = None) -> SourceGrid:
    """Read a gridded DEM from NetCDF (classic through scipy, NetCDF4/HDF5 through netCDF4).

    ``window``: a function (geographic, crs) -> :class:`Window`; only those nodes of the
    elevation variable are read (memory-mapped for classic files), so a DEM far larger than
    memory can serve a small mission."""
    path = Path(path)
    try:
        head = path.open("rb").read(8)
    except OSError as e:
        raise InputError(f"cannot read DEM ({e.strerror})", file=str(path)) from None
    if head[:3] == b"CDF":
        from scipy.io import netcdf_file
        try:
            # mmap: only the window's pages are read (without it scipy reads every variable)
            ds = netcdf_file(str(path), "r", mmap=window is not None, maskandscale=False)
        except Exception as e:  # scipy raises TypeError/ValueError on truncated files
            raise InputError(f"corrupt NetCDF file ({e})", file=str(path)) from None
        variables = ds.variables
    elif head[:4] == b"\x89HDF":
        try:
            import netCDF4
        except ImportError:
            raise InputError("NetCDF4/HDF5 DEM needs the netCDF4 package (pip install netCDF4)",
                             file=str(path)) from None
        try:
            ds = netCDF4.Dataset(str(path))
        except OSError as e:
            raise InputError(f"corrupt NetCDF4 file ({e})", file=str(path)) from None
        ds.set_auto_maskandscale(False)
        variables = ds.variables
    else:
        raise InputError("not a NetCDF file (bad magic number)", file=str(path))
    try:
        names = {k.lower(): k for k in variables}
        if variable is None:
            variable = next((names[n.lower()] for n in _ZNAMES if n.lower() in names), None)
            if variable is None:
                raise InputError(f"no elevation/depth variable among {sorted(variables)}: set "
                                 "bathymetry.variable", file=str(path), field="variable")
        elif variable not in variables:
            raise InputError(f"'{variable}' is not a variable of {path.name} (it has "
                             f"{', '.join(sorted(variables))})", field="bathymetry.variable")
        v = variables[variable]
        lon, lat, geographic = _coordinate_names(variables, x_variable, y_variable, crs, path,
                                                 tuple(getattr(v, "dimensions", ())))
        if len(v.shape) != 2:
            raise InputError(f"variable '{variable}' must be 2-D, has shape {v.shape}",
                             file=str(path), field="variable")
        dims = tuple(getattr(v, "dimensions", ()))
        x, x_dim = _axis(variables[lon], 1, lon, path)
        y, _ = _axis(variables[lat], 0, lat, path)
        x_first = bool(dims) and x_dim is not None and dims[0] == x_dim
        if window is None:
            z = np.array(v[:], dtype=np.float64)
        else:
            rows, cols = window(geographic, crs).indices(x, y, path)
            z = np.array(v[cols, rows] if x_first else v[rows, cols], dtype=np.float64)
            x, y = x[cols], y[rows]
        if x_first:
            z = z.T
        fill = _attr(v, "_FillValue")
        if fill is None:
            fill = _attr(v, "missing_value")
        raw_bad = None
        if fill is not None:
            raw_bad = np.isclose(z, float(np.asarray(fill).ravel()[0]))
        scale, offset = _attr(v, "scale_factor"), _attr(v, "add_offset")
        if scale is not None:
            z = z * float(np.asarray(scale).ravel()[0])
        if offset is not None:
            z = z + float(np.asarray(offset).ravel()[0])
        if raw_bad is not None:
            z[raw_bad] = np.nan
        attrs = {"positive": _attr(v, "positive"), "standard_name": _text_attr(v, "standard_name")}
        sign = _sign_from(variable, attrs, z_positive, str(path)) * \
            _length_scale(_text_attr(v, "units"), variable, str(path))
    except InputError as e:
        # the frames of a helper that raised hold the file's variables: drop them before closing
        raise e.with_traceback(None) from None
    finally:
        v = variables = None       # no array may still map the file when it closes
        ds.close()
    return _finish(x, y, sign * mask_nodata(z), geographic, crs, path)


# A depth variable's units attribute -> metres. CF/UDUNITS spellings of the units DEMs come in.
_LENGTH_UNITS = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
                 "cm": 0.01, "centimeter": 0.01, "centimeters": 0.01, "dm": 0.1,
                 "decimeter": 0.1, "decimeters": 0.1, "mm": 0.001, "ft": 0.3048, "feet": 0.3048,
                 "foot": 0.3048, "us_survey_foot": 1200.0 / 3937.0, "fathom": 1.8288,
                 "fathoms": 1.8288}


def _length_scale(units: str | None, name: str, path: str) -> float:
    if not units:
        return 1.0
    scale = _LENGTH_UNITS.get(units.strip().lower())
    if scale is None:
        raise InputError(f"variable '{name}' has units {units!r}, not a length (m, cm, ft, "
                         "...)", file=path, field="variable")
    return scale


def _finish(x, y, depth, geographic, crs, path) -> SourceGrid:
    path = Path(path)
    if x.ndim != 1 or y.ndim != 1 or depth.shape != (len(y), len(x)):
        raise InputError(f"grid shape mismatch: x {x.shape}, y {y.shape}, z {depth.shape}",
                         file=str(path))
    if len(x) < 2 or len(y) < 2:
        raise InputError("empty DEM (fewer than 2 x 2 nodes)", file=str(path))
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InputError("DEM coordinates contain NaN/Inf", file=str(path))
    if x[0] > x[-1]:
        x, depth = x[::-1], depth[:, ::-1]
    if y[0] > y[-1]:
        y, depth = y[::-1], depth[::-1, :]
    for name, c in (("x/lon", x), ("y/lat", y)):
        d = np.diff(c)
        if np.any(d <= 0) or np.ptp(d) > 1e-3 * abs(d.mean()):
            raise InputError(f"DEM {name} coordinates are not evenly spaced and monotonic",
                             file=str(path))
    if not np.isfinite(depth).any():
        raise InputError(f"DEM has no valid data (all NoData; values beyond "
                         f"{SENTINEL_ABS_M / 1000:g} km count as NoData: a DEM in cm or dm?)",
                         file=str(path))
    if geographic and (y[0] < -90 or y[-1] > 90):
        raise InputError("latitudes outside [-90, 90]", file=str(path))
    return SourceGrid(x=x, y=y, depth=depth, geographic=geographic, crs=crs, source=str(path),
                      checksum=_sha1(path))


def read_geotiff(path: str | Path, *, z_positive: str | None = None, window=None) -> SourceGrid:
    """Read a GeoTIFF DEM with rasterio (optional dependency: ``pip install augdrake[geotiff]``).

    Pixel-is-area rasters give the value at the pixel centre, so node coordinates are the pixel
    centres (half-cell shift from the geotransform origin); pixel-is-point rasters sit on the
    transform's corner coordinates.
    """
    try:
        import rasterio
    except ImportError:
        raise InputError("GeoTIFF DEMs need rasterio: pip install 'augdrake[geotiff]'",
                         file=str(path)) from None
    try:
        with rasterio.open(str(path)) as ds:
            T = ds.transform
            nodata = ds.nodata
            crs = ds.crs
            point = (ds.tags().get("AREA_OR_POINT", "Area").lower() == "point")
            if abs(T.b) > 0 or abs(T.d) > 0:
                raise InputError("rotated GeoTIFF geotransforms are not supported",
                                 file=str(path))
            if crs is None:
                raise InputError("GeoTIFF has no CRS", file=str(path))
            geographic = bool(crs.is_geographic)
            half = 0.0 if point else 0.5
            x = T.c + T.a * (np.arange(ds.width) + half)
            y = T.f + T.e * (np.arange(ds.height) + half)
            if window is None:
                z = ds.read(1).astype(np.float64)
            else:
                from rasterio.windows import Window as RasterWindow
                rows, cols = window(geographic, None if geographic else crs.to_string()
                                    ).indices(x, y, path)
                z = ds.read(1, window=RasterWindow(cols.start, rows.start,
                                                   cols.stop - cols.start,
                                                   rows.stop - rows.start)).astype(np.float64)
                x, y = x[cols], y[rows]
    except rasterio.errors.RasterioIOError as e:
        raise InputError(f"cannot read GeoTIFF ({e})", file=str(path)) from None
    sign = 1.0 if z_positive == "down" else -1.0   # GeoTIFF DEMs are elevations by convention
    return _finish(x, y, sign * mask_nodata(z, nodata), geographic,
                   None if geographic else crs.to_string(), path)


def read_xyz(path: str | Path, *, z_positive: str | None = None, geographic: bool | None = None,
             crs: str | None = None) -> SourceGrid:
    """Read an XYZ ASCII grid (``x y z`` or ``lon lat z`` per line, whitespace or comma, on a
    complete regular lattice in any row order). Scattered soundings must be gridded offline."""
    path = Path(path)
    text = read_input_text(path)
    rows = []
    for ln, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        if len(parts) != 3:
            raise InputError(f"expected 3 columns x y z, got {len(parts)}", file=str(path), line=ln)
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise InputError(f"not a number in '{s}'", file=str(path), line=ln) from None
    if len(rows) < 4:
        raise InputError("empty DEM (fewer than 4 points)", file=str(path))
    a = np.array(rows)
    xs, xi = np.unique(a[:, 0], return_inverse=True)
    ys, yi = np.unique(a[:, 1], return_inverse=True)
    if len(xs) * len(ys) != len(a):
        raise InputError(f"XYZ points are not a complete grid ({len(xs)} x {len(ys)} != "
                         f"{len(a)} points; grid scattered soundings offline)", file=str(path))
    z = np.full((len(ys), len(xs)), np.nan)
    z[yi, xi] = a[:, 2]
    if geographic is None:
        geographic = crs is None
    if z_positive is None:
        raise InputError("XYZ files carry no sign: set bathymetry.z_positive", file=str(path),
                         field="z_positive")
    sign = 1.0 if z_positive == "down" else -1.0
    return _finish(xs, ys, sign * mask_nodata(z), geographic, crs, path)


def read_npz(path: str | Path, *, z_positive: str | None = None, crs: str | None = None) -> SourceGrid:
    """Read a NumPy grid: ``.npz`` with (``lon``, ``lat``) or (``x``, ``y``) and one of
    ``elevation`` / ``depth`` / ``z`` / ``topo`` [len(y), len(x)]."""
    path = Path(path)
    try:
        d = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read NumPy DEM ({e})", file=str(path)) from None
    keys = {k.lower(): k for k in d.files}
    if "lon" in keys and "lat" in keys:
        x, y, geographic = d[keys["lon"]], d[keys["lat"]], True
    elif "longitude" in keys and "latitude" in keys:
        x, y, geographic = d[keys["longitude"]], d[keys["latitude"]], True
    elif "x" in keys and "y" in keys:
        x, y, geographic = d[keys["x"]], d[keys["y"]], False
        if crs is None:
            raise InputError("projected x/y grid: set bathymetry.crs", file=str(path), field="crs")
    else:
        raise InputError(f"need lon/lat or x/y arrays, found {d.files}", file=str(path))
    zname = next((keys[n] for n in ("elevation", "depth", "z", "topo") if n in keys), None)
    if zname is None:
        raise InputError(f"need an elevation/depth/z/topo array, found {d.files}", file=str(path))
    sign = _sign_from(zname, {}, z_positive, str(path))
    x, y = np.asarray(x, float), np.asarray(y, float)
    if geographic and x.ndim == 1 and np.all(x > 180):
        x = x - 360.0    # 0..360 E longitudes
    return _finish(x, y, sign * mask_nodata(d[zname]), geographic, crs, path)


def _cropped(src: SourceGrid, window) -> SourceGrid:
    """A source grid read whole (XYZ and NumPy files), cut to the window."""
    rows, cols = window(src.geographic, src.crs).indices(src.x, src.y, src.source)
    if not np.isfinite(src.depth[rows, cols]).any():
        raise InputError("DEM has no valid data in the mission area (all NoData)",
                         file=src.source)
    return SourceGrid(src.x[cols], src.y[rows], src.depth[rows, cols], src.geographic, src.crs,
                      src.source, src.checksum)


def read_source(cfg: DemConfig, window=None) -> SourceGrid:
    """The configured DEM file as a SourceGrid; ``window``: a function (geographic, crs) ->
    :class:`Window` bounding what is read (e.g. :func:`mission_window`)."""
    path = Path(cfg.file) if cfg.file is not None else default_dem_path()
    if not path.exists():
        raise InputError("DEM file not found", file=str(path), field="bathymetry.file")
    fmt = cfg.format
    if fmt == "auto":
        suf = path.suffix.lower()
        fmt = {".nc": "netcdf", ".grd": "netcdf", ".nc4": "netcdf", ".cdf": "netcdf",
               ".tif": "geotiff", ".tiff": "geotiff", ".xyz": "xyz", ".txt": "xyz",
               ".npz": "npz"}.get(suf)
        if fmt is None:
            raise InputError(f"cannot tell the DEM format from '{suf}': set bathymetry.format",
                             file=str(path), field="format")
    if fmt == "netcdf":
        return read_netcdf(path, variable=cfg.variable, z_positive=cfg.z_positive, crs=cfg.crs,
                           window=window, x_variable=cfg.x_variable, y_variable=cfg.y_variable)
    if fmt == "geotiff":
        return read_geotiff(path, z_positive=cfg.z_positive, window=window)
    if fmt == "xyz":
        src = read_xyz(path, z_positive=cfg.z_positive, crs=cfg.crs)
    else:
        src = read_npz(path, z_positive=cfg.z_positive, crs=cfg.crs)
    return src if window is None else _cropped(src, window)


# --------------------------------------------------------------------------------------------
# The DEM in the local frame


@dataclass(frozen=True)
class LocalDem:
    """The seafloor on a regular grid in the local NED tangent plane.

    ``depth[i, j]`` is the depth (m, positive down, NaN = unknown bottom) at ``north0 + i*res``,
    ``east0 + j*res``. Immutable once built (the arrays are write-protected) so a query can never
    see a half-updated grid.
    """
    north0: float
    east0: float
    res: float
    depth: np.ndarray
    source: str = ""
    checksum: str = ""

    def __post_init__(self):
        self.depth.setflags(write=False)

    @property
    def shape(self):
        return self.depth.shape

    @property
    def north_max(self):
        return self.north0 + (self.depth.shape[0] - 1) * self.res

    @property
    def east_max(self):
        return self.east0 + (self.depth.shape[1] - 1) * self.res

    @property
    def north(self):
        return self.north0 + self.res * np.arange(self.depth.shape[0])

    @property
    def east(self):
        return self.east0 + self.res * np.arange(self.depth.shape[1])

    def depth_at(self, n, e):
        """Bilinear depth at (n, e) (m, + down); NaN outside the grid or over unknown bottom."""
        n = np.asarray(n, float)
        e = np.asarray(e, float)
        fi = (n - self.north0) / self.res
        fj = (e - self.east0) / self.res
        H, W = self.depth.shape
        inside = (fi >= 0) & (fi <= H - 1) & (fj >= 0) & (fj <= W - 1)
        i0 = np.clip(np.floor(fi).astype(np.intp), 0, H - 2)
        j0 = np.clip(np.floor(fj).astype(np.intp), 0, W - 2)
        a = fi - i0
        b = fj - j0
        D = self.depth
        z = ((1 - a) * ((1 - b) * D[i0, j0] + b * D[i0, j0 + 1])
             + a * ((1 - b) * D[i0 + 1, j0] + b * D[i0 + 1, j0 + 1]))
        return np.where(inside, z, np.nan)

    def depth_at_point(self, n: float, e: float) -> float:
        """:meth:`depth_at` of one point in Python floats: the same operations in the same
        order, so bit for bit the same value, in ~2 us instead of ~30 us of numpy calls on
        scalars (the seafloor under each vehicle is looked up every 4 s of a run)."""
        fi = (n - self.north0) / self.res
        fj = (e - self.east0) / self.res
        H, W = self.depth.shape
        if not (fi >= 0 and fi <= H - 1 and fj >= 0 and fj <= W - 1):
            return math.nan
        i0 = min(max(math.floor(fi), 0), H - 2)
        j0 = min(max(math.floor(fj), 0), W - 2)
        a = fi - i0
        b = fj - j0
        item = self.depth.item
        return ((1 - a) * ((1 - b) * item(i0, j0) + b * item(i0, j0 + 1))
                + a * ((1 - b) * item(i0 + 1, j0) + b * item(i0 + 1, j0 + 1)))

    def normal_at(self, n, e):
        """Unit seafloor normal pointing up into the water, in NED (n, e, d) (from the gradient)."""
        h = 0.5 * self.res
        dzdn = (self.depth_at(np.add(n, h), e) - self.depth_at(np.subtract(n, h), e)) / (2 * h)
        dzde = (self.depth_at(n, np.add(e, h)) - self.depth_at(n, np.subtract(e, h))) / (2 * h)
        v = np.stack([dzdn, dzde, -np.ones_like(dzdn)], axis=-1)
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    def covers(self, n, e, radius: float = 0.0) -> bool:
        return bool(self.north0 <= n - radius and n + radius <= self.north_max
                    and self.east0 <= e - radius and e + radius <= self.east_max)

    def subgrid(self, i0: int, i1: int, j0: int, j1: int) -> "LocalDem":
        """Nodes [i0, i1) x [j0, j1) clipped to the grid, as a new LocalDem (a view, read-only)."""
        H, W = self.depth.shape
        i0, i1, j0, j1 = max(i0, 0), min(i1, H), max(j0, 0), min(j1, W)
        return LocalDem(self.north0 + i0 * self.res, self.east0 + j0 * self.res, self.res,
                        self.depth[i0:i1, j0:j1], self.source, self.checksum)

    # ---- ray casting on the grid (reference for the rendered sensors, and the kinematic path)

    def raycast(self, origin_ned, directions, max_range: float, min_range: float = 0.0):
        """Ranges (m) along unit ``directions`` [k, 3] (NED) from ``origin_ned`` to the bilinear
        seafloor; NaN for no hit within [min_range, max_range] or over unknown bottom.

        Marches in steps of at most half a cell (and of the vertical distance to the bottom, which
        bounds how far the ray can go before it can cross), then refines the crossing by bisection.
        """
        o = np.asarray(origin_ned, float)
        d = np.atleast_2d(np.asarray(directions, float))
        k = d.shape[0]
        step = 0.5 * self.res
        out = np.full(k, np.nan)
        t_prev = np.zeros(k)
        g_prev = self._gap(o, d, t_prev)
        active = np.isfinite(g_prev) & (g_prev > 0)
        t = np.zeros(k)
        while active.any():
            t_new = np.minimum(t + step, max_range)
            g = self._gap(o, d, t_new)
            hit = active & np.isfinite(g) & (g <= 0)
            lost = active & ~np.isfinite(g)
            if hit.any():
                lo, hi = t[hit], t_new[hit]
                oo, dd = o, d[hit]
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    gm = self._gap(oo, dd, mid)
                    up = gm > 0
                    lo = np.where(up, mid, lo)
                    hi = np.where(up, hi, mid)
                out[hit] = 0.5 * (lo + hi)
            active &= ~hit & ~lost & (t_new < max_range)
            t = t_new
        out[(out < min_range)] = np.nan
        return out

    def _gap(self, o, d, t):
        """Seafloor depth minus point depth at o + t d (> 0: above the bottom)."""
        p = o[None, :] + t[:, None] * d if np.ndim(t) else o + t * d
        return self.depth_at(p[..., 0], p[..., 1]) - p[..., 2]


def default_resolution(src_res_m: float, tile_m: float = 1500.0) -> float:
    """The local grid spacing when the config gives none: the source's own spacing, refined to
    FINEST_DEFAULT_M for coarser sources but never by more than MAX_DEFAULT_REFINEMENT (why:
    at the constant), and at most a quarter tile so every tile has cells to mesh."""
    return min(max(min(src_res_m, FINEST_DEFAULT_M), src_res_m / MAX_DEFAULT_REFINEMENT),
               tile_m / 4)


def _resample(src: SourceGrid, frame, res: float | None, tile_m: float = 1500.0) -> LocalDem:
    """Resample a source grid onto a regular local-frame grid (bilinear; a nan-aware box filter
    first when downsampling so each target node is a cell average)."""
    from pyproj import Transformer
    from scipy.interpolate import RegularGridInterpolator

    if src.geographic:
        # Source spacing in metres at the grid centre (for the default resolution).
        lat_c = 0.5 * (src.y[0] + src.y[-1])
        dy = (src.y[1] - src.y[0]) * 111_320.0
        dx = (src.x[1] - src.x[0]) * 111_320.0 * math.cos(math.radians(lat_c))
    else:
        dx, dy = src.x[1] - src.x[0], src.y[1] - src.y[0]
    src_res = float(min(abs(dx), abs(dy)))
    if res is None:
        res = default_resolution(src_res, tile_m)
    # Boundary of the source in the local frame -> bounding box of the local grid.
    X, Y = src.x, src.y
    bx = np.concatenate([X, np.full(len(Y), X[-1]), X[::-1], np.full(len(Y), X[0])])
    by = np.concatenate([np.full(len(X), Y[0]), Y, np.full(len(X), Y[-1]), Y[::-1]])
    if src.geographic:
        to_src = None
        bn, be = frame.to_ne(by, bx)
    else:
        to_src = Transformer.from_crs("EPSG:4326", src.crs, always_xy=True)
        blon, blat = Transformer.from_crs(src.crs, "EPSG:4326", always_xy=True).transform(bx, by)
        bn, be = frame.to_ne(blat, blon)
    # The tangent plane is accurate to ~0.1 % within ~150 km of the origin (geodesy.max_radius_km)
    far = float(np.max(np.hypot(bn, be)))
    if far > MAX_RADIUS_M:
        raise InputError(f"DEM reaches {far / 1000:.0f} km from the mission origin (more than "
                         f"{MAX_RADIUS_M / 1000:.0f} km: the local frame would distort it); crop "
                         "the DEM or move the origin", file=src.source)
    n0 = math.ceil(np.min(bn) / res) * res
    e0 = math.ceil(np.min(be) / res) * res
    nN = int(math.floor((np.max(bn) - n0) / res)) + 1
    nE = int(math.floor((np.max(be) - e0) / res)) + 1
    if nN < 2 or nE < 2:
        raise InputError("DEM is smaller than one cell of the local grid", file=src.source)
    if nN * nE > MAX_NODES:
        raise InputError(f"local DEM grid would have {nN} x {nE} nodes at {res:g} m: set a "
                         "coarser bathymetry.resolution_m or crop the DEM", file=src.source)
    z = src.depth
    factor = res / src_res
    if factor >= 2.0:
        from scipy import ndimage
        k = int(round(factor))
        valid = np.isfinite(z)
        zs = ndimage.uniform_filter(np.where(valid, z, 0.0), size=k, mode="nearest")
        ws = ndimage.uniform_filter(valid.astype(float), size=k, mode="nearest")
        z = np.where(ws > 0.5, zs / np.maximum(ws, 1e-12), np.nan)
    interp = RegularGridInterpolator((src.y, src.x), z, method="linear", bounds_error=False,
                                     fill_value=np.nan)
    nn = n0 + res * np.arange(nN)
    ee = e0 + res * np.arange(nE)
    NN, EE = np.meshgrid(nn, ee, indexing="ij")
    lat, lon = frame.to_latlon(NN.ravel(), EE.ravel())
    if to_src is None:
        qx, qy = np.asarray(lon), np.asarray(lat)
    else:
        qx, qy = to_src.transform(lon, lat)
    depth = interp(np.column_stack([qy, qx])).reshape(nN, nE)
    return LocalDem(float(n0), float(e0), float(res), depth, src.source, src.checksum)


def flat_dem(depth_m: float, half_size_m: float = 50_000.0, res: float = 500.0) -> LocalDem:
    """An analytic flat bottom (a plane is exact on any grid, so a coarse one serves)."""
    n = int(round(2 * half_size_m / res)) + 1
    return LocalDem(-half_size_m, -half_size_m, res, np.full((n, n), float(depth_m)),
                    source=f"flat:{depth_m}", checksum=f"flat-{depth_m}-{half_size_m}-{res}")


def load_dem(cfg: DemConfig, frame, mission_points_ne=None) -> LocalDem:
    """Read, clean and project the configured DEM into ``frame`` (an augdrake.geo.LocalFrame).

    ``mission_points_ne``: (north, east) points of the mission (start positions, waypoints);
    only the source within ``cfg.window_margin_m`` of their bounding box is read."""
    if cfg.flat_depth_m is not None:
        return flat_dem(cfg.flat_depth_m)
    cache = _dem_cache_path(cfg, frame, mission_points_ne)
    dem, slope = _read_cached_dem(cache)
    if dem is None:
        dem = _project(cfg, frame, mission_points_ne)
        slope = _median_slope(dem)
        _write_cached_dem(cache, dem, slope)
    _warn_if_steep(dem, slope)
    return dem


def _project(cfg: DemConfig, frame, mission_points_ne) -> LocalDem:
    window = None
    if mission_points_ne is not None and len(mission_points_ne):
        def window(geographic, crs):
            return mission_window(frame, mission_points_ne, cfg.window_margin_m, geographic,
                                  crs)
    src = read_source(cfg, window)
    src.depth = fill_small_holes(src.depth, cfg.fill_max_cells)
    dem = _resample(src, frame, cfg.resolution_m, cfg.tile_m)
    if cfg.datum_offset_m:
        dem = LocalDem(dem.north0, dem.east0, dem.res, dem.depth + cfg.datum_offset_m,
                       dem.source, dem.checksum)
    if not np.isfinite(dem.depth).any():
        raise InputError("DEM does not overlap the mission frame (no valid node after "
                         "projection)", file=src.source)
    return dem


# Reading, hole-filling and resampling a DEM into the frame is ~1 s of every run's set-up on
# the shipped Woods Hole grid (measured with cProfile on `augdrake simulate`: read 0.5 s,
# fill 0.5 s, resample 1.1 s under the profiler), the same every time for the same file,
# section and frame. The result is kept beside the tile meshes, keyed by all of its inputs
# (the file's size and modification time, every field of the section, the frame's origin and
# the mission points that choose the read window), so a cached grid is the computed one bit
# for bit. AUGDRAKE_NO_DEM_CACHE=1 turns it off. Bump when the processing changes. The grid's
# median slope (the unit check's statistic, ~40 ms of a cached load) is kept beside it.
_DEM_CACHE_VERSION = 2


def _dem_cache_path(cfg: DemConfig, frame, mission_points_ne) -> Path | None:
    if os.environ.get("AUGDRAKE_NO_DEM_CACHE"):
        return None
    path = Path(cfg.file) if cfg.file is not None else default_dem_path()
    try:
        st = path.stat()
    except OSError:
        return None                     # read_source reports it
    points = None if mission_points_ne is None else \
        [[float(n), float(e)] for n, e in mission_points_ne]
    key = json.dumps([_DEM_CACHE_VERSION, str(path.resolve()), st.st_size, st.st_mtime_ns,
                      {k: str(v) for k, v in dataclasses.asdict(cfg).items()},
                      float(frame.lat0_deg), float(frame.lon0_deg), points])
    from .tiles import default_cache_dir
    base = Path(cfg.cache_dir).parent if cfg.cache_dir is not None else \
        default_cache_dir().parent
    return base / "dem" / (hashlib.sha256(key.encode()).hexdigest()[:32] + ".npz")


def _read_cached_dem(path: Path | None) -> tuple[LocalDem | None, float | None]:
    """(the cached grid, its median slope) or (None, None)."""
    if path is None or not path.exists():
        return None, None
    try:
        with np.load(path, allow_pickle=False) as z:
            slope = float(z["median_slope"])
            return LocalDem(float(z["north0"]), float(z["east0"]), float(z["res"]),
                            np.array(z["depth"]), str(z["source"]), str(z["checksum"])), \
                None if math.isnan(slope) else slope
    except (OSError, KeyError, ValueError):
        return None, None               # a damaged entry is recomputed (and rewritten)


def _write_cached_dem(path: Path | None, dem: LocalDem, slope: float | None) -> None:
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, north0=dem.north0, east0=dem.east0, res=dem.res, depth=dem.depth,
                 source=dem.source, checksum=dem.checksum,
                 median_slope=math.nan if slope is None else slope)
        os.replace(tmp, path)           # atomic: a parallel run never reads half a file
    except OSError:
        pass                            # a read-only cache only costs the recomputation


def _median_slope(dem: LocalDem) -> float | None:
    """The grid's median seafloor slope (rise over run), None for a grid too small or empty."""
    if min(dem.depth.shape) < 3:
        return None
    gy, gx = np.gradient(dem.depth, dem.res)
    slope = np.hypot(gx, gy)
    slope = slope[np.isfinite(slope)]
    return float(np.median(slope)) if slope.size else None


def _warn_if_steep(dem: LocalDem, slope: float | None) -> None:
    """Seafloor and coast are mostly gentle (the Woods Hole grid: median slope 1.2 deg, 99 % of
    it under 12 deg); a grid whose median slope (``slope``, ``_median_slope``) passes 45 deg
    is nearly always in cm or dm read as metres, which no value range can tell for a shallow
    one."""
    if slope is not None and slope > 1.0:
        warnings.warn(f"DEM {dem.source}: median seafloor slope "
                      f"{math.degrees(math.atan(slope)):.0f} deg: depths in cm "
                      "or dm read as metres? (give the variable a units attribute)",
                      stacklevel=3)


def check_start_in_water(dem: LocalDem, what: str, n: float, e: float, depth_m: float) -> None:
    """A vehicle must start in the water above the seafloor: a start on land is nearly always
    a DEM whose sign is flipped (elevations read as depths, or the reverse)."""
    d = float(dem.depth_at(n, e))
    if not math.isfinite(d):
        return          # unknown bottom there: coverage is checked separately
    if d <= 0.0:
        raise InputError(f"{what} is on land ({-d:.1f} m above the sea surface in the DEM "
                         f"{dem.source}): is the DEM's sign flipped? (bathymetry.z_positive)",
                         field="start")
    if depth_m > d:
        raise InputError(f"{what} at {depth_m:g} m is under the seafloor ({d:.1f} m there in "
                         f"the DEM {dem.source})", field="start")


def check_coverage(dem: LocalDem, points_ne, cfg: DemConfig, margin_m: float = 0.0) -> LocalDem:
    """Before a run: every mission point (n, e) must lie on the DEM with ``margin_m`` to spare.

    Raises InputError, or with ``fallback_depth_m`` returns a flat bottom at that depth and warns
    (documented fallback for scenarios that ask for it).
    """
    pts = np.atleast_2d(np.asarray(points_ne, float))
    bad = [tuple(p) for p in pts if not dem.covers(p[0], p[1], margin_m)]
    if not bad:
        return dem
    msg = (f"DEM {dem.source} (north {dem.north0:.0f}..{dem.north_max:.0f} m, east "
           f"{dem.east0:.0f}..{dem.east_max:.0f} m) does not cover mission point "
           f"n={bad[0][0]:.0f} e={bad[0][1]:.0f} m (+{margin_m:.0f} m margin)")
    if cfg.fallback_depth_m is None:
        raise InputError(msg + "; set bathymetry.fallback_depth_m for a flat bottom",
                         field="bathymetry.file")
    warnings.warn(msg + f"; using a flat bottom at {cfg.fallback_depth_m} m", stacklevel=2)
    return flat_dem(cfg.fallback_depth_m)


# Module-level convenience for tests and the kinematic path.
_DEFAULT: dict = {}


def seafloor_depth(n, e, dem: LocalDem | None = None):
    """Seafloor depth (m, + down) at local (north, east) by bilinear DEM interpolation; NaN
    outside the DEM or over unknown bottom. Without ``dem``, the shipped Woods Hole grid in the
    frame centred at :data:`DEFAULT_ORIGIN` (loaded once)."""
    if dem is None:
        if "dem" not in _DEFAULT:
            from ..geo import LocalFrame
            _DEFAULT["dem"] = load_dem(DemConfig(), LocalFrame(*DEFAULT_ORIGIN))
        dem = _DEFAULT["dem"]
    out = dem.depth_at(n, e)
    return float(out) if np.ndim(out) == 0 else out
