"""The stateful navigation systems (DeadReckoning, Gps, BatteryMonitor) publish the state their
periodic update will store, and the update stores exactly that value, computed once per tick:
the update reads it back from the Context's cache instead of advancing a second time."""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from augdrake import sensors as S
from augdrake.geo import LocalFrame
from augdrake.systems.nav_sensors import B_AMPHR, B_ENERGY_J, B_POWER_W, F_LAT, F_LON, F_TIME, \
    F_VALID
from augdrake.systems.navigation import NavigationConfig, add_navigation

FRAME = LocalFrame(41.5, -70.7)


def _counting(system):
    """Count calls of the system's real ``_advance`` (instance attribute wrapping it)."""
    real = system._advance
    system.n_advance = 0

    def advance(context):
        system.n_advance += 1
        return real(context)
    system._advance = advance


def test_updates_store_the_published_state_computed_once_per_tick(make_yo):
    t, X, info = make_yo(z_max=30.0, n_yos=1, surface_s=200.0, current_ne=(0.05, 0.15))
    b = DiagramBuilder()
    src = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, X)))
    const = lambda v: b.AddSystem(ConstantVectorSource(np.atleast_1d(np.asarray(v, float)))) \
        .get_output_port()
    ports = add_navigation(b, NavigationConfig().with_seed(7), FRAME,
                           state=src.get_output_port(), battery_position=const(0.01),
                           ballast_volume=const(-1e-4), fin_angle=const(0.02),
                           thruster_power=const(0.0), current_velocity=const([0.05, 0.15, 0.0]))
    dr, gps, bm = (ports.systems[k] for k in ("dead_reckoning", "gps", "battery_monitor"))
    for s in (dr, gps, bm):
        _counting(s)
    sim = Simulator(b.Build())
    root = sim.get_mutable_context()
    sim.Initialize()
    ctx = {s: s.GetMyContextFromRoot(root) for s in (dr, gps, bm)}
    fixes = 0
    for k in range(1, int(info["t_end"] // 4.0)):
        sim.AdvanceTo(4.0 * k)                       # at the tick, before its updates
        n0 = {s: s.n_advance for s in (dr, gps, bm)}
        nav = ports.navigation.Eval(ctx[dr])
        fix = ports.gps_fix.Eval(ctx[gps])
        bat = ports.battery.Eval(ctx[bm])
        sim.AdvanceTo(4.0 * k + 1e-3)                # the updates at 4 k have run
        assert {s: s.n_advance - n0[s] for s in (dr, gps, bm)} == {dr: 1, gps: 1, bm: 1}
        assert np.array_equal(ctx[dr].get_discrete_state(0).value(), nav, equal_nan=True)
        g = ctx[gps].get_discrete_state(0).value()
        assert np.array_equal(g[[S.G_VALID, S.G_LAST_LAT, S.G_LAST_LON, S.G_LAST_TIME]],
                              fix[[F_VALID, F_LAT, F_LON, F_TIME]], equal_nan=True)
        e = ctx[bm].get_discrete_state(0).value()
        assert (e[S.E_CHARGE_AH], e[S.E_POWER_W], e[S.E_ENERGY_J]) == \
            (bat[B_AMPHR], bat[B_POWER_W], bat[B_ENERGY_J])
        fixes += fix[F_VALID] > 0.5
    # the run covered the dive and the surface with fixes, and the battery drained
    assert fixes > 10 and np.nanmax(dr.get_output_port().Eval(ctx[dr])) > 0
    assert bat[B_AMPHR] > 0.0


def test_battery_advances_once_per_tick_with_the_slocum_controller_in_the_loop():
    """With the controller changing its commands every tick (which invalidates the servo
    positions' output caches, values unchanged), the battery update still reuses the advance the
    controller's read computed: it shares the controller's unrestricted-update pass."""
    from pathlib import Path

    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import load_scenario
    from augdrake.simconfig import make_simulator, scenario_simulator_config
    repo = Path(__file__).resolve().parents[2]
    scn = load_scenario(repo / "benchmarks" / "scenarios" / "c_deep_kinematic.yaml")
    d, mh = build_mission_diagram(scn, log_dir=None)
    bm = next(s for s in d.GetSystems() if s.get_name() == "glider1/battery_monitor")
    _counting(bm)
    h = mh.vehicles["glider1"]
    sim = make_simulator(d, scenario_simulator_config(scn, [h.glider.params.model],
                                                      [h.glider.params]))
    mh.install(sim)
    sim.Initialize()
    n0 = bm.n_advance
    sim.AdvanceTo(600.0)
    ticks = 600 // 4           # the ticks at 4, 8, ..., 600 s
    assert bm.n_advance - n0 == ticks
    assert bm.get_output_port().Eval(bm.GetMyContextFromRoot(sim.get_context()))[B_AMPHR] > 0
