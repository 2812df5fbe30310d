"""The DEM's fast paths give exactly what the slow ones give: the processed-DEM cache
(load_dem: a cached grid is the computed one bit for bit, and any change of its inputs, the
file, the section or the mission points, computes it afresh) and the one-point depth lookup."""

import os

import numpy as np
import pytest

from augdrake.environment import dem as D
from augdrake.environment.dem import DemConfig, LocalDem, load_dem

from .test_dem_window import FRAME, POINTS, regional_nc


def test_cached_grid_equals_the_computed_one_and_follows_its_inputs(tmp_path, monkeypatch):
    monkeypatch.setenv("AUGDRAKE_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("AUGDRAKE_NO_DEM_CACHE", raising=False)
    src = tmp_path / "regional.nc"
    regional_nc(src, half_deg=0.4, step=0.01)
    cfg = DemConfig(file=src, resolution_m=500.0)
    calls = []
    real = D._project
    monkeypatch.setattr(D, "_project", lambda *a: calls.append(a) or real(*a))

    first = load_dem(cfg, FRAME, POINTS)
    again = load_dem(cfg, FRAME, POINTS)
    assert len(calls) == 1 and len(list((tmp_path / "cache" / "dem").glob("*.npz"))) == 1
    for a, b in ((first, again),):
        assert np.array_equal(a.depth, b.depth, equal_nan=True)
        assert (a.north0, a.east0, a.res, a.source, a.checksum) == \
            (b.north0, b.east0, b.res, b.source, b.checksum)
    assert not again.depth.flags.writeable

    load_dem(DemConfig(file=src, resolution_m=400.0), FRAME, POINTS)      # another section
    load_dem(cfg, FRAME, POINTS[:1])                                      # another window
    assert len(calls) == 3
    # a rewritten file (new contents, new mtime) is read again
    regional_nc(src, half_deg=0.4, step=0.02)
    os.utime(src, ns=(os.stat(src).st_atime_ns, os.stat(src).st_mtime_ns + 10**9))
    changed = load_dem(cfg, FRAME, POINTS)
    assert len(calls) == 4 and not np.array_equal(changed.depth, first.depth, equal_nan=True)

    monkeypatch.setenv("AUGDRAKE_NO_DEM_CACHE", "1")
    load_dem(cfg, FRAME, POINTS)
    assert len(calls) == 5


def test_a_cached_grid_is_checked_for_units_as_the_computed_one(tmp_path, monkeypatch):
    """The unit check's median slope is kept with the cached grid: the same statistic, so the
    same warning (or none) from the cache as from the computation."""
    import warnings
    monkeypatch.setenv("AUGDRAKE_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("AUGDRAKE_NO_DEM_CACHE", raising=False)
    gentle, steep = tmp_path / "gentle.nc", tmp_path / "steep.nc"
    regional_nc(gentle, half_deg=0.4, step=0.01)
    regional_nc(steep, half_deg=0.4, step=0.01)
    cfg = DemConfig(file=steep, resolution_m=500.0)
    slopes = []
    real = D._median_slope
    monkeypatch.setattr(D, "_median_slope", lambda dem: slopes.append(real(dem)) or slopes[-1])
    # a slope no seafloor has in metres: 1000 m deeper every 500 m cell northward
    ramp = 10.0 + 1000.0 * np.arange(50.0)[:, None] + np.zeros((50, 100))
    monkeypatch.setattr(D, "_project", lambda *a: LocalDem(0.0, 0.0, 500.0, ramp))
    for _ in range(2):      # computed, then cached
        with pytest.warns(UserWarning, match=r"median seafloor slope \d+ deg"):
            load_dem(cfg, FRAME, POINTS)
    assert len(slopes) == 1 and slopes[0] > 1.0
    monkeypatch.undo()
    monkeypatch.setenv("AUGDRAKE_CACHE", str(tmp_path / "cache"))
    for _ in range(2):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            load_dem(DemConfig(file=gentle, resolution_m=500.0), FRAME, POINTS)


def test_one_point_depth_is_the_bilinear_depth_bit_for_bit():
    rng = np.random.default_rng(7)
    depth = rng.uniform(10.0, 50.0, (120, 90))
    depth[5, 5] = depth[60, 70] = np.nan
    dem = LocalDem(-500.0, -700.0, 7.3, depth)
    pts = rng.uniform(-600.0, 700.0, (20000, 2))
    # the grid's corners and edges exactly, where the cell index is clipped
    pts[:4] = [(dem.north0, dem.east0), (dem.north_max, dem.east_max),
               (dem.north_max, dem.east0), (dem.north0 + 3.1, dem.east_max)]
    many = dem.depth_at(pts[:, 0], pts[:, 1])
    one = np.array([dem.depth_at_point(float(n), float(e)) for n, e in pts])
    assert np.array_equal(many, one, equal_nan=True)
    assert 1000 < np.isnan(one).sum() < 19000 and np.isfinite(one[:4]).all()
