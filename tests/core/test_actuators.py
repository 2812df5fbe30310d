"""Actuators: the C++-primitive servo obeys the documented law; thruster power and thrust."""

import math

import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.physics import actuators as law
from augdrake.physics.scalar import FLOAT, GENERIC
from augdrake.systems.actuators import BatteryDrive, Thruster
from augdrake.vehicles.params import ServoLimits, ThrusterParams

LIM = ServoLimits(min=-0.03, max=0.03, rate_per_s=0.002, time_constant_s=1.0)


def servo_derivative(x, cmd):
    b = DiagramBuilder()
    s = b.AddSystem(BatteryDrive(LIM))
    b.Connect(b.AddSystem(ConstantVectorSource([cmd])).get_output_port(), s.get_input_port())
    d = b.Build()
    ctx = d.CreateDefaultContext()
    ctx.SetContinuousState([x])
    return d.EvalTimeDerivatives(ctx).CopyToVector()[0]


@pytest.mark.parametrize("x,cmd", [(0.0, 0.01), (0.0, -0.5), (0.0291, 0.0295), (0.02, -0.02),
                                   (-0.0299, 1.0), (0.01, 0.01)])
def test_servo_matches_law(x, cmd):
    expected = law.servo_rate(FLOAT, x, cmd, LIM.min, LIM.max, LIM.rate_per_s,
                              LIM.time_constant_s)
    assert servo_derivative(x, cmd) == pytest.approx(expected, abs=1e-15)
    assert abs(expected) <= LIM.rate_per_s + 1e-15


def test_servo_reaches_clipped_command_at_its_rate():
    from augdrake.simconfig import make_simulator
    b = DiagramBuilder()
    s = b.AddSystem(BatteryDrive(LIM))
    b.Connect(b.AddSystem(ConstantVectorSource([0.5])).get_output_port(), s.get_input_port())
    d = b.Build()
    sim = make_simulator(d)
    sim.AdvanceTo(5.0)
    x5 = sim.get_context().get_continuous_state_vector()[0]
    assert x5 == pytest.approx(5.0 * LIM.rate_per_s, rel=1e-3)  # rate-limited ramp
    sim.AdvanceTo(60.0)
    assert sim.get_context().get_continuous_state_vector()[0] == pytest.approx(0.03, abs=1e-5)


def test_servo_converts_scalar_types():
    s = BatteryDrive(LIM)
    assert s.ToAutoDiffXd() is not None and s.ToSymbolic() is not None


def test_actuator_disk_thrust_satisfies_momentum_theory():
    area = law.disk_area(0.1)
    for P in (0.5, 3.0, 10.0):
        for V in (0.0, 0.3, 1.0):
            T = law.actuator_disk_thrust_n(FLOAT, P, V, 1025.0, area)
            s = math.sqrt(V * V + 2 * T / (1025.0 * area))
            assert T * (V + s) / 2 == pytest.approx(P, rel=1e-9)
            assert law.actuator_disk_thrust_n(GENERIC, P, V, 1025.0, area) == pytest.approx(T)
    # Faster inflow, less thrust for the same power.
    assert law.actuator_disk_thrust_n(FLOAT, 3.0, 1.0, 1025.0, area) < \
        law.actuator_disk_thrust_n(FLOAT, 3.0, 0.0, 1025.0, area)


def test_thruster_power_polynomial_and_off():
    poly = (0.08, 0.4, 0.5)
    assert law.thruster_power_w(FLOAT, 10.0, poly, 15.0) == pytest.approx(8 + 4 + 0.5)
    assert law.thruster_power_w(FLOAT, 20.0, poly, 15.0) == pytest.approx(0.08 * 225 + 6 + 0.5)
    assert law.thruster_power_w(FLOAT, 0.0, poly, 15.0) == 0.0
    assert law.thruster_power_w(FLOAT, -3.0, poly, 15.0) == 0.0


def test_thruster_system_spins_up_to_thrust():
    from augdrake.simconfig import make_simulator
    p = ThrusterParams(command="power", power_poly_w=(0.0, 1.0, 0.0), command_max=20.0,
                       efficiency=0.3, prop_diameter_m=0.1, spin_up_time_s=1.0)
    b = DiagramBuilder()
    th = b.AddSystem(Thruster(p, 1025.0))
    b.Connect(b.AddSystem(ConstantVectorSource([10.0])).get_output_port(),
              th.GetInputPort("thruster_cmd"))
    b.Connect(b.AddSystem(ConstantVectorSource([0.5])).get_output_port(),
              th.GetInputPort("speed_through_water_m_s"))
    b.ExportOutput(th.GetOutputPort("thrust_n"), "thrust")
    b.ExportOutput(th.GetOutputPort("electrical_power_w"), "power")
    d = b.Build()
    sim = make_simulator(d)
    sim.AdvanceTo(1.0)
    p1 = d.GetOutputPort("power").Eval(sim.get_context())[0]
    assert p1 == pytest.approx(10.0 * (1 - math.exp(-1.0)), rel=1e-3)
    sim.AdvanceTo(20.0)
    T = d.GetOutputPort("thrust").Eval(sim.get_context())[0]
    assert T == pytest.approx(law.actuator_disk_thrust_n(FLOAT, 3.0, 0.5, 1025.0,
                                                         law.disk_area(0.1)), rel=1e-4)
    assert 1.0 < T < 10.0  # newtons, not watts
    ad = d.ToAutoDiffXd()
    assert ad.num_continuous_states() == 1
