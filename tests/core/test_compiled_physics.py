"""The compiled float physics (augdrake.physics.compiled) is the same model as the Python one:
random states on every shipped vehicle, both plants, and whole simulations agree."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.physics import compiled
from augdrake.physics import flight_model as fmp
from augdrake.physics import glider as phys
from augdrake.physics import plant as pp
from augdrake.physics.glider import EulerSingularityError
from augdrake.physics.scalar import FLOAT
from augdrake.vehicles.params import load_vehicle

pytestmark = pytest.mark.skipif(not compiled.enabled(), reason="numba unavailable/disabled")

VEHICLES = ("verification", "field", "comet", "comet_dynamic")


def _cases(rng, n):
    for _ in range(n):
        x = rng.normal(size=12) * np.array([50, 50, 300, .3, .5, 3, .4, .05, .05, .05, .05, .05])
        x[2] = abs(x[2]) if rng.uniform() < 0.9 else rng.uniform(-0.3, 0.3)  # some at the surface
        x[6] = abs(x[6]) + 0.05
        yield (x, rng.uniform(-.03, .03), rng.uniform(-2.5e-4, 2.5e-4), rng.uniform(-.5, .5),
               rng.uniform(0, 3) if rng.uniform() < 0.3 else 0.0, rng.normal(size=3) * 0.3,
               rng.uniform(1000, 1030))


def _worst_relative_difference(module, name, constants, seed):
    """Compiled vs Python float right-hand side of ``module.name`` over random states."""
    fast = compiled.compile_module(module, [name], stripped=["check_euler"])[name]
    python = getattr(module, name)
    rec = compiled.as_record(constants)
    worst = 0.0
    for x, b, vb, fin, thr, cur, rho in _cases(np.random.default_rng(seed), 400):
        ref = np.array(python(FLOAT, constants, x.tolist(), b, vb, fin, thr, tuple(cur), rho))
        got = np.array(fast(rec, x, b, vb, fin, thr, cur, rho))
        worst = max(worst, float(np.max(np.abs(got - ref) / (1.0 + np.abs(ref)))))
    return worst


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_6dof_equals_python_float(vehicle):
    c = phys.GliderConstants.from_params(load_vehicle(vehicle))
    assert _worst_relative_difference(phys, "glider_derivatives", c, 7) <= 1e-10


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_flight_model_equals_python_float(vehicle):
    p = load_vehicle(vehicle)
    k = fmp.FlightConstants.from_params(p.flight_model, p.gravity_m_s2)
    assert _worst_relative_difference(fmp, "flight_derivatives", k, 8) <= 1e-10


def _plant_cases(rng, n):
    for x, b, vb, fin, thr, cur, rho in _cases(rng, n):
        act = [rng.uniform(-.03, .03), rng.uniform(-2.5e-4, 2.5e-4), rng.uniform(-.5, .5),
               rng.uniform(0, 8) if rng.uniform() < 0.5 else 0.0]
        commands = np.array([b, vb, fin, rng.uniform(-1, 20) if thr else 0.0])
        floor = x[2] + rng.uniform(-0.5, 3.0) if rng.uniform() < 0.2 else phys.NO_BOTTOM
        yield np.concatenate([x, act]), commands, np.array([*cur, rho, floor])


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("name", ["glider_plant_derivatives", "flight_plant_derivatives"])
def test_compiled_plant_with_actuators_equals_python_float(vehicle, name):
    """The plants' 16-state right-hand sides (rigid body, servos, thruster spin-up and
    actuator-disk thrust, seafloor contact), compiled against Python, thrusting or not."""
    p = load_vehicle(vehicle)
    if name == "glider_plant_derivatives":
        c = phys.GliderConstants.from_params(p)
    else:
        c = fmp.FlightConstants.from_params(p.flight_model, p.gravity_m_s2).replace(
            surface_band=p.hull.radius_m, belly=p.hull.radius_m)
    a = pp.ActuatorConstants.from_params(p)
    into = name.replace("_derivatives", "_into")   # what the float plant runs
    fast = compiled.compile_module(pp, [into], stripped=["check_euler"])[into]
    python = getattr(pp, name)
    rc, ra = compiled.as_record(c), compiled.as_record(a)
    worst, thrusting = 0.0, 0
    for x, cmd, water in _plant_cases(np.random.default_rng(11), 300):
        ref = np.array(python(FLOAT, c, a, x.tolist(), cmd.tolist(), water.tolist()))
        got = np.full(pp.NUM_PLANT_STATES, np.nan)
        fast(rc, ra, x, cmd, water, got)
        worst = max(worst, float(np.max(np.abs(got - ref) / (1.0 + np.abs(ref)))))
        thrusting += pp.thrust_at(FLOAT, a, x.tolist(), water.tolist()) > 0.1
    assert thrusting > 50
    assert worst <= 1e-10


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_anchored_plant_equals_python_float(vehicle):
    """The anchored right-hand side (what the float 6-DOF plant runs in simulation), compiled
    against Python, over anchors that hold (on and off the ramp), none (NaN), later than the
    time, and for other commands."""
    name = "glider_plant_anchored_into"
    p = load_vehicle(vehicle)
    c = phys.GliderConstants.from_params(p)
    a = pp.ActuatorConstants.from_params(p)
    fast = compiled.compile_module(pp, [name], stripped=["check_euler"])[name]
    python = getattr(pp, name)
    rc, ra = compiled.as_record(c), compiled.as_record(a)
    rng = np.random.default_rng(5)
    worst, held = 0.0, 0
    for x, cmd, water in _plant_cases(rng, 300):
        kind = rng.integers(4)
        anchor = np.concatenate([[0.0], x[pp.X_BATTERY_M:pp.X_FIN_RAD + 1]
                                 + rng.uniform(-0.02, 0.02, 3) * [1, 0.01, 10], cmd])
        if kind == 1:
            anchor[0] = np.nan
        elif kind == 2:
            anchor[0] = 10.0
        elif kind == 3:
            anchor[4] += 1e-3
        t = float(rng.uniform(0.0, 5.0))
        ref = [np.nan] * pp.NUM_PLANT_STATES
        python(FLOAT, c, a, x.tolist(), cmd.tolist(), water.tolist(), anchor.tolist(), t, ref)
        ref = np.array(ref)
        got = np.full(pp.NUM_PLANT_STATES, np.nan)
        fast(rc, ra, x, cmd, water, anchor, t, got)
        worst = max(worst, float(np.max(np.abs(got - ref) / (1.0 + np.abs(ref)))))
        held += kind == 0 and t < 10.0
    assert held > 50
    assert worst <= 1e-10


def _glide(plant_factory, fast: bool, battery_m, ballast_m3, rho, seconds=600.0):
    """The plant alone with fixed dive commands in a cross current, the thruster running for
    the first 100 s, radau3 (the product integrator): the compiled and Python right-hand sides
    give the same trajectory."""
    from pydrake.systems.primitives import Multiplexer, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial
    b = DiagramBuilder()
    plant = b.AddSystem(plant_factory())
    if not fast:
        plant._fast = None
    thruster = b.AddSystem(Multiplexer([3, 1]))
    b.Connect(b.AddSystem(ConstantVectorSource([battery_m, ballast_m3, 0.05])).get_output_port(),
              thruster.get_input_port(0))
    on = b.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, 100.0, seconds], np.array([[10.0, 0.0, 0.0]]))))   # volts, off after 100 s
    b.Connect(on.get_output_port(), thruster.get_input_port(1))
    b.Connect(thruster.get_output_port(), plant.GetInputPort("actuator_commands"))
    b.Connect(b.AddSystem(ConstantVectorSource([0.05, 0.2, 0.0, rho, phys.NO_BOTTOM]))
              .get_output_port(), plant.GetInputPort("water_at_vehicle"))
    d = b.Build()
    sim = Simulator(d)
    x0 = np.zeros(12)
    x0[2], x0[4], x0[6] = 5.0, -0.3, 0.3
    plant.set_initial_state(plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), x0)
    sim.AdvanceTo(seconds)
    return plant.GetMyContextFromRoot(sim.get_context()).get_continuous_state_vector(
        ).CopyToVector()


@pytest.mark.parametrize("vehicle,battery_m,ballast_m3,rho", [
    ("field", -0.004, 1.5e-4, 1025.0), ("comet", 0.0, 2.3e-4, 1004.0)])
def test_simulation_same_with_and_without_compiled_physics(vehicle, battery_m, ballast_m3, rho):
    from augdrake.diagrams.glider import make_plant
    params = load_vehicle(vehicle)   # field: 6-DOF, comet: kinematic
    a = _glide(lambda: make_plant(params), True, battery_m, ballast_m3, rho)
    b = _glide(lambda: make_plant(params), False, battery_m, ballast_m3, rho)
    assert a[2] > 20.0   # it really dived
    assert a[pp.X_BATTERY_M] == pytest.approx(battery_m) and a[pp.X_POWER_W] < 1e-6
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


@pytest.mark.parametrize("actuators", [True, False])
def test_compiled_plant_still_fails_loudly_at_the_euler_singularity(actuators):
    from augdrake.systems.glider_dynamics import GliderDynamics
    plant = GliderDynamics(load_vehicle("verification"), actuators=actuators)
    assert plant._fast is not None
    ctx = plant.CreateDefaultContext()
    x = np.zeros(ctx.num_continuous_states())
    x[4] = math.pi / 2
    ctx.SetContinuousState(x)
    plant.get_input_port(0).FixValue(ctx, np.zeros(plant.get_input_port(0).size()))
    plant.GetInputPort("water_at_vehicle").FixValue(ctx, [0.0, 0.0, 0.0, 1024.0,
                                                          phys.NO_BOTTOM])
    with pytest.raises(EulerSingularityError, match="singular"):
        plant.EvalTimeDerivatives(ctx)


def test_a_later_process_takes_the_rewritten_source_from_the_index(tmp_path, monkeypatch):
    """The first compile writes the rewritten file and an index named by the sources' hash; a
    later one (here: the in-process memo emptied) loads that file without rewriting, and a
    changed constant of the physics is a different index, rewritten anew."""
    from augdrake.environment import raycast
    monkeypatch.setenv("AUGDRAKE_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_modules", {})
    entries = ["cast_beams", "cast_ray"]
    first = compiled.compile_module(raycast, entries)
    (index,) = (tmp_path / "numba").glob("raycast_src_*.json")
    text, names = compiled._rewrite(raycast, entries, ())
    (py,) = [p for p in (tmp_path / "numba").glob("raycast_*.py")]
    assert py.read_text() == text

    def no_rewrite(*a):
        raise AssertionError("rewritten although indexed")
    monkeypatch.setattr(compiled, "_modules", {})
    monkeypatch.setattr(compiled, "_rewrite", no_rewrite)
    again = compiled.compile_module(raycast, entries)
    assert set(again) == set(first)
    # the same generated module (file) and code
    assert again["cast_ray"].py_func.__module__ == first["cast_ray"].py_func.__module__
    assert again["cast_ray"].py_func.__code__.co_code == \
        first["cast_ray"].py_func.__code__.co_code

    monkeypatch.setattr(compiled, "_modules", {})
    monkeypatch.setattr(raycast, "RAYCAST_TEST_CONSTANT", 1.5, raising=False)
    with pytest.raises(AssertionError, match="rewritten although indexed"):
        compiled.compile_module(raycast, entries)
    assert len(list((tmp_path / "numba").glob("raycast_src_*.json"))) == 1


def test_compiled_sideslip_roll_equals_python_float():
    """The sideslip roll moment (zero on the shipped files but comet_dynamic) on both paths."""
    import dataclasses
    c = dataclasses.replace(phys.GliderConstants.from_params(load_vehicle("field")),
                            roll_sideslip=-3.3)
    assert _worst_relative_difference(phys, "glider_derivatives", c, 9) <= 1e-10


def test_compiled_lateral_cg_equals_python_float():
    """The lateral CG offset's restoring moments (zero but on comet_dynamic) on both paths."""
    import dataclasses
    c = dataclasses.replace(phys.GliderConstants.from_params(load_vehicle("field")),
                            y_g=4e-4)
    assert _worst_relative_difference(phys, "glider_derivatives", c, 9) <= 1e-10


def test_compiled_fin_neutral_equals_python_float():
    import dataclasses
    c = dataclasses.replace(phys.GliderConstants.from_params(load_vehicle("field")),
                            fin_neutral=0.05)
    assert _worst_relative_difference(phys, "glider_derivatives", c, 9) <= 1e-10
