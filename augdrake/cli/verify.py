"""``augdrake verify table1``: the paper's six verification cases beside the reference."""

from __future__ import annotations

import json
from pathlib import Path

from .. import verification as ver
from ..vehicles.params import load_vehicle


def register(sub):
    p = sub.add_parser("verify", help="run the model verification cases (paper Table 1)")
    p.add_argument("suite", choices=["table1"], help="which verification suite")
    p.add_argument("--vehicle", default="verification",
                   help="vehicle file or shipped name (default: verification, paper eq. 20)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="DIR", help="write one PNG figure per case into DIR")
    p.set_defaults(func=run)


def run(args) -> int:
    params = load_vehicle(args.vehicle)
    results = ver.run_table1(params)
    if args.plot:
        from ..io.plots import verification_case_figure
        out = Path(args.plot)
        out.mkdir(parents=True, exist_ok=True)
        for cid, (summary, (t, x)) in results.items():
            verification_case_figure(cid, t, x, summary, ver.REFERENCE[cid],
                                     out / f"table1_case{cid}.png")
    failed = []
    if args.json:
        cases = {}
        for cid, (s, _) in results.items():
            cases[cid] = {k: round(v, 4) for k, v in s.items()}
            cases[cid]["reference"] = ver.REFERENCE[cid]
            if cid != "6":
                ok = ver.within_tolerance(cid, s)
                cases[cid]["within_tolerance"] = all(ok.values())
                if not all(ok.values()):
                    failed.append(cid)
        print(json.dumps({"vehicle": params.name, "cases": cases}, indent=1))
    else:
        print(f"Table 1 verification, vehicle '{params.name}' (augdrake | reference)")
        print(f"{'case':>4} {'pitch peak deg (t)':>24} {'pitch 60 s deg':>16} "
              f"{'x(60) m':>16} {'z(60) m':>16}  ok")
        for cid, (s, _) in results.items():
            r = ver.REFERENCE[cid]
            if cid == "6":
                peak = f"{s['pitch_min_deg']:.1f}..{s['pitch_max_deg']:.1f}|" \
                       f"{r['pitch_min_deg']:.0f}..{r['pitch_max_deg']:.0f}"
                p60, mark = f"{s['pitch_60_deg']:7.2f}|  -   ", "(qualitative)"
            else:
                ok = ver.within_tolerance(cid, s)
                if not all(ok.values()):
                    failed.append(cid)
                peak = f"{s['pitch_peak_deg']:6.2f} ({s['pitch_peak_time_s']:4.1f})|{r['pitch_peak_deg']:6.2f}"
                p60 = f"{s['pitch_60_deg']:7.2f}|{r['pitch_60_deg']:6.1f}"
                mark = "yes" if all(ok.values()) else "NO: " + ",".join(k for k, v in ok.items() if not v)
            print(f"{cid:>4} {peak:>24} {p60:>16} {s['x_60_m']:7.2f}|{r['x_60_m']:6.1f}  "
                  f"{s['z_60_m']:7.2f}|{r['z_60_m']:6.1f}  {mark}")
        print("tolerances (cases 1-5): positions 3 % (0.1 m at 0), pitch 0.5 deg")
    return 1 if failed else 0
