"""``augdrake mission check FILE.mi [--mafiles DIR]``: lint a Slocum mission and print the
resolved behavior stack (every argument, its value and where it came from)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..geo import utm_band_letter, utm_to_latlon
from ..slocum import defaults as D
from ..slocum.mission import parse_mission
from ._args import nonnegative_int, positive_float


def register(subparsers) -> None:
    p = subparsers.add_parser("mission", help="Slocum mission files (.mi/.ma)")
    sub = p.add_subparsers(dest="mission_command", metavar="ACTION")
    c = sub.add_parser("check", help="lint a mission and print its resolved behavior stack")
    c.add_argument("file", help="the .mi mission file")
    c.add_argument("--mafiles", help="directory of .ma argument files (default: the flight "
                   "card's mafiles/ next to missions/)")
    c.add_argument("--autoexec", help="autoexec.mi to apply first (default: the flight card's "
                   "config/autoexec.mi if present)")
    c.add_argument("--masterdata", help="the firmware's masterdata file, exactly as the vendor "
                   "ships it: its table replaces the profile's")
    c.add_argument("--profile", choices=D.PROFILE_NAMES, default="twr-10.5",
                   help="firmware profile (default twr-10.5; bsd: backseat parameters and "
                   "mode bits)")
    c.add_argument("--strict", action="store_true",
                   help="arguments and sensors not in the firmware's table are errors "
                   "(default: warnings)")
    c.add_argument("--lenient", action="store_true",
                   help="disallowed codes and stray tokens are warnings (default: errors)")
    c.add_argument("--changed", action="store_true",
                   help="print only arguments that differ from the defaults table")
    c.add_argument("--quiet", action="store_true", help="print only the diagnostics")
    c.set_defaults(func=run_check)
    r = sub.add_parser("run", help="fly a mission on a shipped or given vehicle (plant, "
                       "actuators, navigation sensors, Slocum controller); still water, flat "
                       "bottom-less sea; writes the dba log and the behavior log as it goes")
    r.add_argument("file", help="the .mi mission file")
    r.add_argument("--start", required=True, metavar="LAT,LON",
                   help="start position in decimal degrees (the LMC origin)")
    r.add_argument("--vehicle", default="field", help="vehicle name or YAML file")
    r.add_argument("--model", choices=("dynamic", "kinematic"),
                   help="plant mode (default: the vehicle file's)")
    r.add_argument("--duration", type=positive_float, metavar="S",
                   help="stop after this many seconds if the mission has not ended "
                        "(default 86400, one day)")
    r.add_argument("--hours", type=positive_float, help=argparse.SUPPRESS)   # deprecated
    r.add_argument("--quiet", action="store_true",
                   help="no progress line (it is shown only on a terminal anyway)")
    r.add_argument("--mafiles", help="directory of .ma files")
    r.add_argument("--masterdata", help="the firmware's masterdata file (as shipped)")
    r.add_argument("--profile", choices=D.PROFILE_NAMES, default="twr-10.5",
                   help="firmware profile (default twr-10.5)")
    r.add_argument("--out", default="augdrake-out", help="log directory")
    r.add_argument("--seed", type=nonnegative_int, default=1, help="sensor noise seed")
    r.set_defaults(func=run_mission)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _fmt(v: float) -> str:
    return f"{v:.10g}"


def run_check(args) -> int:
    m = parse_mission(args.file, args.mafiles, args.autoexec, strict=args.strict,
                      lenient=args.lenient, masterdata=args.masterdata, profile=args.profile)
    out = sys.stdout
    # problems first, in line order (parse_mission sorts them), then what the mission is
    for d in m.diagnostics:
        print(d.one_line(), file=sys.stderr if d.level == "error" else out, flush=True)
    if not args.quiet:
        _print_stack(m, args.changed, out)
    ne, nw = len(m.errors), len(m.warnings)
    kind = " (loadmission file: sensor lines only)" if m.is_loadmission else ""
    print(f"{ne} error(s), {nw} warning(s){kind}", file=out)
    return 2 if ne else 0


def _print_stack(m, changed: bool, out) -> None:
    print(f"mission {m.path}  (profile {m.profile.name})", file=out)
    print(f"  mafiles  {m.mafiles}", file=out)
    if m.autoexec:
        print(f"  autoexec {m.autoexec}" + (f" (glider {m.glider_name})"
                                            if m.glider_name else ""), file=out)
    if m.masterdata:
        print(f"  masterdata {m.masterdata}", file=out)
    if m.installed:
        print(f"  installed {' '.join(m.installed)}", file=out)
    if m.sensors:
        print("sensors set:" if m.is_loadmission else "sensors:", file=out)
        for name, av in m.sensors.items():
            print(f"  {name:34s} {_fmt(av.value):>14s}  ({av.unit or '-'})  "
                  f"{av.where()}", file=out)
    if not m.behaviors:
        return
    print("behaviors (highest priority first):", file=out)
    for b in m.behaviors:
        src = Path(b.file).name + f":{b.line}"
        extra = f"  args from {Path(b.ma_file).name}" if b.ma_file else ""
        print(f"  {b.instance}  [{src}]{extra}", file=out)
        table = m.profile.behaviors[b.name]
        for name, av in b.args.items():
            if changed and av.origin == "default":
                continue
            ref = f"  -> {av.ref} (every cycle)" if av.ref else ""
            print(f"      {name:30s} {_fmt(av.value):>14s}  "
                  f"({av.unit or table[name].unit})  {av.where()}{ref}", file=out)
        for i, w in enumerate(b.waypoints):
            print(f"      waypoint {i}: {_waypoint_text(w)}  {Path(w.file).name}:{w.line}",
                  file=out)


def _waypoint_text(w) -> str:
    if w.units == 2:
        return f"lat {w.lat_deg:.6f} lon {w.lon_deg:.6f}  (DDMM {w.y:g} {w.x:g})"
    if w.units == 1:
        lat, lon = utm_to_latlon(w.utm_zd, w.utm_zc, w.x, w.y)
        return (f"lat {lat:.6f} lon {lon:.6f}  (UTM {w.utm_zd}"
                f"{utm_band_letter(w.utm_zc)} {w.x:g} E {w.y:g} N)")
    return f"LMC x {w.x:g} m east, y {w.y:g} m north"


def _latlon(text: str):
    from ..errors import InputError
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--start needs LAT,LON in decimal degrees, got '{text}'",
                         field="start")
    if not (-90 < lat < 90 and -180 <= lon <= 180):
        raise InputError(f"--start {lat},{lon} is not a position", field="start")
    return lat, lon


def _duration(args) -> float:
    """--duration S, like ``simulate``; --hours H still works, with a warning."""
    if args.hours is not None:
        if args.duration is not None:
            from ..errors import InputError
            raise InputError("give --duration S (seconds) only; --hours is its deprecated "
                             "old form", field="--hours")
        print("augdrake mission run: warning: --hours is deprecated, use --duration "
              f"{args.hours * 3600.0:g} (seconds, as for simulate)", file=sys.stderr)
        return args.hours * 3600.0
    return args.duration if args.duration is not None else 86400.0


def run_mission(args) -> int:
    import dataclasses
    import time

    import numpy as np
    from pydrake.systems.framework import DiagramBuilder, EventStatus

    from ..diagrams.glider import add_glider
    from ..diagrams.slocum import add_slocum_controller
    from ..geo import LocalFrame
    from ..progress import Progress
    from ..simconfig import make_simulator
    from ..slocum.engine import launch_state_sensors
    from ..slocum.mission import load_mission
    from ..systems.navigation import NavigationConfig, add_navigation
    from ..vehicles.params import load_vehicle

    t0 = time.perf_counter()
    lat, lon = _latlon(args.start)
    t_end = _duration(args)
    mission = load_mission(args.file, args.mafiles, masterdata=args.masterdata,
                           profile=args.profile)
    mission.require_behaviors()
    for d in mission.warnings:
        print(d.one_line(), file=sys.stderr)
    params = load_vehicle(args.vehicle)
    if args.model:
        params = dataclasses.replace(params, model=args.model)
    b = DiagramBuilder()
    g = add_glider(b, params, "glider")
    launch = launch_state_sensors(mission)     # the mission's own m_water_vx/vy lines
    nav = add_navigation(b, NavigationConfig().with_seed(args.seed), LocalFrame(lat, lon),
                         state=g.state, battery_position=g.battery_position_m,
                         ballast_volume=g.ballast_volume_m3, fin_angle=g.fin_angle_rad,
                         thruster_power=g.electrical_power_w,
                         speed_through_water=g.speed_through_water_m_s,
                         initial_water_vxy=(launch["m_water_vx"], launch["m_water_vy"]),
                         name="glider")
    ctrl = add_slocum_controller(b, g, nav.glider_status, mission, origin_latlon=(lat, lon),
                                 profile=args.profile,
                                 log_dir=args.out)
    diagram = b.Build()
    sim = make_simulator(diagram)
    ctx = sim.get_mutable_context()
    g.set_initial_state(ctx, np.zeros(12))
    cctx = ctrl.GetMyContextFromRoot(ctx)
    prog = Progress(t_end, False if args.quiet else None)

    def monitor(context):
        # One AdvanceTo with this monitor, not chunks: the step sequence stays the one a
        # single run takes, and the run stops at the step the mission ends.
        prog.update(context.get_time())
        if not ctrl.engine(cctx).running:
            return EventStatus.ReachedTermination(diagram, "the mission has ended")
        return EventStatus.Succeeded()

    sim.set_monitor(monitor)
    setup = time.perf_counter() - t0
    wall0 = time.perf_counter()
    prog.t0 = prog.clock()
    try:
        sim.AdvanceTo(t_end)
    finally:
        ctrl.close_log()
        prog.close(ctx.get_time())
    t = ctx.get_time()
    eng = ctrl.engine(cctx)
    wall = time.perf_counter() - wall0
    status = eng.result if eng.result is not None else "in progress"
    print(f"{mission.name}: {t / 3600.0:.2f} h simulated; set-up {setup:.1f} s, simulation "
          f"loop {wall:.1f} s ({t / max(wall, 1e-9):.0f}x real time); x_mission_status {status}; "
          f"{int(eng.s['m_tot_num_inflections'])} inflections; logs in "
          f"{Path(args.out) / mission.name}.dba/.log")
    return 0 if eng.result in (None, -1) else 1
