"""The processed-DEM cache (augdrake.environment.dem.load_dem): a cached grid is the computed
one bit for bit, and any change of its inputs (the file, the section, the mission points)
computes it afresh."""

import os

import numpy as np

from augdrake.environment import dem as D
from augdrake.environment.dem import DemConfig, load_dem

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
