"""Actuators: the laws, and the plant that integrates them (servos, thruster spin-up and
thrust inside GliderDynamics / GliderFlightModel)."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.diagrams.glider import add_glider, make_plant
from augdrake.physics import actuators as law
from augdrake.physics import plant as pp
from augdrake.physics.glider import NO_BOTTOM
from augdrake.physics.scalar import FLOAT, GENERIC
from augdrake.vehicles.params import load_vehicle

FIELD = load_vehicle("field")
LIM = FIELD.actuators.battery_position_m


def _plant_context(params, x, commands, water=(0.0, 0.0, 0.0, 1025.0, NO_BOTTOM)):
    plant = make_plant(params)
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    plant.GetInputPort("actuator_commands").FixValue(ctx, commands)
    plant.GetInputPort("water_at_vehicle").FixValue(ctx, list(water))
    return plant, ctx


@pytest.mark.parametrize("model", ["dynamic", "kinematic"])
@pytest.mark.parametrize("x,cmd", [(0.0, 0.01), (0.0, -0.5), (0.0251, 0.0253), (0.02, -0.02),
                                   (-0.0253, 1.0), (0.01, 0.01)])
def test_plant_servo_rate_is_the_law(model, x, cmd):
    import dataclasses
    params = dataclasses.replace(FIELD, model=model)
    s = np.zeros(pp.NUM_PLANT_STATES)
    s[2], s[6], s[pp.X_BATTERY_M] = 10.0, 0.3, x
    plant, ctx = _plant_context(params, s, [cmd, 0.0, 0.0, 0.0])
    got = plant.EvalTimeDerivatives(ctx).CopyToVector()[pp.X_BATTERY_M]
    expected = law.servo_rate(FLOAT, x, cmd, LIM.min, LIM.max, LIM.rate_per_s,
                              LIM.time_constant_s)
    assert got == expected
    assert abs(expected) <= LIM.rate_per_s + 1e-15


def _glider_with_commands(commands, params=FIELD):
    b = DiagramBuilder()
    g = add_glider(b, params, "g")
    b.Connect(b.AddSystem(ConstantVectorSource(commands)).get_output_port(),
              g.actuator_commands)
    return b.Build(), g


def test_servo_reaches_clipped_command_at_its_rate():
    from augdrake.simconfig import make_simulator
    d, g = _glider_with_commands([0.5, 0.0, 0.0, 0.0])
    sim = make_simulator(d)
    g.set_initial_state(sim.get_mutable_context(), [0, 0, 50, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    sim.AdvanceTo(5.0)
    ctx = g.plant.GetMyContextFromRoot(sim.get_context())
    assert g.battery_position_m.Eval(ctx)[0] == pytest.approx(5.0 * LIM.rate_per_s, rel=1e-3)
    sim.AdvanceTo(60.0)
    assert g.battery_position_m.Eval(ctx)[0] == pytest.approx(LIM.max, abs=1e-5)
    assert g.actuator_state.Eval(ctx)[0] == g.battery_position_m.Eval(ctx)[0]


def test_set_initial_state_keeps_the_actuators():
    d, g = _glider_with_commands([0.0, 0.0, 0.0, 0.0])
    ctx = d.CreateDefaultContext()
    g.set_actuator_state(ctx, battery_position_m=0.01, ballast_volume_m3=-1e-4)
    g.set_initial_state(ctx, [1, 2, 3, 0, 0.1, 0, 0, 0, 0, 0, 0, 0])
    pc = g.plant.GetMyContextFromRoot(ctx)
    assert list(g.actuator_state.Eval(pc)) == [0.01, -1e-4, 0.0, 0.0, 0.0]
    split = d.GetSubsystemByName("g/state")
    assert list(g.state.Eval(split.GetMyContextFromRoot(ctx))[:3]) == [1, 2, 3]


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


def test_plant_thruster_spins_up_to_thrust_at_its_speed_through_water():
    """10 V on the field glider's thruster (0.08 x^2 + 0.4 x W: 12 W), held level in the water
    column by a kinematic model at rest: the power follows the first-order spin-up, the
    thrust is the actuator disk's at the plant's own speed through the water."""
    from augdrake.simconfig import make_simulator
    import dataclasses
    t = FIELD.actuators.thruster
    params = dataclasses.replace(FIELD, model="kinematic")
    d, g = _glider_with_commands([0.0, 0.0, 0.0, 10.0], params)
    sim = make_simulator(d)
    g.set_initial_state(sim.get_mutable_context(), [0, 0, 50, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    target = law.thruster_power_w(FLOAT, 10.0, t.power_poly_w, t.command_max)
    assert target == pytest.approx(12.0)
    sim.AdvanceTo(1.0)
    ctx = g.plant.GetMyContextFromRoot(sim.get_context())
    assert g.electrical_power_w.Eval(ctx)[0] == pytest.approx(
        target * (1 - math.exp(-1.0 / t.spin_up_time_s)), rel=1e-3)
    sim.AdvanceTo(20.0)
    T = g.thrust_n.Eval(ctx)[0]
    V = g.speed_through_water_m_s.Eval(ctx)[0]
    assert V > 0.1       # the thrust drives it
    assert T == pytest.approx(law.actuator_disk_thrust_n(
        FLOAT, t.efficiency * target, V, FIELD.reference_density_kg_m3,
        law.disk_area(t.prop_diameter_m)), rel=1e-4)
    assert 1.0 < T < 12.0  # newtons, not watts
    assert g.actuator_state.Eval(ctx)[3] == T


def test_plant_with_actuators_converts_scalar_types():
    """AutoDiffXd through the whole right-hand side (the thrust's Newton solve included: its
    gradient matches a finite difference); the symbolic plant names the thrust as a function
    of power and inflow (its Newton tree would cost Drake's feedthrough inspection ~0.3 s of
    unmemoized traversal per output)."""
    from pydrake.autodiffutils import AutoDiffXd
    from pydrake.symbolic import Expression, Variable
    plant = make_plant(FIELD)
    ad = plant.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    x = np.zeros(pp.NUM_PLANT_STATES)
    x[2], x[6], x[pp.X_POWER_W] = 10.0, 0.3, 3.0
    xs = [AutoDiffXd(v, np.eye(1)[0] if i == pp.X_POWER_W else np.zeros(1))
          for i, v in enumerate(x)]
    ctx.SetContinuousState(xs)
    ad.GetInputPort("actuator_commands").FixValue(ctx, [AutoDiffXd(0.0)] * 4)
    ad.GetInputPort("water_at_vehicle").FixValue(
        ctx, [AutoDiffXd(v) for v in (0.0, 0.0, 0.0, 1025.0, NO_BOTTOM)])
    du_dP = ad.EvalTimeDerivatives(ctx).CopyToVector()[6].derivatives()[0]

    def du(P):
        x2 = x.copy()
        x2[pp.X_POWER_W] = P
        p, c = _plant_context(FIELD, x2, [0.0] * 4)
        return p.EvalTimeDerivatives(c).CopyToVector()[6]
    assert du_dP > 0 and du_dP == pytest.approx((du(3.0 + 1e-6) - du(3.0 - 1e-6)) / 2e-6,
                                                rel=1e-5)
    # Feedthrough: the thrust depends on the water (its inflow), not on the commands (the
    # symbolic plant keeps the thrust an opaque function of power and inflow).
    fresh = make_plant(FIELD)
    water = fresh.GetInputPort("water_at_vehicle").get_index()
    commands = fresh.GetInputPort("actuator_commands").get_index()
    thrust = fresh.GetOutputPort("thrust_n").get_index()
    assert fresh.HasDirectFeedthrough(water, thrust)
    assert not fresh.HasDirectFeedthrough(commands, thrust)
    assert not fresh.HasDirectFeedthrough(water, fresh.GetOutputPort("full_state").get_index())
    sym = fresh.ToSymbolic()
    sctx = sym.CreateDefaultContext()
    sym.GetInputPort("water_at_vehicle").FixValue(sctx, [Expression(Variable(f"w{i}"))
                                                         for i in range(5)])
    sym.GetInputPort("actuator_commands").FixValue(sctx, [Expression(0.0)] * 4)
    thrust_expr = sym.GetOutputPort("thrust_n").Eval(sctx)[0]
    assert "actuator_disk_thrust_n" in str(thrust_expr)
    assert {v.get_name() for v in thrust_expr.GetVariables()} == {"w0", "w1", "w2"}


def _water_seen(**kwargs):
    b = DiagramBuilder()
    g = add_glider(b, FIELD, "g", **kwargs)
    return b, g


def test_add_glider_builds_the_water_vector_from_its_pieces():
    from pydrake.systems.framework import OutputPort
    b, g = _water_seen()            # still water, reference density, no bottom
    b.Connect(b.AddSystem(ConstantVectorSource([0.0] * 4)).get_output_port(),
              g.actuator_commands)
    d = b.Build()
    ctx = d.CreateDefaultContext()
    pc = g.plant.GetMyContextFromRoot(ctx)
    assert list(g.water_at_vehicle.Eval(pc)) == [0.0, 0.0, 0.0, FIELD.reference_density_kg_m3,
                                                 NO_BOTTOM]
    assert g.current_velocity_ned is None and g.seafloor_depth_m is None

    b = DiagramBuilder()
    cur = b.AddSystem(ConstantVectorSource([0.1, -0.2, 0.0])).get_output_port()
    floor = b.AddSystem(ConstantVectorSource([40.0])).get_output_port()
    g = add_glider(b, FIELD, "g", current=cur, density="external", seafloor=floor)
    b.Connect(b.AddSystem(ConstantVectorSource([1021.0])).get_output_port(),
              g.water_density_kg_m3)
    b.Connect(b.AddSystem(ConstantVectorSource([0.0] * 4)).get_output_port(),
              g.actuator_commands)
    d = b.Build()
    pc = g.plant.GetMyContextFromRoot(d.CreateDefaultContext())
    assert list(g.water_at_vehicle.Eval(pc)) == [0.1, -0.2, 0.0, 1021.0, 40.0]

    b, g = _water_seen(current="external", density="external")   # the caller's vector
    assert g.current_velocity_ned is None
    assert g.water_at_vehicle.get_system() is g.plant and isinstance(g.state, OutputPort)
    with pytest.raises(ValueError, match="current_velocity_ned"):
        _water_seen(current="tidal")
    with pytest.raises(ValueError, match="seafloor"):
        _water_seen(current="external", density="external", seafloor=floor)


def test_scalar_command_inputs_feed_the_plant_through_one_multiplexer():
    b, g = _water_seen()
    for port, value in ((g.battery_position_cmd_m, 0.01), (g.ballast_volume_cmd_m3, -1e-4),
                        (g.fin_angle_cmd_rad, 0.2), (g.thruster_cmd, 5.0)):
        b.Connect(b.AddSystem(ConstantVectorSource([value])).get_output_port(), port)
    d = b.Build()
    pc = g.plant.GetMyContextFromRoot(d.CreateDefaultContext())
    assert list(g.actuator_commands.Eval(pc)) == [0.01, -1e-4, 0.2, 5.0]
    assert [s.get_name() for s in d.GetSystems()].count("g/commands") == 1


# -- the servos anchored at the start of an integrator step (radau3's Newton iterations) --------
SERVO = dict(lo=LIM.min, hi=LIM.max, rate=LIM.rate_per_s, tau=LIM.time_constant_s)


def _exact_servo(x0, command, dt, lo, hi, rate, tau):
    """The servo law's closed-form solution for a held command (ramp, then exponential)."""
    e0 = min(max(command, lo), hi) - x0
    band, s = rate * tau, math.copysign(1.0, e0)
    t_band = max(abs(e0) - band, 0.0) / rate
    if dt < t_band:
        return x0 + s * rate * dt
    e_band = min(abs(e0), band)
    return x0 + e0 - s * e_band * math.exp(-(dt - t_band) / tau)


