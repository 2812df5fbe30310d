"""Batch / Monte Carlo runs of one scenario on Dask (``augdrake batch SWEEP.yaml``).

A sweep file names a scenario and the parameters to vary::

    scenario: ../missions/default.yaml      # relative to the sweep file
    mode: random                            # grid (cartesian product of lists) or random
    samples: 100                            # random: number of runs
    seed: 1                                 # random: the sampler's seed
    duration_s: 86400                       # optional override of the scenario's duration
    parameters:
      seed: {min: 1, max: 1000000}          # scenario seed (integers: uniform integer draw)
      current_scale: {min: 0.5, max: 1.5}   # every current layer scaled by this
      start_offset_s: [0, 21600, 43200]     # start time shifted by this (a list: uniform choice)
      vehicle.hull_hydrodynamics.drag_scale: {mean: 1.0, sd: 0.05}   # any VehicleParams field

Grid mode takes lists only; random mode draws each run from lists (uniform choice), ``{min,
max}`` (uniform; integers if both are integers) or ``{mean, sd}`` (normal). Other parameter
names: ``start_utc`` (ISO time), ``duration_s``. Every run's values are checked before anything
is submitted, vehicle fields by the same rules as a vehicle file (a normal draw below a
field's minimum is an error naming the sweep file, line, run and value, not a run), and every
run's start and end against the current layers' data (a start offset that carries a run past
the end of its tide table is an error naming that parameter, not a run failing on a worker).

Every run gets a folder ``OUT/runs/run-<hash of its parameters>`` holding the run's outputs and
``result.json`` (status ok|failed, parameters, summary or error and traceback), written on the
worker as the run finishes. Re-running the same sweep skips runs whose result.json says ok
(failed runs are tried again). A failed run never stops the others. At the end: ``OUT/runs.csv``
(one row per run and vehicle; also ``runs.parquet`` with pyarrow, ``pip install
'augdrake[parquet]'``) and ``OUT/spread.png`` (final positions with 1- and 2-sigma ellipses).

On a cluster of your own (``--scheduler``), start the workers with one thread each and with
``distributed.worker.memory.pause: false`` (e.g. ``DASK_DISTRIBUTED__WORKER__MEMORY__PAUSE=False
dask worker ADDRESS --nthreads 1``): every finished run leaves ~5 MB behind in its worker
(pydrake keeps Python LeafSystems alive), so a worker that pauses for memory never resumes,
while one that is restarted at its limit carries on (:func:`local_cluster` does this). Runs are
also ~7 % faster with the event loop woken less often: ``DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL=1s
DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL=5s
DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL=1s`` (:data:`CLUSTER_SETTINGS`), for the
scheduler too.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import itertools
import json
import math
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional

import numpy as np

from . import config
from .config import check
from .errors import InputError

SPECIAL = ("seed", "current_scale", "start_offset_s", "start_utc", "duration_s")
MAX_RUNS = 100_000


@dataclass
class SweepConfig:
    scenario: Path
    mode: Literal["grid", "random"] = "grid"
    # A run costs seconds to hours and a row in memory before it starts: a sweep larger than
    # this is a typo (``1000000000``), and expanding it would take gigabytes.
    samples: int = field(default=0, metadata=check(min=0, max=MAX_RUNS))
    seed: int = field(default=0, metadata=check(min=0))
    duration_s: Optional[float] = field(default=None, metadata=check(gt=0))
    parameters: dict[str, Any] = field(default_factory=dict)
    # Per-run outputs (the trajectory CSV and summary are always written).
    plots: bool = False
    netcdf: bool = False
    sensor_logs: bool = True        # False: no per-ping CSVs (saves disk over many runs)

    def validate(self):
        for name, spec in self.parameters.items():
            if name not in SPECIAL and not name.startswith("vehicle."):
                raise _unknown_parameter(name)
            if self.mode == "grid" and not isinstance(spec, list):
                raise InputError("grid sweeps take a list of values", field=f"parameters.{name}")
            if isinstance(spec, list):
                if not spec:
                    raise InputError("empty list of values", field=f"parameters.{name}")
            elif isinstance(spec, dict):
                keys = set(spec)
                if keys not in ({"min", "max"}, {"mean", "sd"}):
                    raise InputError("give a list, {min, max} or {mean, sd}",
                                     field=f"parameters.{name}")
                for k in sorted(keys):
                    v = spec[k]
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                            not math.isfinite(v):
                        raise InputError(f"{k} must be a finite number, got {v!r}",
                                         field=f"parameters.{name}")
                if keys == {"min", "max"} and not spec["min"] <= spec["max"]:
                    raise InputError("min must not exceed max", field=f"parameters.{name}")
                if keys == {"mean", "sd"} and spec["sd"] < 0:
                    raise InputError(f"sd must be >= 0, got {spec['sd']}",
                                     field=f"parameters.{name}")
            else:
                raise InputError("give a list, {min, max} or {mean, sd}",
                                 field=f"parameters.{name}")
        if self.mode == "random" and self.samples < 1:
            raise InputError("a random sweep needs samples >= 1", field="samples")
        if self.mode == "grid":
            n = math.prod(len(v) for v in self.parameters.values())
            if n > MAX_RUNS:
                raise InputError(f"the grid has {n} runs, more than {MAX_RUNS}",
                                 field="parameters")


def _parameter_lines(path) -> dict:
    """Sweep parameter name -> its line in the sweep file (for errors found after loading)."""
    raw = config.load_yaml(path)
    return getattr(raw.get("parameters") if isinstance(raw, dict) else None, "key_lines", {})


def _unknown_parameter(name: str) -> InputError:
    return InputError(f"unknown sweep parameter (known: {', '.join(SPECIAL)}, vehicle.<field>)",
                      field=f"parameters.{name}")


def load_sweep(path: str | Path) -> SweepConfig:
    path = Path(path)
    if not path.exists():
        raise InputError("no such sweep file", file=str(path))
    try:
        sw = config.load(SweepConfig, path)
    except InputError as e:
        # SweepConfig.validate knows the parameter, not its line: find it in the file
        lines = _parameter_lines(path)
        name = (e.field or "").removeprefix("parameters.")
        if e.field == "parameters":      # the sweep as a whole (its size)
            line = getattr(config.load_yaml(path), "key_lines", {}).get("parameters")
        elif name in lines:
            line = lines[name]
        else:
            raise
        raise InputError(e.message, file=str(path), line=line, field=e.field) from None
    if not sw.scenario.is_absolute():
        sw.scenario = (path.parent / sw.scenario).resolve()
    if not sw.scenario.is_file():
        raw = config.load_yaml(path)
        raise InputError(f"no such scenario file {sw.scenario}", file=str(path),
                         line=getattr(raw, "key_lines", {}).get("scenario"), field="scenario")
    from .scenario import load_scenario
    scn = load_scenario(sw.scenario)       # scenario problems surface now, not in 100 workers
    for name in sw.parameters:
        if name.startswith("vehicle."):
            p = scn.vehicle_params(scn.vehicles[0])
            try:
                _get_path(p, name[len("vehicle."):])
            except AttributeError:
                raise InputError("no such vehicle parameter", file=str(path),
                                 field=f"parameters.{name}") from None
    return sw


def expand(sw: SweepConfig) -> list[dict]:
    """The runs of a sweep: one parameter dict each (deterministic for a given sweep)."""
    names = list(sw.parameters)
    if sw.mode == "grid":
        combos = itertools.product(*(sw.parameters[n] for n in names)) if names else [()]
        return [dict(zip(names, c)) for c in combos]
    rng = np.random.default_rng(sw.seed)
    runs = []
    for _ in range(sw.samples):
        run = {}
        for n in names:
            spec = sw.parameters[n]
            if isinstance(spec, list):
                v = spec[int(rng.integers(len(spec)))]
            elif "min" in spec:
                lo, hi = spec["min"], spec["max"]
                if isinstance(lo, int) and isinstance(hi, int):
                    v = int(rng.integers(lo, hi + 1))
                else:
                    v = float(rng.uniform(lo, hi))
            else:
                v = float(rng.normal(spec["mean"], spec["sd"]))
            run[n] = v
        runs.append(run)
    return runs


def run_id(params: dict, duration_s) -> str:
    key = json.dumps(dict(params=params, duration_s=duration_s), sort_keys=True, default=str)
    return "run-" + hashlib.sha1(key.encode()).hexdigest()[:12]


# ---- applying one run's parameters to a scenario

def _get_path(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def _vehicle_with(p, overrides: dict):
    """``p`` (VehicleParams) with dotted-path ``overrides``, through the same strict loading as
    a vehicle file: types converted and checked, ranges and cross-field rules enforced (a
    negative drag coefficient is an error, never a run)."""
    from .vehicles.params import VehicleParams
    d = config.to_dict(p)
    for dotted, value in overrides.items():
        *head, last = dotted.split(".")
        node = d
        for k in head:
            node = node[k]
        node[last] = value
    return config.from_dict(VehicleParams, d, path="vehicle")


def _special(name: str, value):
    """One run's value of a scenario-level parameter, checked (InputError) and normalized."""
    if name == "start_utc":
        from .scenario import start_time
        if not isinstance(value, str):
            raise InputError(f"expected an ISO time string, got {value!r}")
        try:
            start_time(value)
        except ValueError as e:
            raise InputError(f"not an ISO time ({e}): {value!r}") from None
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise InputError(f"expected a finite number, got {value!r}")
    if name == "seed":
        if value != int(value) or value < 0:
            raise InputError(f"a seed is an integer >= 0, got {value!r}")
        return int(value)
    if name == "current_scale" and value < 0:
        raise InputError(f"must be >= 0, got {value!r}")
    if name == "duration_s" and not value > 0:
        raise InputError(f"must be > 0, got {value!r}")
    return float(value)


