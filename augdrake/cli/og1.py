"""``augdrake og1 FILE.dba``: an OceanGliders OG1.0 NetCDF from a Slocum dba mission log
(one of ours, or a real glider's dbd2asc output)."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("og1", help="OceanGliders OG1.0 NetCDF from a Slocum dba log")
    p.add_argument("dba", help="Slocum ASCII dba file")
    p.add_argument("-o", "--out", metavar="NC", help="output file (default: <OG1 id>.nc "
                   "beside the dba)")
    p.add_argument("--serial", metavar="ID", help="platform serial, OG1 form unit_<number> "
                   "(default: unit_<glider name from the dba header>)")
    p.add_argument("--name", metavar="NAME", help="glider nickname (default: from the header)")
    p.add_argument("--data-mode", default="P", choices=list("RPADM"),
                   help="OG1 data mode letter (default P: the full onboard record, no QC)")
    p.add_argument("--observed", action="store_true",
                   help="the log is a real glider's: no 'simulated' title and comment")
    p.add_argument("--attr", action="append", default=[], metavar="KEY=VALUE",
                   help="global attribute, e.g. contributor_name=\"A. Pilot\" (repeatable)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import InputError
    from ..io.og1 import dba_to_og1
    attrs = {}
    for a in args.attr:
        key, sep, value = a.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--attr {a!r}: expected KEY=VALUE", field="attr")
        attrs[key.strip()] = value
    path = dba_to_og1(args.dba, args.out, platform_serial=args.serial,
                      platform_name=args.name, data_mode=args.data_mode, attrs=attrs,
                      simulated=not args.observed)
    print(path)
    return 0
