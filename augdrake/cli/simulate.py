"""``augdrake simulate [SCENARIO]``: run a scenario (the built-in default without arguments)."""

from __future__ import annotations

import json

from ..run import derived_errors, run_scenario
from ..scenario import load_scenario
from ._args import nonnegative_float, nonnegative_int, positive_float


def register(sub):
    p = sub.add_parser("simulate", help="run a scenario (default: the built-in one)")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: built-in default)")
    p.add_argument("--duration", type=positive_float, metavar="S", help="override the duration (s)")
    p.add_argument("--out", default="augdrake-out", metavar="DIR",
                   help="output folder (default ./augdrake-out)")
    p.add_argument("--seed", type=nonnegative_int, metavar="N", help="override the scenario seed")
    p.add_argument("--after-mission", choices=("stop", "drift"),
                   help="when every mission has ended: stop the run (default; the scenario's "
                        "after_mission) or drift on to the duration")
    p.add_argument("--quiet", action="store_true",
                   help="no progress line (it is shown only on a terminal anyway)")
    p.add_argument("--meshcat", action="store_true",
                   help="live 3-D view in Meshcat (localhost; URL printed at the start); on a "
                        "terminal the viewer stays open after the run until Enter or Ctrl-C")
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
                       progress=False if args.quiet else None,
                       plots=False if args.no_plots else None, meshcat=args.meshcat,
                       record_html=args.record_html, realtime=args.realtime,
                       backseat=_backseat_options(args), after_mission=args.after_mission)
    s = res.summary
    if args.json_summary:
        print(json.dumps(s, indent=1))
    else:
        print(timing_line(s))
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
    if res.meshcat is not None:
        keep_viewer_open(res.meshcat)
    # An end-of-run file that could not be written (named on stderr as it failed) fails the
    # command, after every other output is written.
    return 1 if s["interrupted"] or s.get("error") or derived_errors(s) else 0


def timing_line(s: dict) -> str:
    """The run in one line: simulated time and why it ended, then set-up and loop time
    apart, with the loop's and the whole process's realtime factors, each labelled."""
    why = {"missions ended": "every mission ended", "duration": "the duration",
           "interrupted": "interrupted", "error": "stopped by an error"}[s["end"]]
    return (f"scenario '{s['scenario']}': {span(s['simulated_s'])} simulated "
            f"(ended: {why}); set-up {s['setup_s']:.1f} s, simulation loop {s['loop_s']:.2f} s "
            f"({_x(s['realtime_factor'])} real time, {s['steps']} integrator steps), whole "
            f"process {s['process_s']:.1f} s ({_x(s['realtime_factor_process'])} real time)")


def span(t_s: float) -> str:
    """Simulated time: hours for a long run, seconds for one that ended early."""
    return f"{t_s / 3600:.2f} h" if t_s >= 360.0 else f"{t_s:.1f} s"


def _x(rtf) -> str:
    return "?x" if rtf is None else f"{rtf:,.0f}x"


def keep_viewer_open(meshcat) -> None:
    """Keep the live view up after the run, for looking at the result, until Enter or
    Ctrl-C; not when nobody is at a terminal to press them (a script must not hang)."""
    import sys
    if not sys.stdin.isatty():
        return
    print(f"Meshcat stays open at {meshcat.web_url()}: press Enter (or Ctrl-C) to close it",
          file=sys.stderr, flush=True)
    try:
        sys.stdin.readline()
    except KeyboardInterrupt:
        pass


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