def check_runs(sw: SweepConfig, runs: list[dict], sweep_path):
    """Every run's parameter values, checked before anything is submitted: a bad value is an
    InputError naming the sweep file, the parameter's line, the run and the value, not a
    failed (or silently wrong) run on a worker. Returns the sweep's Scenario (as loaded)."""
    from .scenario import load_scenario
    lines = _parameter_lines(sweep_path)
    scn = load_scenario(sw.scenario)
    bases = {repr(p): p for p in (scn.vehicle_params(v) for v in scn.vehicles)}
    for i, params in enumerate(runs):
        vehicle = {}
        for name, value in params.items():
            where = dict(file=str(sweep_path), line=lines.get(name), field=f"parameters.{name}")
            if name.startswith("vehicle."):
                vehicle[name[len("vehicle."):]] = (value, where)
                continue
            try:
                _special(name, value)
            except InputError as e:
                raise InputError(f"run {i + 1} of {len(runs)}: {e.message}", **where) from None
        if vehicle:
            for base in bases.values():
                try:
                    _vehicle_with(base, {k: v for k, (v, _) in vehicle.items()})
                except InputError as e:
                    # the field the vehicle check names is one of this run's overrides
                    name = (e.field or "").removeprefix("vehicle.")
                    where = vehicle.get(name, next(iter(vehicle.values())))[1]
                    raise InputError(f"run {i + 1} of {len(runs)}: {e.message}",
                                     **where) from None
    _check_run_times(sw, runs, sweep_path, scn, lines)
    return scn


