"""Benchmark: what the Meshcat view costs a run, and the ASV's own cost.

Runs the built-in default scenario (one Slocum glider over the Woods Hole DEM) for
``--hours`` three times: no view, live view (publish every 0.5 s of wall time), and live view
plus HTML recording; then one kinematic ASV alone on a waypoint square. Prints realtime factors
(``--json``: one JSON object). The view's cost should be within noise of the run without it,
because it adds no events: it samples from the Simulator monitor.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from pydrake.systems.framework import DiagramBuilder

from augdrake.diagrams.mission import build_mission_diagram
from augdrake.diagrams.visualization import add_meshcat_view, start_meshcat
from augdrake.geo import LocalFrame
from augdrake.scenario import load_scenario
from augdrake.simconfig import make_simulator, simulator_config_from_dict
from augdrake.systems.surface_vehicle import add_surface_vehicle
from augdrake.vehicles.surface import SurfaceVehicleConfig, SurfaceWaypoint


def run_default(duration, view_mode, meshcat, html):
    scn = load_scenario()
    diagram, mh = build_mission_diagram(scn)
    sim = make_simulator(diagram, simulator_config_from_dict(scn.simulator))
    view = None
    if view_mode != "off":
        view = add_meshcat_view(mh, meshcat, record=view_mode == "record")
    mh.install(sim, view.wrap() if view else None)
    t0 = time.perf_counter()
    sim.Initialize()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    out = dict(view=view_mode, wall_s=wall, realtime_factor=duration / wall,
               steps=sim.get_num_steps_taken())
    if view:
        t1 = time.perf_counter()
        path = view.finish(sim.get_context(), html if view_mode == "record" else None)
        out.update(publishes=view.publish_count, samples=view.sample_count,
                   tiles_loaded=view.tile_loads, finish_s=time.perf_counter() - t1)
        if path is not None:
            out["html_bytes"] = path.stat().st_size
    return out


def run_asv(duration):
    frame = LocalFrame(41.545, -70.69)
    wps = [SurfaceWaypoint(*map(float, frame.to_latlon(n, e)))
           for n, e in ((1000, 0), (1000, 1000), (0, 1000), (0, 0))]
    b = DiagramBuilder()
    asv = add_surface_vehicle(b, SurfaceVehicleConfig(waypoints=wps, at_end="loop"), frame, "asv")
    sim = make_simulator(b.Build())
    asv.set_initial_state(sim.get_mutable_context(), 0.0, 0.0)
    t0 = time.perf_counter()
    sim.Initialize()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    return dict(wall_s=wall, realtime_factor=duration / wall, steps=sim.get_num_steps_taken())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    duration = 3600.0 * a.hours
    meshcat = start_meshcat(0)
    with tempfile.TemporaryDirectory() as tmp:
        html = Path(tmp) / "run.html"
        res = {m: run_default(duration, m, meshcat, html) for m in ("off", "live", "record")}
    res["asv_alone"] = run_asv(duration)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    for k, v in res.items():
        extra = "".join(f"  {x}={v[x]}" for x in ("publishes", "samples", "html_bytes") if x in v)
        print(f"{k:10s} {v['realtime_factor']:8.0f}x real time  wall {v['wall_s']:6.2f} s  "
              f"steps {v['steps']}{extra}")


if __name__ == "__main__":
    main()
