"""Benchmark: cost of the ocean environment (us per current lookup) and its effect on a glider.

Prints microseconds per ``velocity_ned`` call for each source and the composite
stratified + tide fields (target < 20 us), the gridded ROMS lookup cost and memory (lazy tiles),
the Drake ``OceanCurrent`` port evaluation, and the realtime factor of one glider gliding for
``--hours`` in still water versus in stratified + tidal current (AUG Sim's Buzzards Bay setup:
NOAA table ACT1951, flood 255 deg, ebb 69 deg, start 2021-04-10 14:52 UTC). ``--json`` prints
one JSON object; ``--plot FILE.png`` draws the tide, its slack times and the glider's drift.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
import tracemalloc
from pathlib import Path

import numpy as np

from augdrake.config import from_dict
from augdrake.environment.currents import CurrentConfig, make_current_source
from augdrake.geo import LocalFrame

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"          # shipped with the repository
TIDE_TABLE = REPO / "missions" / "buzzards_bay" / "data" / "ACT1951_1_Annual_2021.csv"
# The ROMS file may not be redistributed here: from the data folder tests/conftest.py uses.
ARCTIC = Path(os.environ.get("AUGDRAKE_SHARED_DATA", REPO.parent / "shared" / "data")) / \
    "ocean_models/opendrift/Arctic20_1to5Feb_2016.nc"
START = "2021-04-10T14:52:00Z"
FRAME = LocalFrame(41.52, -70.67)

LAYERS = {
    "stratified": {"type": "profile", "format": "legacy",
                   "file": str(DATA / "currents/kolumbo/ocean_current_avg_dive_a_mean.csv")},
    "stratified_pchip": {"type": "profile", "format": "legacy", "interp": "pchip",
                         "file": str(DATA / "currents/kolumbo/ocean_current_avg_dive_a_mean.csv")},
    "tide_events": {"type": "tide_events", "file": str(TIDE_TABLE),
                    "flood_toward_deg": 255.0, "ebb_toward_deg": 69.0},
    "tide_harmonic": {"type": "tide_harmonic", "station": "ACT1616_1",
                      "file": str(DATA / "tidal/harmonic_current_stations.yaml"),
                      "ratio": {"depth_m": [0, 20, 40], "value": [1.0, 0.8, 0.5]}},
    "gauss_markov": {"type": "gauss_markov", "tau_s": 1800.0, "sigma_mps": [0.03, 0.03, 0.0],
                     "seed": 7},
}
CASES = {
    "stratified": ["stratified"],
    "tide_events": ["tide_events"],
    "tide_harmonic": ["tide_harmonic"],
    "gauss_markov": ["gauss_markov"],
    "stratified+tide_events": ["stratified", "tide_events"],
    "stratified_pchip+tide_events": ["stratified_pchip", "tide_events"],
    "stratified+tide_harmonic": ["stratified", "tide_harmonic"],
    "stratified+tide_harmonic+gauss_markov": ["stratified", "tide_harmonic", "gauss_markov"],
}


def field(names):
    return make_current_source(from_dict(CurrentConfig, {"layers": [LAYERS[n] for n in names]}),
                               FRAME, START)


def us_per_call(f, n=20000, repeats=3):
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(n):
            # a glider-like path: time advances, depth sweeps 0-200 m
            f.velocity_ned(k * 0.5, 0.3 * k, -0.1 * k, (k * 0.2) % 200.0)
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def drake_eval_us(f, n=20000):
    from augdrake.systems.ocean import OceanCurrent
    sys = OceanCurrent(f)
    ctx = sys.CreateDefaultContext()
    port = sys.get_output_port()
    sys.get_input_port().FixValue(ctx, [0.0, 0.0, 30.0])
    t0 = time.perf_counter()
    for k in range(n):
        ctx.SetTime(k * 0.5)  # invalidates the cache like an integrator step does
        port.Eval(ctx)
    return (time.perf_counter() - t0) / n * 1e6


def gridded_case():
    """Arctic20 ROMS file, a 4-day drifting path; timing and memory in separate passes
    (tracemalloc slows Python allocation several-fold)."""
    import resource

    from augdrake.environment.gridded import GriddedCurrent
    path = ARCTIC
    frame = LocalFrame(74.02497, 17.622372)

    def path_queries(g, n=20000):
        for k in range(n):  # 4 days at ~0.2 m/s: crosses cells and all 5 records
            g.velocity_ned(k * 17.0, k * 3.0, k * 2.0, (k * 0.7) % 400.0)

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    t0 = time.perf_counter()
    g = GriddedCurrent(path, frame, 1454328000.0, chunk=16)  # 2016-02-01 12:00 UTC
    open_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    g.velocity_ned(0.0, 0.0, 0.0, 10.0)
    first_ms = (time.perf_counter() - t0) * 1e3
    n = 20000
    t0 = time.perf_counter()
    path_queries(g, n)
    with_reads = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    path_queries(g, n)  # same path again: every tile cached
    cached = (time.perf_counter() - t0) / n * 1e6
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    tracemalloc.start()
    g2 = GriddedCurrent(path, frame, 1454328000.0, chunk=16)
    path_queries(g2, n)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return dict(file_mb=round(path.stat().st_size / 1e6, 2), open_s=round(open_s, 3),
                first_lookup_ms=round(first_ms, 1), us_per_lookup=round(with_reads, 1),
                us_per_lookup_cached=round(cached, 1), tiles_read=g.reads,
                tiles_in_file=5 * math.ceil(g.ny / 16) * math.ceil(g.nx / 16),
                cache_mb=round(g.cached_megabytes(), 3),
                python_peak_alloc_mb=round(peak / 1e6, 2),
                max_rss_growth_mb=round(rss1 - rss0, 1))


def glider_case(hours, current, *, drift=False, layers=("stratified", "tide_events"),
                source=None):
    """One verification glider for ``hours``. ``current``: None (still water), "direct"
    (OceanCurrent evaluated at every derivative call) or a hold period in s (OceanCurrent
    sampled by a ZeroOrderHold, spec section 2). ``drift``: start neutral and at rest at 5 m
    (the vehicle just drifts with the water, for the plot) instead of the -26 deg dive trim."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink, ZeroOrderHold

    from augdrake.diagrams.glider import add_glider
    from augdrake.linearize import trim_and_linearize
    from augdrake.simconfig import make_simulator
    from augdrake.systems.ocean import OceanCurrent
    from augdrake.vehicles.params import load_vehicle
    params = load_vehicle("verification")
    trim = trim_and_linearize(params, ballast_m3=1.576e-4, pitch_rad=math.radians(-26)).trim
    b = DiagramBuilder()
    g = add_glider(b, params, "g", current="still" if current is None else "external")
    cur = None
    if current == "constant":  # C++ source, same magnitude as the tide: dynamics-only baseline
        b.Connect(b.AddSystem(ConstantVectorSource([-0.1, -0.4, 0.0])).get_output_port(),
                  g.current_velocity_ned)
    elif current is not None:
        cur = b.AddSystem(OceanCurrent(source if source is not None else field(list(layers))))
        b.Connect(g.position_ned, cur.get_input_port())
        if current == "direct":
            b.Connect(cur.get_output_port(), g.current_velocity_ned)
        else:
            zoh = b.AddSystem(ZeroOrderHold(float(current), 3))
            b.Connect(cur.get_output_port(), zoh.get_input_port())
            b.Connect(zoh.get_output_port(), g.current_velocity_ned)
    batt, ball = (0.0, 0.0) if drift else (trim.battery_m, trim.ballast_m3)
    for port, value in ((g.battery_position_cmd_m, batt), (g.ballast_volume_cmd_m3, ball),
                        (g.fin_angle_cmd_rad, 0.0), (g.thruster_cmd, 0.0)):
        b.Connect(b.AddSystem(ConstantVectorSource([value])).get_output_port(), port)
    log = b.AddSystem(VectorLogSink(3, publish_period=60.0)) if drift else None
    if log is not None:
        b.Connect(g.position_ned, log.get_input_port())
    diagram = b.Build()
    sim = make_simulator(diagram)
    ctx = sim.get_mutable_context()
    x0 = np.zeros(12)
    x0[2] = 5.0
    g.set_initial_state(ctx, x0 if drift else trim.state())
    g.set_actuator_state(ctx, battery_position_m=batt, ballast_volume_m3=ball, fin_angle_rad=0.0)
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(hours * 3600.0)
    wall = time.perf_counter() - t0
    out = dict(realtime_factor=round(hours * 3600.0 / wall), steps=sim.get_num_steps_taken())
    if log is not None:
        data = log.FindLog(sim.get_context())
        out["log"] = (data.sample_times(), data.data())
        out["field"] = cur.source
    return out


