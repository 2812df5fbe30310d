"""A run that would outlast a current layer's data stops before it starts (not hours in), with
one line naming the scenario's line; a run inside the data runs."""

import json
import subprocess
import sys

from augdrake.run import run_scenario
from augdrake.scenario import MISSIONS_DIR, load_scenario

TIDE_NAME = "ACT1951_1_Annual_2021.csv"     # the yo_scenario fixture's table, 2020-2022


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "augdrake.cli.main", *map(str, args)],
                          capture_output=True, text=True)


def test_simulate_and_check_refuse_a_run_past_the_tide_table(tmp_path, yo_scenario):
    scn = tmp_path / "scn.yaml"
    scn.write_text(yo_scenario(start_utc="2022-12-31T23:00:00Z", duration_s=7200))
    out = tmp_path / "out"
    for r in (_cli("simulate", scn, "--out", out), _cli("scenario", "check", scn)):
        assert r.returncode == 2 and "Traceback" not in r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1
        assert f"{scn}:4: duration_s: the run 2022-12-31T23:00:00Z .. 2023-01-01T01:00:00Z " \
               "ends after the data of current layer" in lines[0]
        assert "2022-12-31T23:56:00Z" in lines[0] and TIDE_NAME in lines[0]
    assert not any(p.is_file() for p in out.rglob("*"))     # no log was opened
    # A --duration that reaches past the table: the scenario's duration_s line is not at fault.
    scn2 = tmp_path / "scn2.yaml"
    scn2.write_text(yo_scenario(start_utc="2022-12-31T22:00:00Z", duration_s=3000))
    for cmd in ("simulate", "console"):
        r = _cli(cmd, scn2, "--duration", 10800, "--out", out)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        line, = r.stderr.strip().splitlines()
        assert f"{scn2}: duration: the run 2022-12-31T22:00:00Z .. 2023-01-01T01:00:00Z ends " \
               "after the data of current layer" in line
        assert "shorten duration," in line and line.endswith(
            "(this run: 10800 s, not the scenario's duration_s of 3000 s)")
    assert _cli("scenario", "check", scn2).returncode == 0
    # 50 min: inside the table, it runs to the end.
    r = run_scenario(load_scenario(scn), out, duration_s=3000.0, progress=False, plots=False)
    assert r.summary["error"] is None and r.summary["simulated_s"] == 3000.0


def test_a_model_grid_that_misses_a_waypoint_is_an_error_before_the_run(tmp_path, model_grid):
    """The default mission (waypoints ~1.2 km out) in an ocean model reaching ~250 m around
    the start: refused before the run, naming the first waypoint outside and the model; with
    ``outside: hold`` (the nearest cell beyond the grid) it builds."""
    import pytest

    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.errors import InputError
    text = (MISSIONS_DIR / "default.yaml").read_text().replace(
        "file: buzzards_bay/", f"file: {MISSIONS_DIR}/buzzards_bay/")
    i, j = text.index("      - type: tide_events"), text.index("  bathymetry:")
    scn_file = tmp_path / "scn.yaml"

    def scenario_in(model, extra=""):
        scn_file.write_text(text[:i] + f"      - {{type: gridded, file: {model}{extra}}}\n"
                            + text[j:])
        return load_scenario(scn_file)

    near = model_grid(41.543, 41.547, -70.693, -70.687)
    with pytest.raises(InputError) as e:
        build_mission_diagram(scenario_in(near), duration_s=3600.0)
    msg = str(e.value)
    assert msg.startswith(f"{scn_file}:") and "environment.current: glider1's waypoint" in msg
    assert "of goto_list_" in msg and "bb_yo.mi" in msg and "model.nc" in msg
    assert "outside: hold" in msg
    build_mission_diagram(scenario_in(near, ", outside: hold"), duration_s=3600.0)
    # The start itself outside the model: named as such, by `scenario check` too.
    scenario_in(model_grid(41.60, 41.61, -70.60, -70.59, name="far.nc"))
    r = _cli("scenario", "check", scn_file)
    assert r.returncode == 2
    assert "the start of glider1 (north 0 m, east 0 m) lies outside" in r.stderr


