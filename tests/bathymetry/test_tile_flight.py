"""A vehicle flies across several tiles while BathymetryTiles swaps them in SceneGraph: the
rendered altimeter/DVL stay continuous and equal to the merged-grid ray cast at every ping."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from augdrake.environment.dem import DemConfig, LocalDem
from augdrake.geo import LocalFrame
from augdrake.systems.bathymetry import rotation_ned_body, straight_track

sys.path.insert(0, str(Path(__file__).parent))
from sensor_rig import read  # noqa: E402


def vendor_sine_dem():
    # The vendor simulator's bottom D = avg - delta sin(2 pi r / wavelength), r from the origin.
    res = 5.0
    n = np.arange(-300.0, 300.0 + 1, res)
    e = np.arange(-200.0, 2600.0 + 1, res)
    N, E = np.meshgrid(n, e, indexing="ij")
    return LocalDem(-300.0, -200.0, res, 45.0 - 8.0 * np.sin(2 * np.pi * np.hypot(N, E) / 350.0))


def tiled(tmp_path, tile_m, keep):
    return DemConfig(tile_m=tile_m, overlap_m=10.0, keep_tiles=keep, pin_margin_m=20.0,
                     prefetch_m=20.0, update_period_s=1.0, cache_dir=tmp_path)


FRAME = LocalFrame(41.5, -70.7)


def fly(sim, h, suite, fn, t_end):
    rows = []
    for k in range(int(t_end)):
        sim.AdvanceTo(k + 0.5)
        ctx = sim.get_context()
        x = fn(k)   # the ping at t = k
        a = read(suite, ctx, "altitude_m")[0]
        r = read(suite, ctx, "dvl_ranges_m")
        rows.append((x, a, r.copy(), len(h.tiles.loaded_keys)))
    return rows


def test_flight_across_tile_swaps_is_continuous(tmp_path, altimeter_dvl_on_replay):
    dem = vendor_sine_dem()
    # 2.4 km east at 20 m/s (fast, to keep the test short), 25 m deep, pitched -26 deg.
    fn = straight_track([0.0, -100.0, 25.0], math.radians(90), 20.0, math.radians(-26))
    T = 120
    # Horizontal motion of a pitched glider is speed * cos(pitch).
    sim, h, suite = altimeter_dvl_on_replay(tiled(tmp_path, 200.0, 12), FRAME, fn, dem=dem,
                                            period_s=1.0, max_sensor_range_m=90.0)
    alt, dvl = suite.altimeter, suite.dvl
    rows = fly(sim, h, suite, fn, T)
    loads = sum(len(l) for _, l, _ in h.tiles.swap_log)
    evicts = sum(len(e) for _, _, e in h.tiles.swap_log)
    assert loads >= 15 and evicts >= 5          # many swaps happened during the flight
    assert max(r[3] for r in rows) <= 12        # bounded by keep_tiles
    errs, alts = [], []
    for x, a, r, _ in rows:
        R = rotation_ned_body(*x[3:6])
        ref_a = np.nanmin(dem.raycast(x[:3], (R @ alt.beams.dirs_b.T).T, 100.0))
        ref_r = dem.raycast(x[:3], (R @ dvl.beams.dirs_b.T).T, 90.0)
        assert np.isfinite(a), "no altimeter return over a 37-53 m bottom"
        errs.append(abs(a - ref_a) / (0.005 * ref_a + 0.1))
        ok = np.isfinite(ref_r) & (ref_r > 1.0)
        assert np.all(np.isfinite(r[ok]))
        # Mesh (triangles) vs grid (bilinear) differ slightly on the curved sine bottom.
        errs.append(np.max(np.abs(r[ok] - ref_r[ok]) / (0.005 * ref_r[ok] + 0.1)))
        alts.append(a)
    assert max(errs) <= 1.0
    # Continuity: consecutive pings 20 m apart differ by no more than the bottom relief allows.
    jumps = np.abs(np.diff(alts))
    assert jumps.max() < 20.0 * 8.0 * 2 * np.pi / 350.0 * 1.5


def test_rendered_ray_across_boundary_equals_one_merged_tile(tmp_path, altimeter_dvl_on_replay):
    dem = vendor_sine_dem()
    x = np.zeros(12)
    x[0:3] = [195.0, 200.0, 20.0]       # at a corner of 200 m tiles (200, 200)
    x[3:6] = [0.1, -0.3, 0.7]
    fn = lambda t: x
    out = []
    for tile_m in (200.0, 5000.0):      # many small tiles vs a single tile holding everything
        sim, h, suite = altimeter_dvl_on_replay(
            tiled(tmp_path / str(tile_m), tile_m, 16), FRAME, fn, dem=dem, period_s=1.0,
            max_sensor_range_m=90.0)
        sim.AdvanceTo(0.5)
        c = sim.get_context()
        out.append((read(suite, c, "altitude_m")[0], read(suite, c, "dvl_ranges_m")))
        # The footprint spans four small tiles, but only one big tile.
        assert len(h.grid.keys_in_disc(x[0], x[1], 90.0)) == (1 if tile_m > 1000 else 4)
    assert out[0][0] == pytest.approx(out[1][0], abs=1e-3)
    assert out[0][1] == pytest.approx(out[1][1], abs=1e-3, nan_ok=True)
