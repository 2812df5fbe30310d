"""Rendered range sensors vs analytic geometry (flat, sloped, stepped seafloors).

Done-when target: altimeter and DVL beams within 0.5 % of range + 0.1 m.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.geometry import SceneGraph
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.environment.dem import DemConfig, LocalDem
from augdrake.geo import LocalFrame
from augdrake.systems.bathymetry import ReplayedState, add_bathymetry, rotation_ned_body
from augdrake.systems.range_sensors import (Altimeter, AltimeterConfig, DvlConfig, Multibeam,
                                            MultibeamConfig)

sys.path.insert(0, str(Path(__file__).parent))
from sensor_rig import add_sensor_suite, read  # noqa: E402

FRAME = LocalFrame(41.5, -70.7)
RES = 5.0


def grid_dem(fn, half=1200.0, res=RES):
    n = np.arange(-half, half + res / 2, res)
    N, E = np.meshgrid(n, n, indexing="ij")
    return LocalDem(-half, -half, res, fn(N, E).astype(float))


def tol(r):
    return 0.005 * r + 0.1


class Rig:
    """Seafloor + one vehicle with altimeter and DVL (in a NavigationSuite) and multibeam
    (noise off unless given). ``alt``, ``dvl``, ``mb``: the sensors' plain objects."""

    def __init__(self, dem, state, tmp, alt=None, dvl=None, mb=None, current=None):
        b = DiagramBuilder()
        sg = b.AddSystem(SceneGraph())
        self.h = add_bathymetry(b, sg, DemConfig(tile_m=600.0, overlap_m=20.0, cache_dir=tmp),
                                FRAME, dem=dem, max_sensor_range_m=150.0)
        src = b.AddSystem(ConstantVectorSource(np.asarray(state, float))) \
            if not callable(state) else b.AddSystem(ReplayedState(state))
        out = src.get_output_port()
        self.suite = add_sensor_suite(
            b, out, self.h.grid, query=sg.get_query_output_port(), current=current,
            altimeter=alt or AltimeterConfig(sigma_m=0, sigma_fraction=0, dropout=0),
            dvl=dvl or DvlConfig(sigma_mps=0))
        self.mb_system = b.AddSystem(Multibeam(
            mb or MultibeamConfig(sigma_m=0, sigma_fraction=0), self.h.grid))
        self.alt, self.dvl = self.suite.altimeter, self.suite.dvl
        self.mb = self.mb_system.swath
        b.Connect(out, self.h.tiles.get_input_port(0))
        b.Connect(out, self.h.poses["glider"].get_input_port())
        b.Connect(sg.get_query_output_port(), self.mb_system.GetInputPort("query_object"))
        b.Connect(out, self.mb_system.GetInputPort("state"))
        self.diagram = b.Build()
        self.sim = Simulator(self.diagram)
        self.h.tiles.install(self.sim)

    def at(self, t):
        self.sim.AdvanceTo(t)
        return self

    def out(self, sensor, port):
        system = self.mb_system if sensor is self.mb else self.suite
        return read(system, self.sim.get_context(), port)

    def query(self):
        return self.suite.GetInputPort("query_object").Eval(
            self.suite.GetMyContextFromRoot(self.sim.get_context()))


def beams_ned(sensor, state):
    return (rotation_ned_body(*state[3:6]) @ sensor.beams.dirs_b.T).T


def step_raycast(o, dirs, e_step, d_west, d_east):
    """Exact ranges to a vertical step at e = e_step (depth d_west for e < e_step)."""
    out = []
    for d in dirs:
        best = math.inf
        for depth, west in ((d_west, True), (d_east, False)):
            if d[2] > 0:
                t = (depth - o[2]) / d[2]
                e = o[1] + t * d[1]
                if (e < e_step) == west and t > 0:
                    best = min(best, t)
        if d[1] != 0:   # the wall face
            t = (e_step - o[1]) / d[1]
            z = o[2] + t * d[2]
            if t > 0 and min(d_west, d_east) <= z <= max(d_west, d_east):
                best = min(best, t)
        out.append(best)
    return np.array(out)


