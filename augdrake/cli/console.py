"""``augdrake console [SCENARIO]``: fly a scenario interactively with a GliderDOS-like console,
optionally with a backseat driver on a pty or TCP extctl link."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

from ._args import nonnegative_float, positive_float


def register(sub):
    p = sub.add_parser("console", help="fly a scenario with a GliderDOS-like console "
                       "(and an extctl backseat link)")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: built-in default)")
    p.add_argument("--vehicle", help="the Slocum vehicle to talk to (default: the first)")
    p.add_argument("--rate", type=nonnegative_float, default=10.0, metavar="X",
                   help="real-time factor (default 10; 0 = as fast as possible)")
    p.add_argument("--duration", type=positive_float, metavar="S", help="override the duration (s)")
    p.add_argument("--out", default="augdrake-out", metavar="DIR",
                   help="mission logs go here (default ./augdrake-out)")
    p.add_argument("--backseat", metavar="pty|tcp[:PORT]",
                   help="open the extctl link on a pseudo-terminal or a localhost TCP port")
    p.add_argument("--link", metavar="PATH", help="with --backseat pty: a stable symlink to "
                   "the device (e.g. /tmp/glider1-extctl)")
    p.add_argument("--lockstep", action="store_true",
                   help="wait for the backseat's answer every cycle (deterministic)")
    p.add_argument("--timeout", type=positive_float, default=2.0, metavar="S",
                   help="lockstep: longest wait for an answer (default 2 s)")
    p.add_argument("--extctl-ini", metavar="FILE", help="index map (default: the scenario's, "
                   "else the flight card's science/config/extctl.ini, also in science/ "
                   "beside flight/)")
    p.add_argument("--always-on", action="store_true", help="link up from the first cycle "
                   "(default: while the proglet's start sensor or c_science_all_on >= 0, as "
                   "on the glider)")
    p.add_argument("--paused", action="store_true", help="start paused (type 'run')")
    p.add_argument("--script", metavar="FILE",
                   help="read commands from FILE instead of the terminal, then quit")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..backseat import attach_backseat
    from ..console import Console
    from ..diagrams.mission import build_mission_diagram
    from ..scenario import load_scenario
    from ..simconfig import make_simulator, simulator_config_from_dict

    scn = load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    duration = args.duration if args.duration is not None else scn.duration_s
    diagram, mh = build_mission_diagram(scn, log_dir=out, duration_s=duration)
    sim = make_simulator(diagram, simulator_config_from_dict(scn.simulator))
    mh.install(sim)
    con = Console(sim, mh, args.vehicle, emit=lambda s: print(s, flush=True),
                  end_time=duration)
    ep = None
    if args.backseat:
        ep = attach_backseat(sim, mh, con.name, args.backseat, lockstep=args.lockstep,
                             timeout_s=args.timeout, link=args.link,
                             extctl_ini=args.extctl_ini, always_on=args.always_on)
        print(f"{con.name}: extctl backseat link on {ep.address}"
              f" ({'lockstep' if args.lockstep else 'free-running'})", flush=True)
    sim.set_target_realtime_rate(args.rate)
    sim.Initialize()
    print(f"{scn.name}: {con.name} ready at t = 0 s, {args.rate:g}x real time; "
          "'help' lists the commands", flush=True)

    worker = [None]

    def run_async(dur):
        if worker[0] is not None and worker[0].is_alive():
            print("already running", flush=True)
            return
        worker[0] = threading.Thread(target=con.run, args=(dur,), daemon=True)
        worker[0].start()

    if not args.paused and not args.script:
        run_async(None)
    lines = open(args.script) if args.script else sys.stdin
    try:
        for line in lines:
            if line.strip().lower() in ("quit", "exit"):
                break
            reply = con.execute(line, run_async=None if args.script else run_async)
            if reply:
                print(reply, flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        con.stop()
        if worker[0] is not None:
            worker[0].join(timeout=30)
        if args.script:
            lines.close()
        if ep is not None:
            ep.close()
        for h in mh.vehicles.values():
            if h.kind == "slocum":
                h.controller.close_log()
            for log in h.sensor_logs.values():     # their buffered last rows too
                log.close()
    print(con.status(), flush=True)
    return 1 if con.error else 0