def _run_span(sw: SweepConfig, scn, params: dict) -> tuple[float, float]:
    """(start as Unix time, duration s) of one run, as ``apply_parameters`` and the worker's
    ``run_scenario(duration_s=sweep duration)`` will set them."""
    from .scenario import start_time
    t = start_time(params.get("start_utc", scn.start_utc))
    t += dt.timedelta(seconds=params.get("start_offset_s", 0.0))
    duration = sw.duration_s if sw.duration_s is not None else \
        params.get("duration_s", scn.duration_s)
    return t.timestamp(), float(duration)


def _check_run_times(sw: SweepConfig, runs: list[dict], sweep_path, scn, lines: dict) -> None:
    """Every run's whole span against the current layers' data (tide tables, prediction
    windows, model records): a run that would leave them is an error before submission, not a
    run that fails on its worker hours in. The layers are read once, at the first run's start
    (a scenario start outside the data is no error when no run starts there); a window
    predicted from the start moves with each run's start."""
    from .environment.currents import (check_position_coverage, check_time_coverage,
                                       make_current_source)
    from .geo import LocalFrame
    if scn.environment.current is None or not runs:
        return

    def located(i, e, edge):
        """``e`` as the error of run ``i``, at the sweep line that moved its start or end."""
        params = runs[i]
        moved = [n for n in ("start_utc", "start_offset_s", "duration_s") if n in params]
        if edge == "start_utc":
            moved = [n for n in moved if n != "duration_s"]
        if moved:
            where = dict(file=str(sweep_path), line=lines.get(moved[0]),
                         field=f"parameters.{moved[0]}")
        elif sw.duration_s is not None and edge == "duration_s":
            raw = config.load_yaml(sweep_path)
            where = dict(file=str(sweep_path), field="duration_s",
                         line=getattr(raw, "key_lines", {}).get("duration_s"))
        else:
            where = dict(file=e.file or scn.source, line=e.line, field=e.field)
        return InputError(f"run {i + 1} of {len(runs)}: {e.message}", **where)

    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    built = _run_span(sw, scn, runs[0])[0]
    try:
        field = make_current_source(scn.environment.current, frame, built)
    except InputError as e:          # e.g. the first run starts outside a tide table
        if e.file is None:           # a layer's own setting: the scenario's line
            from .diagrams.mission import in_scenario
            raise in_scenario(scn, e) from None
        raise located(0, e, "start_utc") from None
    points = None
    for i, params in enumerate(runs):
        if params.get("current_scale", 1.0) == 0.0:
            continue        # every layer off: no data is asked for
        start, duration = _run_span(sw, scn, params)
        try:
            check_time_coverage(field, start, duration, built_epoch_unix=built)
        except InputError as e:
            raise located(i, e, e.field) from None
        if points is None and any(hasattr(L.source, "covers") for L in field.layers):
            # starts and waypoints are every run's: checked once, as the scenario's own
            from .diagrams.mission import in_scenario, labelled_mission_points
            points = labelled_mission_points(
                scn, frame, {v.name: v.start.north_east(frame) for v in scn.vehicles})
            try:
                check_position_coverage(field, points, duration)
            except InputError as e:
                raise in_scenario(scn, e) from None