def test_flat_bottom_all_sensors(tmp_path):
    depth = 60.0
    x = np.zeros(12)
    x[0:3] = [30.0, -40.0, 12.0]
    x[4] = math.radians(-26)          # nominal dive: the altimeter beam is vertical
    x[5] = math.radians(70)
    x[6:9] = [0.35, 0.02, -0.01]
    rig = Rig(grid_dem(lambda N, E: np.full_like(N, depth)), x, tmp_path).at(0.5)
    # Outputs are held ping results: no direct feedthrough from state or query_object.
    for s in (rig.suite, rig.mb_system):
        held = [o for o in range(s.num_output_ports()) if s.get_output_port(o).get_name()
                .startswith(("altitude", "altimeter", "dvl", "multibeam"))]
        assert len(held) == (9 if s is rig.suite else 2)
        assert not any(s.HasDirectFeedthrough(i, o) for i in range(s.num_input_ports())
                       for o in held)
    h = depth - x[2]
    # Altimeter: vertical centre ray; the cone's shortest ray is the centre one on a flat bottom.
    alt = rig.out(rig.alt, "altitude_m")[0]
    assert alt == pytest.approx(h, abs=tol(h))
    assert rig.out(rig.alt, "altitude_valid")[0] == 1.0
    # DVL: beam ranges = h / (vertical component of each beam)
    B = beams_ned(rig.dvl, x)
    ref = h / B[:, 2]
    r = rig.out(rig.dvl, "dvl_ranges_m")
    assert np.all(np.abs(r - ref) <= tol(ref))
    assert rig.out(rig.dvl, "dvl_valid")[0] == 1.0
    assert rig.out(rig.dvl, "dvl_mode")[0] == 1.0
    assert rig.out(rig.dvl, "dvl_velocity_body") == pytest.approx(x[6:9], abs=1e-9)
    assert rig.out(rig.dvl, "dvl_altitude_m")[0] == pytest.approx(
        np.mean(ref) * math.cos(math.radians(30)), abs=tol(h))
    # Multibeam: every beam and its seafloor point.
    Bm = beams_ned(rig.mb, x)
    refm = h / Bm[:, 2]
    rm = rig.out(rig.mb, "multibeam_ranges_m")
    inr = refm <= rig.mb.cfg.max_range_m
    assert np.all(np.abs(rm[inr] - refm[inr]) <= tol(refm[inr]))
    assert np.isnan(rm[~inr]).all()
    pts = rig.out(rig.mb, "multibeam_points_ned").reshape(-1, 3)
    assert np.abs(pts[inr, 2] - depth).max() < 0.1


def test_sloped_bottom_with_roll_and_pitch(tmp_path):
    slope = 0.15                      # 8.5 deg, deepening to the east
    dem = grid_dem(lambda N, E: 50.0 + slope * E)
    x = np.zeros(12)
    x[0:3] = [-100.0, 150.0, 20.0]
    x[3:6] = [math.radians(4), math.radians(-20), math.radians(135)]
    rig = Rig(dem, x, tmp_path).at(0.5)
    for sensor, port in ((rig.dvl, "dvl_ranges_m"), (rig.mb, "multibeam_ranges_m")):
        B = beams_ned(sensor, x)
        ref = dem.raycast(x[:3], B, 400.0)
        # Exact plane intersection (the grid raycast agrees with it too).
        plane = (50.0 + slope * x[1] - x[2]) / (B[:, 2] - slope * B[:, 1])
        assert ref == pytest.approx(plane, abs=1e-5)
        r = rig.out(sensor, port)
        ok = plane <= sensor.max_range
        assert np.all(np.abs(r[ok] - plane[ok]) <= tol(plane[ok]))
        worst = np.max(np.abs(r[ok] - plane[ok]) / plane[ok])
        assert worst < 1e-3
    # Altimeter = shortest of centre + 4 cone rays.
    B = beams_ned(rig.alt, x)
    plane = (50.0 + slope * x[1] - x[2]) / (B[:, 2] - slope * B[:, 1])
    assert rig.out(rig.alt, "altitude_m")[0] == pytest.approx(plane.min(), abs=tol(plane.min()))


