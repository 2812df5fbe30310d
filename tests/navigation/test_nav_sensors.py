"""Sensor models: pressure/depth, compass, attitude, GPS acquisition, USBL, energy, seeds."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from augdrake import sensors as S
from augdrake.errors import InputError
from augdrake.geo import LocalFrame, distance_m
from augdrake import layouts as L
from augdrake import navsuite as NS
from augdrake.physics.glider import NO_BOTTOM
from augdrake.systems.nav_sensors import Usbl
from augdrake.systems.navigation import (F_LAT, F_LON, F_TIME, F_VALID, NavigationConfig,
                                         NavigationSuite)


# ---------------------------------------------------------------- pressure and depth

@pytest.mark.parametrize("model", ["teos10", "hydrostatic"])
@pytest.mark.parametrize("lat", [0.0, 41.5, 54.75, 80.0])
def test_pressure_depth_round_trip_below_1cm(model, lat):
    depths = np.concatenate([np.linspace(0.0, 10.0, 41), np.linspace(10.0, 1000.0, 100)])
    worst = max(abs(S.depth_from_gauge_pressure(S.gauge_pressure_pa(d, lat, model, 1025.0),
                                                lat, model, 1025.0) - d) for d in depths)
    assert worst < 0.01


def test_teos10_table_matches_gsw_within_a_millimetre():
    tab = S.Teos10Table(54.75)
    depths = np.concatenate([np.linspace(0.0, 50.0, 501), np.linspace(50.0, 11990.0, 997)])
    worst = max(abs(tab.pressure_pa(d) - S.gauge_pressure_pa(d, 54.75)) for d in depths)
    assert worst < 10.0  # Pa, i.e. < 1 mm of water
    assert tab.pressure_pa(12500.0) == S.gauge_pressure_pa(12500.0, 54.75)  # beyond: exact


def test_glider_depth_rule_bias_in_sea_and_fresh_water():
    # m_depth = m_pressure / 0.1 bar/m over-reads depth in sea water (~0.8 % at 10 m, ~1 % at
    # 1000 m with TEOS-10) and under-reads in fresh water (rho g < 1e4 Pa/m).
    for z, lo, hi in ((10.0, 1.006, 1.010), (100.0, 1.007, 1.010), (1000.0, 1.009, 1.012)):
        ratio = S.glider_depth_m(S.gauge_pressure_pa(z, 45.0)) / z
        assert lo < ratio < hi
    fresh = S.glider_depth_m(S.gauge_pressure_pa(50.0, 45.0, "hydrostatic", 1000.0)) / 50.0
    assert fresh == pytest.approx(1000.0 * S.gravity(45.0) / 1e4, rel=1e-12)
    assert fresh < 0.985
    assert S.glider_depth_m(-300.0) == 0.0  # surface readings below 0 clip to 0


def test_measured_pressure_noise_and_quantisation():
    cfg = S.PressureSensorConfig()
    noise = S.NoiseStream(cfg.seed, S.STREAM_PRESSURE, 1)
    true_p = S.gauge_pressure_pa(30.0, 54.0)
    ps = np.array([S.measure_pressure(cfg, 30.0, 54.0, 1025.0, noise.normals(k)[0])[0]
                   for k in range(4000)])
    assert np.std(ps - true_p) == pytest.approx(0.002e5, rel=0.05)
    assert abs(np.mean(ps - true_p)) < 0.0002e5
    steps = ps / (cfg.resolution_bar * 1e5)
    assert np.allclose(steps, np.round(steps), atol=1e-6)


# ---------------------------------------------------------------- compass, attitude

def test_compass_is_true_minus_declination_wrapped():
    cfg = S.CompassConfig(declination_deg=12.0, sigma_rad=0.0)
    assert S.magnetic_heading(cfg, math.radians(100.0)) == pytest.approx(math.radians(88.0))
    h = S.magnetic_heading(cfg, math.radians(5.0))  # wraps into [0, 2 pi)
    assert h == pytest.approx(math.radians(353.0))
    assert cfg.mag_var_rad == pytest.approx(-math.radians(12.0))  # m_gps_mag_var = -D
    west = S.CompassConfig(declination_deg=-3.0, sigma_rad=0.0)
    assert S.magnetic_heading(west, 0.0) == pytest.approx(math.radians(3.0))
    dev = S.CompassConfig(deviation_rad=(0.01, 0.0, 0.0, 0.02), sigma_rad=0.0)
    psi = 1.0
    assert S.magnetic_heading(dev, psi) == pytest.approx(psi + 0.01 * math.sin(psi)
                                                         + 0.02 * math.cos(2 * psi))


def test_wmm_declination_at_woods_hole_and_limits():
    import datetime as dt
    when = dt.datetime(2021, 4, 10, 14, 52, tzinfo=dt.timezone.utc)
    d = S.wmm_declination_deg(41.535, -70.685, when)
    assert -15.0 < d < -13.5          # about 14 deg west off Cape Cod
    assert 3.0 < S.wmm_declination_deg(54.75, 15.10, when) < 6.5   # Bornholm: east
    cfg = S.resolve_declination(S.CompassConfig(declination_model="wmm"), 41.535, -70.685, when)
    assert cfg.declination_deg == d and cfg.mag_var_rad == pytest.approx(-math.radians(d))
    with pytest.raises(InputError, match="start date"):
        S.resolve_declination(S.CompassConfig(declination_model="wmm"), 41.5, -70.7)
    with pytest.raises(InputError, match="no World Magnetic Model"):
        S.wmm_declination_deg(41.5, -70.7, dt.datetime(2045, 1, 1, tzinfo=dt.timezone.utc))


def _state_source(builder, x):
    return builder.AddSystem(ConstantVectorSource(np.asarray(x, float))).get_output_port()


def _suite(frame=None, **cfgs):
    """A NavigationSuite with the given sub-configs (pressure=..., imu=..., ...)."""
    return NavigationSuite(dataclasses.replace(NavigationConfig(), **cfgs),
                           frame or LocalFrame(41.5, -70.7))


def _actuators(battery=0.0, ballast=0.0, fin=0.0, power=0.0):
    a = [0.0] * L.ACTUATOR_STATE_SIZE
    a[L.A_BATTERY_M], a[L.A_BALLAST_M3], a[L.A_FIN_RAD], a[L.A_POWER_W] = \
        battery, ballast, fin, power
    a[L.A_THRUST_N] = math.nan
    return a


def _eval(system, port, x, t=0.0, water=None):
    ctx = system.CreateDefaultContext()
    ctx.SetTime(t)
    system.GetInputPort("state").FixValue(ctx, np.asarray(x, float))
    system.GetInputPort("actuator_state").FixValue(ctx, _actuators())
    if water is not None:
        system.GetInputPort("water_at_vehicle").FixValue(ctx, np.asarray(water, float))
    return system.GetOutputPort(port).Eval(ctx).copy()


def test_imu_and_compass_systems_report_the_plant_attitude():
    x = np.zeros(12)
    x[3:6] = [0.1, -0.45, 7.0]      # roll, pitch (nose down), yaw beyond 2 pi
    x[9:12] = [0.01, 0.02, -0.03]
    suite = _suite(imu=S.ImuConfig(sigma_attitude_rad=0.0, sigma_rate_rad_s=0.0,
                                   bias_pitch_rad=0.01),
                   compass=S.CompassConfig(declination_deg=-10.0, sigma_rad=0.0))
    a = _eval(suite, "attitude", x)
    assert a == pytest.approx([0.1, -0.44, 7.0 - 2 * math.pi, 0.01, 0.02, -0.03])
    assert _eval(suite, "magnetic_heading_rad", x)[0] == pytest.approx(
        S.wrap_2pi(7.0 + math.radians(10.0)))
    # The plain models (no Context) give the same numbers.
    assert NS.AttitudeModel(suite.cfg.imu).measure(0.0, x.tolist()) == tuple(a)
    assert NS.CompassModel(suite.cfg.compass).measure(0.0, 7.0) == \
        _eval(suite, "magnetic_heading_rad", x)[0]
    # Noise is held over a sample period and changes with the next one.
    noisy = _suite()
    assert np.array_equal(_eval(noisy, "attitude", x, 4.0), _eval(noisy, "attitude", x, 7.9))
    assert not np.array_equal(_eval(noisy, "attitude", x, 4.0), _eval(noisy, "attitude", x, 8.0))


def test_pressure_system_uses_density_input_for_hydrostatic_model():
    x = np.zeros(12)
    x[2] = 20.0
    suite = _suite(LocalFrame(54.0, 10.0), pressure=S.PressureSensorConfig(
        model="hydrostatic", sigma_bar=0.0, resolution_bar=0.0))
    out = _eval(suite, "pressure", x, water=[0.0, 0.0, 0.0, 1005.0, NO_BOTTOM])
    assert out[0] == pytest.approx(1005.0 * S.gravity(54.0) * 20.0)
    assert out[1] == pytest.approx(out[0] / 1e4)
    assert out[2] == 1.0
    # No density given (NaN, or no water input): the config's density.
    rho = suite.cfg.pressure.density_kg_m3
    for water in ([0.0, 0.0, 0.0, math.nan, NO_BOTTOM], None):
        assert _eval(suite, "pressure", x, water=water)[0] == pytest.approx(
            rho * S.gravity(54.0) * 20.0)


# ---------------------------------------------------------------- GPS

def _run_gps(times, depths, cfg, t_end, north=None):
    frame = LocalFrame(41.5, -70.7)
    X = np.zeros((12, len(times)))
    X[2] = depths
    if north is not None:
        X[0] = north
    b = DiagramBuilder()
    src = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, X)))
    gps = b.AddSystem(_suite(frame, gps=cfg))
    b.Connect(src.get_output_port(), gps.GetInputPort("state"))
    b.Connect(_state_source(b, _actuators()), gps.GetInputPort("actuator_state"))
    sim = Simulator(b.Build())
    ctx = sim.get_mutable_context()
    out = []
    for t in np.arange(0.0, t_end + 1e-9, cfg.check_period_s):
        sim.AdvanceTo(t)
        out.append(gps.GetOutputPort("gps_fix").Eval(gps.GetMyContextFromRoot(ctx)).copy())
    return np.array(out), frame


def test_gps_silent_at_depth_and_fixes_within_its_delay_after_surfacing():
    cfg = S.GpsConfig(time_to_first_fix_s=47.0, sigma_m=0.0)
    # Climbing steadily at 0.1 m/s from 20 m: the antenna breaks 0.5 m at t = 195.
    times = np.array([0.0, 200.0, 400.0])
    depths = np.array([20.0, 0.0, 0.0])
    out, frame = _run_gps(times, depths, cfg, 320.0)
    t = np.arange(0.0, 320.0 + 1e-9, 4.0)
    valid = out[:, F_VALID] > 0.5
    assert not valid[t < 195.0 + 47.0].any()
    first = t[valid][0]
    assert 195.0 + 47.0 <= first < 195.0 + 47.0 + cfg.check_period_s
    assert valid[t >= first].all()
    assert np.isnan(out[t < first, F_LAT]).all()  # no position before the first fix
    assert out[-1, F_TIME] == pytest.approx(320.0)
    assert out[-1, F_LAT] == pytest.approx(41.5) and out[-1, F_LON] == pytest.approx(-70.7)


def test_gps_dip_below_threshold_resets_acquisition():
    cfg = S.GpsConfig(time_to_first_fix_s=45.0, sigma_m=0.0)
    # Surface from 0, dip to 3 m around t = 30, back at the surface at t = 40.
    times = np.array([0.0, 24.0, 30.0, 36.0, 40.0, 300.0])
    depths = np.array([0.0, 0.0, 3.0, 3.0, 0.0, 0.0])
    out, _ = _run_gps(times, depths, cfg, 160.0)
    t = np.arange(0.0, 160.0 + 1e-9, 4.0)
    valid = out[:, F_VALID] > 0.5
    # Resurfaced through 0.5 m at t = 39.5: no fix until 84.5, then at the next check.
    assert not valid[t < 84.5].any()
    assert t[valid][0] == 88.0


def test_gps_noise_is_gauss_markov_with_the_configured_sigma():
    cfg = S.GpsConfig(sigma_m=2.5, correlation_time_s=300.0, seed=11)
    s = S.gps_initial_state()
    frame = LocalFrame(41.5, -70.7)
    noise = S.NoiseStream(cfg.seed, S.STREAM_GPS, 2)
    errs = []
    for k in range(20000):
        s = S.gps_take_fix(cfg, s, 30.0 * k, 0.0, 0.0, noise.normals(k), frame)
        errs.append((s[S.G_LAST_N], s[S.G_LAST_E]))
    e = np.array(errs)
    assert np.std(e[:, 0]) == pytest.approx(2.5, rel=0.06)
    lag = 10  # 300 s
    rho = np.corrcoef(e[:-lag, 1], e[lag:, 1])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.06)
    # The fix's lat/lon is the noisy north/east through the mission frame.
    lat, lon = frame.to_latlon(s[S.G_LAST_N], s[S.G_LAST_E])
    assert s[S.G_LAST_LAT] == lat and s[S.G_LAST_LON] == lon


def test_gps_ttff_lognormal_is_seeded_and_clipped():
    cfg = S.GpsConfig(ttff_log_sigma=0.6, seed=5)
    a = [S.time_to_first_fix(cfg, n) for n in range(200)]
    assert a == [S.time_to_first_fix(cfg, n) for n in range(200)]
    assert min(a) >= 20.0 and max(a) <= 120.0
    assert len(set(a)) > 50
    other = S.GpsConfig(ttff_log_sigma=0.6, seed=6)
    assert a != [S.time_to_first_fix(other, n) for n in range(200)]
    with pytest.raises(InputError, match="ttff_max_s"):
        S.GpsConfig(ttff_min_s=50.0, ttff_max_s=40.0).validate()


# ---------------------------------------------------------------- USBL

def test_usbl_range_bearing_and_range_dependent_noise():
    cfg = S.UsblConfig(sigma_range_m=0.0, sigma_range_frac=0.0, sigma_bearing_rad=0.0,
                       sigma_depth_m=0.0, max_range_m=2000.0)
    m = S.usbl_measure(cfg, (300.0, 400.0, 101.0), (0.0, 0.0, 1.0), 8.0, 1)
    assert m[S.U_VALID] == 1.0
    assert m[S.U_RANGE] == pytest.approx(math.sqrt(300**2 + 400**2 + 100**2))
    assert m[S.U_BEARING] == pytest.approx(math.atan2(400.0, 300.0))
    assert (m[S.U_NORTH], m[S.U_EAST]) == pytest.approx((300.0, 400.0))
    assert S.usbl_measure(cfg, (3000.0, 0.0, 10.0), (0, 0, 1), 8.0, 1)[S.U_VALID] == 0.0
    noisy = S.UsblConfig()
    near = [S.usbl_measure(noisy, (100.0, 0, 50), (0, 0, 1), 0, k)[S.U_RANGE] for k in range(2000)]
    far = [S.usbl_measure(noisy, (2500.0, 0, 50), (0, 0, 1), 0, k)[S.U_RANGE] for k in range(2000)]
    assert np.std(near) == pytest.approx(0.5 + 0.002 * math.hypot(100, 49), rel=0.1)
    assert np.std(far) == pytest.approx(0.5 + 0.002 * math.hypot(2500, 49), rel=0.1)


def test_usbl_system_samples_and_holds():
    x = np.zeros(12)
    x[:3] = [100.0, 0.0, 31.0]
    b = DiagramBuilder()
    src = _state_source(b, x)
    usbl = b.AddSystem(Usbl(S.UsblConfig(period_s=8.0)))
    b.Connect(src, usbl.get_input_port(0))
    sim = Simulator(b.Build())
    sim.AdvanceTo(20.0)
    m = usbl.get_output_port(0).Eval(usbl.GetMyContextFromRoot(sim.get_context()))
    assert m[S.U_TIME] == 16.0 and m[S.U_VALID] == 1.0
    assert m[S.U_RANGE] == pytest.approx(math.hypot(100.0, 30.0), abs=3.0)


# ---------------------------------------------------------------- energy

def test_pump_work_against_ambient_pressure_and_hotel_load():
    cfg = S.EnergyConfig(pump_efficiency=0.25, pump_energy_per_m3_j=0.0, hotel_power_w=1.0,
                         sensor_power_w={}, battery_motor_energy_per_m_j=0.0,
                         fin_energy_per_rad_j=0.0)
    s = S.energy_initial_state(ballast_m3=2e-4)
    p = 1025.0 * 9.81 * 100.0
    # Pump 200 cc out (more buoyant) at 100 m over 4 s: p V / eta plus 4 J of hotel load.
    s = S.energy_advance(cfg, s, 4.0, 0.0, 0.0, 0.0, p, 0.0)
    assert s[S.E_ENERGY_J] == pytest.approx(p * 2e-4 / 0.25 + 4.0)
    # Taking the water back in is pressure-assisted: only the hotel load.
    s2 = S.energy_advance(cfg, s, 8.0, 2e-4, 0.0, 0.0, p, 0.0)
    assert s2[S.E_ENERGY_J] - s[S.E_ENERGY_J] == pytest.approx(4.0)
    # Re-evaluating at the same time adds nothing (Drake evaluates before and after updates).
    assert np.array_equal(S.energy_advance(cfg, s2, 8.0, 2e-4, 0.0, 0.0, p, 0.0), s2)
    v_full = S.battery_voltage(cfg, 0.0, 0.0)
    assert S.battery_voltage(cfg, 75.0, 0.0) == pytest.approx(12.5)
    assert S.battery_voltage(cfg, 0.0, 30.0) == pytest.approx(v_full - 30.0 / 15.0 * 0.1)


def test_battery_monitor_integrates_thruster_power():
    cfg = S.EnergyConfig(capacity_ah=10.0, hotel_power_w=0.0, sensor_power_w={})
    b = DiagramBuilder()
    x = np.zeros(12)
    bm = b.AddSystem(_suite(LocalFrame(45.0, 0.0), energy=cfg))
    b.Connect(_state_source(b, x), bm.GetInputPort("state"))
    b.Connect(_state_source(b, _actuators(power=15.0)), bm.GetInputPort("actuator_state"))
    sim = Simulator(b.Build())
    sim.AdvanceTo(3600.0)
    out = bm.GetOutputPort("battery").Eval(bm.GetMyContextFromRoot(sim.get_context()))
    assert out[4] == pytest.approx(15.0 * 3600.0)          # J
    # 15 W for an hour from a 15 V battery ~ 1 Ah (voltage sags as it drains).
    assert 1.0 < out[1] < 1.0 * 15.0 / 14.5
    assert out[2] == pytest.approx(10.0 - out[1])
    assert out[0] < 15.0


def test_energy_config_is_validated():
    with pytest.raises(InputError, match="voltage_empty_v"):
        S.EnergyConfig(voltage_full_v=10.0, voltage_empty_v=12.0).validate()
    with pytest.raises(InputError, match="sensor_power_w.gps"):
        S.EnergyConfig(sensor_power_w={"gps": -1.0}).validate()


# ---------------------------------------------------------------- seeds

def test_noise_streams_reproducible_and_seed_dependent():
    a = S.NoiseStream(42, S.STREAM_COMPASS, 3)
    b = S.NoiseStream(42, S.STREAM_COMPASS, 3)
    c = S.NoiseStream(43, S.STREAM_COMPASS, 3)
    za = np.array([a.normals(k) for k in range(50)])
    zb = np.array([b.normals(k) for k in range(50)])
    zc = np.array([c.normals(k) for k in range(50)])
    assert np.array_equal(za, zb)
    assert not np.allclose(za, zc)
    assert abs(np.corrcoef(za.ravel(), zc.ravel())[0, 1]) < 0.2
    with pytest.raises(InputError):
        S.NoiseStream(-1, 1, 1)


def test_noise_stream_block_path_equals_the_one_sample_definition():
    # sequential reads use the uint64-array hashing of a block of samples; random reads and
    # the definition (_normals_one) must give the very same numbers, across block edges
    for seed, stream, n in ((0, S.STREAM_PRESSURE, 1), (2, S.STREAM_ATTITUDE, 6),
                            (2 ** 63 + 7, S.STREAM_GPS, 2), (12345, S.STREAM_COMPASS, 5)):
        seq, ref = S.NoiseStream(seed, stream, n), S.NoiseStream(seed, stream, n)
        k0 = 2 ** 40 - 3
        ks = list(range(k0, k0 + 2 * S.NoiseStream.BLOCK + 5)) + [k0 + 7, k0 + 10 ** 6, 17]
        for k in ks:
            assert seq.normals(k) == ref._normals_one(k)
    ns = S.NoiseStream(9, S.STREAM_ATTITUDE, 6)
    z = np.array([ns.normals(k) for k in range(3000)])
    assert abs(z.mean()) < 0.05 and abs(z.std() - 1.0) < 0.05
