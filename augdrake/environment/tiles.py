"""Seafloor tiles on demand: cutting a LocalDem into square tiles, meshing them (cached on disk),
per-tile depth bounds, and the keep-N LRU + pinning policy that decides which tiles are loaded.

Pure Python (no Drake): ``systems/bathymetry.py`` turns the decisions into SceneGraph
registrations. Tiles are squares of ``tile_m`` true local metres keyed ``(i, j) = (floor(e / L),
floor(n / L))`` with an ``overlap_m`` margin on every side (environment.md section 7.3). Two tiles
share the exact DEM nodes of their overlap, so the surfaces coincide there and a ray sees the same
seafloor whichever tile answers it.

Meshes are written in Drake's z-up world frame, which augdrake fixes to ENU (x east, y north,
z up): ``(e, n, -depth)``. That conversion lives here for vertices and in
``augdrake.systems.bathymetry.ned_to_world`` for poses; nothing else converts.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .dem import LocalDem

TileKey = tuple  # (i, j) = (floor(e / L), floor(n / L))


def default_cache_dir() -> Path:
    base = os.environ.get("AUGDRAKE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "augdrake")
    return Path(base) / "tiles"


@dataclass(frozen=True)
class Tile:
    key: TileKey
    dem: LocalDem                # the tile's nodes including the overlap
    min_depth: float             # over valid nodes (m); +inf when none
    max_depth: float
    valid_fraction: float


class TileGrid:
    """Cuts a LocalDem into tiles and meshes them (OBJ files cached by content hash)."""

    def __init__(self, dem: LocalDem, tile_m: float = 1500.0, overlap_m: float = 50.0,
                 cache_dir: Path | None = None, block_cells: int = 16,
                 chunk_m: float | None = 375.0):
        self.dem = dem
        self.L = float(tile_m)
        self.overlap = float(overlap_m)
        # Render chunks: a tile is registered in SceneGraph as k x k chunk meshes, so only the
        # chunks a sensor can reach cost render time (the renderer draws every registered
        # triangle; a whole 1500 m tile at 9 m is ~0.45 ms per ping on this machine).
        self.k = max(1, int(round(self.L / chunk_m))) if chunk_m else 1
        self.C = self.L / self.k
        self.cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self._tiles: dict = {}
        self._paths: dict = {}
        self._cpaths: dict = {}
        self._csurf: dict = {}      # chunk key -> MeshSurface of a registered chunk
        # Coarse min/max-depth pyramid (one level) for "provably out of range" tests.
        b = int(block_cells)
        self._b = b
        D = dem.depth
        H, W = D.shape
        hb, wb = -(-H // b), -(-W // b)
        pad = np.full((hb * b, wb * b), np.nan)
        pad[:H, :W] = D
        blocks = pad.reshape(hb, b, wb, b)
        with np.errstate(all="ignore"):
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                self._bmin = np.nanmin(blocks, axis=(1, 3))
                self._bmax = np.nanmax(blocks, axis=(1, 3))
        self._bmin = np.where(np.isnan(self._bmin), np.inf, self._bmin)
        self._bmax = np.where(np.isnan(self._bmax), -np.inf, self._bmax)
        self._disc_min: dict = {}
        self._extent = (dem.east0, dem.east_max, dem.north0, dem.north_max)

    # ---- keys and extents

    def key_at(self, n: float, e: float) -> TileKey:
        return (int(math.floor(e / self.L)), int(math.floor(n / self.L)))

    def keys_in_disc(self, n: float, e: float, r: float) -> list:
        """Keys of every tile whose nominal square intersects the disc, that holds DEM data."""
        return self._squares_in_disc(self.L, n, e, r)

    def chunk_keys_in_disc(self, n: float, e: float, r: float) -> list:
        """Global chunk keys (ci, cj) = (floor(e / C), floor(n / C)) of chunks whose square
        intersects the disc and holds DEM data. Chunk (ci, cj) belongs to tile
        (ci // k, cj // k)."""
        return self._squares_in_disc(self.C, n, e, r)

    def _squares_in_disc(self, L: float, n: float, e: float, r: float) -> list:
        """(i, j) of the squares [iL, (i+1)L] x [jL, (j+1)L] (east x north) that meet the disc
        and the DEM's extent, i-major. Runs on every tile re-plan (several discs per vehicle),
        so the DEM extent is read once and rows/columns are rejected before the inner loop."""
        e_lo, e_hi, n_lo, n_hi = self._extent
        rr = r * r
        js = []
        for j in range(int(math.floor((n - r) / L)), int(math.floor((n + r) / L)) + 1):
            if not ((j + 1) * L < n_lo or j * L > n_hi):
                dn = max(j * L - n, 0.0, n - (j + 1) * L)
                js.append((j, dn * dn))
        out = []
        for i in range(int(math.floor((e - r) / L)), int(math.floor((e + r) / L)) + 1):
            if (i + 1) * L < e_lo or i * L > e_hi:
                continue
            # distance from the disc centre to the square, squared
            de = max(i * L - e, 0.0, e - (i + 1) * L)
            de2 = de * de
            for j, dn2 in js:
                if de2 + dn2 <= rr:
                    out.append((i, j))
        return out

    def chunk_keys_in_rect(self, i0: int, i1: int, j0: int, j1: int) -> list:
        """Global chunk keys with i0 <= ci <= i1, j0 <= cj <= j1 that hold DEM data."""
        C = self.C
        return [(i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)
                if self._overlaps(i * C, (i + 1) * C, j * C, (j + 1) * C)]

    def chunk_tile(self, ckey) -> TileKey:
        return (ckey[0] // self.k, ckey[1] // self.k)

    def _overlaps(self, e_lo, e_hi, n_lo, n_hi) -> bool:
        d = self.dem
        return not (e_hi < d.east0 or e_lo > d.east_max or n_hi < d.north0 or n_lo > d.north_max)

    def exists(self, key: TileKey) -> bool:
        i, j = key
        d = self.dem
        return not ((i + 1) * self.L < d.east0 or i * self.L > d.east_max
                    or (j + 1) * self.L < d.north0 or j * self.L > d.north_max)

    def _sub(self, e_lo, e_hi, n_lo, n_hi) -> LocalDem:
        d = self.dem
        j0 = int(math.floor((e_lo - d.east0) / d.res))
        j1 = int(math.ceil((e_hi - d.east0) / d.res)) + 1
        i0 = int(math.floor((n_lo - d.north0) / d.res))
        i1 = int(math.ceil((n_hi - d.north0) / d.res)) + 1
        return d.subgrid(i0, i1, j0, j1)

    def tile(self, key: TileKey) -> Tile:
        t = self._tiles.get(key)
        if t is None:
            i, j = key
            sub = self._sub(i * self.L - self.overlap, (i + 1) * self.L + self.overlap,
                            j * self.L - self.overlap, (j + 1) * self.L + self.overlap)
            v = sub.depth[np.isfinite(sub.depth)]
            t = Tile(key, sub, float(v.min()) if v.size else math.inf,
                     float(v.max()) if v.size else -math.inf, v.size / max(sub.depth.size, 1))
            self._tiles[key] = t
        return t

    def forget(self, key: TileKey):
        """Drop the in-memory arrays of a tile (the mesh stays cached on disk)."""
        self._tiles.pop(key, None)
        self._paths.pop(key, None)
        for ck in [c for c in self._cpaths if self.chunk_tile(c) == key]:
            del self._cpaths[ck]
        for ck in [c for c in self._csurf if self.chunk_tile(c) == key]:
            del self._csurf[ck]

    # ---- depth bounds under a footprint

    def min_depth_in_disc(self, n: float, e: float, r: float) -> float:
        """A lower bound of the seafloor depth within the horizontal disc (m): the minimum over
        the coarse blocks holding every DEM node of the cells that meet the disc's bounding
        square (so also of the mesh triangles and bilinear patches there, which interpolate
        those nodes). +inf when the footprint has no known bottom at all (unknown bottom or off
        the DEM)."""
        d = self.dem
        res, b = d.res, self._b
        # Cells [k, k + 1] meeting [lo, hi] have nodes floor(lo) .. floor(hi) + 1.
        i0 = math.floor((n - r - d.north0) / res) // b
        i1 = (math.floor((n + r - d.north0) / res) + 1) // b + 1
        j0 = math.floor((e - r - d.east0) / res) // b
        j1 = (math.floor((e + r - d.east0) / res) + 1) // b + 1
        hb, wb = self._bmin.shape
        i0, i1, j0, j1 = max(i0, 0), min(i1, hb), max(j0, 0), min(j1, wb)
        if i0 >= i1 or j0 >= j1:
            return math.inf
        key = (i0, i1, j0, j1)
        v = self._disc_min.get(key)
        if v is None:
            # Pings along a track fall in the same few block windows: memoise them (bounded).
            if len(self._disc_min) > 4096:
                self._disc_min.clear()
            v = self._disc_min[key] = float(self._bmin[i0:i1, j0:j1].min())
        return v

    # ---- meshes

    def mesh_path(self, key: TileKey) -> Path | None:
        """OBJ file of the whole tile (with its overlap) in Drake world (ENU) coordinates."""
        if key in self._paths:
            return self._paths[key]
        return self._mesh_file(key, self._paths, self.tile(key).dem, "tile")

    def chunk_mesh_path(self, ckey) -> Path | None:
        """OBJ file of one render chunk: the nodes covering its square (neighbouring chunks
        share their boundary cells, so the surface is watertight). None if all unknown bottom."""
        if ckey in self._cpaths:
            return self._cpaths[ckey]
        return self._mesh_file(ckey, self._cpaths, self._chunk_sub(ckey), "chunk")

    def _chunk_sub(self, ckey) -> LocalDem:
        i, j = ckey
        C = self.C
        return self._sub(i * C, (i + 1) * C, j * C, (j + 1) * C)

    def chunk_surface(self, ckey) -> MeshSurface | None:
        """The triangles of ``chunk_mesh_path(ckey)``'s mesh (for the ray-cast range sensors),
        kept until ``drop_chunk_surface``: ``BathymetryTiles`` builds them when it registers
        the chunk in SceneGraph and drops them when it removes it. None: no mesh."""
        s = self._csurf.get(ckey, False)
        if s is False:
            s = self._csurf[ckey] = mesh_surface(self._chunk_sub(ckey))
        return s

    def drop_chunk_surface(self, ckey) -> None:
        self._csurf.pop(ckey, None)

    def _mesh_file(self, key, memo, sub: LocalDem, kind: str) -> Path | None:
        """Mesh ``sub`` to an OBJ file, built once and cached on disk by a hash of its exact
        content. None when it holds no complete cell."""
        path = memo.get(key, False)
        if path is not False:
            return path
        _paths = memo
        h = hashlib.sha1()
        h.update(np.ascontiguousarray(sub.depth).tobytes())
        h.update(np.array([sub.north0, sub.east0, sub.res, *sub.depth.shape], float).tobytes())
        name = f"{kind}_{key[0]}_{key[1]}_{h.hexdigest()[:16]}.obj"
        path = self.cache_dir / name
        if path.exists():
            _paths[key] = path
            return path
        text = mesh_obj_text(sub)
        if text is None:
            _paths[key] = None
            return None
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(text)
        os.replace(tmp, path)   # atomic: parallel runs never read a half-written mesh
        _paths[key] = path
        return path


def mesh_arrays(dem: LocalDem):
    """Vertices [k, 3] (ENU: e, n, -depth), unit normals [k, 3] and triangles [m, 3] (0-based)
    of the grid surface. Only cells with four valid corners are meshed, so no vertex ever
    carries NoData; each cell is split along the same diagonal everywhere."""
    D = dem.depth
    H, W = D.shape
    valid = np.isfinite(D)
    cell = valid[:-1, :-1] & valid[1:, :-1] & valid[:-1, 1:] & valid[1:, 1:]
    if not cell.any():
        return None
    used = np.zeros_like(valid)
    used[:-1, :-1] |= cell
    used[1:, :-1] |= cell
    used[:-1, 1:] |= cell
    used[1:, 1:] |= cell
    index = np.full(D.shape, -1, dtype=np.int64)
    index[used] = np.arange(int(used.sum()))
    ii, jj = np.nonzero(used)
    n = dem.north0 + dem.res * ii
    e = dem.east0 + dem.res * jj
    verts = np.column_stack([e, n, -D[ii, jj]])
    # Normals from central differences of the depth (one-sided at edges / next to NoData).
    Df = np.where(valid, D, np.nan)
    with np.errstate(invalid="ignore"):
        dn = np.gradient(np.where(valid, D, np.nanmean(Df)), dem.res, axis=0)
        de = np.gradient(np.where(valid, D, np.nanmean(Df)), dem.res, axis=1)
    # up = -depth, so d(up)/de = -de; normal of z = f(x, y) is (-fx, -fy, 1)
    nrm = np.column_stack([de[ii, jj], dn[ii, jj], np.ones(len(ii))])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    ci, cj = np.nonzero(cell)
    a = index[ci, cj]
    b = index[ci, cj + 1]      # east neighbour
    c = index[ci + 1, cj]      # north neighbour
    d = index[ci + 1, cj + 1]
    # Counter-clockwise seen from above (+z) in ENU: a(e,n) -> b(e+1,n) -> d(e+1,n+1)
    tris = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return verts, nrm, tris


def _written(values) -> list:
    """Coordinates as the OBJ file writes them (mm). SceneGraph parses these digits, so the
    ray cast's triangles (``mesh_surface``) are read back from the same text."""
    return [f"{v:.3f}" for v in values]


def mesh_obj_text(dem: LocalDem) -> str | None:
    m = mesh_arrays(dem)
    if m is None:
        return None
    verts, nrm, tris = m
    lines = ["# augdrake seafloor tile, Drake world frame (ENU: x east, y north, z up), metres"]
    lines += [f"v {x} {y} {z}" for x, y, z in zip(*(_written(c) for c in verts.T))]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in nrm]
    t1 = tris + 1
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in t1]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class MeshSurface:
    """The triangles of ``mesh_obj_text(dem)`` as a grid, in the coordinates the OBJ file gives
    SceneGraph: node (i, j) at ``(x[j], y[i], z[i, j])`` (ENU; z NaN where the DEM has no
    node), each cell with four finite corners split into triangles (a, b, d) and (a, d, c) as
    in ``mesh_arrays``. What ``augdrake.environment.raycast`` intersects the beams with."""
    x: np.ndarray        # [W] east of node column j (m)
    y: np.ndarray        # [H] north of node row i (m)
    z: np.ndarray        # [H, W] up = -depth (m)