def test_stepped_bottom(tmp_path):
    # 15 m step at e = 0: 40 m deep to the west, a 25 m shelf to the east. On a 1 m grid the wall
    # is a one-cell ramp, so only beams that land on the floors (not on the wall) are compared.
    idx = np.arange(301)
    E = np.meshgrid(idx, idx, indexing="ij")[1] * 1.0 - 150.0
    dem = LocalDem(-150.0, -150.0, 1.0, np.where(E < 0, 40.0, 25.0))
    x = np.zeros(12)
    x[0:3] = [0.0, -6.0, 5.0]         # 6 m west of the step, flying north, level
    rig = Rig(dem, x, tmp_path).at(0.5)
    for sensor, port in ((rig.alt, "altitude_m"), (rig.dvl, "dvl_ranges_m"),
                         (rig.mb, "multibeam_ranges_m")):
        B = beams_ned(sensor, x)
        ref = step_raycast(x[:3], B, 0.0, 40.0, 25.0)
        hit_e = x[1] + ref * B[:, 1]
        hit_d = x[2] + ref * B[:, 2]
        on_floor = (np.abs(hit_e) > 1.5) & np.isclose(hit_d, np.where(hit_e < 0, 40.0, 25.0))
        r = rig.out(sensor, port)
        if sensor is rig.alt:        # centre + cone rays all land on the 40 m floor
            assert on_floor.all()
            assert r[0] == pytest.approx(ref.min(), abs=tol(ref.min()))
            continue
        sel = on_floor & (ref <= sensor.max_range)
        assert np.all(np.abs(r[sel] - ref[sel]) <= tol(ref[sel])), (sensor.name, r, ref)
        # Both levels are seen: beams to the east land on the shelf, to the west on the floor.
        assert (hit_d[sel] == 25.0).any() and (hit_d[sel] == 40.0).any()


def test_water_track_fallback_and_no_bottom(tmp_path):
    x = np.zeros(12)
    x[0:3] = [0.0, 0.0, 30.0]
    x[5] = math.radians(90)           # heading east
    x[6:9] = [0.4, 0.0, 0.05]
    current = [0.1, -0.2, 0.0]        # NED
    rig = Rig(grid_dem(lambda N, E: np.full_like(N, 400.0)), x, tmp_path, current=current).at(0.5)
    assert rig.out(rig.dvl, "dvl_mode")[0] == 2.0
    v_rel = x[6:9] - rotation_ned_body(*x[3:6]).T @ np.array(current)
    assert rig.out(rig.dvl, "dvl_velocity_body") == pytest.approx(v_rel, abs=1e-9)
    assert math.isnan(rig.out(rig.dvl, "dvl_altitude_m")[0])
    assert rig.out(rig.alt, "altitude_valid")[0] == 0.0
    assert math.isnan(rig.out(rig.alt, "altitude_m")[0])
    # 370 m of water below: every sensor proved "no bottom" from the DEM bound, no render at all.
    assert rig.alt.renders == 0 and rig.dvl.renders == 0 and rig.mb.renders == 0
    assert rig.alt.skips >= 1


def test_noise_is_seeded_and_bit_identical(tmp_path):
    x = np.zeros(12)
    x[2] = 10.0
    x[4] = math.radians(-26)
    dem = grid_dem(lambda N, E: np.full_like(N, 50.0))

    def run(seed):
        cfg = AltimeterConfig(period_s=1.0, seed=seed, dropout=0.2)
        rig = Rig(dem, x, tmp_path, alt=cfg)
        out = []
        for k in range(40):
            rig.at(k + 0.5)
            out.append((rig.out(rig.alt, "altitude_m")[0], rig.out(rig.alt, "altitude_valid")[0]))
        return np.array(out)

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, c, equal_nan=True)
    valid = a[:, 1] == 1
    assert 20 <= valid.sum() < 40     # ~20 % dropouts
    err = a[valid, 0] - 40.0
    sigma = 0.1 + 0.005 * 40.0
    assert np.abs(err).max() < 5 * sigma and np.std(err) > 0.3 * sigma


def test_grid_backend_without_scenegraph_matches_plane():
    """Sensors with the query port unconnected ray-cast the DEM grid (kinematic runs)."""
    from augdrake.environment.tiles import TileGrid
    slope = 0.1
    dem = grid_dem(lambda N, E: 40.0 + slope * N)
    x = np.zeros(12)
    x[0:3] = [50.0, 0.0, 10.0]
    x[4] = math.radians(-26)
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource(x))
    grid = TileGrid(dem, 600.0, 20.0)
    suite = add_sensor_suite(b, src.get_output_port(), grid,
                             altimeter=AltimeterConfig(sigma_m=0, sigma_fraction=0, dropout=0),
                             dvl=DvlConfig(sigma_mps=0))
    sim = Simulator(b.Build())
    sim.AdvanceTo(0.5)
    c = sim.get_context()
    B = beams_ned(suite.altimeter, x)
    plane = (40.0 + slope * x[0] - x[2]) / (B[:, 2] - slope * B[:, 0])
    assert read(suite, c, "altitude_m")[0] == pytest.approx(plane.min(), abs=1e-6)
    v = read(suite, c, "dvl_velocity_body")
    assert v == pytest.approx(x[6:9], abs=1e-9)


