"""FVCOM (unstructured triangles, sigma layers) currents, read lazily (spec environment §6.2).

Element-centre velocities ``u, v (time, siglay, nele)`` are used constant over each triangle
(the spec's default, close to nearest-neighbour horizontally — a known limitation), linear in
depth between the element's layer depths and linear in time. Layer depths of an element are the
mean of its three nodes' ``z = siglay (h + zeta) + zeta``; depth below the instantaneous surface
is ``zeta - z``. Data are read per time record in blocks of ``block`` elements and kept in an
LRU cache; the containing triangle is found with a KD-tree on element centres and a barycentric
test. Outside the mesh: InputError (or the nearest element with ``outside: hold``).
"""

from __future__ import annotations

from bisect import bisect_right
from collections import OrderedDict

import numpy as np

from ..errors import InputError
from .gridded import ModelCoverage, _open


class FvcomCurrent(ModelCoverage):
    def __init__(self, path, frame, epoch_unix: float, *, time_origin_utc=None,
                 outside: str = "error", cache_mb: float = 256.0, block: int = 4096):
        self.path, self.frame, self.epoch = str(path), frame, float(epoch_unix)
        self.outside, self.block = outside, int(block)
        self.cache_bytes = int(cache_mb * 1e6)
        self._cache: OrderedDict = OrderedDict()
        self._bytes = 0
        self.reads = 0
        ds = self.ds = _open(path)
        for name in ("nv", "u", "v", "h", "siglay"):
            if name not in ds.variables:
                raise InputError(f"not an FVCOM file: no variable {name!r}", file=self.path)
        nv = np.asarray(ds["nv"].values)
        if nv.shape[0] != 3:
            nv = nv.T
        self.nv = nv.astype(int) - 1  # 1-based in the file
        lat = ds["lat"].values.astype(float)
        lon = ds["lon"].values.astype(float)
        lon0 = frame.lon0_deg
        lon = (lon - lon0 + 180.0) % 360.0 - 180.0 + lon0
        n, e = frame.to_ne(lat, lon)
        self.nn, self.ne = np.asarray(n, float), np.asarray(e, float)
        cn = self.nn[self.nv].mean(axis=0)
        ce = self.ne[self.nv].mean(axis=0)
        from scipy.spatial import cKDTree
        self._tree = cKDTree(np.column_stack([cn, ce]))
        self.h = ds["h"].values.astype(float)
        sig = ds["siglay"].values.astype(float)
        self.siglay = sig if sig.ndim == 2 else np.repeat(sig[:, None], len(self.h), axis=1)
        self.zeta = ds["zeta"] if "zeta" in ds.variables else None
        tv = ds["time"]
        units = tv.attrs.get("units", "")
        vals = tv.values.astype(float)
        if "since" in units:
            import cftime
            cal = tv.attrs.get("calendar", "standard")
            dates = np.atleast_1d(cftime.num2date(vals, units, calendar=cal,
                                                  only_use_cftime_datetimes=True))
            ref = cftime.datetime(1970, 1, 1, calendar=cal)
            self.times = np.array([(d - ref).total_seconds() for d in dates])
        elif time_origin_utc is not None:
            from .tidal import parse_utc
            self.times = parse_utc(time_origin_utc) + vals * 86400.0  # FVCOM 'days'
        else:
            raise InputError(f"time units {units!r} have no epoch; give time_origin_utc",
                             file=self.path)
        self._last = None

    def _element(self, n, e):
        """Index of the triangle containing (n, e), by barycentric test."""
        cand = []
        if self._last is not None:
            cand.append(self._last)
        _, idx = self._tree.query((n, e), k=min(8, self.nv.shape[1]))
        cand.extend(np.atleast_1d(idx).tolist())
        for k in cand:
            a, b, c = self.nv[:, k]
            x1, y1, x2, y2, x3, y3 = (self.ne[a], self.nn[a], self.ne[b], self.nn[b],
                                      self.ne[c], self.nn[c])
            det = (y2 - y3) * (x1 - x3) + (x3 - x2) * (y1 - y3)
            l1 = ((y2 - y3) * (e - x3) + (x3 - x2) * (n - y3)) / det
            l2 = ((y3 - y1) * (e - x3) + (x1 - x3) * (n - y3)) / det
            if l1 >= -1e-9 and l2 >= -1e-9 and 1.0 - l1 - l2 >= -1e-9:
                self._last = k
                return k
        if self.outside == "hold":
            return int(np.atleast_1d(idx)[0])
        raise InputError(f"position north {n:.0f} m east {e:.0f} m is outside the FVCOM mesh",
                         file=self.path)

    _where = _element   # ModelCoverage: the mesh element of (n, e), or InputError

    def _column(self, rec, k):
        blk = k // self.block
        key = (rec, blk)
        got = self._cache.get(key)
        if got is None:
            k0, k1 = blk * self.block, min((blk + 1) * self.block, self.nv.shape[1])
            u = self.ds["u"].isel({self.ds["u"].dims[0]: rec,
                                   self.ds["u"].dims[-1]: slice(k0, k1)}).values.astype(float)
            v = self.ds["v"].isel({self.ds["v"].dims[0]: rec,
                                   self.ds["v"].dims[-1]: slice(k0, k1)}).values.astype(float)
            nodes = self.nv[:, k0:k1]
            if self.zeta is not None:
                zeta_nodes = self.zeta.isel({self.zeta.dims[0]: rec}).values.astype(float)
                zeta_nodes = np.where(np.isfinite(zeta_nodes), zeta_nodes, 0.0)
            else:
                zeta_nodes = np.zeros_like(self.h)
            z = self.siglay[:, nodes] * (self.h[nodes] + zeta_nodes[nodes]) + zeta_nodes[nodes]
            zeta_el = zeta_nodes[nodes].mean(axis=0)
            depth = zeta_el[None, :] - z.mean(axis=1)  # (siglay, elements)
            got = (depth, u, v, k0)
            self._cache[key] = got
            self._bytes += depth.nbytes * 3
            self.reads += 1
            while self._bytes > self.cache_bytes and len(self._cache) > 1:
                _, old = self._cache.popitem(last=False)
                self._bytes -= old[0].nbytes * 3
        else:
            self._cache.move_to_end(key)
        depth, u, v, k0 = got
        j = k - k0
        d, a, b = depth[:, j], u[:, j], v[:, j]
        ok = np.isfinite(a) & np.isfinite(b)
        o = np.argsort(d[ok])
        return d[ok][o].tolist(), a[ok][o].tolist(), b[ok][o].tolist()

    def velocity_ned(self, t, n, e, d):
        ts = self.times
        ua = self.epoch + t
        if len(ts) == 1:
            recs = ((0, 1.0),)
        elif ua < ts[0] or ua > ts[-1]:
            if self.outside != "hold":
                from .tidal import iso_utc
                raise InputError(f"time {iso_utc(ua)} outside the model records", file=self.path)
            recs = ((0 if ua < ts[0] else len(ts) - 1, 1.0),)
        else:
            k = min(int(np.searchsorted(ts, ua, side="right")) - 1, len(ts) - 2)
            w = (ua - ts[k]) / (ts[k + 1] - ts[k])
            recs = ((k, 1.0 - w), (k + 1, w))
        el = self._element(n, e)
        vn = ve = 0.0
        for rec, w in recs:
            if w == 0.0:
                continue
            dz, a, b = self._column(rec, el)
            if not dz:
                return 0.0, 0.0, 0.0
            if d <= dz[0]:
                x, y = a[0], b[0]
            elif d >= dz[-1]:
                x, y = a[-1], b[-1]
            else:
                i = bisect_right(dz, d) - 1
                f = (d - dz[i]) / (dz[i + 1] - dz[i])
                x, y = a[i] + f * (a[i + 1] - a[i]), b[i] + f * (b[i + 1] - b[i])
            ve += w * x
            vn += w * y
        return vn, ve, 0.0


__all__ = ["FvcomCurrent"]