def _scale_current(env, scale: float):
    from .environment.currents import ScheduleStep
    if env.current is not None:
        for layer in env.current.layers:
            if layer.schedule:
                layer.schedule = [dataclasses.replace(s, gain=s.gain * scale)
                                  for s in layer.schedule]
            else:   # a step at -inf would do; -1e12 s is before any scenario epoch
                layer.schedule = [ScheduleStep(gain=scale, t_s=-1e12)]
    elif env.current_ned_m_s is not None:
        env.current_ned_m_s = tuple(scale * c for c in env.current_ned_m_s)


def apply_parameters(scn, params: dict):
    """Set one run's parameters on a freshly loaded Scenario (in place) and return it."""
    vehicle = {}
    for name, value in params.items():
        if name.startswith("vehicle."):
            vehicle[name[len("vehicle."):]] = value
            continue
        if name not in SPECIAL:
            raise _unknown_parameter(name)
        value = _special(name, value)
        if name == "seed":
            scn.seed = value
        elif name == "current_scale":
            _scale_current(scn.environment, value)
        elif name == "start_offset_s":
            from .scenario import start_time
            t = start_time(scn.start_utc) + dt.timedelta(seconds=value)
            scn.start_utc = t.isoformat().replace("+00:00", "Z")
        elif name == "start_utc":
            scn.start_utc = value
        elif name == "duration_s":
            scn.duration_s = value
    if vehicle:
        base = scn.vehicle_params

        def vehicle_params(entry, _base=base):
            return _vehicle_with(_base(entry), vehicle)
        # The diagram builder asks the scenario for each vehicle's parameters.
        scn.vehicle_params = vehicle_params
    return scn


