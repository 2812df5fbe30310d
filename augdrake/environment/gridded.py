"""Gridded ocean-model currents from NetCDF (ROMS/CROCO s-coordinates, z-level grids such as
HYCOM or ROMS products interpolated to z), read lazily (spec environment §6).

Access design (§6.3):

* Opening reads metadata and the horizontal grid only; velocity data are read in tiles of
  ``chunk x chunk`` rho cells x all levels x one time record, decoded by xarray (CF
  ``scale_factor``/``add_offset``/``_FillValue`` are applied on the packed values), averaged
  from C-grid u/v points to rho points, rotated from grid axes to east/north, and kept in an LRU
  cache with a byte budget (``cache_mb``).
* A query is 4-D linear: the containing grid cell is found in the local NED plane (KD-tree on
  the rho points, then inversion of the cell's bilinear map), every supporting water column is
  interpolated linearly in depth at its own level depths for that record (s-levels recomputed
  from that column's h and zeta), columns on land or without valid levels are dropped and the
  weights renormalised, then the two records bracketing t are blended linearly.
* Depth is below the instantaneous sea surface (as a pressure gauge sees it): for s-grids
  ``depth = zeta - z``. Above the top level the top value is held, below the deepest valid
  level the deepest value. All-land stencils give zero current and a counted warning, never NaN.
  Outside the grid or the time span: InputError (``outside: error``, default) or the nearest
  cell / record (``outside: hold``). A scenario's run is checked against both before it starts
  (``time_span_unix``, ``covers``: start positions and waypoints).
* Horizontal velocities come out as geographic east/north at the query point and are used as
  local N/E (meridian convergence of the aeqd frame is < 0.1 deg within 150 km of the origin).
  Vertical velocity is not read (glider-scale effects are below the model's w resolution).
"""

from __future__ import annotations

import warnings
from bisect import bisect_right
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..errors import InputError

_EAST_NAMES = ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity")
_NORTH_NAMES = ("northward_sea_water_velocity", "surface_northward_sea_water_velocity")
_X_NAMES = ("x_sea_water_velocity", "sea_water_x_velocity", "sea_water_x_velocity_at_u_location",
            "x_sea_water_velocity_at_u_location")
_Y_NAMES = ("y_sea_water_velocity", "sea_water_y_velocity", "sea_water_y_velocity_at_v_location",
            "y_sea_water_velocity_at_v_location")


def _open(path):
    import xarray as xr
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", file=str(path))
    try:
        # cache=False: xarray would otherwise keep every variable it ever touched in memory
        return xr.open_dataset(path, decode_times=False, mask_and_scale=True, cache=False)
    except Exception as e:  # engine errors are many kinds; report them as bad input
        raise InputError(f"cannot open as NetCDF ({type(e).__name__}: {e})", file=str(path)) \
            from None


class ModelCoverage:
    """What a run may ask an ocean model (``outside``, record ``times`` and ``_where(n, e)``,
    which raises InputError off the model), for the checks before a run."""

    span_hint = "or give the layer outside: hold (the nearest record)"

    def covers(self, n, e) -> bool:
        """Whether a query at (n, e) has an answer (on the model, or ``outside: hold``)."""
        try:
            self._where(n, e)
        except InputError:
            return False
        return True

    def time_span_unix(self):
        """(first, last) record time, None when any time has an answer (one record, or
        ``outside: hold``)."""
        if self.outside == "hold" or len(self.times) < 2:
            return None
        return float(self.times[0]), float(self.times[-1])


def _staggered(dim: str, rho_dim: str, staggered_names, size: int, n_rho: int) -> bool:
    if dim in staggered_names:
        return True
    if dim == rho_dim:
        return False
    return size == n_rho - 1


