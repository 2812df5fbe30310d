"""The NavigationSuite publishes the state its periodic update will store, and the update
stores exactly that value, computed once per tick: the update reads it back from the Context's
cache instead of advancing a second time. The plain model (no Context) gives the very same
numbers, and jobs with periods of their own update only their own state."""

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from augdrake import layouts as L
from augdrake import sensors as S
from augdrake import status as ST
from augdrake.geo import LocalFrame
from augdrake.physics.glider import NO_BOTTOM
from augdrake.systems.navigation import (B_AMPHR, B_ENERGY_J, B_POWER_W, F_LAT, F_LON, F_TIME,
                                         F_VALID, NavigationConfig, add_navigation)

FRAME = LocalFrame(41.5, -70.7)
ACT = [0.01, -1e-4, 0.02, math.nan, 0.0]      # actuator_state (thrust unused)
WATER = [0.05, 0.15, 0.0, 1026.0, NO_BOTTOM]   # water_at_vehicle


def _counting(suite):
    """Count calls of the suite model's real ``advance`` (instance attribute wrapping it)."""
    real = suite.model.advance
    suite.n_advance = 0

    def advance(*args):
        suite.n_advance += 1
        return real(*args)
    suite.model.advance = advance


def _yo_diagram(make_yo, cfg, log_period=None):
    t, X, info = make_yo(z_max=30.0, n_yos=1, surface_s=200.0, current_ne=(0.05, 0.15))
    b = DiagramBuilder()
    src = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, X)))
    const = lambda v: b.AddSystem(ConstantVectorSource(np.atleast_1d(np.asarray(v, float)))) \
        .get_output_port()
    ports = add_navigation(b, cfg, FRAME, state=src.get_output_port(),
                           battery_position=const(ACT[0]), ballast_volume=const(ACT[1]),
                           fin_angle=const(ACT[2]), thruster_power=const(ACT[4]),
                           current_velocity=const(WATER[:3]), water_density=const(WATER[3]))
    logs = None
    if log_period is not None:
        logs = [b.AddSystem(VectorLogSink(n, log_period)) for n in (ST.STATUS_SIZE, 12)]
        b.Connect(ports.glider_status, logs[0].get_input_port())
        b.Connect(src.get_output_port(), logs[1].get_input_port())
    return b.Build(), ports, info, logs


