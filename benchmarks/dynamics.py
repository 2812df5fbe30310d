"""Benchmark: 1 h of the verification vehicle in steady glide, plant + actuators.

Prints the realtime factor (simulated seconds per wall second); --json for one JSON object.
The glider starts from its -26 deg dive trim (so the run measures cruising, not a transient)
with the actuators already at their commands; a second case adds a steady turn and a cross
current so the lateral (roll) mode is excited, which is what limits explicit integrators.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.diagrams.glider import add_glider
from augdrake.linearize import trim_and_linearize
from augdrake.simconfig import make_simulator, simulator_config_from_dict
from augdrake.vehicles.params import load_vehicle


def run(scheme: str, turning: bool, duration=3600.0, repeats=3):
    params = load_vehicle("verification")
    trim = trim_and_linearize(params, ballast_m3=1.576e-4, pitch_rad=math.radians(-26)).trim
    b = DiagramBuilder()
    current = b.AddSystem(ConstantVectorSource([0.0, 0.15 if turning else 0.0, 0.0]))
    g = add_glider(b, params, "g", current=current.get_output_port())
    fin = 0.05 if turning else 0.0
    b.Connect(b.AddSystem(ConstantVectorSource([trim.battery_m, trim.ballast_m3, fin, 0.0]))
              .get_output_port(), g.actuator_commands)
    diagram = b.Build()
    best = None
    for _ in range(repeats):
        sim = make_simulator(diagram, simulator_config_from_dict({"integration_scheme": scheme}))
        ctx = sim.get_mutable_context()
        g.set_initial_state(ctx, trim.state())
        g.set_actuator_state(ctx, battery_position_m=trim.battery_m,
                             ballast_volume_m3=trim.ballast_m3, fin_angle_rad=fin)
        sim.Initialize()
        t0 = time.perf_counter()
        sim.AdvanceTo(duration)
        wall = time.perf_counter() - t0
        rtf = duration / wall
        if best is None or rtf > best[0]:
            best = (rtf, sim.get_num_steps_taken(),
                    diagram.GetMyContextFromRoot(ctx).get_time())
    return dict(realtime_factor=round(best[0]), steps=best[1])


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    results = {}
    for scheme in ("radau3", "runge_kutta3"):
        for turning in (False, True):
            results[f"{scheme}{'_turning_cross_current' if turning else '_straight'}"] = \
                run(scheme, turning)
    headline = results["radau3_straight"]["realtime_factor"]
    if args.json:
        print(json.dumps({"realtime_factor": headline, "cases": results}))
    else:
        for k, v in results.items():
            print(f"{k:40s} {v['realtime_factor']:>9,}x real time  ({v['steps']} steps / h)")
        print(f"realtime_factor (default integrator, steady glide): {headline:,}x")


if __name__ == "__main__":
    main()
