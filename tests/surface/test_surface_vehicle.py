"""Kinematic ASV: waypoint following, crabbing into a cross current, station keeping on a moving
target and on a real glider, the 12-state output, strict config, and the USBL wiring."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from augdrake import config
from augdrake import sensors as S
from augdrake.errors import InputError
from augdrake.geo import LocalFrame
from augdrake.simconfig import make_simulator
from augdrake.systems.bathymetry import ReplayedState, ned_to_world, straight_track
from augdrake.systems.surface_vehicle import add_surface_vehicle, add_usbl
from augdrake.vehicles.surface import FollowConfig, SurfaceVehicleConfig, SurfaceWaypoint

FRAME = LocalFrame(41.545, -70.69)


def wp(n, e):
    lat, lon = FRAME.to_latlon(n, e)
    return SurfaceWaypoint(float(lat), float(lon))


def run(cfg, duration, current=(0.0, 0.0, 0.0), target_fn=None, x0=(0.0, 0.0, 0.0, 0.0),
        period=2.0):
    b = DiagramBuilder()
    target = b.AddSystem(ReplayedState(target_fn)).get_output_port() if target_fn else None
    cur = b.AddSystem(ConstantVectorSource(list(current))).get_output_port()
    p = add_surface_vehicle(b, cfg, FRAME, "asv", target_state=target, current=cur)
    logs = {}
    for name, port in (("state", p.state), ("wp", p.waypoint_index), ("vel", p.velocity_ned),
                       ("xcvr", p.transceiver_ned)):
        logs[name] = b.AddSystem(VectorLogSink(port.size(), period))
        b.Connect(port, logs[name].get_input_port())
    sim = make_simulator(b.Build())
    ctx = sim.get_mutable_context()
    p.set_initial_state(ctx, *x0)
    sim.Initialize()
    sim.AdvanceTo(duration)
    out = {k: v.FindLog(ctx).data() for k, v in logs.items()}
    out["t"] = logs["state"].FindLog(ctx).sample_times()
    return p, out


def test_waypoint_triangle_in_order_at_cruise_speed_within_limits():
    pts = [(1000.0, 0.0), (1000.0, 1000.0), (0.0, 0.0)]
    cfg = SurfaceVehicleConfig(waypoints=[wp(*q) for q in pts])
    p, o = run(cfg, 3600.0)
    np.testing.assert_allclose(p.waypoints_ne, pts, atol=1e-6)   # lat/lon round trip
    x, t, idx = o["state"], o["t"], o["wp"][0]
    # Reached in order, each when within the acceptance radius.
    assert list(np.unique(idx)) == [0.0, 1.0, 2.0, 3.0] and np.all(np.diff(idx) >= 0)
    for k, (n, e) in enumerate(pts):
        i = int(np.argmax(idx > k))
        assert math.hypot(x[0, i] - n, x[1, i] - e) < cfg.acceptance_radius_m + 2.0 * 2.0
    # Leg length / cruise speed plus the acceleration and turning lags (a few tens of s).
    total = 1000.0 + 1000.0 + math.hypot(1000.0, 1000.0) - 3 * cfg.acceptance_radius_m
    t_done = t[int(np.argmax(idx == 3.0))]
    assert total / cfg.cruise_speed_m_s < t_done < total / cfg.cruise_speed_m_s + 90.0
    # Then it holds station on the last waypoint.
    after = t > t_done + 300.0
    assert np.max(np.hypot(x[0, after], x[1, after])) < 3.0
    # Limits: speed through water (= |u| in still water) and turn rate.
    assert np.max(np.abs(x[6])) <= cfg.max_speed_m_s + 1e-9
    assert np.max(np.abs(x[11])) <= math.radians(cfg.max_turn_rate_deg_s) + 1e-9
    assert np.all(x[2] == 0.0) and np.all(x[3:5] == 0.0)


def test_crabs_into_a_cross_current_and_stays_on_the_line():
    cfg = SurfaceVehicleConfig(waypoints=[wp(2000.0, 0.0)])
    c = 0.5
    p, o = run(cfg, 1200.0, current=(0.0, c, 0.0))
    x, t = o["state"], o["t"]
    steady = (t > 200.0) & (x[0] < 1900.0)
    # Water velocity = ground (1.5 m/s along the bearing chi to the waypoint) - current
    # (0.5 E): about atan2(-0.5, 1.5) = -18.4 deg while chi stays near north.
    chi = np.arctan2(-x[1], 2000.0 - x[0])
    u = cfg.cruise_speed_m_s
    expect = np.arctan2(u * np.sin(chi) - c, u * np.cos(chi))
    np.testing.assert_allclose(x[5, steady], expect[steady], atol=2e-3)
    assert np.all(np.abs(expect[steady] - math.atan2(-c, u)) < 0.01)
    np.testing.assert_allclose(o["vel"][0, steady], cfg.cruise_speed_m_s, atol=5e-3)
    # Swept east only while speeding up and turning from north (a few tens of metres), after
    # which the bearing-to-waypoint law keeps the cross-track error from growing.
    assert np.max(np.abs(x[1])) < 40.0
    assert abs(x[1, np.argmax(x[0] > 1800.0)]) < 0.5 * np.max(np.abs(x[1]))
    # Body velocities are over ground: rotating them back gives the NED ground velocity.
    psi = x[5]
    vn = x[6] * np.cos(psi) - x[7] * np.sin(psi)
    ve = x[6] * np.sin(psi) + x[7] * np.cos(psi)
    np.testing.assert_allclose(np.vstack([vn, ve]), o["vel"][:2], atol=1e-12)


def test_holds_the_last_waypoint_against_a_current():
    cfg = SurfaceVehicleConfig(waypoints=[wp(300.0, 300.0)])
    _, o = run(cfg, 2400.0, current=(0.3, -0.2, 0.0))
    x, t = o["state"], o["t"]
    late = t > 1200.0
    d = np.hypot(x[0, late] - 300.0, x[1, late] - 300.0)
    assert np.max(d) < 2.0
    # Pointing into the current, steaming at its speed.
    np.testing.assert_allclose(x[5, late] % (2 * math.pi), math.atan2(0.2, -0.3) % (2 * math.pi),
                               atol=0.02)


def test_loop_mode_wraps_to_the_first_waypoint():
    cfg = SurfaceVehicleConfig(waypoints=[wp(300.0, 0.0), wp(0.0, 0.0)], at_end="loop")
    _, o = run(cfg, 1500.0)
    idx = o["wp"][0]
    # 300 m legs at 1.5 m/s: several laps, index cycles 0, 1, 0, 1 and never reaches 2.
    assert np.max(idx) == 1.0
    assert np.count_nonzero(np.diff(idx) < 0) >= 2


def test_follows_a_moving_target_at_the_offset():
    hdg, speed = math.radians(60.0), 0.4
    fn = straight_track([200.0, -100.0, 20.0], hdg, speed, pitch_rad=math.radians(-20.0))
    cfg = SurfaceVehicleConfig(follow=FollowConfig(offset_north_m=-30.0, offset_east_m=10.0))
    _, o = run(cfg, 3000.0, current=(0.1, 0.15, 0.0), target_fn=fn)
    x, t = o["state"], o["t"]
    target = np.array([fn(tt)[:2] for tt in t]).T
    err = np.hypot(x[0] - target[0] + 30.0, x[1] - target[1] - 10.0)
    assert err[0] > 150.0                    # started far away
    late = t > 1500.0
    # Feed-forward of the target's ground velocity (body velocities rotated by its pitch and
    # heading) leaves only the sampled-guidance lag.
    assert np.max(err[late]) < 1.0
    np.testing.assert_allclose(o["vel"][0, late], speed * math.cos(hdg), atol=0.01)
    np.testing.assert_allclose(o["vel"][1, late], speed * math.sin(hdg), atol=0.01)


def test_state_output_feeds_the_world_pose_converter():
    cfg = SurfaceVehicleConfig(waypoints=[wp(0.0, 500.0)])
    _, o = run(cfg, 200.0)
    x = o["state"][:, -1]
    X = ned_to_world(x)
    np.testing.assert_allclose(X.translation(), [x[1], x[0], 0.0], atol=1e-12)
    # Heading east (yaw pi/2): the body x axis points along world +x (east) in ENU.
    np.testing.assert_allclose(X.rotation().matrix()[:, 0], [1.0, 0.0, 0.0], atol=1e-2)
    np.testing.assert_allclose(o["xcvr"][:, -1], [x[0], x[1], cfg.transducer_depth_m])


def test_usbl_from_the_asv_to_a_real_glider():
    from augdrake.diagrams.glider import add_glider
    from augdrake.diagrams.mission import add_yo_controller
    from augdrake.scenario import MISSIONS_DIR, load_scenario

    scn = load_scenario(MISSIONS_DIR / "yo_open_loop.yaml")
    entry = scn.vehicles[0]
    b = DiagramBuilder()
    g = add_glider(b, scn.vehicle_params(entry), "g1")
    yo = entry.mission.yo
    yo.dive_to_m, yo.climb_to_m = 40.0, 3.0
    add_yo_controller(b, g, yo)
    cfg = SurfaceVehicleConfig(follow=FollowConfig(offset_north_m=50.0))
    asv = add_surface_vehicle(b, cfg, FRAME, "asv1", target_state=g.state)
    ucfg = S.UsblConfig(period_s=8.0, seed=11)
    u = add_usbl(b, asv, g.state, "g1", ucfg)
    logs = {k: b.AddSystem(VectorLogSink(port.size(), 8.0)) for k, port in
            (("usbl", u.usbl), ("g", g.state), ("a", asv.transceiver_ned), ("r", u.range_m))}
    for k, port in (("usbl", u.usbl), ("g", g.state), ("a", asv.transceiver_ned),
                    ("r", u.range_m)):
        b.Connect(port, logs[k].get_input_port())
    sim = make_simulator(b.Build())
    ctx = sim.get_mutable_context()
    x0 = np.zeros(12)
    x0[2] = 0.5
    g.set_initial_state(ctx, x0)
    asv.set_initial_state(ctx, -100.0, 0.0)
    sim.Initialize()
    sim.AdvanceTo(1800.0)
    m = logs["usbl"].FindLog(ctx).data()
    G, A = logs["g"].FindLog(ctx).data(), logs["a"].FindLog(ctx).data()
    np.testing.assert_array_equal(logs["r"].FindLog(ctx).data()[0], m[S.U_RANGE])
    ok = m[S.U_VALID] == 1.0
    assert ok.sum() > 100
    # A held sample is at most one ping old: compare with the truth one period earlier.
    Gp, Ap = G[:, :-1], A[:, :-1]
    mm = m[:, 1:][:, ok[1:]]
    true_r = np.linalg.norm(Gp[:3] - Ap, axis=0)[ok[1:]]
    sig = ucfg.sigma_range_m + ucfg.sigma_range_frac * true_r
    z = (mm[S.U_RANGE] - true_r) / sig
    assert abs(np.mean(z)) < 0.3 and 0.7 < np.std(z) < 1.3
    assert np.max(np.abs(mm[S.U_DEPTH] - Gp[2][ok[1:]])) < 5 * ucfg.sigma_depth_m
    assert np.max(G[2]) > 30.0               # the glider was really diving
    # The ASV kept station 50 m north of the glider: USBL ranges stay near that.
    late = np.arange(m.shape[1]) > m.shape[1] // 2
    assert np.all(mm[S.U_RANGE][late[1:][ok[1:]]] < 50.0 + np.max(G[2]) + 10.0)


def test_config_is_strict_with_file_and_line(tmp_path):
    f = tmp_path / "asv.yaml"
    f.write_text("max_speed_m_s: 2.0\nwaypoints:\n  - {lat_deg: 41.5, lon_deg: -70.7}\n"
                 "cruise_speeed_m_s: 1.0\n")
    with pytest.raises(InputError) as e:
        config.load(SurfaceVehicleConfig, f)
    assert e.value.line == 4 and e.value.field == "cruise_speeed_m_s"
    assert "did you mean cruise_speed_m_s" in e.value.message
    f.write_text("cruise_speed_m_s: 3.0\nwaypoints:\n  - {lat_deg: 41.5, lon_deg: -70.7}\n")
    with pytest.raises(InputError, match="cruise_speed_m_s: must be <= max_speed_m_s"):
        config.load(SurfaceVehicleConfig, f)
    f.write_text("follow: {offset_north_m: 10}\nwaypoints:\n  - {lat_deg: 41.5, lon_deg: -70.7}\n")
    with pytest.raises(InputError, match="not both"):
        config.load(SurfaceVehicleConfig, f)
    f.write_text("at_end: stop\nwaypoints:\n  - {lat_deg: 41.5, lon_deg: -70.7}\n")
    with pytest.raises(InputError, match="at_end") as e:
        config.load(SurfaceVehicleConfig, f)
    assert e.value.line == 1
    f.write_text("max_speed_m_s: 2.0\n")
    with pytest.raises(InputError, match="needs waypoints or follow"):
        config.load(SurfaceVehicleConfig, f)
    f.write_text("follow: {target: glider2, offset_east_m: -40}\ntransducer_depth_m: 2.5\n")
    cfg = config.load(SurfaceVehicleConfig, f)
    assert cfg.mode == "follow" and cfg.follow.offset_east_m == -40.0
    with pytest.raises(ValueError, match="needs target_state"):
        add_surface_vehicle(DiagramBuilder(), cfg, FRAME, "asv")


def test_holds_station_in_the_default_scenario_tide():
    """Wired as a scenario would: the surface current at the ASV's own position (the ACT1951
    tidal-current prediction in Buzzards Bay) drives it, with no algebraic loop."""
    from augdrake.diagrams.world import add_vehicle_environment
    from augdrake.scenario import load_scenario, start_time

    scn = load_scenario()
    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    b = DiagramBuilder()
    lat, lon = frame.to_latlon(200.0, -300.0)
    asv = add_surface_vehicle(b, SurfaceVehicleConfig(
        waypoints=[SurfaceWaypoint(float(lat), float(lon))]), frame, "asv1")
    venv = add_vehicle_environment(b, scn.environment, frame, start_time(scn.start_utc), "asv1",
                                   asv.position_ned)
    b.Connect(venv.current_velocity_ned, asv.current_velocity_ned)
    logs = {}
    for k, port in (("x", asv.state), ("c", venv.current_velocity_ned)):
        logs[k] = b.AddSystem(VectorLogSink(port.size(), 20.0))
        b.Connect(port, logs[k].get_input_port())
    sim = make_simulator(b.Build())
    ctx = sim.get_mutable_context()
    asv.set_initial_state(ctx, 0.0, 0.0)
    sim.Initialize()
    sim.AdvanceTo(3 * 3600.0)
    x, c = logs["x"].FindLog(ctx).data(), logs["c"].FindLog(ctx).data()
    t = logs["x"].FindLog(ctx).sample_times()
    late = t > 1200.0
    speed_c = np.hypot(c[0], c[1])
    assert np.max(speed_c[late]) > 0.2          # a real tide, not still water
    assert np.max(np.hypot(x[0, late] - 200.0, x[1, late] + 300.0)) < 5.0   # turns at slack
    # Where the tide runs, the ASV points into it (within 10 deg).
    strong = late & (speed_c > 0.15)
    into = np.arctan2(-c[1], -c[0])
    assert np.max(np.abs(np.angle(np.exp(1j * (x[5] - into)))[strong])) < math.radians(10.0)
