"""``augdrake simulate [SCENARIO]``: run a scenario (the built-in default without arguments)."""

from __future__ import annotations

import json

from ..run import run_scenario
from ..scenario import load_scenario
from ._args import nonnegative_float, nonnegative_int, positive_float


def register(sub):
    p = sub.add_parser("simulate", help="run a scenario (default: the built-in one)")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: built-in default)")
    p.add_argument("--duration", type=positive_float, metavar="S", help="override the duration (s)")
    p.add_argument("--out", default="augdrake-out", metavar="DIR",
                   help="output folder (default ./augdrake-out)")
    p.add_argument("--seed", type=nonnegative_int, metavar="N", help="override the scenario seed")
    p.add_argument("--meshcat", action="store_true",
                   help="live 3-D view in Meshcat (localhost; URL printed at the start)")
    p.add_argument("--record-html", metavar="FILE", help="write the run as a Meshcat HTML file")
    p.add_argument("--backseat", metavar="pty|tcp[:PORT]",
                   help="open an extctl link for a backseat program (pseudo-terminal or TCP)")
    p.add_argument("--backseat-vehicle", metavar="NAME",
                   help="which Slocum vehicle gets the link (default: the first)")
    p.add_argument("--lockstep", action="store_true",
                   help="wait for the backseat's answer every cycle (deterministic at any speed)")
    p.add_argument("--backseat-timeout", type=positive_float, default=2.0, metavar="S",
                   help="lockstep wait per cycle (default 2 s)")
    p.add_argument("--backseat-link", metavar="PATH", help="symlink to the pty device")
    p.add_argument("--extctl-ini", metavar="PATH",
                   help="the link's extctl.ini (default: the scenario's, else the flight "
                        "card's science/config/extctl.ini, also in science/ beside flight/)")
    p.add_argument("--realtime", type=nonnegative_float, metavar="X",
                   help="pace the run at X times real time (default: as fast as possible)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--json-summary", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    scn = load_scenario(args.scenario)
    if args.seed is not None:
        scn.seed = args.seed
    res = run_scenario(scn, args.out, duration_s=args.duration,
                       plots=False if args.no_plots else None, meshcat=args.meshcat,
                       record_html=args.record_html, realtime=args.realtime,
                       backseat=_backseat_options(args))
    s = res.summary
    if args.json_summary:
        print(json.dumps(s, indent=1))
    else:
        print(f"scenario '{s['scenario']}': {s['simulated_s'] / 3600:.2f} h simulated in "
              f"{s['wall_s']:.2f} s wall: {s['realtime_factor']:,.0f}x real time "
              f"({s['steps']} integrator steps){' [interrupted]' if s['interrupted'] else ''}")
        for name, v in s["vehicles"].items():
            if name == "_backseat":
                print(f"  backseat link: {v}")
                continue
            if v["model"] == "surface_vehicle":
                print(f"  {name} [surface vehicle, {v['mission']}]: {v['distance_m']:.0f} m "
                      f"travelled, USBL on {', '.join(v['usbl_targets']) or 'nothing'}")
                continue
            extra = ""
            if v["mission"] == "slocum":
                extra = (f", mission {v['mission_status']}"
                         f" (result {v['mission_result']}, abort {v['abort_code']})"
                         f", {v.get('waypoints_reached', 0)} waypoints reached")
            print(f"  {name} [{v['model']}]: {v['distance_m']:.0f} m travelled, "
                  f"{v['inflections']} inflections, max depth {v['max_depth_m']:.1f} m, "
                  f"mean speed through water {v['mean_speed_through_water_m_s']:.2f} m/s{extra}")
        if s.get("error"):
            print(f"run stopped early: {s['error']}")
        print("outputs: " + ", ".join(str(f) for f in res.files))
    return 1 if s["interrupted"] or s.get("error") else 0


def _backseat_options(args):
    if not args.backseat:
        return None
    kind, _, port = args.backseat.partition(":")
    if kind not in ("pty", "tcp"):
        from ..errors import InputError
        raise InputError(f"--backseat must be pty or tcp[:PORT], got {args.backseat!r}")
    opts = dict(transport=args.backseat, vehicle=args.backseat_vehicle,
                lockstep=args.lockstep, timeout_s=args.backseat_timeout)
    if args.backseat_link:
        opts["link"] = args.backseat_link
    if args.extctl_ini:
        opts["extctl_ini"] = args.extctl_ini
    return opts
