"""Benchmark: a long sweep on a worker with a small memory limit (issue 8, batch at scale).

Every finished run leaves its Drake diagram in the worker (pydrake keeps Python-implemented
LeafSystems alive), so a worker's memory only grows over a sweep. This script runs a sweep of
short (c) runs on one worker with a small memory limit, once with the default cluster
(``augdrake.batch.local_cluster``: the worker never pauses, its nanny restarts it at the limit)
and once with Dask's own defaults (the worker pauses at 80 % of its limit), and prints how many
runs finished, how long it took, the worker's resident memory per run, and whether the sweep
stalled.

    benchmarks/batch_memory.py [--runs 60] [--limit 450MB] [--timeout 120] [--only ours|dask]

The limit has to sit a little above one worker's resident set after its first run (~330-380
MB here) for the effect to show within a minute.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENARIO = HERE / "scenarios" / "c_deep_kinematic.yaml"


def _rss_mb(dask_worker):
    import psutil
    return psutil.Process(os.getpid()).memory_info().rss / 1e6


def _status(dask_worker):
    return str(dask_worker.status)


def run(kind: str, runs: int, limit: str, timeout: float) -> dict:
    from dask.distributed import Client, LocalCluster

    from augdrake import batch
    if kind == "ours":
        cluster = batch.local_cluster(1, memory_limit=limit)
    else:
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR,
                               memory_limit=limit)
    client = Client(cluster)
    work = Path(tempfile.mkdtemp(prefix=f"augdrake-batchmem-{kind}-"))
    sweep = work / "sweep.yaml"
    sweep.write_text(f"scenario: {SCENARIO}\nduration_s: 300\nmode: random\n"
                     f"samples: {runs}\nseed: 3\nparameters:\n  seed: {{min: 1, max: 1000000}}\n")
    out: dict = {}
    t0 = time.perf_counter()
    th = threading.Thread(target=lambda: out.update(r=batch.run_batch(
        sweep, work / "out", client=client, progress=False)), daemon=True)
    th.start()
    samples, statuses, addresses = [], set(), set()
    while th.is_alive() and time.perf_counter() - t0 < timeout:
        time.sleep(2.0)
        try:
            for addr, mb in client.run(_rss_mb).items():
                addresses.add(addr)
                samples.append(round(mb, 1))
            statuses.update(client.run(_status).values())
        except Exception:   # noqa: BLE001 - a worker restarting between the two calls
            pass
    elapsed = time.perf_counter() - t0
    finished = len(list((work / "out" / "runs").glob("*/result.json")))
    res = dict(cluster=kind, limit=limit, runs=runs, finished=finished,
               stalled=th.is_alive(), seconds=round(elapsed, 1),
               worker_processes=len(addresses), statuses=sorted(statuses),
               rss_mb_min_max=[min(samples), max(samples)] if samples else None)
    if not th.is_alive():
        res["ok"] = sum(r["status"] == "ok" for r in out["r"].results)
    try:
        client.close(timeout=5)
        cluster.close(timeout=5)
    except Exception:   # noqa: BLE001 - a paused worker may not shut down cleanly
        pass
    shutil.rmtree(work, ignore_errors=True)
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--limit", default="450MB")
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--only", choices=("ours", "dask"))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    results = [run(k, a.runs, a.limit, a.timeout) for k in ("ours", "dask")
               if a.only in (None, k)]
    for r in results:
        print(json.dumps(r) if a.json else
              f"{r['cluster']:>5}: {r['finished']}/{r['runs']} runs finished in {r['seconds']} s"
              f"{' (STALLED)' if r['stalled'] else ''}; worker processes {r['worker_processes']},"
              f" statuses {r['statuses']}, worker RSS {r['rss_mb_min_max']} MB")
    sys.stdout.flush()
    os._exit(0)     # a paused worker can hold the interpreter's shutdown


if __name__ == "__main__":
    main()