def test_seafloor_contact_is_isolated_and_can_stop_the_run():
    from augdrake.systems.bathymetry import SeafloorContact, straight_track
    dem = grid_dem(lambda N, E: 30.0 + 0.0 * N)
    fn = straight_track([0.0, 0.0, 10.0], 0.0, 0.5, 0.0, depth_rate_mps=0.2)  # sinking 0.2 m/s
    hits = []
    for terminate in (False, True):
        b = DiagramBuilder()
        src = b.AddSystem(ReplayedState(fn))
        sc = b.AddSystem(SeafloorContact(dem, 0.5, terminate=terminate,
                                         on_contact=lambda t, x: hits.append(t)))
        b.Connect(src.get_output_port(), sc.get_input_port(0))
        sim = Simulator(b.Build())
        sim.get_mutable_integrator().set_maximum_step_size(10.0)
        sim.get_mutable_context().SetAccuracy(1e-4)   # witness isolation needs an accuracy
        st = sim.AdvanceTo(300.0)
        # 19.5 m of clearance at 0.2 m/s: contact at t = 97.5 s
        assert len(sc.contacts) == 1
        assert sc.contacts[0][0] == pytest.approx(97.5, abs=0.05)
        end = sim.get_context().get_time()
        assert (end == pytest.approx(97.5, abs=0.05)) if terminate else end == 300.0
    assert len(hits) == 2


def test_lever_arm_and_altimeter_vertical_in_a_nominal_dive(tmp_path):
    # Spec 10.6: the altimeter beam is vertical at -26 deg pitch.
    a = Altimeter(AltimeterConfig())
    x = np.zeros(12)
    x[4] = math.radians(-26)
    assert beams_ned(a, x)[0] == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)
    # Sensors 1 m forward and 0.3 m below the vehicle origin, vehicle pitching and yawing.
    off = (1.0, 0.0, 0.3)
    x = np.zeros(12)
    x[0:3] = [10.0, 20.0, 15.0]
    x[4] = math.radians(-26)
    x[6:12] = [0.4, 0.0, 0.05, 0.0, 0.02, 0.05]
    quiet = dict(sigma_m=0, sigma_fraction=0)
    rig = Rig(grid_dem(lambda N, E: np.full_like(N, 55.0)), x, tmp_path,
              alt=AltimeterConfig(dropout=0, mount_offset_m=off, **quiet),
              dvl=DvlConfig(sigma_mps=0, mount_offset_m=off),
              mb=MultibeamConfig(mount_offset_m=off, **quiet)).at(0.5)
    R = rotation_ned_body(*x[3:6])
    origin = x[:3] + R @ np.array(off)
    assert rig.out(rig.alt, "altitude_m")[0] == pytest.approx(55.0 - origin[2], abs=1e-3)
    v_s = x[6:9] + np.cross(x[9:12], off)
    assert rig.out(rig.dvl, "dvl_velocity_body") == pytest.approx(v_s, abs=1e-9)
    pts = rig.out(rig.mb, "multibeam_points_ned").reshape(-1, 3)
    ok = np.isfinite(pts[:, 2])
    assert np.abs(pts[ok, 2] - 55.0).max() < 1e-3
    # The grid backend applies the same lever arm.
    from augdrake.environment.tiles import TileGrid
    g = TileGrid(grid_dem(lambda N, E: np.full_like(N, 55.0)), 600.0, 20.0, cache_dir=tmp_path)
    a2 = Altimeter(AltimeterConfig(mount_offset_m=off), g)
    assert a2.measure(None, x) == pytest.approx(55.0 - origin[2], abs=1e-6)


