"""``augdrake batch SWEEP.yaml``: a grid or random sweep of one scenario on Dask."""

from __future__ import annotations

from ..batch import run_batch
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
    p.set_defaults(func=run)


def run(args) -> int:
    res = run_batch(args.sweep, args.out, scheduler=args.scheduler, workers=args.workers)
    ok = sum(r.get("status") == "ok" for r in res.results)
    failed = [r for r in res.results if r.get("status") != "ok"]
    print(f"{len(res.results)} runs: {ok} ok ({res.skipped} already finished), "
          f"{len(failed)} failed")
    for r in failed:
        print(f"  {r['run_id']} {r.get('params')}: {r.get('error')}")
    print("outputs: " + ", ".join(str(f) for f in res.files))
    return 1 if failed else 0