@pytest.mark.parametrize("x0,cmd", [(0.0, 0.02), (0.01, -0.5), (0.0, 0.0005), (0.02, 0.02)])
def test_anchored_servo_is_the_law_on_its_solution_with_slope_minus_one_over_tau(x0, cmd):
    for dt in (0.0, 0.3, 1.0, 4.0, 13.0, 40.0, 80.0):
        x = _exact_servo(x0, cmd, dt, **SERVO)
        law_rate = law.servo_rate(FLOAT, x, cmd, *SERVO.values())
        got = law.servo_rate_anchored(FLOAT, x, x0, cmd, *SERVO.values(), dt)
        assert got == pytest.approx(law_rate, rel=1e-9, abs=1e-12)
        # off the solution the slope is -1/tau in every phase (the state law's is 0 on the ramp)
        h = 1e-6
        slope = (law.servo_rate_anchored(FLOAT, x + h, x0, cmd, *SERVO.values(), dt)
                 - law.servo_rate_anchored(FLOAT, x - h, x0, cmd, *SERVO.values(), dt)) / (2 * h)
        if abs(min(max(cmd, LIM.min), LIM.max) - x) > 2 * h or abs(cmd - x0) > 2 * h:
            assert slope == pytest.approx(-1.0 / LIM.time_constant_s, rel=1e-6)


