"""Tiles: cutting, overlap, meshes and their cache, keep-N LRU with pinning."""

import math

import numpy as np
import pytest

from augdrake.environment.dem import LocalDem
from augdrake.environment.tiles import TileGrid, TileManager, mesh_arrays


def sine_dem(half_n=1500.0, half_e=1500.0, res=10.0):
    n = np.arange(-half_n, half_n + res / 2, res)
    e = np.arange(-half_e, half_e + res / 2, res)
    N, E = np.meshgrid(n, e, indexing="ij")
    r = np.hypot(N, E)
    return LocalDem(-half_n, -half_e, res, 60.0 - 10.0 * np.sin(2 * np.pi * r / 400.0))


def test_keys_extents_and_shared_overlap(tmp_path):
    dem = sine_dem()
    g = TileGrid(dem, tile_m=500.0, overlap_m=50.0, cache_dir=tmp_path)
    assert g.key_at(n=10.0, e=-10.0) == (-1, 0)
    assert g.key_at(n=499.9, e=500.0) == (1, 0)
    a, b = g.tile((0, 0)), g.tile((1, 0))       # east neighbours
    # a covers e in [-50, 550], b e in [450, 1050]: the overlap nodes are the same DEM nodes.
    assert a.dem.east0 == pytest.approx(-50.0) and a.dem.east_max == pytest.approx(550.0)
    assert b.dem.east0 == pytest.approx(450.0)
    cols_a = slice(int(round((450.0 - a.dem.east0) / 10)), None)
    cols_b = slice(0, int(round((550.0 - b.dem.east0) / 10)) + 1)
    assert np.array_equal(a.dem.depth[:, cols_a], b.dem.depth[:, cols_b])
    assert a.min_depth >= 50.0 - 1e-9 and a.max_depth <= 70.0 + 1e-9
    # Disc selection: a disc of 100 m at the corner (0, 0) touches four tiles.
    assert sorted(g.keys_in_disc(0.0, 0.0, 100.0)) == [(-1, -1), (-1, 0), (0, -1), (0, 0)]
    # Coarse bound is a true lower bound of the depth under the disc.
    rng = np.random.default_rng(0)
    for n, e in rng.uniform(-1200, 1200, (20, 2)):
        lo = g.min_depth_in_disc(n, e, 150.0)
        nn, ee = np.meshgrid(np.linspace(n - 150, n + 150, 31), np.linspace(e - 150, e + 150, 31))
        inside = np.hypot(nn - n, ee - e) <= 150
        assert lo <= np.nanmin(dem.depth_at(nn[inside], ee[inside])) + 1e-9


def test_mesh_is_enu_and_drops_nodata(tmp_path):
    D = np.full((21, 31), 30.0)
    D[5:8, 10:12] = np.nan            # unknown bottom patch
    dem = LocalDem(100.0, 200.0, 5.0, D)
    verts, nrm, tris = mesh_arrays(dem)
    # ENU world: x = east, y = north, z = -depth
    assert verts[:, 0].min() == pytest.approx(200.0) and verts[:, 1].min() == pytest.approx(100.0)
    assert np.all(verts[:, 2] == -30.0)
    assert np.allclose(nrm, [0, 0, 1])
    full_cells = 20 * 30
    holed = full_cells - np.count_nonzero(
        ~(np.isfinite(D[:-1, :-1]) & np.isfinite(D[1:, :-1]) & np.isfinite(D[:-1, 1:])
          & np.isfinite(D[1:, 1:])))
    assert len(tris) == 2 * holed
    # Triangles wind counter-clockwise seen from above (normals up).
    p = verts[tris]
    cz = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    assert np.all(cz > 0)


def test_mesh_cache_reused_and_keyed_by_content(tmp_path):
    g = TileGrid(sine_dem(), tile_m=500.0, overlap_m=20.0, cache_dir=tmp_path)
    p1 = g.mesh_path((0, 0))
    m1 = p1.stat().st_mtime_ns
    g2 = TileGrid(sine_dem(), tile_m=500.0, overlap_m=20.0, cache_dir=tmp_path)
    assert g2.mesh_path((0, 0)) == p1 and p1.stat().st_mtime_ns == m1
    other = sine_dem()
    shifted = LocalDem(other.north0, other.east0, other.res, other.depth + 1.0)
    assert TileGrid(shifted, 500.0, 20.0, cache_dir=tmp_path).mesh_path((0, 0)) != p1
    all_nan = LocalDem(0.0, 0.0, 10.0, np.full((60, 60), np.nan))
    assert TileGrid(all_nan, 500.0, 20.0, cache_dir=tmp_path).mesh_path((0, 0)) is None


