"""``augdrake currents predict|plot``: tidal-current predictions and current plots."""

from __future__ import annotations

import json

from ._args import nonnegative_float, positive_float


def register(sub):
    p = sub.add_parser("currents", help="tidal-current predictions and current plots")
    cs = p.add_subparsers(dest="currents_command", metavar="SUBCOMMAND", required=True)
    pr = cs.add_parser("predict", help="predict a harmonic (or subordinate) current station")
    pr.add_argument("stations", help="stations YAML (XTide-derived harmonic constants)")
    pr.add_argument("station", help="station id, e.g. ACT1616_1")
    pr.add_argument("--start", required=True, metavar="UTC", help="ISO 8601 start time (UTC)")
    pr.add_argument("--hours", type=positive_float, default=25.0)
    pr.add_argument("--step-min", type=positive_float, default=6.0)
    pr.add_argument("--nodal", choices=["auto", "file", "computed"], default="auto")
    pr.add_argument("--json", action="store_true", help="print the rows as JSON")
    pr.set_defaults(func=run_predict)
    pl = cs.add_parser("plot", help="plot the current a scenario's vehicle would feel")
    pl.add_argument("scenario", nargs="?", help="scenario YAML (default: built-in)")
    pl.add_argument("--out", required=True, metavar="PNG")
    pl.add_argument("--days", type=positive_float, default=1.0)
    pl.add_argument("--depth", type=nonnegative_float, default=0.0, metavar="M")
    pl.add_argument("--at", metavar="LAT,LON", help="position (default: the mission origin)")
    pl.set_defaults(func=run_plot)


def run_predict(args) -> int:
    from ..environment.tidal import predict_station
    rows = predict_station(args.stations, args.station, args.start, args.hours, args.step_min,
                           nodal=args.nodal)
    if args.json:
        print(json.dumps(rows))
        return 0
    keys = list(rows[0]) if rows else []
    print("  ".join(f"{k:>14s}" for k in keys))
    for r in rows:
        print("  ".join(f"{v:>14.4f}" if isinstance(v, float) else f"{str(v):>14s}"
                        for v in r.values()))
    return 0


def run_plot(args) -> int:
    from ..environment.current_plots import plot_current
    from ..environment.currents import UniformCurrent, make_current_source
    from ..errors import InputError
    from ..geo import LocalFrame
    from ..scenario import load_scenario, start_time

    scn = load_scenario(args.scenario)
    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    env = scn.environment
    epoch = start_time(scn.start_utc)
    field = make_current_source(env.current, frame, epoch) if env.current is not None \
        else UniformCurrent(*(env.current_ned_m_s or (0.0, 0.0, 0.0)))
    at = None
    if args.at:
        try:
            at = tuple(float(v) for v in args.at.split(","))
        except ValueError:
            raise InputError(f"--at must be LAT,LON, got {args.at!r}") from None
    png = plot_current(field, frame, scn.start_utc, args.out, at_latlon=at, days=args.days,
                       depth_m=args.depth, title=f"{scn.name}: current")
    print(png)
    return 0
