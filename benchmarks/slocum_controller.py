"""Benchmark: the Slocum controller on the 24 h deep mission (missions/deep_1000).

Default: the pure engine closed around the crude kinematic glider of the tests
(tests/slocum/glider_plant.py); prints engine us per 4 s cycle (plant time excluded), the
cost of one engine state copy (what Drake pays per unrestricted update), and the controller's
own realtime factor. ``--full dynamic|kinematic --hours H``: the real plant + navigation +
SlocumController diagram (simulator defaults), realtime factor of the whole diagram.
``--json`` prints one JSON object.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEEP = REPO / "missions" / "deep_1000" / "missions" / "deep.mi"
LAT0, LON0 = 39.82, -70.62


def engine_only(hours: float):
    sys.path.insert(0, str(REPO / "tests" / "slocum"))
    from glider_plant import CrudePlant
    from augdrake.slocum.engine import SlocumEngine
    from augdrake.slocum.mission import load_mission
    m = load_mission(DEEP)
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, water_depth=1000.0, pump_rate=4.0, pump_full=260.0,
                       w_full=0.18, magvar=m.sensor("m_gps_mag_var"))
    t, t_end, t_eng, n = 0.0, hours * 3600.0, 0.0, 0
    while t < t_end and eng.running:
        s = plant.sensors()
        a = time.perf_counter()
        cmds = eng.step(t, s)
        t_eng += time.perf_counter() - a
        n += 1
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        t += eng.cycle_time
    a = time.perf_counter()
    for _ in range(1000):
        copy.deepcopy(eng)
    t_copy = (time.perf_counter() - a) / 1000
    per_cycle = t_eng / n
    return {"case": "engine+crude plant", "sim_hours": t / 3600.0, "cycles": n,
            "engine_us_per_cycle": per_cycle * 1e6, "engine_copy_us": t_copy * 1e6,
            "controller_realtime_factor": 4.0 / (per_cycle + 2 * t_copy),
            "status": eng.status, "inflections": eng.s["m_tot_num_inflections"]}


def full(mode: str, hours: float):
    import numpy as np
    from pydrake.systems.framework import DiagramBuilder

    from augdrake.diagrams.glider import add_glider
    from augdrake.diagrams.slocum import add_slocum_controller
    from augdrake.geo import LocalFrame
    from augdrake.simconfig import make_simulator
    from augdrake.slocum.mission import load_mission
    from augdrake.systems.navigation import NavigationConfig, add_navigation
    from augdrake.vehicles.params import load_vehicle
    p = dataclasses.replace(load_vehicle("field"), model=mode)
    b = DiagramBuilder()
    g = add_glider(b, p, "glider")
    nav = add_navigation(b, NavigationConfig().with_seed(1), LocalFrame(LAT0, LON0),
                         state=g.state, battery_position=g.battery_position_m,
                         ballast_volume=g.ballast_volume_m3, fin_angle=g.fin_angle_rad,
                         thruster_power=g.electrical_power_w,
                         speed_through_water=g.speed_through_water_m_s, name="glider")
    ctrl = add_slocum_controller(b, g, nav.glider_status, load_mission(DEEP))
    d = b.Build()
    sim = make_simulator(d)
    ctx = sim.get_mutable_context()
    g.set_initial_state(ctx, np.zeros(12))
    sim.Initialize()
    a = time.perf_counter()
    sim.AdvanceTo(hours * 3600.0)
    wall = time.perf_counter() - a
    eng = ctrl.engine(ctrl.GetMyContextFromRoot(ctx))
    return {"case": f"full diagram ({mode}, simconfig defaults)", "sim_hours": hours,
            "wall_s": wall, "realtime_factor": hours * 3600.0 / wall,
            "steps": sim.get_num_steps_taken(), "status": eng.status,
            "abort_code": eng.abort_code, "inflections": eng.s["m_tot_num_inflections"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--full", choices=("dynamic", "kinematic"))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    r = full(a.full, a.hours) if a.full else engine_only(a.hours)
    if a.json:
        print(json.dumps(r))
    else:
        for k, v in r.items():
            print(f"{k:28s} {v:.1f}" if isinstance(v, float) else f"{k:28s} {v}")


if __name__ == "__main__":
    main()