# ---- one run (on a worker)

def _write_json(path: Path, data: dict):
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    tmp.replace(path)   # atomic: a half-written result never counts as finished


def execute_run(scenario_path: str, params: dict, duration_s, run_dir: str, plots: bool = False,
                netcdf: bool = False, sensor_logs: bool = True) -> dict:
    """Run one sweep member and write ``run_dir/result.json``; never raises."""
    from .run import run_scenario
    from .scenario import load_scenario
    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = dict(run_id=out.name, params=params, status="failed", error=None)
    try:
        scn = apply_parameters(load_scenario(scenario_path), params)
        scn.outputs.plots, scn.outputs.netcdf = plots, netcdf
        scn.outputs.sensor_logs = sensor_logs
        r = run_scenario(scn, out, duration_s=duration_s, progress=False, plots=plots)
        res["summary"] = r.summary
        if r.summary.get("error") or r.summary.get("interrupted"):
            res["error"] = r.summary.get("error") or "interrupted"
        else:
            res["status"] = "ok"
    except Exception as e:  # noqa: BLE001 - one run's failure is data, not the batch's end
        res["error"] = f"{type(e).__name__}: {e}".splitlines()[0]
        res["traceback"] = traceback.format_exc()
    res["wall_s"] = time.perf_counter() - t0
    _write_json(out / "result.json", res)
    return res


def finished(run_dir: Path) -> dict | None:
    f = run_dir / "result.json"
    if not f.exists():
        return None
    try:
        r = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    return r if r.get("status") == "ok" else None


# ---- the batch (client side)

# Dask settings of the default cluster (see local_cluster).
CLUSTER_SETTINGS = {
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.pause": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


def local_cluster(workers: int = 2, memory_limit="auto"):
    """The default cluster: ``workers`` single-threaded worker processes (Drake systems hold
    the GIL, so threads would only take turns), no dashboard, and :data:`CLUSTER_SETTINGS`
    instead of Dask's defaults:

    - Never pause a worker for memory. Every finished run leaves its Drake diagram behind
      (pydrake keeps Python-implemented LeafSystems alive: ~5 MB per 24 h run of benchmark
      (c)), and a paused worker waits for memory that never comes back: the sweep stalls
      without an error (benchmarks/batch_memory.py: a 450 MB worker paused after 13 and, in
      another run, 44 of 60 short runs, and stayed paused). Without the pause the nanny
      restarts the worker at its terminate threshold and the run in flight is retried (the
      same sweep: 60 of 60 in 24 s, three restarts). With this machine's default
      limit (half of 24 GB per worker) that is after ~2,000 runs per worker.
    - No statistical profiler: it takes the GIL every 10 ms to sample the running task for a
      dashboard this cluster does not serve (cost within this machine's drift: the 100-run
      (c) batch 17 min 25 s with it, 16 min 51 s without).
    - Fewer wake-ups of the event loops: a worker's health tick (every 20 ms by default), memory
      monitor (100 ms) and system monitor (500 ms) each take the GIL from the simulation,
      which hands it back and forth at every Drake callback, and the scheduler's (in this
      process) take CPU time from the two workers of a 2-core machine. At 1 s, 1 s and 5 s (a
      blocked loop is still reported after 3 s; the nanny still restarts a worker at its
      memory limit, within a second) four 24 h runs of (c) on two workers take 33.6-33.9 s
      (15.9-16.6 s each) against 35.4-37.2 s (16.4-17.9 s each) with Dask's defaults.

    The settings apply to the scheduler made here and to every worker, restarted ones too.
    """
    import copy
    import logging

    import dask
    from dask.distributed import LocalCluster
    # The scheduler reads them from this process's config while it is made; each nanny gets
    # them as its own config, which a restarted worker inherits (dask.config.set alone
    # would not reach a restarted worker).
    with dask.config.set(CLUSTER_SETTINGS):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=None, silence_logs=logging.ERROR,
                            memory_limit=memory_limit, config=copy.deepcopy(dask.config.config))