def test_anchored_servo_integrates_to_the_closed_form():
    x0, cmd, x, t, h = -0.01, 0.02, -0.01, 0.0, 1e-3   # 29 mm away: 25 s of ramp, then the band
    while t < 40.0 - 1e-12:      # midpoint rule on the anchored law, anchored once at t = 0
        k = law.servo_rate_anchored(FLOAT, x, x0, cmd, *SERVO.values(), t)
        xm = x + 0.5 * h * k
        x += h * law.servo_rate_anchored(FLOAT, xm, x0, cmd, *SERVO.values(), t + 0.5 * h)
        t += h
    assert x == pytest.approx(_exact_servo(x0, cmd, 40.0, **SERVO), abs=1e-8)


def _anchored_plant(commands, anchor, t, x_servos=(0.0, 0.0, 0.0)):
    s = np.zeros(pp.NUM_PLANT_STATES)
    s[2], s[6] = 10.0, 0.3
    s[pp.X_BATTERY_M:pp.X_FIN_RAD + 1] = x_servos
    plant, ctx = _plant_context(FIELD, s, commands)
    ctx.SetTime(t)
    ctx.SetDiscreteState(0, anchor)
    return plant, ctx, s


def test_plant_without_an_anchor_or_with_other_commands_uses_the_state_law():
    cmd = [0.02, 1e-4, 0.3, 0.0]
    nan = np.full(pp.ANCHOR_SIZE, np.nan)
    stale = np.array([0.0, 0.0, 0.0, 0.0, 0.01, 1e-4, 0.3, 0.0])   # battery command changed
    rates = []
    for anchor in (nan, stale):
        plant, ctx, s = _anchored_plant(cmd, anchor, 2.0, (0.001, 0.0, 0.0))
        rates.append(plant.EvalTimeDerivatives(ctx).CopyToVector()[pp.X_BATTERY_M])
    assert rates == [LIM.rate_per_s, LIM.rate_per_s]    # on the ramp: the rate limit