def test_updates_store_the_published_state_computed_once_per_tick(make_yo):
    d, ports, info, _ = _yo_diagram(make_yo, NavigationConfig().with_seed(7))
    suite = ports.systems["suite"]
    assert all(s is suite for k, s in ports.systems.items())     # one system, all jobs
    _counting(suite)
    sim = Simulator(d)
    root = sim.get_mutable_context()
    sim.Initialize()
    ctx = suite.GetMyContextFromRoot(root)
    m = suite.model
    fixes = 0
    for k in range(1, int(info["t_end"] // 4.0)):
        sim.AdvanceTo(4.0 * k)                       # at the tick, before its updates
        n0 = suite.n_advance
        nav = ports.navigation.Eval(ctx)
        fix = ports.gps_fix.Eval(ctx)
        bat = ports.battery.Eval(ctx)
        sim.AdvanceTo(4.0 * k + 1e-3)                # the updates at 4 k have run
        assert suite.n_advance - n0 == 1
        xd = ctx.get_discrete_state(0).value()
        assert np.array_equal(xd[m.nav_slice], nav, equal_nan=True)
        g = xd[m.gps_slice]
        assert np.array_equal(g[[S.G_VALID, S.G_LAST_LAT, S.G_LAST_LON, S.G_LAST_TIME]],
                              fix[[F_VALID, F_LAT, F_LON, F_TIME]], equal_nan=True)
        e = xd[m.energy_slice]
        assert (e[S.E_CHARGE_AH], e[S.E_POWER_W], e[S.E_ENERGY_J]) == \
            (bat[B_AMPHR], bat[B_POWER_W], bat[B_ENERGY_J])
        fixes += fix[F_VALID] > 0.5
    # the run covered the dive and the surface with fixes, and the battery drained
    assert fixes > 10 and np.nanmax(ports.navigation.Eval(ctx)) > 0
    assert bat[B_AMPHR] > 0.0


def test_the_plain_model_gives_the_systems_glider_status_bit_for_bit(make_yo):
    """NavigationSuiteModel stepped by hand at the 4 s ticks (no Drake) reproduces every
    glider_status the system published: the system only moves data."""
    d, ports, info, (slog, xlog) = _yo_diagram(make_yo, NavigationConfig().with_seed(5), 4.0)
    sim = Simulator(d)
    sim.AdvanceTo(info["t_end"])
    root = sim.get_context()
    st, times = slog.FindLog(root).data(), slog.FindLog(root).sample_times()
    X = xlog.FindLog(root).data()
    m = ports.systems["suite"].model
    xd = m.initial_state(0.0, X[:, 0].tolist(), ACT, WATER)
    for i, t in enumerate(times):
        x = X[:, i].tolist()
        tick = m.advance(xd, t, x, ACT, WATER)
        assert np.array_equal(np.array(m.status(tick)), st[:, i], equal_nan=True), t
        xd = tick.state
    assert times[-1] > 700.0 and np.nanmax(st[ST.S_DEPTH_M]) > 25.0
    assert (st[ST.S_GPS_VALID] > 0.5).any()


def test_a_job_with_its_own_period_updates_only_its_own_state(make_yo):
    cfg = NavigationConfig().with_seed(7)
    cfg = dataclasses.replace(cfg, gps=dataclasses.replace(cfg.gps, check_period_s=2.0))
    d, ports, info, _ = _yo_diagram(make_yo, cfg)
    suite = ports.systems["suite"]
    m = suite.model
    assert m.periods() == {2.0: [m.gps_slice], 4.0: [m.nav_slice, m.energy_slice]}
    sim = Simulator(d)
    ctx = suite.GetMyContextFromRoot(sim.get_mutable_context())
    sim.AdvanceTo(8.001)
    at8 = ctx.get_discrete_state(0).value().copy()
    sim.AdvanceTo(10.001)                  # the GPS check at 10 s, no DR or energy update
    at10 = ctx.get_discrete_state(0).value().copy()
    assert at8[m.gps_slice][S.G_T_PREV] == 8.0 and at10[m.gps_slice][S.G_T_PREV] == 10.0
    assert np.array_equal(at10[m.nav_slice], at8[m.nav_slice], equal_nan=True)
    assert np.array_equal(at10[m.energy_slice], at8[m.energy_slice], equal_nan=True)
    sim.AdvanceTo(12.001)
    at12 = ctx.get_discrete_state(0).value()
    assert at12[m.energy_slice][S.E_T_PREV] == 12.0
    # the first fix of the mission-start surface interval comes at 2 s resolution
    fix_t = []
    t = 12.0
    while not fix_t and t < 120.0:
        t += 2.0
        sim.AdvanceTo(t)
        f = ports.gps_fix.Eval(ctx)
        if f[F_VALID] > 0.5:
            fix_t.append(f[F_TIME])
    assert fix_t == [46.0]                  # surfaced at 0 s, TTFF 45 s: the 46 s check


def test_the_suite_advances_once_per_tick_with_the_slocum_controller_in_the_loop():
    """With the controller changing its commands every tick, the suite's update still reuses
    the advance the controller's read of glider_status computed: it shares the controller's
    unrestricted-update pass."""
    from pathlib import Path

    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import load_scenario
    from augdrake.simconfig import make_simulator, scenario_simulator_config
    repo = Path(__file__).resolve().parents[2]
    scn = load_scenario(repo / "benchmarks" / "scenarios" / "c_deep_kinematic.yaml")
    d, mh = build_mission_diagram(scn, log_dir=None)
    h = mh.vehicles["glider1"]
    suite = h.navigation.systems["suite"]
    assert suite.get_name() == "glider1/navigation"
    _counting(suite)
    sim = make_simulator(d, scenario_simulator_config(scn, [h.glider.params.model],
                                                      [h.glider.params]))
    mh.install(sim)
    sim.Initialize()
    n0 = suite.n_advance
    sim.AdvanceTo(600.0)
    ticks = 600 // 4           # the ticks at 4, 8, ..., 600 s
    assert suite.n_advance - n0 == ticks
    assert h.navigation.battery.Eval(suite.GetMyContextFromRoot(sim.get_context()))[B_AMPHR] > 0


def test_vector_ports_give_what_the_scalar_ports_give(make_yo):
    """``actuator_state`` / ``water_at_vehicle`` given whole (the plant's and the ocean's
    vector ports) or gathered from the scalar ports by add_navigation: the same status."""
    import pytest
    t, X, info = make_yo(z_max=30.0, n_yos=1, surface_s=200.0)
    runs = []
    for vectors in (False, True):
        b = DiagramBuilder()
        src = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, X)))
        const = lambda v: b.AddSystem(ConstantVectorSource(np.atleast_1d(np.asarray(
            v, float)))).get_output_port()
        ports = dict(actuator_state=const(ACT), water=const(WATER)) if vectors else dict(
            battery_position=const(ACT[0]), ballast_volume=const(ACT[1]),
            fin_angle=const(ACT[2]), thruster_power=const(ACT[4]),
            current_velocity=const(WATER[:3]), water_density=const(WATER[3]))
        nav = add_navigation(b, NavigationConfig().with_seed(2), FRAME,
                             state=src.get_output_port(), **ports)
        log = b.AddSystem(VectorLogSink(ST.STATUS_SIZE, 4.0))
        b.Connect(nav.glider_status, log.get_input_port())
        sim = Simulator(b.Build())
        sim.AdvanceTo(info["t_end"])
        runs.append(log.FindLog(sim.get_context()).data())
    assert np.array_equal(runs[0], runs[1], equal_nan=True)
    assert np.nanmax(runs[0][ST.S_COULOMB_AMPHR_TOTAL]) > 0.0
    with pytest.raises(ValueError, match="actuator_state or battery_position"):
        add_navigation(DiagramBuilder(), NavigationConfig(), FRAME, state=src.get_output_port())


def test_without_an_energy_model_the_battery_fields_are_nan(make_yo):
    cfg = dataclasses.replace(NavigationConfig().with_seed(7), energy=None)
    d, ports, info, (slog, _) = _yo_diagram(make_yo, cfg, 4.0)
    assert ports.battery is None and ports.systems["battery_monitor"] is None
    m = ports.systems["suite"].model
    assert m.energy_slice is None and m.size == S.GPS_STATE_SIZE + len(m.dr.initial())
    sim = Simulator(d)
    sim.AdvanceTo(info["t_end"])
    st = slog.FindLog(sim.get_context()).data()
    for f in (ST.S_BATTERY_VOLTAGE_V, ST.S_COULOMB_AMPHR_TOTAL, ST.S_BATTERY_REMAINING_AH):
        assert np.isnan(st[f]).all()
    assert (st[ST.S_GPS_VALID] > 0.5).any() and np.nanmax(st[ST.S_DEPTH_M]) > 25.0