def test_a_run_that_drifts_out_of_the_model_stops_early_and_keeps_what_it_flew(
        tmp_path, model_grid, yo_scenario):
    """1.5 m/s east carries the glider out of a model reaching ~250 m east in under 4 min:
    nothing before the run can know that, so the run stops there, like any early end: the
    trajectory so far and the summary are written, the error names the model and position,
    and the CLI says so with exit status 1."""
    from augdrake.io.trajectory import read_trajectory_csv
    path = model_grid(41.533, 41.537, -70.688, -70.682, east_mps=1.5)
    scn = tmp_path / "scn.yaml"
    scn.write_text(yo_scenario(f"{{type: gridded, file: {path}}}"))
    out = tmp_path / "out"
    r = _cli("simulate", scn, "--out", out)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "run stopped early: " + str(path) in r.stdout and "outside the model grid" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert str(path) in s["error"] and "east 25" in s["error"]
    assert 100.0 < s["simulated_s"] < 240.0
    d = read_trajectory_csv(out / "glider1_trajectory.csv")
    assert d["time"][-1] >= s["simulated_s"] - 10.0 and d["east"][-1] > 200.0


def test_the_console_says_why_a_run_stopped_and_stays_up(tmp_path, model_grid):
    """The default Slocum mission (kinematic) in a model covering its start and waypoints,
    with 3 m/s westward water: the glider is carried out of the model's west edge (~2.5 km)
    after ~14 min. The console's run ends there with the model's error on the console,
    instead of a traceback from its simulation thread, and the console still answers."""
    from augdrake.console import Console
    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.simconfig import make_simulator, simulator_config_from_dict
    path = model_grid(41.525, 41.565, -70.72, -70.66, east_mps=-3.0)
    text = (MISSIONS_DIR / "default.yaml").read_text().replace(
        "file: buzzards_bay/", f"file: {MISSIONS_DIR}/buzzards_bay/").replace(
        "    vehicle: field\n", "    vehicle: field\n    model: kinematic\n")
    i, j = text.index("      - type: tide_events"), text.index("  bathymetry:")
    scn_file = tmp_path / "scn.yaml"
    scn_file.write_text(text[:i] + f"      - {{type: gridded, file: {path}}}\n" + text[j:])
    scn = load_scenario(scn_file)
    diagram, mh = build_mission_diagram(scn, log_dir=tmp_path / "out", duration_s=1800.0)
    sim = make_simulator(diagram, simulator_config_from_dict(scn.simulator))
    mh.install(sim)
    con = Console(sim, mh, end_time=1800.0)
    sim.Initialize()
    t = con.run()
    assert 600.0 < t < 1200.0
    assert "outside the model grid" in con.error and str(path) in con.error
    assert con.lines[-1] == f"run stopped at t = {t:.0f} s: {con.error}"
    assert con.execute("get m_depth").startswith("sensor: m_depth = ")
    mh.vehicles["glider1"].controller.close_log()
    dba = (tmp_path / "out" / "glider1" / "bb_yo.dba").read_text().splitlines()
    assert len(dba) > 100


def test_errors_about_a_current_layer_point_at_the_environment_section(tmp_path, yo_scenario):
    from augdrake.diagrams.mission import in_scenario
    from augdrake.errors import InputError
    p = tmp_path / "scn.yaml"
    p.write_text(yo_scenario())
    scn = load_scenario(p)
    e = in_scenario(scn, InputError("no flood direction", field="current.layers[0].station"))
    assert (e.file, e.line) == (scn.source, 16)       # `environment:` (fixture's layout)
    e = in_scenario(scn, InputError("bad", field="duration_s"))
    assert e.line == 4 and str(e) == f"{scn.source}:4: duration_s: bad"
