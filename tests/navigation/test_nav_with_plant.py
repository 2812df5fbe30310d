"""Navigation stack on the real 6-DOF plant (GliderDynamics via diagrams.glider.add_glider)."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from augdrake import status as ST
from augdrake.diagrams.glider import add_glider
from augdrake.diagrams.mission import add_yo_controller
from augdrake.geo import LocalFrame
from augdrake.scenario import MISSIONS_DIR, load_scenario
from augdrake.simconfig import make_simulator
from augdrake.systems.navigation import NavigationConfig, add_navigation


def _fly(builder, g, t_end):
    """Build, start the glider at 0.5 m heading 255 deg at rest, simulate to t_end; the
    root context."""
    sim = make_simulator(builder.Build())
    ctx = sim.get_mutable_context()
    x0 = np.zeros(12)
    x0[2], x0[5] = 0.5, math.radians(255.0)
    g.set_initial_state(ctx, x0)
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return ctx


def test_dead_reckoning_error_over_one_plant_yo_is_the_current():
    """One 3-60-3 m yo of the verification glider in a uniform 0.2 m/s eastward current.

    The glider never surfaces here (the open-loop yo controller has no surface behaviour),
    so the estimator's formula is applied to the DR error over exactly one yo cycle, the
    quantity the first fix would measure: (truth - DR) / T. DR uses its own measurements
    (TEOS-10 pressure rule, noisy pitch and compass) and the default u_angle_of_attack,
    which differs from the plant's, so this also checks the assumptions are close enough.
    """
    scn = load_scenario(MISSIONS_DIR / "yo_open_loop.yaml")
    entry = scn.vehicles[0]
    params = scn.vehicle_params(entry)
    yo = entry.mission.yo
    yo.dive_to_m, yo.climb_to_m = 60.0, 3.0
    b = DiagramBuilder()
    cur = b.AddSystem(ConstantVectorSource([0.0, 0.2, 0.0])).get_output_port()
    g = add_glider(b, params, "g1", current=cur)
    add_yo_controller(b, g, yo)
    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    cfg = NavigationConfig().with_seed(3)
    nav = add_navigation(b, cfg, frame, state=g.state, battery_position=g.battery_position_m,
                         ballast_volume=g.ballast_volume_m3, fin_angle=g.fin_angle_rad,
                         thruster_power=g.electrical_power_w,
                         speed_through_water=g.speed_through_water_m_s, current_velocity=cur)
    slog = b.AddSystem(VectorLogSink(ST.STATUS_SIZE, 4.0))
    xlog = b.AddSystem(VectorLogSink(12, 4.0))
    b.Connect(nav.glider_status, slog.get_input_port())
    b.Connect(g.state, xlog.get_input_port())
    alog = b.AddSystem(VectorLogSink(1, 4.0))
    b.Connect(g.angle_of_attack_rad, alog.get_input_port())
    ctx = _fly(b, g, 1500.0)
    st, t = slog.FindLog(ctx).data(), slog.FindLog(ctx).sample_times()
    X = xlog.FindLog(ctx).data()
    aoa = np.abs(alog.FindLog(ctx).data()[0])
    z = X[2]
    # Climb-to inflections: local depth minima near 3 m after the first dive.
    mins = [i for i in range(1, len(t) - 1)
            if z[i] <= z[i - 1] and z[i] < z[i + 1] and z[i] < 4.0 and t[i] > 100.0]
    i0 = int(np.argmax(z > 10.0))  # well into the first dive
    i1 = next(i for i in range(i0 + 1, len(t)) if z[i] > 10.0 and z[i] > z[i - 1]
              and any(m < i for m in mins))  # same depth, one full yo cycle later
    T = t[i1] - t[i0]
    assert 400.0 < T < 1300.0
    dn = (X[0, i1] - X[0, i0]) - (st[ST.S_Y_LMC_M, i1] - st[ST.S_Y_LMC_M, i0])
    de = (X[1, i1] - X[1, i0]) - (st[ST.S_X_LMC_M, i1] - st[ST.S_X_LMC_M, i0])
    vn, ve = dn / T, de / T
    print(f"plant yo T = {T:.0f} s: DR-error current ({vn:.4f} N, {ve:.4f} E) m/s")
    assert math.hypot(vn - 0.0, ve - 0.2) < 0.02
    # m_speed in mid-water tracks the plant's horizontal speed through the water (the
    # residual is the u_angle_of_attack mismatch and the 0.1 bar/m depth bias, ~1-2 %).
    mid = (z > 15.0) & (z < 45.0)
    ratio = np.median(st[ST.S_SPEED_M_S][mid] / (st[ST.S_SPEED_THROUGH_WATER_M_S][mid]
                                                  * np.cos(np.abs(X[4][mid]) + aoa[mid])))
    assert ratio == pytest.approx(1.0, abs=0.03)


def test_speed_through_water_from_the_water_is_the_plant_ports_number():
    """``speed_through_water="water"``: the suite's glider_status speed through the water,
    computed from the state and the water vector, is the plant port's number bit for bit on a
    yo in a current with a vertical part (every term of the relative velocity is nonzero)."""
    from augdrake.physics.glider import NO_BOTTOM
    scn = load_scenario(MISSIONS_DIR / "yo_open_loop.yaml")
    entry = scn.vehicles[0]
    params = scn.vehicle_params(entry)
    b = DiagramBuilder()
    g = add_glider(b, params, "g1", current="external", density="external")
    water = b.AddSystem(ConstantVectorSource([0.07, 0.2, -0.01, 1026.0, NO_BOTTOM]))
    b.Connect(water.get_output_port(), g.water_at_vehicle)
    add_yo_controller(b, g, entry.mission.yo)
    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    with pytest.raises(ValueError, match="water vector port"):
        add_navigation(DiagramBuilder(), NavigationConfig(), frame, state=g.state,
                       actuator_state=g.actuator_state, speed_through_water="water")
    nav = add_navigation(b, NavigationConfig().with_seed(3), frame, state=g.state,
                         actuator_state=g.actuator_state, water=water.get_output_port(),
                         speed_through_water="water")
    slog = b.AddSystem(VectorLogSink(ST.STATUS_SIZE, 4.0))
    vlog = b.AddSystem(VectorLogSink(1, 4.0))
    b.Connect(nav.glider_status, slog.get_input_port())
    b.Connect(g.speed_through_water_m_s, vlog.get_input_port())
    ctx = _fly(b, g, 400.0)
    suite = slog.FindLog(ctx).data()[ST.S_SPEED_THROUGH_WATER_M_S]
    port = vlog.FindLog(ctx).data()[0]
    assert len(suite) > 50 and np.all(port > 0.05)
    assert np.array_equal(suite, port)


def test_actuator_positions_give_the_suite_what_the_actuator_state_port_gives():
    """A suite fed the plant's actuator states through ``actuator_positions`` (C++ slices)
    reports the same glider_status, bit for bit, as one fed the plant's Python
    ``actuator_state`` port, on a yo that moves the battery and the pump."""
    scn = load_scenario(MISSIONS_DIR / "yo_open_loop.yaml")
    entry = scn.vehicles[0]
    params = scn.vehicle_params(entry)
    b = DiagramBuilder()
    cur = b.AddSystem(ConstantVectorSource([0.05, 0.2, 0.0])).get_output_port()
    g = add_glider(b, params, "g1", current=cur)
    add_yo_controller(b, g, entry.mission.yo)
    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    logs = []
    for name, given in (("a", dict(actuator_state=g.actuator_state)),
                        ("b", dict(actuator_positions=g.actuator_positions))):
        nav = add_navigation(b, NavigationConfig().with_seed(3), frame, state=g.state,
                             speed_through_water=g.speed_through_water_m_s,
                             current_velocity=cur, name=name, **given)
        logs.append(b.AddSystem(VectorLogSink(ST.STATUS_SIZE, 4.0)))
        b.Connect(nav.glider_status, logs[-1].get_input_port())
    ctx = _fly(b, g, 400.0)
    a, c = (log.FindLog(ctx).data() for log in logs)
    for field in (ST.S_BATTERY_POSITION_M, ST.S_BALLAST_VOLUME_M3):
        assert np.ptp(a[field]) > 0        # the yo moved it
    assert np.array_equal(a, c, equal_nan=True)


def test_mark_connected_skips_the_check_and_fails_loudly_when_wrong():
    """An input said to be connected is read without HasValue: unconnected after all, the read
    raises (no silent 'not given'); a name the system does not have fails at once."""
    from augdrake.systems.navigation import NavigationSuite
    from augdrake.systems.slocum_controller import SlocumController
    suite = NavigationSuite(NavigationConfig(), LocalFrame(41.5, -70.7))
    ctx = suite.CreateDefaultContext()
    assert suite._water(ctx) is None                 # unconnected, unmarked: not given
    suite.mark_connected("water_at_vehicle")
    with pytest.raises(RuntimeError):
        suite._water(ctx)
    with pytest.raises(RuntimeError):
        suite.mark_connected("no_such_input")
    from augdrake.slocum.mission import load_mission
    ctrl = SlocumController(load_mission(MISSIONS_DIR / "deep_1000" / "missions" / "deep.mi"))
    with pytest.raises(RuntimeError):
        ctrl.mark_connected("no_such_input")
    ctrl.mark_connected("altimeter_reading")