def plot(path, hours, drifting):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from augdrake.environment import tidal
    t, pos = drifting["log"]
    tide = drifting["field"].layers[0].source
    epoch = tidal.parse_utc(START)
    ts = np.arange(0.0, hours * 3600.0, 60.0)
    u = [tide.speed_major(x) for x in ts]
    slacks = [s - epoch for s in tide.signal.slack_times() if 0 <= s - epoch <= hours * 3600]
    # along-axis drift: flood direction 255 deg
    a = math.radians(255.0)
    along = pos[0] * math.cos(a) + pos[1] * math.sin(a)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax[0].plot(ts / 3600, u, label="ACT1951 major-axis speed (+ flood toward 255 deg)")
    ax[1].plot(t / 3600, along, label="drift along 255 deg (flood direction)")
    for k in (0, 1):
        for s in slacks:
            ax[k].axvline(s / 3600, color="k", lw=0.6, ls=":")
        ax[k].legend(loc="upper right", fontsize=8)
    ax[0].axhline(0.0, color="grey", lw=0.5)
    ax[0].set_ylabel("m/s")
    ax[0].set_title(f"Neutral glider drifting in the NOAA ACT1951 tide from {START}\n"
                    "(dotted: slack times of the NOAA table)")
    ax[1].set_xlabel("hours since start")
    ax[1].set_ylabel("m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--hours", type=float, default=1.0, help="glider run length (0 = skip)")
    ap.add_argument("--plot", type=Path, default=None)
    args = ap.parse_args()
    lookups = {name: round(us_per_call(field(layers)), 2) for name, layers in CASES.items()}
    res = {"us_per_call": lookups,
           "drake_port_eval_us_stratified+tide_events": round(
               drake_eval_us(field(["stratified", "tide_events"])), 2),
           "gridded_roms_arctic20": gridded_case() if ARCTIC.exists() else
           f"skipped: {ARCTIC} not found (set AUGDRAKE_SHARED_DATA)"}
    if args.hours > 0:
        res["glider"] = {"still_water": glider_case(args.hours, None),
                         "constant_current_cpp_source": glider_case(args.hours, "constant"),
                         "stratified+tide_events_direct": glider_case(args.hours, "direct"),
                         "stratified+tide_events_zoh_10s": glider_case(args.hours, 10.0),
                         "stratified_pchip+tide_events_direct": glider_case(
                             args.hours, "direct", layers=("stratified_pchip", "tide_events"))}
        if ARCTIC.exists():
            from augdrake.environment.gridded import GriddedCurrent
            roms = GriddedCurrent(ARCTIC, LocalFrame(74.02497, 17.622372), 1454328000.0,
                                  chunk=16)
            res["glider"]["gridded_roms_arctic20_direct"] = glider_case(args.hours, "direct",
                                                                        source=roms)
            res["glider"]["gridded_roms_arctic20_direct"]["tiles_read"] = roms.reads
    if args.plot is not None:
        hours = 25.0
        drifting = glider_case(hours, 10.0, drift=True, layers=("tide_events",))
        plot(args.plot, hours, drifting)
        res["plot"] = str(args.plot)
    res["target_us_per_call"] = 20.0
    res["stratified+tide_us_per_call"] = max(lookups["stratified+tide_events"],
                                             lookups["stratified+tide_harmonic"])
    if args.json:
        print(json.dumps(res))
        return
    for k, v in lookups.items():
        print(f"{k:42s} {v:7.2f} us/call")
    print(f"{'Drake OceanCurrent port Eval':42s} {res['drake_port_eval_us_stratified+tide_events']:7.2f}"
          " us/call")
    print("gridded ROMS (Arctic20):", res["gridded_roms_arctic20"])
    if "glider" in res:
        for k, v in res["glider"].items():
            print(f"glider {args.hours} h {k:26s} {v['realtime_factor']:>9,}x real time "
                  f"({v['steps']} steps)")


if __name__ == "__main__":
    main()
