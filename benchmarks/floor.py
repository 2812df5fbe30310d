"""Benchmark: the physics floor under benchmarks (a) and (c).

One field glider (plant with its actuators, current through a 4 s zero-order hold, as in the
suite) driven by a minimal Python yo controller that ticks every 4 s like the Slocum cycle
(dive to 900 m, climb to 5 m): everything of (a)/(c) except the sensors, navigation, Slocum
engine, logs and bathymetry tiles. What it prints is the most a run of the suite could reach
if all of that per-tick work cost nothing.

    benchmarks/floor.py [--hours 24] [--json] [--idle N]

``--idle N`` adds N Python systems that do nothing (an input port and one output of their
discrete state, no events) to the kinematic floor and prints what each costs per tick: Drake
calls every subsystem's CalcTimeDerivatives at each derivative evaluation, and for a Python
system that call goes through pydrake's trampoline even when it has no continuous state.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from pydrake.systems.framework import BasicVector, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, ZeroOrderHold

from augdrake.diagrams.glider import add_glider
from augdrake.simconfig import make_simulator, simulator_config_from_dict
from augdrake.vehicles.params import load_vehicle

CYCLE_S = 4.0


class YoTicker(LeafSystem):
    """Battery and pump to +-full every cycle by depth: the least a 4 s controller can do."""

    def __init__(self):
        super().__init__()
        self._state = self.DeclareVectorInputPort("state", 12)
        # augdrake.layouts ACTUATOR_COMMAND_FIELDS: battery, ballast, fin, thruster
        self._cmd = self.DeclareDiscreteState(BasicVector([0.0] * 4))
        self.DeclareStateOutputPort("actuator_commands", self._cmd)
        self._mode = self.DeclareDiscreteState(BasicVector([1.0]))   # +1 diving, -1 climbing
        self.DeclarePeriodicDiscreteUpdateEvent(CYCLE_S, 0.0, self._tick)

    def _tick(self, context, xd):
        depth = self._state.Eval(context)[2]
        mode = context.get_discrete_state(self._mode).GetAtIndex(0)
        if (mode > 0 and depth > 900.0) or (mode < 0 and depth < 5.0):
            mode = -mode
        xd.get_mutable_vector(self._mode).SetAtIndex(0, mode)
        cmd = xd.get_mutable_vector(self._cmd)
        cmd.SetAtIndex(0, 0.01 * mode)
        cmd.SetAtIndex(1, 2.6e-4 * mode)
        return EventStatus.Succeeded()


class Idle(LeafSystem):
    """A Python system with ports and state but nothing to compute between events."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorInputPort("state", 12)
        self.DeclareStateOutputPort("y", self.DeclareDiscreteState(1))


def run(model: str, scheme: str, hours: float, idle: int = 0) -> dict:
    params = dataclasses.replace(load_vehicle("field"), model=model)
    b = DiagramBuilder()
    water = b.AddSystem(ConstantVectorSource([0.1, 0.05, 0.0]))
    hold = b.AddSystem(ZeroOrderHold(CYCLE_S, 3))
    b.Connect(water.get_output_port(), hold.get_input_port())
    g = add_glider(b, params, "glider", current=hold.get_output_port())
    yo = b.AddSystem(YoTicker())
    b.Connect(g.state, yo.get_input_port())
    b.Connect(yo.GetOutputPort("actuator_commands"), g.actuator_commands)
    for _ in range(idle):
        b.Connect(g.state, b.AddSystem(Idle()).get_input_port())
    sim = make_simulator(b.Build(), simulator_config_from_dict({"integration_scheme": scheme}))
    sim.Initialize()
    duration = hours * 3600.0
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    ticks = duration / CYCLE_S
    return dict(model=model, integration_scheme=scheme, simulated_s=duration,
                wall_s=round(wall, 2), realtime_factor=round(duration / wall),
                us_per_tick=round(1e6 * wall / ticks, 1),
                steps_per_tick=round(sim.get_num_steps_taken() / ticks, 2),
                evals_per_tick=round(
                    sim.get_integrator().get_num_derivative_evaluations() / ticks, 2))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--idle", type=int, default=0, metavar="N",
                    help="also time the kinematic floor with N idle Python systems")
    a = ap.parse_args(argv)
    # the suite's integrators: radau3 for one 6-DOF glider, RK3 for the kinematic mode
    results = {"a_floor": run("dynamic", "radau3", a.hours),
               "c_floor": run("kinematic", "runge_kutta3", a.hours)}
    if a.idle:
        r = results[f"c_floor_{a.idle}_idle"] = run("kinematic", "runge_kutta3", a.hours, a.idle)
        r["us_per_idle_system_per_tick"] = round(
            (r["us_per_tick"] - results["c_floor"]["us_per_tick"]) / a.idle, 2)
    if a.json:
        print(json.dumps(results))
        return
    for k, r in results.items():
        print(f"{k}: {r['realtime_factor']:>7,}x real time, {r['us_per_tick']} us per 4 s tick "
              f"({r['steps_per_tick']} steps, {r['evals_per_tick']} derivative evaluations)"
              + (f"; {r['us_per_idle_system_per_tick']} us per idle Python system"
                 if "us_per_idle_system_per_tick" in r else ""))


if __name__ == "__main__":
    main()