def mesh_surface(dem: LocalDem) -> MeshSurface | None:
    """``mesh_obj_text(dem)``'s triangles (None when it writes no mesh). A vertex's x is its
    column's east and y its row's north (``mesh_arrays``), written digit for digit like the
    file's, so the surface is exactly the registered mesh."""
    D = dem.depth
    H, W = D.shape
    valid = np.isfinite(D)
    if not (valid[:-1, :-1] & valid[1:, :-1] & valid[:-1, 1:] & valid[1:, 1:]).any():
        return None
    x = np.array(_written(dem.east0 + dem.res * np.arange(W)), dtype=float)
    y = np.array(_written(dem.north0 + dem.res * np.arange(H)), dtype=float)
    z = np.full(D.shape, np.nan)
    z[valid] = np.array(_written(-D[valid]), dtype=float)
    for a in (x, y, z):
        a.setflags(write=False)
    return MeshSurface(x, y, z)


class TileManager:
    """Which tiles are prepared and which chunks are registered for rendering (section 7.3).

    Two levels, because a registered triangle costs render time on every ping (the VTK engine
    draws all of them) while a prepared tile costs only memory:

    * **cache** (keep-N LRU of tiles, ``keep_n``): tiles kept ready: the 3 x 3 block around
      every vehicle plus every tile within ``pin_radius_m + prefetch_m``; the chunk meshes within
      that prefetch disc are written ahead of need. Needed tiles are never evicted; beyond them
      the least recently needed go once more than ``keep_n`` are cached.
    * **active** (render chunks registered in SceneGraph): the pinned chunks, those intersecting
      the disc of ``pin_radius_m`` (largest sensor range + margin) around any vehicle. A chunk
      leaves only once it is ``hysteresis_m`` farther, so a vehicle on an edge does not make it
      flap. Tiles holding an active chunk stay cached.

    ``update(positions_ne)`` returns ``(register, unregister)`` chunk-key lists; several vehicles
    share tiles and chunks (sets, not per-vehicle lists).
    """

    def __init__(self, grid: TileGrid, *, keep_n: int = 16, pin_radius_m: float = 200.0,
                 prefetch_m: float = 300.0, hysteresis_m: float = 50.0):
        self.grid = grid
        self.keep_n = int(keep_n)
        self.pin_radius = float(pin_radius_m)
        self.prefetch = float(prefetch_m)
        self.hysteresis = float(hysteresis_m)
        self.cache: OrderedDict = OrderedDict()    # tile key -> None, most recently needed last
        self.active: set = set()                   # chunk keys
        self.pinned: set = set()
        self._wanted = None
        self.prefetch_chunks: set = set()
        self._prepared = None   # the prefetch_chunks prepare() last wrote
        self.loads = 0          # chunk registrations
        self.unloads = 0
        self.evictions = 0      # tile cache evictions

    def needed(self, positions_ne) -> tuple[set, set]:
        """(pinned chunk keys, wanted tile keys) for these vehicle positions."""
        g = self.grid
        pinned, wanted = set(), set()
        self.prefetch_chunks = set()
        for n, e in positions_ne:
            i, j = g.key_at(n, e)
            wanted.update(k for k in ((i + a, j + b) for a in (-1, 0, 1) for b in (-1, 0, 1))
                          if g.exists(k))
            pinned.update(g.chunk_keys_in_disc(n, e, self.pin_radius))
            self.prefetch_chunks.update(g.chunk_keys_in_disc(n, e, self.pin_radius + self.prefetch))
            wanted.update(g.keys_in_disc(n, e, self.pin_radius + self.prefetch))
        return pinned, wanted

    def update(self, positions_ne) -> tuple[list, list]:
        g = self.grid
        pinned, wanted = self.needed(positions_ne)
        if pinned == self.pinned and wanted == self._wanted and self.active == pinned:
            # Nothing to change: the same chunks are pinned and already active, and the same
            # tiles wanted, which the last update left last in the LRU in this same order.
            return [], []
        self._wanted = wanted
        self.pinned = pinned
        keep_active = set()
        if self.active - pinned:
            for n, e in positions_ne:
                keep_active.update(g.chunk_keys_in_disc(n, e, self.pin_radius + self.hysteresis))
        unregister = sorted(k for k in self.active if k not in pinned and k not in keep_active)
        register = sorted(k for k in pinned if k not in self.active)
        self.active = (self.active - set(unregister)) | pinned
        busy = {g.chunk_tile(c) for c in self.active}
        for k in sorted(wanted | busy):
            self.cache[k] = None
            self.cache.move_to_end(k)
        excess = len(self.cache) - self.keep_n
        if excess > 0:
            for k in list(self.cache):
                if excess <= 0:
                    break
                if k in wanted or k in busy:
                    continue
                del self.cache[k]
                g.forget(k)
                self.evictions += 1
                excess -= 1
        self.loads += len(register)
        self.unloads += len(unregister)
        return register, unregister

    def prepare(self):
        """Write the chunk meshes of the prefetch disc ahead of need (memoised: cheap when
        nothing changed)."""
        if self.prefetch_chunks == self._prepared:
            return      # written at the last update (their tiles are wanted: not forgotten)
        for c in self.prefetch_chunks:
            self.grid.chunk_mesh_path(c)
        self._prepared = self.prefetch_chunks