@dataclass
class BatchResult:
    out_dir: Path
    results: list          # result dicts in sweep order
    skipped: int
    files: list


def run_batch(sweep_path: str | Path, out_dir: str | Path = "augdrake-batch", *,
              scheduler: str | None = None, workers: int = 2, progress: bool | None = None,
              client=None) -> BatchResult:
    """Run (or resume) a sweep. ``scheduler``: address of an existing Dask scheduler; else a
    LocalCluster of ``workers`` single-threaded processes (Drake systems hold the GIL)."""
    sw = load_sweep(sweep_path)
    runs = expand(sw)
    check_runs(sw, runs, sweep_path)
    out = Path(out_dir)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    ids = [run_id(p, sw.duration_s) for p in runs]
    results: dict[str, dict] = {}
    todo = []
    for rid, p in zip(ids, runs):
        done = finished(out / "runs" / rid)
        if done is not None:
            results[rid] = done
        else:
            todo.append((rid, p))
    skipped = len(results)
    show = sys.stderr.isatty() if progress is None else progress
    (out / "sweep.json").write_text(json.dumps(dict(
        sweep=str(Path(sweep_path).resolve()), scenario=str(sw.scenario),
        runs=[dict(run_id=r, params=p) for r, p in zip(ids, runs)]), indent=1, default=str))

    if todo:
        own = None
        if client is None:
            # Not the process's default client (we pass ours explicitly): a default one
            # sets dask's global scheduler to dask.distributed while it lives. Measured:
            # in the test suite, xarray reads after the batch tests then failed with 'no
            # Client active' (depending on order and on when clients were collected).
            from dask.distributed import Client
            if scheduler:
                try:
                    client = own = Client(scheduler, set_as_default=False)
                except (OSError, ValueError) as e:   # unreachable, refused, a bad address
                    raise InputError(f"cannot reach the Dask scheduler at {scheduler!r} "
                                     f"({str(e).splitlines()[0]})", field="--scheduler") from None
            else:
                client = own = Client(local_cluster(workers), set_as_default=False)
        try:
            _run_on(client, sw, todo, out, results, len(runs), skipped, show)
        finally:
            if own is not None:
                cluster = own.cluster
                own.close()
                if cluster is not None and not scheduler:
                    cluster.close()
    ordered = [results[r] for r in ids]
    files = write_table(ordered, out)
    png = spread_figure(ordered, out / "spread.png")
    if png is not None:
        files.append(png)
    return BatchResult(out, ordered, skipped, files)


def _run_on(client, sw, todo, out, results, total, skipped, show):
    from .progress import Progress, runs_line
    futures = {}
    for rid, p in todo:
        f = client.submit(execute_run, str(sw.scenario), p, sw.duration_s,
                          str((out / "runs" / rid).resolve()), sw.plots, sw.netcdf,
                          sw.sensor_logs, key=f"augdrake-{rid}", pure=False)
        futures[f] = (rid, p)
    failed = [0]
    prog = Progress(total, show, describe=runs_line(skipped, lambda: failed[0]), start=skipped)
    for f in _completed(futures, client.loop, lambda: prog.update(len(results))):
        rid, p = futures[f]
        try:
            r = f.result()
        except Exception as e:  # noqa: BLE001 - e.g. a worker died: record it, go on
            r = dict(run_id=rid, params=p, status="failed",
                     error=f"{type(e).__name__}: {e}".splitlines()[0])
            _write_json(out / "runs" / rid / "result.json", r) if (out / "runs" / rid).exists() \
                else None
        results[rid] = r
        failed[0] += r.get("status") != "ok"
        prog.update(len(results), force=True)
    prog.close(len(results))


