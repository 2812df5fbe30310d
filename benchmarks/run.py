"""Benchmark suite (issue 8): the fixed, seeded scenarios of benchmarks/scenarios/.

    (a) a_deep_dynamic    one field glider, 6-DOF, altimeter/pressure/IMU/compass/GPS/DVL,
                          deep.mi (stock-like), stratified + tidal current, 24 h, 1000 m water
    (b) b_shelf_40        (a) in 40 m water: altimeter and DVL on the bottom
    (c) c_deep_kinematic  (a) with the kinematic flight model
    (d) d_ten_gliders     ten gliders of (a) in one diagram
    (e) e_deep_30d        (a) for 30 days: is memory flat?
    (f) f_shelf_kinematic one field glider, kinematic, altimeter only, our own shelf yo
                          (shelf/shelf_yo.mi: ~4 m down to 3-4 m above the bottom, turned by
                          the altimeter the firmware runs, c_alt_time -1), 24 h over the
                          synthetic 35-45 m shelf DEM shelf/shelf_dem.nc (make_shelf_dem.py),
                          shelf profile + tidal current (issue 24)
    (g) g_shelf_dynamic   (f) in 6-DOF

Each scenario runs in its own process (so peak memory is its own) through the product path
(``augdrake.run.run_scenario``, CSV logging included, no plots) and reports realtime factor
(simulated / wall seconds of the simulation loop), derivative evaluations per simulated
second, integrator steps and peak resident memory; (d) also the aggregate glider-seconds per
wall second, (e) resident memory after day 1 and at the end.

    benchmarks/run.py [--json] [--quick] [--only a,c] [--hours H] [--days D]

``--quick``: 2 h for (a)-(d), (f), (g) and 2 days for (e) instead of 24 h / 30 days. Record
full runs in benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENARIOS = {
    "a": "a_deep_dynamic.yaml",
    "b": "b_shelf_40.yaml",
    "c": "c_deep_kinematic.yaml",
    "d": "d_ten_gliders.yaml",
    "e": "e_deep_30d.yaml",
    "f": "f_shelf_kinematic.yaml",
    "g": "g_shelf_dynamic.yaml",
}
# x real time (d: glider-runs aggregate), issue 24's targets ((b): issue 8's)
TARGETS = {"a": 8_000, "b": 1_000, "c": 15_000, "d": 2_500, "f": 8_000, "g": 5_000}


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # kB on Linux


def run_one(key: str, duration_s: float | None) -> dict:
    """In this process: run one scenario and measure it."""
    from augdrake.run import run_scenario
    from augdrake.scenario import load_scenario
    scn = load_scenario(HERE / "scenarios" / SCENARIOS[key])
    day_rss = {}

    def on_sample(t):
        day = int(t // 86400.0)
        if day not in day_rss:   # first row of each simulated day
            day_rss[day] = (_rss_mb(), _peak_mb())

    with tempfile.TemporaryDirectory(prefix=f"augdrake-bench-{key}-") as out:
        rss0 = _rss_mb()
        # drift: the fixed span each case has always measured (days of memory included),
        # not cut short where a mission ends
        r = run_scenario(scn, out, duration_s=duration_s, progress=False, plots=False,
                         on_sample=on_sample, after_mission="drift")
        peak_sim = max((p for _, p in day_rss.values()), default=_peak_mb())
        s = r.summary
    sim_s, wall = s["simulated_s"], s["wall_s"]
    res = dict(case=key, scenario=s["scenario"], vehicles=len(s["vehicles"]),
               simulated_s=sim_s, wall_s=wall, realtime_factor=s["realtime_factor"],
               derivative_evaluations_per_sim_s=s["derivative_evaluations"] / sim_s,
               steps=s["steps"], mean_step_s=sim_s / max(s["steps"], 1),
               rss_before_build_mb=rss0, peak_rss_mb=_peak_mb(),
               error=s.get("error"),
               mission_status={n: v.get("mission_status") for n, v in s["vehicles"].items()})
    if res["vehicles"] > 1:
        res["glider_realtime_factor"] = res["vehicles"] * sim_s / wall
    if key == "e":
        days = sorted(day_rss)
        res["rss_mb_by_day"] = {d: round(day_rss[d][0], 1) for d in days}
        if len(days) >= 2:
            first, last = day_rss[days[1]][0], day_rss[days[-1]][0]   # end of day 1, last day
            res["rss_growth_day1_to_end_pct"] = 100.0 * (last - first) / first
        res["peak_rss_during_simulation_mb"] = peak_sim
    return res


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os
    from importlib.metadata import PackageNotFoundError, version
    try:
        drake = version("drake")
    except PackageNotFoundError:
        drake = "?"
    return dict(cpu=cpu, cores=os.cpu_count(), python=platform.python_version(),
                drake=drake, platform=platform.platform())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true", help="2 h runs (e: 2 days)")
    ap.add_argument("--only", default="abcdefg", help="cases to run, e.g. 'a,c' (default all)")
    ap.add_argument("--hours", type=float, help="duration of (a)-(d), (f), (g) in hours")
    ap.add_argument("--days", type=float, help="duration of (e) in days")
    ap.add_argument("--one", help=argparse.SUPPRESS)        # child process: one case
    ap.add_argument("--duration", type=float, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(run_one(args.one, args.duration)))
        return 0
    cases = [c for c in args.only.replace(",", "") if c in SCENARIOS]
    results = []
    for c in cases:
        dur = None
        if c == "e":
            days = args.days if args.days is not None else (2.0 if args.quick else None)
            dur = days * 86400.0 if days is not None else None
        else:
            hours = args.hours if args.hours is not None else (2.0 if args.quick else None)
            dur = hours * 3600.0 if hours is not None else None
        cmd = [sys.executable, str(Path(__file__).resolve()), "--one", c]
        if dur is not None:
            cmd += ["--duration", str(dur)]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            res = dict(case=c, error=(p.stderr.strip().splitlines() or ["failed"])[-1])
        else:
            res = json.loads(p.stdout.strip().splitlines()[-1])
        if c in TARGETS and "realtime_factor" in res:
            res["target"] = TARGETS[c]
        results.append(res)
        if not args.json:
            _print(res)
    if args.json:
        print(json.dumps(dict(machine=machine(), results=results), indent=1))
    return 0


def _print(r: dict):
    if "realtime_factor" not in r:
        print(f"({r['case']}) FAILED: {r.get('error')}")
        return
    line = (f"({r['case']}) {r['scenario']}: {r['simulated_s'] / 3600:.1f} h in {r['wall_s']:.1f} s"
            f" = {r['realtime_factor']:,.0f}x real time")
    if "glider_realtime_factor" in r:
        line += f" ({r['glider_realtime_factor']:,.0f}x per glider-run aggregate)"
    line += (f"; {r['derivative_evaluations_per_sim_s']:.2f} derivative evals / sim s, "
             f"{r['steps']} steps (mean {r['mean_step_s']:.2f} s), peak RSS {r['peak_rss_mb']:.0f} MB")
    if "target" in r:
        line += f" [target {r['target']:,}x]"
    if "rss_growth_day1_to_end_pct" in r:
        line += f"; RSS day 1 -> end {r['rss_growth_day1_to_end_pct']:+.1f} %"
    if r.get("error"):
        line += f"; stopped: {r['error']}"
    print(line, flush=True)


if __name__ == "__main__":
    sys.exit(main())