def test_two_vehicles_share_tiles(tmp_path):
    from augdrake.systems.bathymetry import BathymetryTiles
    dem = grid_dem(lambda N, E: np.full_like(N, 40.0))
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    h = add_bathymetry(b, sg, DemConfig(tile_m=600.0, overlap_m=20.0, cache_dir=tmp_path), FRAME,
                       dem=dem, vehicles=("g1", "g2"), max_sensor_range_m=100.0)
    assert [p.get_name() for p in (h.tiles.get_input_port(0), h.tiles.get_input_port(1))] == [
        "g1_state", "g2_state"]
    sensors = []
    for i, name in enumerate(("g1", "g2")):
        x = np.zeros(12)
        x[0:3] = [0.0, -800.0 + 1600.0 * i, 10.0]   # 1.6 km apart
        x[4] = math.radians(-26)                    # altimeter beam vertical
        src = b.AddSystem(ConstantVectorSource(x))
        b.Connect(src.get_output_port(), h.tiles.get_input_port(i))
        b.Connect(src.get_output_port(), h.poses[name].get_input_port())
        sensors.append(add_sensor_suite(
            b, src.get_output_port(), h.grid, query=sg.get_query_output_port(), name=name,
            altimeter=AltimeterConfig(sigma_m=0, sigma_fraction=0, dropout=0)))
    sim = Simulator(b.Build())
    h.tiles.install(sim)
    sim.AdvanceTo(0.5)
    c = sim.get_context()
    for suite in sensors:
        assert suite.altimeter.name.endswith("/altimeter")
        assert read(suite, c, "altitude_m")[0] == pytest.approx(30.0, abs=0.01)
    keys = h.tiles.loaded_keys
    assert len(keys) == len(set(keys))
    assert isinstance(h.tiles, BathymetryTiles)
    # Chunks around both vehicles, none in the 1.2 km between their pin discs.
    es = sorted({k[0] * h.grid.C for k in keys})
    assert min(es) < -700 and max(es) > 600 and not any(-300 < e < 200 for e in es)


def test_unknown_bottom_and_off_dem_give_no_echo(tmp_path):
    D = np.full((241, 241), 30.0)
    D[100:141, 100:141] = np.nan                      # 200 m unknown-bottom patch at the centre
    dem = LocalDem(-600.0, -600.0, 5.0, D)
    for pos, expect in (([0.0, 0.0, 10.0], False),    # over the hole: no echo, never a spike
                        ([5000.0, 0.0, 10.0], False),  # off the DEM
                        ([-400.0, -400.0, 10.0], True)):
        x = np.zeros(12)
        x[0:3] = pos
        x[4] = math.radians(-26)
        rig = Rig(dem, x, tmp_path / str(pos[0] + pos[1])).at(0.5)
        a = rig.out(rig.alt, "altitude_m")[0]
        assert (rig.out(rig.alt, "altitude_valid")[0] == 1.0) == expect
        if expect:
            assert a == pytest.approx(20.0, abs=0.01)
        else:
            assert math.isnan(a)
            assert np.isnan(rig.out(rig.mb, "multibeam_ranges_m")[60:68]).all()


def test_attitude_bound_skips_only_pings_that_render_empty(tmp_path):
    """The out-of-range bound with the attitude skips a ping only when every beam measured (and
    rendered) would come back empty; near the range limit it skips pings the attitude-free bound would
    render (a DVL beam 30 deg off vertical reaches ~78 m down at 90 m range)."""
    depth = 300.0
    dem = grid_dem(lambda N, E: depth + 0.01 * N)           # gently sloped
    x0 = np.zeros(12)
    x0[0:3] = [0.0, 0.0, 200.0]
    rig = Rig(dem, x0, tmp_path).at(0.5)
    rng = np.random.default_rng(4)
    extra_skips = 0
    q = rig.query()
    for s in (rig.alt, rig.dvl, rig.mb):
        for _ in range(40):
            x = x0.copy()
            x[2] = depth - rng.uniform(0.3, 1.1) * s.max_range     # around the range limit
            x[3:6] = rng.uniform(-0.5, 0.5), rng.uniform(-0.8, 0.8), rng.uniform(-3, 3)
            skip = s.provably_out_of_range(x)
            measured = s._echo(x, lambda: q)          # ray-cast (altimeter, DVL) or rendered
            if skip:
                assert np.isnan(measured).all(), (s.name, x[2:6])
                assert np.isnan(s.rendered_ranges(q, x)).all(), (s.name, x[2:6])
                gap = s.grid.min_depth_in_disc(x[0], x[1], s.reach) - x[2]
                extra_skips += gap <= s.reach         # the attitude-free bound would render
    assert extra_skips >= 10


