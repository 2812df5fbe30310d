"""``augdrake batch SWEEP.yaml``: a grid or random sweep of one scenario on Dask."""

from __future__ import annotations

from pathlib import Path

from ..batch import check_runs, expand, finished, load_sweep, run_batch, run_id
from ._args import positive_int


def register(sub):
    p = sub.add_parser("batch", help="run a sweep of a scenario (Monte Carlo) on Dask")
    p.add_argument("sweep", help="sweep YAML (see augdrake.batch)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=positive_int, default=2, metavar="N",
                   help="LocalCluster worker processes (default 2)")
    p.add_argument("--out", default="augdrake-batch", metavar="DIR",
                   help="output folder (default ./augdrake-batch); re-runs skip finished runs")
    p.add_argument("--quiet", action="store_true",
                   help="no progress line (runs done, ETA; shown only on a terminal anyway)")
    p.add_argument("--check", action="store_true",
                   help="check every run of the sweep (values, current data over each run's "
                        "span) and say what would run, without running or writing anything")
    p.set_defaults(func=run)


def check(args) -> int:
    sw = load_sweep(args.sweep)
    runs = expand(sw)
    scn = check_runs(sw, runs, args.sweep)   # InputError (exit status 2) on any bad run
    hours = (sw.duration_s or scn.duration_s) / 3600.0
    print(f"sweep {args.sweep}: OK: {len(runs)} runs ({sw.mode}) of scenario '{scn.name}' "
          f"({sw.scenario}), {hours:g} h each"
          + (" unless a run sets duration_s" if "duration_s" in sw.parameters else ""))
    for name in sw.parameters:
        values = [r[name] for r in runs]
        if all(isinstance(v, (int, float)) for v in values):
            print(f"  {name}: {min(values):g} .. {max(values):g} ({len(set(values))} values)")
        else:
            print(f"  {name}: {len(set(map(str, values)))} values, e.g. {values[0]!r}")
    runs_dir = Path(args.out) / "runs"
    done = sum(finished(runs_dir / run_id(r, sw.duration_s)) is not None for r in runs)
    print(f"  {done} of {len(runs)} finished in {args.out} already; {len(runs) - done} to run")
    return 0


def run(args) -> int:
    if args.check:
        return check(args)
    res = run_batch(args.sweep, args.out, scheduler=args.scheduler, workers=args.workers,
                    progress=False if args.quiet else None)
    ok = sum(r.get("status") == "ok" for r in res.results)
    failed = [r for r in res.results if r.get("status") != "ok"]
    print(f"{len(res.results)} runs: {ok} ok ({res.skipped} already finished), "
          f"{len(failed)} failed")
    for r in failed:
        print(f"  {r['run_id']} {r.get('params')}: {r.get('error')}")
    print("outputs: " + ", ".join(str(f) for f in res.files))
    return 1 if failed else 0
