"""augdrake batch: a small real sweep on a 2-worker LocalCluster (kinematic yo, a few minutes)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from augdrake.batch import (check_runs, covariance_ellipse, expand, load_sweep, local_cluster,
                            run_batch)
from augdrake.errors import InputError
from augdrake.scenario import MISSIONS_DIR

TIDE_NAME = "ACT1951_1_Annual_2021.csv"     # the yo_scenario fixture's tide table



@pytest.fixture
def scenario(tmp_path, yo_scenario):
    p = tmp_path / "scn.yaml"
    p.write_text(yo_scenario(name="batch_test"))
    return p


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client
    cluster = local_cluster(2)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _sweep(tmp_path, scenario, body: str) -> Path:
    p = tmp_path / "sweep.yaml"
    p.write_text(f"scenario: {scenario.name}\n" + body)
    return p


def test_grid_sweep_current_scale_moves_the_landing_point_and_rerun_skips(
        tmp_path, scenario, client, capsys):
    sweep = _sweep(tmp_path, scenario,
                   "mode: grid\nparameters:\n  current_scale: [0.0, 1.0, 2.0]\n")
    out = tmp_path / "out"
    res = run_batch(sweep, out, client=client, progress=False)
    assert [r["status"] for r in res.results] == ["ok"] * 3
    assert res.skipped == 0
    fin = [(r["summary"]["vehicles"]["glider1"]["final_north_m"],
            r["summary"]["vehicles"]["glider1"]["final_east_m"]) for r in res.results]
    # The tide is ~0.3 m/s here: scaling it by 1 and 2 shifts the end point by equal steps
    # (the kinematic glider's own track does not depend on the current).
    d1 = np.subtract(fin[1], fin[0])
    d2 = np.subtract(fin[2], fin[1])
    assert np.hypot(*d1) > 20.0
    np.testing.assert_allclose(d1, d2, rtol=0.05, atol=1.0)
    for r in res.results:
        d = out / "runs" / r["run_id"]
        assert json.loads((d / "result.json").read_text())["status"] == "ok"
        assert (d / "glider1_trajectory.csv").exists()
    csv = (out / "runs.csv").read_text().splitlines()
    assert len(csv) == 4 and "param.current_scale" in csv[0]
    # --check says what a re-run would do, without running or writing anything
    from augdrake.cli.main import main
    assert main(["batch", str(sweep), "--check", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"sweep {sweep}: OK: 3 runs (grid) of scenario 'batch_test' " \
                       f"({scenario}), 0.0666667 h each"
    assert lines[1] == "  current_scale: 0 .. 2 (3 values)"
    assert lines[2] == f"  3 of 3 finished in {out} already; 0 to run"
    import importlib.util

    import pandas as pd
    table = pd.read_csv(out / "runs.csv")
    if importlib.util.find_spec("pyarrow") is None:
        # the parquet extra is optional (the test extra is lean): CSV only, and no failure
        assert not (out / "runs.parquet").exists()
    else:       # CI (the ci extra): the Parquet table holds what the CSV does
        pq = pd.read_parquet(out / "runs.parquet")
        assert list(pq.columns) == list(table.columns) and len(pq) == 3
        np.testing.assert_array_equal(pq["final_east_m"], table["final_east_m"])
        assert list(pq["status"]) == ["ok"] * 3
    assert (out / "spread.png").exists()

    # Re-run: everything finished is skipped, one deleted run is redone (same result).
    gone = res.results[1]["run_id"]
    shutil.rmtree(out / "runs" / gone)
    res2 = run_batch(sweep, out, client=client, progress=False)
    assert res2.skipped == 2
    assert [r["status"] for r in res2.results] == ["ok"] * 3
    assert res2.results[1]["summary"]["vehicles"]["glider1"]["final_east_m"] == \
        res.results[1]["summary"]["vehicles"]["glider1"]["final_east_m"]


def _small_model_grid(tmp_path, model_grid, yo_scenario):
    """The test scenario in a one-record model, 0.5 m/s east, ~500 m across the start: a run
    that drifts out of it fails mid-way (nothing before the run can know where it will go)."""
    p = tmp_path / "grid_scn.yaml"
    model = model_grid(41.533, 41.537, -70.688, -70.682)
    p.write_text(yo_scenario(f"{{type: gridded, file: {model}}}"))
    return p


def test_failed_run_is_recorded_and_does_not_stop_the_others(tmp_path, client, capsys,
                                                             model_grid, yo_scenario):
    # Three times the model's current carries the glider ~360 m east in the 240 s run, out of
    # the ~250 m the grid reaches: that run fails with the model's error, the others finish,
    # and a re-run tries only the failed one again.
    sweep = _sweep(tmp_path, _small_model_grid(tmp_path, model_grid, yo_scenario),
                   "mode: grid\nparameters:\n  current_scale: [0.5, 3.0, 0.0]\n"
                   "  vehicle.hull_hydrodynamics.drag_scale: [1.0]\n")
    out = tmp_path / "out"
    res = run_batch(sweep, out, client=client, progress=True)
    st = [r["status"] for r in res.results]
    assert st == ["ok", "failed", "ok"]
    lines = capsys.readouterr().err.split("\r")
    # ticking while the first runs go (no estimate yet), then the estimate from the runs done
    assert all("ETA ?" in ln for ln in lines if "0/3 runs done" in ln)
    mid = next(ln for ln in lines if "1/3 runs done" in ln)
    assert "ETA ?" not in mid and "elapsed" in mid
    assert "3/3 runs done (0 finished before, 1 failed)" in lines[-1]
    bad = res.results[1]
    assert "outside the model grid" in bad["error"] and "model.nc" in bad["error"]
    rec = json.loads((out / "runs" / bad["run_id"] / "result.json").read_text())
    assert rec["status"] == "failed" and rec["error"]
    assert rec["params"]["current_scale"] == 3.0
    rows = (out / "runs.csv").read_text().splitlines()
    assert sum(",failed," in r for r in rows) == 1
    # The re-run goes through --scheduler (an existing cluster's address) and leaves it up.
    res2 = run_batch(sweep, out, scheduler=client.scheduler.address, progress=True)
    assert res2.skipped == 2 and res2.results[1]["status"] == "failed"
    bar = capsys.readouterr().err.split("\r")[-1]
    assert "3/3 runs done (2 finished before, 1 failed)" in bar and "ETA 0 s" in bar
    assert client.submit(sum, [1, 2]).result() == 3


def test_random_sweep_is_seeded_and_checks_its_input(tmp_path, scenario):
    body = ("mode: random\nsamples: 5\nseed: 3\nparameters:\n  seed: {min: 1, max: 1000}\n"
            "  current_scale: {min: 0.5, max: 1.5}\n  start_offset_s: [0, 3600]\n"
            "  vehicle.hull_hydrodynamics.drag_scale: {mean: 1.0, sd: 0.05}\n")
    a = expand(load_sweep(_sweep(tmp_path, scenario, body)))
    b = expand(load_sweep(_sweep(tmp_path, scenario, body)))
    assert a == b and len(a) == 5
    assert all(isinstance(r["seed"], int) and 1 <= r["seed"] <= 1000 for r in a)
    assert all(0.5 <= r["current_scale"] <= 1.5 for r in a)
    assert {r["start_offset_s"] for r in a} <= {0, 3600}
    with pytest.raises(InputError, match="unknown sweep parameter"):
        load_sweep(_sweep(tmp_path, scenario, "parameters:\n  wind: [1]\n"))
    with pytest.raises(InputError, match="no such vehicle parameter"):
        load_sweep(_sweep(tmp_path, scenario, "parameters:\n  vehicle.hull.nope: [1]\n"))
    with pytest.raises(InputError, match="grid sweeps take a list"):
        load_sweep(_sweep(tmp_path, scenario, "parameters:\n  seed: {min: 1, max: 2}\n"))


@pytest.mark.parametrize("body,line,match", [
    ("mode: random\nsamples: 5\nparameters:\n  current_scale: {mean: 1.0, sd: -1}\n", 5,
     r"parameters.current_scale: sd must be >= 0, got -1"),
    ("mode: random\nsamples: 5\nparameters:\n  current_scale: {min: abc, max: 2}\n", 5,
     r"parameters.current_scale: min must be a finite number, got 'abc'"),
    ("mode: random\nsamples: 1000000000\nparameters:\n  seed: [1, 2]\n", 3,
     r"samples: must be <= 100000"),
    ("parameters:\n  seed: [%s]\n  current_scale: [%s]\n" % (
        ", ".join(map(str, range(1000))), ", ".join(map(str, range(101)))), 2,
     r"parameters: the grid has 101000 runs, more than 100000"),
])
def test_impossible_sweeps_are_one_located_error(tmp_path, scenario, body, line, match):
    # _sweep puts the scenario on line 1
    p = _sweep(tmp_path, scenario, body)
    with pytest.raises(InputError, match=match) as e:
        load_sweep(p)
    assert e.value.file == str(p) and e.value.line == line


def test_a_missing_scenario_names_the_sweep_line(tmp_path, scenario):
    p = tmp_path / "sweep.yaml"
    p.write_text("mode: grid\nscenario: nowhere.yaml\nparameters:\n  seed: [1]\n")
    with pytest.raises(InputError, match="no such scenario file") as e:
        load_sweep(p)
    assert (e.value.file, e.value.line, e.value.field) == (str(p), 2, "scenario")


def test_bad_run_values_are_errors_before_anything_runs(tmp_path, scenario):
    """Every run's values are checked on the client: the error names the sweep file, the
    parameter's line, the run and the value (a negative drag coefficient, a string current
    scale, a fractional seed, a bad date), and no run folder is made."""
    def err(body, out="out"):
        sweep = _sweep(tmp_path, scenario, body)
        with pytest.raises(InputError) as e:
            run_batch(sweep, tmp_path / out, progress=False)
        assert not (tmp_path / out / "runs").exists() or \
            not list((tmp_path / out / "runs").iterdir())
        return str(e.value)

    m = err("parameters:\n  seed: [1, 2]\n  vehicle.flight_model.cd0: [0.1, -0.5]\n")
    assert "sweep.yaml:4" in m and "parameters.vehicle.flight_model.cd0" in m
    assert "run 2 of 4" in m and "must be > 0, got -0.5" in m
    m = err("parameters:\n  current_scale: [1.0, abc]\n")
    assert "sweep.yaml:3" in m and "run 2 of 2" in m and "'abc'" in m
    assert "integer" in err("parameters:\n  seed: [1.5]\n")
    assert "month must be in 1..12" in err("parameters:\n  start_utc: ['2021-13-40']\n")
    # a normal draw that leaves the field's range is caught as well (cd0 > 0)
    m = err("mode: random\nsamples: 50\nseed: 2\nparameters:\n"
            "  vehicle.flight_model.cd0: {mean: 0.01, sd: 0.02}\n")
    assert "sweep.yaml:6" in m and "must be > 0" in m
    # SweepConfig's own rules point at the parameter's line too
    m = err("mode: random\nsamples: 2\nparameters:\n  seed: [1]\n"
            "  current_scale: {min: 0.5}\n")
    assert "sweep.yaml:6" in m and "parameters.current_scale" in m
    # A start outside the tide table (2020-2022), or one that runs past its end, is no run.
    m = err("mode: grid\nparameters:\n  start_utc: ['2021-04-10T14:52:00Z', "
            "'2030-01-01T00:00:00Z']\n")
    assert "sweep.yaml:4: parameters.start_utc: run 2 of 2: the run 2030-01-01T00:00:00Z" in m
    assert "lies outside the data of current layer" in m and TIDE_NAME in m
    m = err("mode: grid\nduration_s: 7200\nparameters:\n  start_utc: "
            "['2022-12-31T23:00:00Z']\n")
    assert "sweep.yaml:5: parameters.start_utc: run 1 of 1" in m and "ends after" in m
    m = err("mode: grid\nduration_s: 7200\nparameters:\n  seed: [1]\n"
            "  start_offset_s: [0.0, 56000000.0]\n")
    assert "sweep.yaml:6: parameters.start_offset_s: run 2 of 2: the run 2023-01-18" in m
    # The first run outside the table too (the layers are read at its start).
    m = err("mode: grid\nparameters:\n  start_utc: ['2030-01-01T00:00:00Z']\n")
    assert "sweep.yaml:4: parameters.start_utc: run 1 of 1: time 2030-01-01T00:00:00Z " \
           "outside the event table" in m
    # A start at the very end is fine when the sweep switches the current off for that run.
    late = _sweep(tmp_path, scenario, "mode: grid\nparameters:\n  current_scale: [0.0]\n"
                  "  start_utc: ['2022-12-31T23:50:00Z']\n")
    check_runs(load_sweep(late), expand(load_sweep(late)), late)


def test_a_model_that_misses_the_start_is_an_error_before_anything_runs(tmp_path, model_grid,
                                                                       yo_scenario):
    scn = tmp_path / "far.yaml"
    far = model_grid(41.60, 41.61, -70.60, -70.59)
    scn.write_text(yo_scenario(f"{{type: gridded, file: {far}}}"))
    sweep = _sweep(tmp_path, scn, "mode: grid\nparameters:\n  current_scale: [0.0, 1.0]\n")
    with pytest.raises(InputError) as e:
        run_batch(sweep, tmp_path / "out", progress=False)
    assert str(e.value).startswith(f"{scn}:16: environment.current: the start of glider1")
    assert not (tmp_path / "out" / "runs").exists()


def test_check_refuses_a_bad_sweep_and_writes_nothing(tmp_path, scenario, capsys):
    from augdrake.cli.main import main
    sweep = _sweep(tmp_path, scenario, "mode: grid\nparameters:\n  start_utc: "
                   "['2030-01-01T00:00:00Z']\n")
    assert main(["batch", str(sweep), "--check", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "sweep.yaml:4: parameters.start_utc: run 1 of 1:" in err
    assert not (tmp_path / "out").exists()


def test_an_unreachable_scheduler_is_one_clear_error(tmp_path, scenario):
    import dask
    import distributed  # noqa: F401  (its config defaults, before overriding one of them)
    sweep = _sweep(tmp_path, scenario, "mode: grid\nparameters:\n  seed: [1]\n")
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        with pytest.raises(InputError) as e:
            run_batch(sweep, tmp_path / "out", scheduler="tcp://127.0.0.1:9", progress=False)
    assert str(e.value).startswith("--scheduler: cannot reach the Dask scheduler at "
                                   "'tcp://127.0.0.1:9' (")
    with pytest.raises(InputError, match="cannot reach the Dask scheduler at 'no-such-proto://x'"):
        run_batch(sweep, tmp_path / "out", scheduler="no-such-proto://x", progress=False)


def test_vehicle_overrides_go_through_the_vehicle_file_rules(scenario):
    import dataclasses

    from augdrake.batch import apply_parameters
    from augdrake.scenario import load_scenario
    scn = apply_parameters(load_scenario(scenario), {"vehicle.flight_model.cd0": 0.2, "seed": 7})
    p = scn.vehicle_params(scn.vehicles[0])
    assert p.flight_model.cd0 == 0.2 and isinstance(p.flight_model.cd0, float)
    assert scn.seed == 7
    base = load_scenario(scenario)
    q = base.vehicle_params(base.vehicles[0])
    # everything else is the vehicle file's, exactly
    assert p == dataclasses.replace(q, flight_model=dataclasses.replace(q.flight_model, cd0=0.2))
    bad = apply_parameters(load_scenario(scenario), {"vehicle.flight_model.cd0": "x"})
    with pytest.raises(InputError, match="expected a number"):
        bad.vehicle_params(bad.vehicles[0])


def test_covariance_ellipse_matches_the_sample_covariance():
    rng = np.random.default_rng(0)
    pts = rng.multivariate_normal([10.0, -5.0], [[4.0, 1.5], [1.5, 1.0]], size=4000)
    e = covariance_ellipse(pts, 1.0, n=400)
    # Every outline point x satisfies (x - mu)^T C^-1 (x - mu) = 1.
    c_inv = np.linalg.inv(np.cov(pts.T))
    d = e - pts.mean(axis=0)
    np.testing.assert_allclose(np.einsum("ij,jk,ik->i", d, c_inv, d), 1.0, rtol=1e-9)


def _worker_settings(dask_worker):
    import dask
    return (dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.worker.memory.pause"),
            tuple(sorted(k for k in dask_worker.periodic_callbacks if k.startswith("profile"))),
            dask_worker.periodic_callbacks["monitor"].callback_time,    # ms
            dask.config.get("distributed.admin.tick.interval"),
            dask.config.get("distributed.worker.memory.monitor-interval"))


def test_default_cluster_never_pauses_does_not_profile_and_wakes_rarely_even_after_a_restart(
        client):
    # Finished runs leak their Drake diagrams (upstream pydrake), so a worker paused for memory
    # would wait forever and stall the sweep; the 10 ms stack sampler serves no dashboard.
    # A nanny restarts a worker that reaches its memory limit: the restarted one must keep
    # the settings.
    def settings():
        got = client.run(_worker_settings)
        assert len(got) == 2
        return set(got.values())
    # and the event loop woken less often (each wake-up takes the GIL from the simulation)
    expected = {(False, False, (), 5000, "1s", "1s")}
    assert settings() == expected
    sched = client.cluster.scheduler        # in this process: it takes CPU from the workers
    assert (sched.periodic_callbacks["tick"].callback_time,
            sched.periodic_callbacks["monitor"].callback_time) == (1000, 5000)
    import dask
    assert dask.config.get("distributed.admin.tick.interval") == "20ms"   # ours left alone
    client.restart_workers(list(client.scheduler_info()["workers"]))
    assert settings() == expected