def test_kept_generator_gives_the_fresh_philox_stream():
    """Pings reset one kept Philox to (seed, ping index) instead of building a new one: the
    draws equal a freshly built generator's, in any order of pings and seeds."""
    s = Altimeter(AltimeterConfig(period_s=4.0))
    for seed, t in ((7, 0.0), (7, 8.0), (2**63 + 5, 4.0), (7, 4.0), (7, 1e6), (9, 8.0)):
        fresh = np.random.Generator(np.random.Philox(key=seed, counter=int(round(t / 4.0))))
        g = s._rng(seed, t)
        assert g.random() == fresh.random()
        assert np.array_equal(g.standard_normal(5), fresh.standard_normal(5))
        # A partly used generator is reset, not continued.
        again = s._rng(seed, t).standard_normal(3)
        fresh = np.random.Generator(np.random.Philox(key=seed, counter=int(round(t / 4.0))))
        assert np.array_equal(again, fresh.standard_normal(3))


def test_removed_tile_under_the_footprint_raises(tmp_path):
    """The registered-chunk check is cached per SceneGraph geometry version: removing a chunk
    under the footprint must make the next ping raise, never report "no bottom"."""
    x = np.zeros(12)
    x[0:3] = [10.0, 10.0, 20.0]
    x[4] = math.radians(-26)
    rig = Rig(grid_dem(lambda N, E: np.full_like(N, 50.0)), x, tmp_path,
              alt=AltimeterConfig(period_s=1.0, dropout=0)).at(1.5)
    assert rig.alt.renders == 2                  # the second through the cached check
    assert rig.out(rig.alt, "altitude_m")[0] == pytest.approx(30.0, abs=1.0)
    tiles = rig.h.tiles
    key = rig.h.grid.chunk_keys_in_disc(x[0], x[1], 1.0)[0]
    sg = tiles.scene_graph
    root = rig.sim.get_mutable_context()
    sg.RemoveGeometry(sg.GetMyMutableContextFromRoot(root), tiles.source_id, tiles._gids.pop(key))
    with pytest.raises(RuntimeError, match="not loaded"):
        rig.at(2.5)


def test_disc_bound_covers_the_far_nodes_of_edge_cells():
    """min_depth_in_disc bounds the surface (bilinear patches / triangles) of every cell that
    meets the disc, including a shallow node just past the disc's bounding square."""
    from augdrake.environment.tiles import TileGrid
    res, b = 10.0, 16
    D = np.full((100, 100), 100.0)
    D[32, :] = 5.0                     # row 32 = first node of block 2 (rows 32..47)
    dem = LocalDem(0.0, 0.0, res, D)
    g = TileGrid(dem, 600.0, 20.0, block_cells=b)
    n, e, r = 150.0, 500.0, 165.0      # bounding square ends at n = 315, inside cell 31..32
    p = n + r                          # a point of the disc inside that cell
    assert dem.depth_at(p, e) < 100.0
    assert g.min_depth_in_disc(n, e, r) <= dem.depth_at(p, e)


def test_multibeam_without_return_is_the_full_computation_bitwise(tmp_path):
    """A provably empty multibeam ping writes constant NaNs: the same bytes as computing
    origin + NaN * direction for every beam (with a lever arm and any attitude)."""
    off = (0.5, -0.2, 0.3)
    x = np.zeros(12)
    x[0:3] = [20.0, -30.0, 100.0]
    x[3:6] = [0.2, -0.4, 2.0]
    rig = Rig(grid_dem(lambda N, E: np.full_like(N, 400.0)), x, tmp_path,
              mb=MultibeamConfig(mount_offset_m=off)).at(0.5)
    assert rig.mb.skips >= 1 and rig.mb.renders == 0
    R = rotation_ned_body(*x[3:6])
    r = np.full(rig.mb.cfg.beams, np.nan)
    pts = (x[:3] + R @ np.array(off))[None, :] + r[:, None] * (R @ rig.mb.beams.dirs_b.T).T
    assert rig.out(rig.mb, "multibeam_points_ned").tobytes() == pts.ravel().tobytes()
    assert rig.out(rig.mb, "multibeam_ranges_m").tobytes() == r.tobytes()