def test_lru_keeps_pinned_tiles_and_shares_between_vehicles(tmp_path):
    g = TileGrid(sine_dem(half_n=5000.0, half_e=5000.0, res=50.0), tile_m=500.0, overlap_m=20.0,
                 cache_dir=tmp_path, chunk_m=125.0)
    assert g.k == 4 and g.chunk_tile((5, -1)) == (1, -1)
    m = TileManager(g, keep_n=12, pin_radius_m=200.0, prefetch_m=100.0, hysteresis_m=50.0)
    seen_max = 0
    for k in range(200):                      # fly east 4 km, 20 m per update
        pos = [(120.0, -2000.0 + 20.0 * k)]
        register, unregister = m.update(pos)
        pinned, wanted = m.needed(pos)
        assert pinned <= m.active             # pinned chunks are always registered
        assert not (set(unregister) & pinned)
        # Tiles holding a registered chunk are never evicted; the neighbourhood is prepared.
        assert {g.chunk_tile(c) for c in m.active} <= set(m.cache)
        assert wanted <= set(m.cache)
        # Only chunks the sensors could reach (+ hysteresis) stay registered.
        assert m.active <= set(g.chunk_keys_in_disc(120.0, -2000.0 + 20.0 * k, 250.0))
        seen_max = max(seen_max, len(m.cache))
    assert m.evictions > 0 and m.unloads > 0 and seen_max <= 12
    # Hysteresis: moving back and forth by 10 m across the pin radius does not re-register.
    m.update([(120.0, 1000.0 - 295.0)])
    before = m.loads
    for k in range(10):
        m.update([(120.0, 1000.0 - 295.0 + 10.0 * (k % 2))])
    assert m.loads - before <= 1
    # Two vehicles 60 m apart share their tiles and chunks: no duplicate keys.
    m2 = TileManager(g, keep_n=9, pin_radius_m=50.0, prefetch_m=0.0)
    m2.update([(250.0, 250.0), (250.0, 310.0)])
    assert len(m2.cache) == 9
    assert m2.active == set(g.chunk_keys_in_disc(250.0, 250.0, 50.0)) | set(
        g.chunk_keys_in_disc(250.0, 310.0, 50.0))
    # Returning after the tiles were dropped registers them again (the earlier simulator could
    # not).
    m3 = TileManager(g, keep_n=9, pin_radius_m=50.0, prefetch_m=0.0)
    first, _ = m3.update([(250.0, 250.0)])
    m3.update([(250.0, 3250.0)])
    assert (0, 0) not in m3.cache and not (set(first) & m3.active)
    register, _ = m3.update([(250.0, 250.0)])
    assert register == first


def test_chunks_tile_the_surface_watertight(tmp_path):
    dem = sine_dem()
    g = TileGrid(dem, tile_m=500.0, overlap_m=20.0, cache_dir=tmp_path, chunk_m=125.0)
    # Neighbouring chunks share their boundary nodes: the union of chunk meshes covers every
    # cell of the region exactly as one mesh of the region would.
    keys = g.chunk_keys_in_disc(60.0, 60.0, 10.0)
    assert sorted(keys) == [(0, 0)]
    cells = set()
    for ck in [(0, 0), (1, 0), (0, 1), (1, 1)]:
        sub = g._sub(ck[0] * g.C, (ck[0] + 1) * g.C, ck[1] * g.C, (ck[1] + 1) * g.C)
        i0 = int(round((sub.north0 - dem.north0) / dem.res))
        j0 = int(round((sub.east0 - dem.east0) / dem.res))
        H, W = sub.depth.shape
        cells |= {(i0 + a, j0 + b) for a in range(H - 1) for b in range(W - 1)}
        assert g.chunk_mesh_path(ck).exists()
    i_lo = int(round((0 - dem.north0) / dem.res))
    j_lo = int(round((0 - dem.east0) / dem.res))
    n_cells = int(round(250 / dem.res))
    assert {(i_lo + a, j_lo + b) for a in range(n_cells) for b in range(n_cells)} <= cells


def test_grid_ray_across_tile_boundary_equals_merged(tmp_path):
    dem = sine_dem()
    g = TileGrid(dem, tile_m=500.0, overlap_m=50.0, cache_dir=tmp_path)
    o = np.array([480.0, 490.0, 20.0])         # 10-20 m from the tile corner (500, 500)
    dirs = np.array([[math.sin(a) * math.cos(b), math.sin(a) * math.sin(b), math.cos(a)]
                     for a in np.radians([10, 30, 50]) for b in np.radians([0, 45, 90])])
    merged = dem.raycast(o, dirs, 120.0)
    # Each ray on the tile holding its hit point gives the same range.
    for d, r in zip(dirs, merged):
        hit = o + r * d
        t = g.tile(g.key_at(hit[0], hit[1]))
        assert t.dem.raycast(o, d[None], 120.0)[0] == pytest.approx(r, abs=1e-9)


def test_disc_selection_matches_brute_force(tmp_path):
    """Tile and chunk keys of a disc: exactly the squares within r of the centre that overlap
    the DEM (checked against the distance to each square's nearest point)."""
    dem = sine_dem(half_n=1000.0, half_e=1300.0)
    g = TileGrid(dem, tile_m=500.0, overlap_m=20.0, cache_dir=tmp_path, chunk_m=125.0)
    rng = np.random.default_rng(5)
    for n, e, r in zip(rng.uniform(-1600, 1600, 60), rng.uniform(-1900, 1900, 60),
                       rng.uniform(0.0, 700.0, 60)):
        for L, got in ((g.L, g.keys_in_disc(n, e, r)), (g.C, g.chunk_keys_in_disc(n, e, r))):
            want = []
            for i in range(-20, 20):
                for j in range(-20, 20):
                    # nearest point of the square to the centre
                    qe, qn = min(max(e, i * L), (i + 1) * L), min(max(n, j * L), (j + 1) * L)
                    on_dem = not ((i + 1) * L < -1300 or i * L > 1300
                                  or (j + 1) * L < -1000 or j * L > 1000)
                    if math.hypot(qe - e, qn - n) <= r and on_dem:
                        want.append((i, j))
            assert sorted(got) == want
