"""End to end on the shipped real DEM: add_bathymetry(DemConfig()) -> rendered altimeter/DVL
agree with the grid ray cast of the same DEM over Buzzards Bay."""

import math

import numpy as np

from augdrake.environment.dem import DEFAULT_ORIGIN, DemConfig, seafloor_depth
from augdrake.geo import LocalFrame
from augdrake.systems.bathymetry import rotation_ned_body, straight_track


def test_buzzards_bay_run(tmp_path, altimeter_dvl_on_replay):
    frame = LocalFrame(*DEFAULT_ORIGIN)
    # 3 m deep heading north-west across Buzzards Bay (water 15-25 m), 200 s at 2 m/s.
    fn = straight_track([1200.0, -1300.0, 3.0], math.radians(315), 2.0, math.radians(-26))
    sim, h, suite = altimeter_dvl_on_replay(DemConfig(cache_dir=tmp_path), frame, fn,
                                            period_s=4.0, max_sensor_range_m=100.0)
    alt, dvl = suite.altimeter, suite.dvl
    n_ok = 0
    for k in range(50):
        sim.AdvanceTo(4.0 * k + 0.1)
        x = fn(4.0 * k)
        c = sim.get_context()
        ctx = suite.GetMyContextFromRoot(c)
        a = suite.GetOutputPort("altitude_m").Eval(ctx)[0]
        r = suite.GetOutputPort("dvl_ranges_m").Eval(ctx)
        R = rotation_ned_body(*x[3:6])
        ref_a = np.nanmin(h.dem.raycast(x[:3], (R @ alt.beams.dirs_b.T).T, 100.0))
        ref_r = h.dem.raycast(x[:3], (R @ dvl.beams.dirs_b.T).T, 90.0)
        # Vertical altimeter beam at -26 deg pitch: the centre ray sees the water depth.
        water = seafloor_depth(x[0], x[1], h.dem) - x[2]
        assert 5.0 < water < 30.0
        assert a <= water + 0.1
        # Triangles vs bilinear patches on real relief: a few cm (well inside 0.5 % + 0.1 m).
        assert abs(a - ref_a) <= 0.005 * ref_a + 0.1
        ok = np.isfinite(ref_r) & (ref_r > 1.0)
        assert np.all(np.abs(r[ok] - ref_r[ok]) <= 0.005 * ref_r[ok] + 0.1)
        n_ok += int(ok.sum())
    assert n_ok >= 150
    assert h.manager.loads >= 2      # the track crossed render chunks