class GriddedCurrent(ModelCoverage):
    """``velocity_ned(t, n, e, d)`` from a gridded ocean model (see module docstring)."""

    def __init__(self, path, frame, epoch_unix: float, *, grid_file=None, time_origin_utc=None,
                 outside: str = "error", cache_mb: float = 256.0, chunk: int = 32):
        self.path = str(path)
        self.frame, self.epoch = frame, float(epoch_unix)
        self.outside, self.chunk = outside, int(chunk)
        self.cache_bytes = int(cache_mb * 1e6)
        self._cache: OrderedDict = OrderedDict()
        self._cached_bytes = 0
        self.reads = 0           # tile reads from the file (for tests / reports)
        self.land_warnings = 0
        self.ds = _open(path)
        self.gds = _open(grid_file) if grid_file is not None else None
        self._find_velocity()
        self._setup_grid()
        self._setup_vertical()
        self._setup_time(time_origin_utc)
        self._last_cell = None
        self._stencil_key = self._stencil_cols = None

    # ---------------------------------------------------------------- metadata
    def _var(self, *names, required=True, what=""):
        for src in (self.ds, self.gds):
            if src is None:
                continue
            for n in names:
                if n in src.variables:
                    return src[n]
        if required:
            raise InputError(f"no {what or names[0]} variable (looked for {', '.join(names)})",
                             file=self.path)
        return None

    def _by_standard_name(self, names):
        for v in self.ds.data_vars:
            if self.ds[v].attrs.get("standard_name") in names:
                return self.ds[v]
        return None

    def _find_velocity(self):
        e = self._by_standard_name(_EAST_NAMES)
        n = self._by_standard_name(_NORTH_NAMES)
        if e is not None and n is not None:
            self.u, self.v, self.grid_relative = e, n, False
            return
        x = self._by_standard_name(_X_NAMES)
        y = self._by_standard_name(_Y_NAMES)
        if x is None and "u" in self.ds and "v" in self.ds:  # ROMS files without standard names
            x, y = self.ds["u"], self.ds["v"]
        if x is None and "water_u" in self.ds:  # HYCOM names are east/north
            self.u, self.v, self.grid_relative = self.ds["water_u"], self.ds["water_v"], False
            return
        if x is None or y is None:
            raise InputError("no horizontal velocity variables (CF eastward/northward or "
                             "x/y sea_water_velocity, or ROMS u/v)", file=self.path)
        self.u, self.v, self.grid_relative = x, y, True

    def _setup_grid(self):
        lat = self._var("lat_rho", "latitude", "lat", "nav_lat", what="latitude")
        lon = self._var("lon_rho", "longitude", "lon", "nav_lon", what="longitude")
        if lat.ndim == 1 and lon.ndim == 1:
            self._ydim, self._xdim = lat.dims[0], lon.dims[0]
            lon2, lat2 = np.meshgrid(lon.values.astype(float), lat.values.astype(float))
        elif lat.ndim == 2:
            self._ydim, self._xdim = lat.dims
            lat2, lon2 = lat.values.astype(float), lon.values.astype(float)
        else:
            raise InputError("latitude/longitude must be 1-D or 2-D", file=self.path)
        lon0 = self.frame.lon0_deg
        lon2 = (lon2 - lon0 + 180.0) % 360.0 - 180.0 + lon0  # 0..360 files against -180..180
        self.ny, self.nx = lat2.shape
        self.lat, self.lon = lat2, lon2
        nn, ee = self.frame.to_ne(lat2, lon2)
        self.gn, self.ge = np.asarray(nn, float), np.asarray(ee, float)
        self._gnl, self._gel = self.gn.tolist(), self.ge.tolist()
        from scipy.spatial import cKDTree
        self._tree = cKDTree(np.column_stack([self.gn.ravel(), self.ge.ravel()]))
        m = self._var("mask_rho", "mask", "land_binary_mask", required=False)
        self.mask = (m.values > 0.5) if m is not None and m.ndim == 2 else np.ones_like(lat2, bool)
        # C-grid staggering, from the dimension names ROMS/CROCO write (xi_u, eta_v: one point
        # fewer than xi_rho, eta_rho); only a file without them is judged by the array sizes.
        self.u_stag = _staggered(self.u.dims[-1], self._xdim, ("xi_u", "xi_psi"),
                                 self.u.sizes[self.u.dims[-1]], self.nx)
        self.v_stag = _staggered(self.v.dims[-2], self._ydim, ("eta_v", "eta_psi"),
                                 self.v.sizes[self.v.dims[-2]], self.ny)
        # Velocity masks of the u and v points: a packed file's land points decode to its
        # scale/offset (not zero, not NaN), and beside the coast they would be averaged into
        # the water's current.
        self.mask_u = self._velocity_mask(("mask_u",), self.u)
        self.mask_v = self._velocity_mask(("mask_v",), self.v)
        if self.grid_relative:
            a = self._var("angle", required=False)
            if a is not None and a.ndim == 2 and a.shape == lat2.shape:
                ang = a.values.astype(float)
                if "deg" in a.attrs.get("units", ""):
                    ang = np.radians(ang)
            else:
                # xi-axis direction from the geographic positions (conformal grids)
                dlat = np.gradient(lat2, axis=1)
                dlon = np.gradient(lon2, axis=1) * np.cos(np.radians(lat2))
                ang = np.arctan2(dlat, dlon)
            self.cosa, self.sina = np.cos(ang), np.sin(ang)

    def _velocity_mask(self, names, var):
        m = self._var(*names, required=False)
        if m is None or m.ndim != 2:
            return None
        if m.shape != tuple(var.sizes[d] for d in var.dims[-2:]):
            raise InputError(f"{m.name} has shape {m.shape}, its velocity "
                             f"{tuple(var.sizes[d] for d in var.dims[-2:])}", file=self.path,
                             field=m.name)
        return m.values > 0.5

    def _setup_vertical(self):
        zdim = self.u.dims[1] if self.u.ndim == 4 else None
        self.zdim = zdim
        self.s_coord = False
        if zdim is None:
            self.levels = np.array([0.0])
            return
        zc = self._var(zdim, required=False)
        sn = zc.attrs.get("standard_name", "") if zc is not None else ""
        if sn.startswith("ocean_s_coordinate") or zdim in ("s_rho",):
            self.s_coord = True
            self.s = zc.values.astype(float)
            cs = self._var("Cs_r", "Cs_rho", what="s-coordinate stretching Cs_r")
            self.C = cs.values.astype(float)
            vt = self._var("Vtransform", required=False)
            if vt is not None:
                self.vtransform = int(np.asarray(vt.values).item())
            elif "Vtransform" in zc.attrs:
                self.vtransform = int(zc.attrs["Vtransform"])
            else:
                self.vtransform = 2 if sn.endswith("g2") else 1
            if self.vtransform not in (1, 2):
                raise InputError(f"unsupported Vtransform {self.vtransform}", file=self.path)
            self.hc = float(np.asarray(self._var("hc").values).item())
            self.h = self._var("h", what="bathymetry h").values.astype(float)
            zeta = self._var("zeta", required=False)
            self.zeta = zeta if zeta is not None and zeta.ndim == 3 else None
        else:
            if zc is None:
                raise InputError(f"no coordinate variable for vertical dimension {zdim}",
                                 file=self.path)
            z = zc.values.astype(float)
            pos = zc.attrs.get("positive", "down" if np.nanmax(z) > 0 else "up")
            self.levels = z if pos == "down" else -z
            if np.any(np.diff(self.levels) == 0):
                raise InputError("repeated vertical levels", file=self.path)

    def _setup_time(self, time_origin_utc):
        tdim = self.u.dims[0] if self.u.ndim >= 3 else None
        self.tdim = tdim
        if tdim is None:
            self.times = np.array([self.epoch])
            return
        tv = self._var(tdim, "ocean_time", "time", required=False)
        if tv is None:
            raise InputError(f"no time coordinate for dimension {tdim}", file=self.path)
        units = tv.attrs.get("units", "")
        vals = tv.values.astype(float)
        if "since" in units:
            import cftime
            cal = tv.attrs.get("calendar", "standard")
            bad = ~np.isfinite(vals)
            if bad.any():
                # A file cut short (or a record never written) holds fill values here.
                raise InputError(f"time record {int(np.argmax(bad))} of {vals.size} has no value "
                                 "(a truncated or unfinished file?)", file=self.path,
                                 field=tv.name)
            try:
                dates = cftime.num2date(vals, units, calendar=cal,
                                        only_use_cftime_datetimes=True)
                ref = cftime.datetime(1970, 1, 1, calendar=cal)
            except (ValueError, TypeError, OverflowError) as e:
                raise InputError(f"cannot decode time units {units!r} with calendar {cal!r} "
                                 f"({e})", file=self.path, field=f"{tv.name}:units") from None
            self.times = np.array([(d - ref).total_seconds() for d in np.atleast_1d(dates)])
        else:
            if time_origin_utc is None:
                raise InputError(f"time units {units!r} have no epoch; give time_origin_utc",
                                 file=self.path, field="time_origin_utc")
            from .tidal import parse_utc
            scale = {"second": 1.0, "seconds": 1.0, "s": 1.0, "hour": 3600.0, "hours": 3600.0,
                     "day": 86400.0, "days": 86400.0}.get(units.strip().lower())
            if scale is None:
                raise InputError(f"unknown time units {units!r}", file=self.path)
            self.times = parse_utc(time_origin_utc) + vals * scale
        if np.any(np.diff(self.times) <= 0):
            raise InputError("time records not increasing", file=self.path)

    # ---------------------------------------------------------------- data tiles
    def _read(self, var, rec, y0, y1, x0, x1, mask=None):
        sel = {}
        if self.tdim is not None:
            sel[var.dims[0]] = rec
        sel[var.dims[-2]] = slice(y0, y1)
        sel[var.dims[-1]] = slice(x0, x1)
        a = var.isel(sel).values.astype(float)
        a = a if a.ndim == 3 else a[None]
        if mask is not None:
            a = np.where(mask[y0:y1, x0:x1], a, np.nan)
        return a

    def _tile(self, rec, tj, ti):
        key = (rec, tj, ti)
        t = self._cache.get(key)
        if t is not None:
            self._cache.move_to_end(key)
            return t
        C = self.chunk
        j0, j1 = tj * C, min((tj + 1) * C, self.ny)
        i0, i1 = ti * C, min((ti + 1) * C, self.nx)
        if self.u_stag:  # u[.., i] sits between rho i and i+1: need u indices i0-1 .. i1-1
            a0, a1 = max(i0 - 1, 0), min(i1, self.nx - 1)
            raw = self._read(self.u, rec, j0, j1, a0, a1, self.mask_u)
            pad = np.full(raw.shape[:2] + (i1 - i0 + 1,), np.nan)
            pad[:, :, a0 - (i0 - 1): a0 - (i0 - 1) + raw.shape[2]] = raw
            u = np.nanmean(np.stack([pad[:, :, :-1], pad[:, :, 1:]]), axis=0) \
                if pad.size else pad
        else:
            u = self._read(self.u, rec, j0, j1, i0, i1, self.mask_u)
        if self.v_stag:
            b0, b1 = max(j0 - 1, 0), min(j1, self.ny - 1)
            raw = self._read(self.v, rec, b0, b1, i0, i1, self.mask_v)
            pad = np.full((raw.shape[0], j1 - j0 + 1, raw.shape[2]), np.nan)
            pad[:, b0 - (j0 - 1): b0 - (j0 - 1) + raw.shape[1], :] = raw
            v = np.nanmean(np.stack([pad[:, :-1, :], pad[:, 1:, :]]), axis=0)
        else:
            v = self._read(self.v, rec, j0, j1, i0, i1, self.mask_v)
        if self.grid_relative:
            ca, sa = self.cosa[j0:j1, i0:i1], self.sina[j0:j1, i0:i1]
            ue, vn = u * ca - v * sa, u * sa + v * ca
        else:
            ue, vn = u, v
        if self.s_coord:
            h = self.h[j0:j1, i0:i1]
            if self.zeta is not None:
                zeta = self._read(self.zeta, rec, j0, j1, i0, i1)[0]
                zeta = np.where(np.isfinite(zeta), zeta, 0.0)
            else:
                zeta = np.zeros_like(h)
            s, Cs = self.s[:, None, None], self.C[:, None, None]
            if self.vtransform == 1:
                z0 = self.hc * s + (h - self.hc) * Cs
                z = z0 + zeta * (1.0 + z0 / h)
            else:
                z0 = (self.hc * s + h * Cs) / (self.hc + h)
                z = zeta + (zeta + h) * z0
            depth = zeta - z  # below the instantaneous surface
        else:
            depth = np.broadcast_to(self.levels[:, None, None], ue.shape)
        # per column: valid levels sorted by depth, as Python-friendly arrays
        cols = {}
        mask = self.mask[j0:j1, i0:i1]
        for jj in range(j1 - j0):
            for ii in range(i1 - i0):
                if not mask[jj, ii]:
                    continue
                a, b, dz = ue[:, jj, ii], vn[:, jj, ii], depth[:, jj, ii]
                ok = np.isfinite(a) & np.isfinite(b) & np.isfinite(dz)
                if not ok.any():
                    continue
                o = np.argsort(dz[ok])
                cols[(jj + j0, ii + i0)] = (dz[ok][o].tolist(), a[ok][o].tolist(),
                                            b[ok][o].tolist())
        nbytes = sum(len(c[0]) * 3 * 32 + 200 for c in cols.values())
        self._cache[key] = cols
        self._cached_bytes += nbytes
        self.reads += 1
        while self._cached_bytes > self.cache_bytes and len(self._cache) > 1:
            _, old = self._cache.popitem(last=False)
            self._cached_bytes -= sum(len(c[0]) * 3 * 32 + 200 for c in old.values())
        return cols

    def _column(self, rec, j, i):
        C = self.chunk
        return self._tile(rec, j // C, i // C).get((j, i))

    # ---------------------------------------------------------------- location
    def _inside(self, j, i, n, e):
        """Bilinear inversion of cell (j, i)-(j+1, i+1): fractional (eta, xi) or None."""
        if j < 0 or i < 0 or j >= self.ny - 1 or i >= self.nx - 1:
            return None
        N, E = self._gnl, self._gel
        p00 = (N[j][i], E[j][i])
        p01 = (N[j][i + 1], E[j][i + 1])
        p10 = (N[j + 1][i], E[j + 1][i])
        p11 = (N[j + 1][i + 1], E[j + 1][i + 1])
        x = y = 0.5
        for _ in range(8):
            fn = (1 - y) * ((1 - x) * p00[0] + x * p01[0]) + y * ((1 - x) * p10[0] + x * p11[0]) - n
            fe = (1 - y) * ((1 - x) * p00[1] + x * p01[1]) + y * ((1 - x) * p10[1] + x * p11[1]) - e
            dndx = (1 - y) * (p01[0] - p00[0]) + y * (p11[0] - p10[0])
            dedx = (1 - y) * (p01[1] - p00[1]) + y * (p11[1] - p10[1])
            dndy = (1 - x) * (p10[0] - p00[0]) + x * (p11[0] - p01[0])
            dedy = (1 - x) * (p10[1] - p00[1]) + x * (p11[1] - p01[1])
            det = dndx * dedy - dndy * dedx
            if det == 0:
                return None
            dx = (fn * dedy - fe * dndy) / det
            dy = (dndx * fe - dedx * fn) / det
            x -= dx
            y -= dy
            if abs(dx) < 1e-10 and abs(dy) < 1e-10:
                break
        eps = 1e-9
        if -eps <= x <= 1 + eps and -eps <= y <= 1 + eps:
            return min(max(y, 0.0), 1.0), min(max(x, 0.0), 1.0)
        return None

    def locate(self, n, e):
        """(j, i, eta_frac, xi_frac) of the cell containing (n, e)."""
        lc = self._last_cell
        if lc is not None:
            r = self._inside(lc[0], lc[1], n, e)
            if r is not None:
                return lc[0], lc[1], r[0], r[1]
        _, k = self._tree.query((n, e))
        j0, i0 = divmod(int(k), self.nx)
        for dj in (0, -1):
            for di in (0, -1):
                r = self._inside(j0 + dj, i0 + di, n, e)
                if r is not None:
                    self._last_cell = (j0 + dj, i0 + di)
                    return j0 + dj, i0 + di, r[0], r[1]
        if self.outside == "hold":
            j, i = min(j0, self.ny - 2), min(i0, self.nx - 2)
            return j, i, float(j0 - j), float(i0 - i)
        lat, lon = self.frame.to_latlon(n, e)
        raise InputError(f"position {float(lat):.4f}N {float(lon):.4f}E (north {n:.0f} m, east "
                         f"{e:.0f} m) is outside the model grid", file=self.path)

    _where = locate     # ModelCoverage: the grid cell of (n, e), or InputError

    # ---------------------------------------------------------------- query
    def _records(self, t):
        ts = self.times
        ua = self.epoch + t
        if len(ts) == 1:
            return 0, 0, 0.0
        if ua < ts[0] or ua > ts[-1]:
            if self.outside == "hold":
                return (0, 0, 0.0) if ua < ts[0] else (len(ts) - 1, len(ts) - 1, 0.0)
            from .tidal import iso_utc
            raise InputError(f"time {iso_utc(ua)} outside the model records ({iso_utc(ts[0])} "
                             f".. {iso_utc(ts[-1])})", file=self.path)
        k = min(int(np.searchsorted(ts, ua, side="right")) - 1, len(ts) - 2)
        return k, k + 1, (ua - ts[k]) / (ts[k + 1] - ts[k])

    def _stencil(self, k0, k1, j, i):
        key = (k0, k1, j, i)
        if self._stencil_key == key:
            return self._stencil_cols
        cols = []
        for rec in (k0, k1):
            cols.append([self._column(rec, j, i), self._column(rec, j, i + 1),
                         self._column(rec, j + 1, i), self._column(rec, j + 1, i + 1)])
        self._stencil_key, self._stencil_cols = key, cols
        return cols

    def velocity_ned(self, t, n, e, d):
        k0, k1, wt = self._records(t)
        j, i, fy, fx = self.locate(n, e)
        wts = ((1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx)
        cols = self._stencil(k0, k1, j, i)
        out_n = out_e = total = 0.0
        for cs, w_rec in ((cols[0], 1.0 - wt), (cols[1], wt)):
            if w_rec == 0.0:
                continue
            sn = se = sw = 0.0
            for col, w in zip(cs, wts):
                if col is None or w == 0.0:
                    continue
                dz, ue, vn = col
                if d <= dz[0]:
                    a, b = ue[0], vn[0]
                elif d >= dz[-1]:
                    a, b = ue[-1], vn[-1]
                else:
                    k = bisect_right(dz, d) - 1
                    f = (d - dz[k]) / (dz[k + 1] - dz[k])
                    a = ue[k] + f * (ue[k + 1] - ue[k])
                    b = vn[k] + f * (vn[k + 1] - vn[k])
                se += w * a
                sn += w * b
                sw += w
            if sw == 0.0:
                continue
            out_n += w_rec * sn / sw
            out_e += w_rec * se / sw
            total += w_rec
        if total == 0.0:
            self.land_warnings += 1
            if self.land_warnings in (1, 10, 100, 1000):
                warnings.warn(f"{self.path}: no water column around north {n:.0f} m east "
                              f"{e:.0f} m; current set to zero ({self.land_warnings} times)",
                              stacklevel=2)
            return 0.0, 0.0, 0.0
        return out_n / total, out_e / total, 0.0

    def cached_megabytes(self) -> float:
        return self._cached_bytes / 1e6


__all__ = ["GriddedCurrent"]
