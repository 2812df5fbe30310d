"""Dead reckoning, the surfacing current estimate and glider_status, on known kinematic yos."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from augdrake import navigation as N
from augdrake import sensors as S
from augdrake import status as ST
from augdrake.geo import LocalFrame
from augdrake.systems.navigation import NavigationConfig, add_navigation

FRAME = LocalFrame(41.5, -70.7)


def perfect(cfg: NavigationConfig) -> NavigationConfig:
    """No noise, and a pressure rule that reads true depth (rho g = 0.1 bar/m)."""
    cfg.pressure = S.PressureSensorConfig(model="hydrostatic",
                                          density_kg_m3=1e4 / S.gravity(FRAME.lat0_deg),
                                          sigma_bar=0.0, resolution_bar=0.0)
    cfg.imu.sigma_attitude_rad = cfg.imu.sigma_rate_rad_s = 0.0
    cfg.compass.sigma_rad = 0.0
    cfg.gps.sigma_m = 0.0
    return cfg


def run(make_yo, cfg, *, current_ne=(0.0, 0.2), z_max=40.0, n_yos=2, heading_deg=90.0):
    t, X, info = make_yo(z_max=z_max, n_yos=n_yos, current_ne=current_ne,
                         heading_deg=heading_deg)
    traj = PiecewisePolynomial.FirstOrderHold(t, X)
    b = DiagramBuilder()
    src = b.AddSystem(TrajectorySource(traj))
    const = lambda v: b.AddSystem(ConstantVectorSource(np.atleast_1d(np.asarray(v, float)))) \
        .get_output_port()
    ports = add_navigation(b, cfg, FRAME, state=src.get_output_port(),
                           battery_position=const(0.01), ballast_volume=const(-1e-4),
                           fin_angle=const(0.02),
                           current_velocity=const([current_ne[0], current_ne[1], 0.0]))
    nlog = b.AddSystem(VectorLogSink(N.NAV_SIZE, 4.0))
    slog = b.AddSystem(VectorLogSink(ST.STATUS_SIZE, 4.0))
    b.Connect(ports.navigation, nlog.get_input_port())
    b.Connect(ports.glider_status, slog.get_input_port())
    sim = Simulator(b.Build())
    sim.AdvanceTo(info["t_end"])
    ctx = sim.get_context()
    nav = nlog.FindLog(ctx)
    return dict(t=nav.sample_times(), nav=nav.data(), status=slog.FindLog(ctx).data(),
                traj=traj, info=info)


def events(r, frm, to):
    """Rows where x_dr_state goes frm -> to."""
    d = r["nav"][N.N_DR_STATE]
    return [i for i in range(1, d.size) if d[i - 1] == frm and d[i] == to]


def estimates(r):
    """(vx, vy) after each completed estimate (3 -> 4)."""
    return [r["nav"][[N.N_WATER_VX, N.N_WATER_VY], i] for i in events(r, 3, 4)]


def dr_error_at_surfacing(r, mag_var=0.0):
    """|DR - truth| at each surfacing b (1 -> 2), in metres."""
    out = []
    for i in events(r, 1, 2):
        x, y = r["nav"][N.N_DR_SURF_X, i], r["nav"][N.N_DR_SURF_Y, i]
        n, e = N.ne_from_lmc(x, y, mag_var)
        true = r["traj"].value(r["t"][i]).ravel()
        out.append(math.hypot(n - true[0], e - true[1]))
    return out


def test_speed_relation_reproduces_the_logged_m_speed(test_data):
    # On comet-2016 the firmware's m_speed obeys |m_depth_rate| / tan(|m_pitch| + aoa).
    import csv
    rows = list(csv.DictReader(open(test_data / "flight" / "comet-2016-174_eng.csv")))
    cols = ("m_speed", "m_depth_rate", "m_pitch", "u_angle_of_attack")
    last = {}
    ratios = []
    for row in rows:
        for c in ("m_pitch", "u_angle_of_attack"):
            if row.get(c) not in (None, "", "nan"):
                last[c] = float(row[c])
        if any(row.get(c) in (None, "", "nan") for c in cols[:2]) or len(last) < 2:
            continue
        spd, rate = float(row["m_speed"]), float(row["m_depth_rate"])
        if spd > 0.05 and abs(last["m_pitch"]) > math.radians(11):
            ratios.append(N.speed_from_depth_rate(rate, last["m_pitch"],
                                                  abs(last["u_angle_of_attack"])) / spd)
    assert len(ratios) > 200
    assert np.median(ratios) == pytest.approx(1.0, abs=0.005)


def test_dr_error_grows_with_unmodelled_current_and_the_estimate_removes_it(make_yo):
    r = run(make_yo, perfect(NavigationConfig()))
    err1, err2 = dr_error_at_surfacing(r)
    T = r["nav"][N.N_DR_TIME, events(r, 1, 2)[0]]
    # First dive: no estimate yet, so DR misses the whole current drift (0.2 m/s x T).
    assert err1 == pytest.approx(0.2 * T, rel=0.05)
    assert err1 > 100.0
    # Second dive with u_use_current_correction: the estimate removes almost all of it.
    assert err2 < 0.03 * err1 and err2 < 3.0
    print(f"DR error at surfacing: dive 1 {err1:.1f} m, dive 2 {err2:.2f} m (T = {T:.0f} s)")


def test_no_correction_leaves_the_error(make_yo):
    cfg = perfect(NavigationConfig())
    cfg.dead_reckoning.use_current_correction = False
    r = run(make_yo, cfg)
    err1, err2 = dr_error_at_surfacing(r)
    assert err2 == pytest.approx(err1, rel=0.03)
    # Without correction the estimate is the error alone, not error + prior.
    (vx1, vy1), (vx2, vy2) = estimates(r)
    assert vx2 == pytest.approx(vx1, abs=0.005)


def test_depth_averaged_current_perfect_sensors_within_1cm_s(make_yo):
    # environment.md 10.6: perfect sensors and matched angle of attack.
    r = run(make_yo, perfect(NavigationConfig()), n_yos=1)
    (vx, vy), = estimates(r)
    i = events(r, 1, 2)[0]
    true_e, true_n = r["nav"][N.N_TRUE_AVG_VE, i], r["nav"][N.N_TRUE_AVG_VN, i]
    assert (true_e, true_n) == pytest.approx((0.2, 0.0), abs=1e-9)
    assert math.hypot(vx - 0.2, vy) < 0.01
    print(f"perfect sensors, 40 m yo: estimate ({vx:.4f}, {vy:.4f}) m/s")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_depth_averaged_current_realistic_sensors_one_yo(make_yo, seed):
    # Default noise (pressure 0.002 bar, pitch 0.1 deg, compass 0.5 deg, GPS 2.5 m
    # Gauss-Markov), the TEOS-10 pressure bias, one 100 m yo in a uniform 0.2 m/s current.
    r = run(make_yo, NavigationConfig().with_seed(seed), n_yos=1, z_max=100.0,
            current_ne=(0.0, 0.2))
    (vx, vy), = estimates(r)
    assert math.hypot(vx - 0.2, vy) < 0.02
    print(f"seed {seed}, 100 m yo: estimate ({vx:.4f}, {vy:.4f}) m/s")


def test_current_estimate_with_declination_and_oblique_current(make_yo):
    # LMC y is magnetic north; mapped back to true axes the estimate is the true current.
    cfg = perfect(NavigationConfig())
    cfg.compass.declination_deg = 15.0
    cur = (0.12, -0.16)  # north, east
    r = run(make_yo, cfg, current_ne=cur, heading_deg=30.0, n_yos=1)
    (vx, vy), = estimates(r)
    vn, ve = N.ne_from_lmc(vx, vy, cfg.compass.mag_var_rad)
    assert math.hypot(vn - cur[0], ve - cur[1]) < 0.01
    # Without the rotation the components would be 15 deg off: about 0.05 m/s here.
    assert math.hypot(vx - cur[1], vy - cur[0]) > 0.04
    # glider_status DR lat/lon undo the same rotation: at the first fix DR = GPS position.
    st, nav = r["status"], r["nav"]
    n, e = N.ne_from_lmc(nav[N.N_X_LMC], nav[N.N_Y_LMC], cfg.compass.mag_var_rad)
    lat, lon = FRAME.to_latlon(n, e)
    assert np.allclose(st[ST.S_DR_LAT_DEG], lat, rtol=0, atol=1e-10)
    assert np.allclose(st[ST.S_DR_LON_DEG], lon, rtol=0, atol=1e-10)
    fix = st[ST.S_GPS_VALID] > 0.5
    assert np.allclose(st[ST.S_DR_LAT_DEG][fix], st[ST.S_GPS_LAT_DEG][fix], rtol=0, atol=1e-9)


def test_seeds_reproduce_and_differ(make_yo):
    a = run(make_yo, NavigationConfig().with_seed(7), n_yos=1)
    b = run(make_yo, NavigationConfig().with_seed(7), n_yos=1)
    c = run(make_yo, NavigationConfig().with_seed(8), n_yos=1)
    assert np.array_equal(a["status"], b["status"], equal_nan=True)
    assert np.array_equal(a["nav"], b["nav"], equal_nan=True)
    assert not np.allclose(a["status"][ST.S_DEPTH_M], c["status"][ST.S_DEPTH_M])
    assert estimates(a)[0][0] != estimates(c)[0][0]


def test_glider_status_fields(make_yo):
    r = run(make_yo, perfect(NavigationConfig()), n_yos=1)
    st, nav, t = r["status"], r["nav"], r["t"]
    true = np.array([r["traj"].value(tt).ravel() for tt in t]).T
    # Depth from the pressure rule equals true depth here (rho g = 0.1 bar/m, no noise).
    assert np.allclose(st[ST.S_DEPTH_M], true[2], atol=1e-9)
    assert np.allclose(st[ST.S_PITCH_RAD], true[4])
    lat, lon = FRAME.to_latlon(true[0], true[1])
    assert np.allclose(st[ST.S_TRUE_LAT_DEG], lat) and np.allclose(st[ST.S_TRUE_LON_DEG], lon)
    dlat, dlon = FRAME.to_latlon(nav[N.N_Y_LMC], nav[N.N_X_LMC])  # declination 0: LMC = (e, n)
    assert np.allclose(st[ST.S_DR_LAT_DEG], dlat) and np.allclose(st[ST.S_DR_LON_DEG], dlon)
    assert np.array_equal(st[ST.S_X_LMC_M], nav[N.N_X_LMC])
    # GPS valid only at the surface; fix time never in the future.
    valid = st[ST.S_GPS_VALID] > 0.5
    assert (true[2][valid] <= 0.5).all() and valid.any() and not valid.all()
    assert (st[ST.S_GPS_FIX_TIME_S][valid] == t[valid]).all()
    # Vertical speed (+ up) from body velocities: about -0.143 m/s in the dive.
    dive = (true[2] > 5.0) & (true[4] < 0)
    assert np.allclose(st[ST.S_VERTICAL_SPEED_M_S][dive], -0.3 * math.sin(math.radians(28.5)))
    assert np.all(st[ST.S_FIN_ANGLE_RAD] == 0.02) and np.all(st[ST.S_BALLAST_VOLUME_M3] == -1e-4)
    # m_speed from depth rate in mid-dive equals the true horizontal speed through water.
    mid = (true[2] > 10.0) & (true[2] < 30.0) & (true[4] < 0)
    assert np.allclose(st[ST.S_SPEED_M_S][mid], 0.3 * math.cos(math.radians(28.5)), rtol=1e-3)
    assert np.all(np.isnan(st[ST.S_ALTITUDE_M])) and np.all(st[ST.S_ALTITUDE_VALID] == 0.0)
    # Battery: drains monotonically from the hotel load.
    ah = st[ST.S_COULOMB_AMPHR_TOTAL]
    assert np.all(np.diff(ah) >= 0) and ah[-1] > 0
    assert st[ST.S_BATTERY_VOLTAGE_V][0] == 15.0 and np.all(st[ST.S_BATTERY_VOLTAGE_V][1:] < 15.0)


def test_nav_advance_is_idempotent_at_a_fixed_time():
    cfg = N.NavConfig()
    s = N.nav_initial_state(cfg)
    rng = np.random.default_rng(0)
    t, depth = 0.0, 0.0
    for k in range(1, 400):
        t = 4.0 * k
        depth = max(0.0, 30.0 * math.sin(math.pi * k / 100.0))
        pitch = -0.45 if math.cos(math.pi * k / 100.0) > 0 else 0.45
        gps = depth < 0.3
        args = (t, depth, pitch, 1.0, gps, 100.0 + rng.normal(), 50.0, False, (0.1, 0.0))
        s1 = N.nav_advance(cfg, s, *args)
        s2 = N.nav_advance(cfg, s1, *args)
        assert np.array_equal(s1, s2, equal_nan=True), k
        s = s1
    assert s[N.N_N_ESTIMATES] >= 1


def test_current_estimate_is_clipped_to_max_water_speed():
    cfg = N.NavConfig(use_current_correction=False)
    s = N.nav_initial_state(cfg)
    s[N.N_DR_STATE] = N.UNDERWATER
    s[N.N_T_DIVE] = 0.0
    s = N.nav_advance(cfg, s, 100.0, 0.0, 0.0, 0.0, False, 0.0, 0.0)   # surfaced, no fix
    s = N.nav_advance(cfg, s, 104.0, 0.0, 0.0, 0.0, True, 600.0, 800.0)  # 1000 m error / 100 s
    assert math.hypot(s[N.N_WATER_VX], s[N.N_WATER_VY]) == pytest.approx(2.8)
    assert s[N.N_WATER_VY] / s[N.N_WATER_VX] == pytest.approx(800.0 / 600.0)


def test_navigation_config_loads_strictly_from_yaml():
    from augdrake import config
    from augdrake.errors import InputError
    text = ("gps: {time_to_first_fix_s: 60}\n"
            "compass: {declination_deg: -14.5}\n"
            "energy: {capacity_ah: 120, sensor_power_w: {gps: 0.5}}\n")
    c = config.from_dict(NavigationConfig, config.loads_yaml(text, "nav.yaml"), file="nav.yaml")
    assert c.gps.time_to_first_fix_s == 60.0 and c.energy.sensor_power_w == {"gps": 0.5}
    assert c.compass.mag_var_rad == pytest.approx(math.radians(14.5))
    with pytest.raises(InputError, match=r"nav.yaml:1: gps.ttff: unknown key"):
        config.from_dict(NavigationConfig, config.loads_yaml("gps: {ttff: 3}\n", "nav.yaml"),
                         file="nav.yaml")
    with pytest.raises(InputError, match="dead_reckoning.dive_depth_m"):
        config.from_dict(NavigationConfig, config.loads_yaml(
            "dead_reckoning: {surface_depth_m: 3}\n", "nav.yaml"), file="nav.yaml")


@pytest.mark.parametrize("min_dist, dr_dist, expect_vx", [(0.0, 100.0, 0.5),
                                                          (500.0, 100.0, 0.0),
                                                          (500.0, 600.0, 0.5)])
def test_min_segment_distance_gate(min_dist, dr_dist, expect_vx):
    cfg = N.NavConfig(use_current_correction=False, calc_water_vel_min_dist_m=min_dist)
    s = N.nav_initial_state(cfg)
    s[N.N_DR_STATE], s[N.N_T_DIVE] = N.UNDERWATER, 0.0
    s[N.N_DIVE_X] = s[N.N_DIVE_Y] = 0.0
    s[N.N_T_PREV], s[N.N_X_LMC] = 96.0, dr_dist   # DR thinks it went dr_dist m east
    s = N.nav_advance(cfg, s, 100.0, 0.0, 0.0, 0.0, False, 0.0, 0.0)            # surfaced
    s = N.nav_advance(cfg, s, 104.0, 0.0, 0.0, 0.0, True, dr_dist + 50.0, 0.0)  # 50 m off
    assert s[N.N_WATER_VX] == pytest.approx(expect_vx)