def test_plant_anchored_on_a_ramp_pulls_a_servo_back_to_it():
    cmd = [0.02, 1e-4, 0.3, 0.0]
    anchor = np.array([0.0, 0.0, 0.0, 0.0, *cmd])
    t = 2.0
    on = (LIM.rate_per_s * t, 0.0, 0.0)          # where the exact ramp is at t (battery)
    off = (LIM.rate_per_s * t + 1e-4, 0.0, 0.0)
    plant, ctx, _ = _anchored_plant(cmd, anchor, t, on)
    assert plant.EvalTimeDerivatives(ctx).CopyToVector()[pp.X_BATTERY_M] == pytest.approx(
        LIM.rate_per_s, rel=1e-12)
    plant, ctx, _ = _anchored_plant(cmd, anchor, t, off)
    assert plant.EvalTimeDerivatives(ctx).CopyToVector()[pp.X_BATTERY_M] == pytest.approx(
        LIM.rate_per_s - 1e-4 / LIM.time_constant_s, rel=1e-9)


def test_simulation_anchors_the_servos_at_each_step_start():
    from augdrake.simconfig import make_simulator
    d, g = _glider_with_commands([0.02, 1e-4, 0.3, 0.0])
    sim = make_simulator(d)
    g.set_initial_state(sim.get_mutable_context(), [0, 0, 50, 0, 0, 0, 0.3, 0, 0, 0, 0, 0])
    sim.AdvanceTo(6.0)
    ctx = g.plant.GetMyContextFromRoot(sim.get_context())
    anchor = ctx.get_discrete_state(0).CopyToVector()
    assert 0.0 < anchor[0] < 6.0
    assert list(anchor[4:]) == [0.02, 1e-4, 0.3, 0.0]
    # still on the battery's ramp (23 mm at 0.87 mm/s): it moved at the rate limit throughout
    # (to radau3's Newton tolerance, 0.05 x accuracy: the state law's flat ramp it met exactly)
    assert g.battery_position_m.Eval(ctx)[0] == pytest.approx(6.0 * LIM.rate_per_s, rel=1e-2)