def _completed(futures, loop, tick, every_s: float = 0.5):
    """The futures as they finish; meanwhile ``tick()`` about every ``every_s`` of wall time,
    so the progress line's clock moves while the first runs are still going. ``loop``: their
    client's (it need not be the process's default client)."""
    from dask.distributed import as_completed
    ac = as_completed(futures, loop=loop)
    while not ac.is_empty():
        ready = ac.next_batch(block=False)
        if not ready:
            tick()
            time.sleep(every_s)
        yield from ready


# ---- aggregation

def rows(results: list) -> list[dict]:
    """One row per run and vehicle: parameters, status, timing and the vehicle summary."""
    out = []
    for r in results:
        base = dict(run_id=r.get("run_id"), status=r.get("status"), error=r.get("error"))
        base.update({f"param.{k}": v for k, v in (r.get("params") or {}).items()})
        s = r.get("summary") or {}
        for k in ("simulated_s", "end", "wall_s", "realtime_factor", "steps"):
            base[k] = s.get(k)
        vehicles = s.get("vehicles") or {None: {}}
        for name, v in vehicles.items():
            row = dict(base, vehicle=name)
            row.update({k: v.get(k) for k in ("model", "mission", "final_north_m",
                                                "final_east_m", "final_depth_m", "distance_m",
                                                "max_depth_m", "inflections", "mission_status",
                                                "waypoints_reached",
                                                "mean_speed_through_water_m_s")})
            out.append(row)
    return out


def write_table(results: list, out: Path) -> list[Path]:
    import pandas as pd
    df = pd.DataFrame(rows(results))
    files = [out / "runs.csv"]
    df.to_csv(files[0], index=False)
    try:
        import pyarrow  # noqa: F401  (optional: Parquet only when it is installed)
    except ImportError:
        return files
    pq = out / "runs.parquet"
    df.astype({c: "string" for c in df.columns if df[c].dtype == object}).to_parquet(pq)
    files.append(pq)
    return files


def covariance_ellipse(points: np.ndarray, n_sigma: float = 1.0, n: int = 100) -> np.ndarray:
    """Outline (n x 2) of the n-sigma ellipse of 2-D points (rows), from their covariance."""
    mu = points.mean(axis=0)
    w, v = np.linalg.eigh(np.cov(points.T))
    a = np.linspace(0.0, 2.0 * math.pi, n)
    circle = np.stack([np.cos(a), np.sin(a)])
    return (mu[:, None] + v @ (n_sigma * np.sqrt(np.maximum(w, 0.0))[:, None] * circle)).T


def spread_figure(results: list, png: Path) -> Path | None:
    """Final (landing) positions of the successful runs, east vs north, with 1/2-sigma
    ellipses per vehicle. None when fewer than two runs succeeded."""
    pts: dict = {}
    for row in rows(results):
        if row["status"] == "ok" and row["final_north_m"] is not None:
            pts.setdefault(row["vehicle"], []).append((row["final_east_m"], row["final_north_m"]))
    if not any(len(p) >= 2 for p in pts.values()):
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 6))
    for name, p in pts.items():
        p = np.asarray(p)
        sc = ax.scatter(p[:, 0], p[:, 1], s=12, label=f"{name} ({len(p)} runs)")
        if len(p) >= 3:
            for k, ls in ((1, "-"), (2, "--")):
                e = covariance_ellipse(p, k)
                ax.plot(e[:, 0], e[:, 1], ls, color=sc.get_facecolor()[0], lw=1)
    ax.set_xlabel("final east (m)")
    ax.set_ylabel("final north (m)")
    ax.set_title("landing positions (1 and 2 sigma ellipses)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png
