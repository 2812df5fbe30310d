"""OceanCurrent / WaterProperties / VehicleOcean Drake systems: ports, dependencies, values."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, MatrixGain, ZeroOrderHold

from augdrake.environment.currents import CurrentConfig, LayerConfig
from augdrake.environment.density import WaterConfig
from augdrake.geo import LocalFrame
from augdrake.environment.dem import LocalDem
from augdrake.layouts import W_CURRENT_NED, W_DENSITY_KG_M3, W_SEAFLOOR_DEPTH_M, WATER_SIZE
from augdrake.physics.glider import NO_BOTTOM
from augdrake.systems.bathymetry import seafloor_depth_ahead
from augdrake.systems.ocean import OceanCurrent, VehicleOcean, WaterProperties

FRAME = LocalFrame(41.52, -70.67)


def test_ports_and_dependencies(tide_table):
    cfg = CurrentConfig(layers=[
        LayerConfig(type="profile", depth_m=[0.0, 100.0], east_mps=[0.2, 0.0],
                    north_mps=[0.0, 0.1]),
        LayerConfig(type="tide_events", file=tide_table,
                    flood_toward_deg=255.0, ebb_toward_deg=69.0)])
    sys = OceanCurrent(cfg, FRAME, "2021-04-10T14:52:00Z")
    assert sys.get_input_port().get_name() == "position_ned"
    out = sys.GetOutputPort("current_velocity_ned")
    assert out.size() == 3 and sys.HasDirectFeedthrough(0, 0)
    assert sys.num_continuous_states() == 0 and sys.num_discrete_state_groups() == 0
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, [10.0, 20.0, 50.0])
    for t in (0.0, 3600.0, 7200.0):
        ctx.SetTime(t)
        np.testing.assert_allclose(out.Eval(ctx), sys.source.velocity_ned(t, 10.0, 20.0, 50.0))
    ctx.SetTime(0.0)
    v0 = out.Eval(ctx).copy()
    ctx.SetTime(4000.0)  # slack at 15:56 lies in between: the tide has reversed
    v1 = out.Eval(ctx).copy()
    tide0 = v0 - np.array([0.05, 0.1, 0.0])
    tide1 = v1 - np.array([0.05, 0.1, 0.0])
    assert np.dot(tide0[:2], tide1[:2]) < 0


def test_sinking_water_moves_a_neutral_body_down():
    """ROS bug 5: up_mps = -0.01 must sink a body that drifts with the water at 1 cm/s."""
    cfg = CurrentConfig(layers=[LayerConfig(type="uniform", north_mps=0.0, east_mps=0.0,
                                            up_mps=-0.01)])
    b = DiagramBuilder()
    cur = b.AddSystem(OceanCurrent(cfg, FRAME, "2021-04-10T00:00:00Z"))
    pos = b.AddSystem(Integrator(3))
    b.Connect(cur.get_output_port(), pos.get_input_port())
    b.Connect(pos.get_output_port(), cur.get_input_port())
    sim = Simulator(b.Build())
    sim.AdvanceTo(600.0)
    x = pos.get_output_port().Eval(pos.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_allclose(x, [0.0, 0.0, 6.0], atol=1e-9)


def test_water_properties_system():
    wp = WaterProperties(WaterConfig(type="teos10", depth_m=[0.0, 200.0],
                                     temperature_c=[18.0, 10.0], salinity_psu=[35.0, 35.5]),
                         FRAME)
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource([0.0, 0.0, 100.0]))
    w = b.AddSystem(wp)
    b.Connect(src.get_output_port(), w.get_input_port())
    d = b.Build()
    ctx = d.CreateDefaultContext()
    rho = w.GetOutputPort("water_density_kg_m3").Eval(w.GetMyContextFromRoot(ctx))[0]
    assert rho == pytest.approx(wp.water.density(0, 0, 0, 100.0))
    assert 1026.0 < rho < 1029.0 and math.isfinite(rho)
    assert wp.HasDirectFeedthrough(0, 0)


class _Swirl:
    """A current that changes with time and position (so a sample's instant shows)."""

    def velocity_ned(self, t, n, e, d):
        return (0.1 * math.sin(t / 7.0) + 0.01 * e, 0.02 * n - 0.001 * d, 1e-3 * math.cos(t))


class _Layered:
    def density(self, t, n, e, d):
        return 1025.0 + 0.01 * d + 1e-4 * t


def _moving_state(b, velocity12):
    """A 12-state that moves at a constant rate (north, east, depth and attitude change)."""
    src = b.AddSystem(ConstantVectorSource(velocity12))
    x = b.AddSystem(Integrator(12))
    b.Connect(src.get_output_port(), x.get_input_port())
    return x


# north 0.3 m/s, east 0.2, depth 0.1, heading turning; u = 0.4 m/s forward
RATE = [0.3, 0.2, 0.1, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def _slope():
    """A 1 km square shelf, 30 m at north 0 rising 1 m per 100 m toward the north."""
    nn = np.arange(0.0, 1001.0, 10.0)
    return LocalDem(0.0, -500.0, 10.0, np.repeat((30.0 - nn / 100.0)[:, None], 101, axis=1))


def test_sampled_current_is_the_zero_order_hold_it_replaces():
    """Same instants, same values: the held current is bit for bit what OceanCurrent behind a
    ZeroOrderHold of the same period gives, zero before the first sample at t = 0."""
    b = DiagramBuilder()
    x = _moving_state(b, RATE)
    ocean = b.AddSystem(VehicleOcean(_Swirl(), 1025.0, sample_period_s=4.0))
    b.Connect(x.get_output_port(), ocean.get_input_port())
    old = b.AddSystem(OceanCurrent(_Swirl()))
    pos = b.AddSystem(MatrixGain(np.eye(3, 12)))
    hold = b.AddSystem(ZeroOrderHold(4.0, 3))
    b.Connect(x.get_output_port(), pos.get_input_port())
    b.Connect(pos.get_output_port(), old.get_input_port())
    b.Connect(old.get_output_port(), hold.get_input_port())
    sim = Simulator(b.Build())
    root = sim.get_mutable_context()
    oc, hc = ocean.GetMyContextFromRoot(root), hold.GetMyContextFromRoot(root)
    sim.Initialize()
    assert list(ocean.GetOutputPort("current_velocity_ned").Eval(oc)) == [0.0, 0.0, 0.0]
    for t in (0.5, 3.9, 4.0, 6.0, 17.3, 40.0):
        sim.AdvanceTo(t)
        held = ocean.GetOutputPort("current_velocity_ned").Eval(oc)
        assert list(held) == list(hold.get_output_port().Eval(hc))
        k = math.floor((t - 1e-9) / 4.0) * 4.0       # the last sample strictly before t's step
        xk = np.array(RATE[:3]) * k
        np.testing.assert_allclose(held, _Swirl().velocity_ned(k, *xk), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(ocean.GetOutputPort("water_at_vehicle").Eval(oc),
                                      [*held, 1025.0, NO_BOTTOM])


def test_continuous_current_and_density_follow_the_vehicle():
    """sample_period_s 0: the current and density are functions of the position and time of
    each evaluation (no events), as OceanCurrent / WaterProperties are."""
    ocean = VehicleOcean(_Swirl(), _Layered(), sample_period_s=0.0)
    assert ocean.num_discrete_state_groups() == 1
    ctx = ocean.CreateDefaultContext()
    x = np.zeros(12)
    for t, (n, e, d) in ((0.0, (0.0, 0.0, 0.0)), (12.5, (30.0, -4.0, 17.0)), (99.0, (1, 2, 3))):
        x[:3] = n, e, d
        ocean.get_input_port().FixValue(ctx, x)
        ctx.SetTime(t)
        cur = ocean.GetOutputPort("current_velocity_ned").Eval(ctx)
        rho = ocean.GetOutputPort("water_density_kg_m3").Eval(ctx)[0]
        assert list(cur) == list(_Swirl().velocity_ned(t, n, e, d))
        assert rho == _Layered().density(t, n, e, d)
        w = ocean.GetOutputPort("water_at_vehicle").Eval(ctx)
        assert w.size == WATER_SIZE and list(w[W_CURRENT_NED]) == list(cur)
        assert w[W_DENSITY_KG_M3] == rho and w[W_SEAFLOOR_DEPTH_M] == NO_BOTTOM
    assert ocean.GetUniquePeriodicDiscreteUpdateAttribute() is None
    sampled = VehicleOcean(_Swirl(), sample_period_s=4.0).GetUniquePeriodicDiscreteUpdateAttribute()
    assert (sampled.period_sec(), sampled.offset_sec()) == (4.0, 0.0)


def test_seafloor_and_sampled_density_are_held_from_initialization():
    """With a DEM the bottom under the vehicle (seafloor_depth_ahead: the shallower of here
    and one period ahead) is held from initialization and refreshed every 4 s, with the
    density sampled at the current's instants."""
    dem = _slope()
    b = DiagramBuilder()
    x = _moving_state(b, RATE)
    ocean = b.AddSystem(VehicleOcean((0.1, -0.2, 0.0), _Layered(), dem=dem,
                                     sample_period_s=4.0))
    b.Connect(x.get_output_port(), ocean.get_input_port())
    diagram = b.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    xc = x.GetMyContextFromRoot(root)
    x0 = np.zeros(12)
    x0[0], x0[6] = 100.0, 0.5                         # 100 m north, 0.5 m/s forward
    xc.SetContinuousState(x0)
    oc = ocean.GetMyContextFromRoot(root)
    sim.Initialize()
    floor = ocean.GetOutputPort("seafloor_depth_m").Eval(oc)[0]
    # ahead 4 s * 0.5 m/s north = 2 m: 29.0 -> 28.98 m
    assert floor == seafloor_depth_ahead(dem, x0, 4.0) == pytest.approx(30.0 - 1.02)
    assert ocean.GetOutputPort("water_density_kg_m3").Eval(oc)[0] == _Layered().density(
        0.0, 100.0, 0.0, 0.0)
    sim.AdvanceTo(9.0)                                # samples at 0, 4, 8
    xs = x0.copy()
    xs[:12] += np.array(RATE) * 8.0
    w = ocean.GetOutputPort("water_at_vehicle").Eval(oc)
    assert list(w[W_CURRENT_NED]) == [0.1, -0.2, 0.0]
    assert w[W_SEAFLOOR_DEPTH_M] == pytest.approx(seafloor_depth_ahead(dem, xs, 4.0), abs=1e-12)
    assert w[W_DENSITY_KG_M3] == pytest.approx(_Layered().density(8.0, *xs[:3]), abs=1e-12)
    off = VehicleOcean((0, 0, 0), dem=dem).CreateDefaultContext()   # off the DEM: no bottom
    assert off.get_discrete_state(0).get_value()[W_SEAFLOOR_DEPTH_M] == NO_BOTTOM


def test_constant_current_is_changed_like_a_constant_source():
    """The console changes a constant current through get_mutable_source_value (a field has a
    ``source`` instead), and the held outputs follow at once."""
    ocean = VehicleOcean((0.1, 0.0, 0.0), 1020.0)
    assert not hasattr(ocean, "source")
    ctx = ocean.CreateDefaultContext()
    ocean.get_input_port().FixValue(ctx, np.zeros(12))
    port = ocean.GetOutputPort("current_velocity_ned")
    assert list(port.Eval(ctx)) == [0.1, 0.0, 0.0]
    val = ocean.get_mutable_source_value(ctx)
    val.SetFromVector(val.get_value() + [0.0, 0.5, 0.0])
    assert list(port.Eval(ctx)) == [0.1, 0.5, 0.0]
    assert list(ocean.GetOutputPort("water_at_vehicle").Eval(ctx)) == [0.1, 0.5, 0.0, 1020.0,
                                                                       NO_BOTTOM]
    assert ocean.GetOutputPort("water_density_kg_m3").Eval(ctx)[0] == 1020.0
    with pytest.raises(TypeError, match="field"):
        VehicleOcean(_Swirl()).get_mutable_source_value(ctx)
    with pytest.raises(ValueError, match="DEM"):
        VehicleOcean(_Swirl(), dem=_slope(), input_size=3)


def test_mission_diagram_has_one_ocean_per_vehicle_feeding_the_plant(tmp_path):
    """Benchmark (f)'s diagram: glider1/ocean (+ its C++ field split) in place of the current,
    hold, water and seafloor systems; the plant's water_at_vehicle input is the ocean's output."""
    from pathlib import Path

    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import load_scenario
    from augdrake.simconfig import make_simulator

    bench = Path(__file__).resolve().parents[2] / "benchmarks" / "scenarios"
    scn = load_scenario(bench / "f_shelf_kinematic.yaml")
    diagram, mh = build_mission_diagram(scn)
    names = {s.get_name() for s in diagram.GetSystems()}
    assert {"glider1/ocean", "glider1/water_fields"} <= names
    assert not names & {"glider1/ocean_current", "glider1/current_hold", "glider1/water",
                        "glider1/seafloor"}
    h = mh.vehicles["glider1"]
    ocean = h.environment.current_system
    assert h.seafloor is ocean and ocean.source is not None and ocean.sample_period == 4.0
    sim = make_simulator(diagram)
    mh.install(sim)
    sim.Initialize()
    sim.AdvanceTo(41.0)
    root = sim.get_context()
    w = h.environment.water_at_vehicle.Eval(ocean.GetMyContextFromRoot(root))
    plant = h.glider.plant
    pc = plant.GetMyContextFromRoot(root)
    # the ocean's vector is the plant's input itself (no Multiplexer between them)
    assert "glider1/water_at_vehicle" not in names
    assert list(plant.GetInputPort("water_at_vehicle").Eval(pc)) == list(w)
    assert w[W_DENSITY_KG_M3] == 1025.0
    assert 35.0 < w[W_SEAFLOOR_DEPTH_M] < 45.0
    # held from the sample at t = 40: close to, but not, the current at t = 41 where it is now
    now = ocean.current_now(ocean.GetMyContextFromRoot(root))
    assert np.hypot(*w[:2]) > 0.01 and list(w[W_CURRENT_NED]) != list(now)
    np.testing.assert_allclose(w[W_CURRENT_NED], now, atol=1e-3)
