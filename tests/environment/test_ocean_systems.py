"""OceanCurrent / WaterProperties Drake systems: ports, dependencies, values."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator

from augdrake.environment.currents import CurrentConfig, LayerConfig
from augdrake.environment.density import WaterConfig
from augdrake.geo import LocalFrame
from augdrake.systems.ocean import OceanCurrent, WaterProperties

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
