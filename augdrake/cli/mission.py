"""``augdrake mission check FILE.mi [--mafiles DIR]``: lint a Slocum mission and print the
resolved behavior stack (every argument, its value and where it came from)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..slocum import defaults as D
from ..slocum.mission import parse_mission


def register(subparsers) -> None:
    p = subparsers.add_parser("mission", help="Slocum mission files (.mi/.ma)")
    sub = p.add_subparsers(dest="mission_command", metavar="ACTION")
    c = sub.add_parser("check", help="lint a mission and print its resolved behavior stack")
    c.add_argument("file", help="the .mi mission file")
    c.add_argument("--mafiles", help="directory of .ma argument files (default: the flight "
                   "card's mafiles/ next to missions/)")
    c.add_argument("--autoexec", help="autoexec.mi to apply first (default: the flight card's "
                   "config/autoexec.mi if present)")
    c.add_argument("--lenient", action="store_true",
                   help="unknown b_args, disallowed codes and stray tokens are warnings")
    c.add_argument("--changed", action="store_true",
                   help="print only arguments that differ from the defaults table")
    c.add_argument("--quiet", action="store_true", help="print only the diagnostics")
    c.set_defaults(func=run_check)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _fmt(v: float) -> str:
    return f"{v:.10g}"


def run_check(args) -> int:
    m = parse_mission(args.file, args.mafiles, args.autoexec, strict=not args.lenient)
    out = sys.stdout
    if not args.quiet:
        print(f"mission {m.path}", file=out)
        print(f"  mafiles  {m.mafiles}", file=out)
        if m.autoexec:
            print(f"  autoexec {m.autoexec}" + (f" (glider {m.glider_name})"
                                                if m.glider_name else ""), file=out)
        if m.installed:
            print(f"  installed {' '.join(m.installed)}", file=out)
        if m.sensors:
            print("sensors:", file=out)
            for name, av in m.sensors.items():
                print(f"  {name:34s} {_fmt(av.value):>14s}  ({av.unit or '-'})  "
                      f"{av.where()}", file=out)
        print("behaviors (highest priority first):", file=out)
        for b in m.behaviors:
            src = Path(b.file).name + f":{b.line}"
            extra = f"  args from {Path(b.ma_file).name}" if b.ma_file else ""
            print(f"  {b.instance}  [{src}]{extra}", file=out)
            table = D.BEHAVIORS[b.name]
            for name, av in b.args.items():
                if args.changed and av.origin == "default":
                    continue
                ref = f"  -> {av.ref} (every cycle)" if av.ref else ""
                print(f"      {name:30s} {_fmt(av.value):>14s}  "
                      f"({av.unit or table[name].unit})  {av.where()}{ref}", file=out)
            for i, w in enumerate(b.waypoints):
                if w.units == 2:
                    pos = f"lat {w.lat_deg:.6f} lon {w.lon_deg:.6f}  (DDMM {w.y:g} {w.x:g})"
                else:
                    pos = f"LMC x {w.x:g} m east, y {w.y:g} m north"
                print(f"      waypoint {i}: {pos}  {Path(w.file).name}:{w.line}", file=out)
    for d in m.diagnostics:
        print(d.one_line(), file=sys.stderr if d.level == "error" else out)
    ne, nw = len(m.errors), len(m.warnings)
    print(f"{ne} error(s), {nw} warning(s)", file=out)
    return 2 if ne else 0
