"""``augdrake simulate [SCENARIO]``: run a scenario (the built-in default without arguments)."""

from __future__ import annotations

import json

from ..run import run_scenario
from ..scenario import load_scenario


def register(sub):
    p = sub.add_parser("simulate", help="run a scenario (default: the built-in one)")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: built-in default)")
    p.add_argument("--duration", type=float, metavar="S", help="override the duration (s)")
    p.add_argument("--out", default="augdrake-out", metavar="DIR",
                   help="output folder (default ./augdrake-out)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--json-summary", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    scn = load_scenario(args.scenario)
    res = run_scenario(scn, args.out, duration_s=args.duration,
                       plots=False if args.no_plots else None)
    s = res.summary
    if args.json_summary:
        print(json.dumps(s, indent=1))
    else:
        print(f"scenario '{s['scenario']}': {s['simulated_s'] / 3600:.2f} h simulated in "
              f"{s['wall_s']:.2f} s wall: {s['realtime_factor']:,.0f}x real time "
              f"({s['steps']} integrator steps){' [interrupted]' if s['interrupted'] else ''}")
        for name, v in s["vehicles"].items():
            print(f"  {name}: {v['distance_m']:.0f} m travelled, {v['yo_cycles']} yo cycles, "
                  f"max depth {v['max_depth_m']:.1f} m, mean speed through water "
                  f"{v['mean_speed_through_water_m_s']:.2f} m/s")
        print("outputs: " + ", ".join(str(f) for f in res.files))
    return 1 if s["interrupted"] else 0
