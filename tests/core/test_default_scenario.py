"""The built-in default scenario: a real Slocum mission over the Woods Hole DEM in the tide."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from augdrake.errors import InputError
from augdrake.io.trajectory import read_trajectory_csv
from augdrake.scenario import DEFAULT_SCENARIO, MISSIONS_DIR, load_scenario


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("default")
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "simulate", "--duration",
                        "1500", "--out", str(out), "--json-summary"],
                       capture_output=True, text=True, check=True)
    return json.loads(r.stdout), out


def test_default_mission_flies(default_run):
    s, out = default_run
    v = s["vehicles"]["glider1"]
    assert v["mission"] == "slocum" and v["mission_status"] == "running"
    assert v["abort_code"] is None and v["inflections"] >= 10
    d = read_trajectory_csv(out / "glider1_trajectory.csv")
    z = d["depth"]
    assert 10.0 < z.max() < 13.5           # d_target_depth 11 m in 13-16 m of water
    # The glider heads north for waypoint A (1.2 km N, 0.4 km W).
    assert d["north"][-1] > 300.0
    assert (out / "glider1" / "bb_yo.dba").exists() and (out / "track.png").exists()


def test_altimeter_sees_the_seafloor(default_run):
    _, out = default_run
    from augdrake.io.dba import read_dba
    tags, names, units, data = read_dba(out / "glider1" / "bb_yo.dba")
    col = {n: data[:, i] for i, n in enumerate(names)}
    alt, depth = col["m_altitude"], col["m_depth"]
    ok = np.isfinite(alt) & (alt > 0) & (depth > 3)
    assert ok.sum() > 50
    water = alt[ok] + depth[ok]
    assert 12.0 < np.median(water) < 16.5   # the DEM's 13-16 m around the track


def test_missing_mission_file_fails_before_run(tmp_path):
    shutil.copytree(MISSIONS_DIR / "buzzards_bay", tmp_path / "buzzards_bay")
    (tmp_path / "buzzards_bay" / "mafiles" / "yo20.ma").unlink()
    p = tmp_path / "s.yaml"
    p.write_text(DEFAULT_SCENARIO.read_text())
    with pytest.raises(InputError, match="yo20.ma|yo.*20"):
        load_scenario(p)
    text = DEFAULT_SCENARIO.read_text().replace("bb_yo.mi", "nope.mi")
    p.write_text(text)
    with pytest.raises(InputError, match="mission file not found") as e:
        load_scenario(p)
    # the scenario's line of the file key, and the field as other errors name it
    line = 1 + next(i for i, ln in enumerate(text.splitlines())
                    if "file: " in ln and "nope.mi" in ln)
    assert e.value.one_line().startswith(f"{p}:{line}: vehicles[0].mission.slocum.file: ")


def test_dem_not_covering_the_mission_fails_before_run(tmp_path):
    shutil.copytree(MISSIONS_DIR / "buzzards_bay", tmp_path / "buzzards_bay")
    p = tmp_path / "s.yaml"
    p.write_text(DEFAULT_SCENARIO.read_text().replace(
        "origin: {lat_deg: 41.545, lon_deg: -70.69}", "origin: {lat_deg: 41.0, lon_deg: -70.0}")
        .replace("north_m: 0.0, east_m: 0.0", "lat_deg: 41.0, lon_deg: -70.0"))
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "simulate", str(p),
                        "--duration", "10", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "cover" in r.stderr.lower() or "outside" in r.stderr.lower()
    environment = 1 + DEFAULT_SCENARIO.read_text().splitlines().index("environment:")
    assert f"{p}:{environment}: bathymetry.file: DEM " in r.stderr   # the scenario's line


def test_an_unknown_vehicle_names_the_scenario_line(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(DEFAULT_SCENARIO.read_text().replace("vehicle: field", "vehicle: fieldd"))
    with pytest.raises(InputError) as e:
        load_scenario(p)
    line = 1 + DEFAULT_SCENARIO.read_text().splitlines().index("    vehicle: field")
    assert (e.value.file, e.value.line, e.value.field) == (str(p), line, "vehicles[0].vehicle")
    assert e.value.message.startswith("no such vehicle file (shipped vehicles: ")
    assert e.value.message.endswith(str(tmp_path / "fieldd"))


def test_scenario_check_cli():
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "scenario", "check",
                        str(MISSIONS_DIR / "fleet.yaml")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("vehicle glider") == 3 and "kinematic" in r.stdout


def test_scenario_check_reports_typo(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text((MISSIONS_DIR / "fleet.yaml").read_text().replace("sensors: {altimeter",
                                                                   "sensor: {altimeter", 1))
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "scenario", "check", str(p)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "vehicles[0].sensor: unknown key" in r.stderr
    assert f"{p}:" in r.stderr


def test_interrupted_long_run_keeps_readable_outputs(tmp_path):
    """Stop a 24 h run part-way (SIGTERM; Ctrl-C takes the same path): every output up to that
    point is readable and the summary says interrupted."""
    import signal
    import time
    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, "-m", "augdrake.cli.main", "simulate", "--duration",
                          "86400", "--out", str(out), "--no-plots"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv = out / "glider1_trajectory.csv"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120:
        if csv.exists() and csv.read_text().count("\n") > 150:
            break
        time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 1, stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] and 400 < s["simulated_s"] < 86400
    d = read_trajectory_csv(csv)
    assert d["time"][-1] <= s["simulated_s"] and len(d["time"]) > 100
    from augdrake.io.dba import read_dba
    _, names, _, data = read_dba(out / "glider1" / "bb_yo.dba")
    assert data.shape[0] > 50 and "m_depth" in names
    from scipy.io import netcdf_file
    with netcdf_file(out / "glider1_trajectory.nc", "r", mmap=False) as nc:
        assert len(nc.variables["time"][:]) == len(d["time"])


def test_fleet_with_asv_and_usbl(tmp_path):
    """Three gliders and an ASV in one diagram: the ASV keeps station 50 m astern of glider1
    and its USBL ranges match the true slant ranges to each glider."""
    from augdrake.run import run_scenario
    scn = load_scenario(MISSIONS_DIR / "fleet.yaml")
    res = run_scenario(scn, tmp_path, duration_s=900.0, progress=False, plots=False,
                       record_html=tmp_path / "fleet.html")
    assert set(res.summary["vehicles"]) == {"glider1", "glider2", "glider3", "asv1"}
    # every output once (the OG1 files sit in the log folders beside the dba)
    assert len(set(res.files)) == len(res.files) and all(p.is_file() for p in res.files)
    assert sum(p.name.startswith("unit_") for p in res.files) == 3
    asv = read_trajectory_csv(tmp_path / "asv1_trajectory.csv")
    g1 = read_trajectory_csv(tmp_path / "glider1_trajectory.csv")
    late = asv["time"] > 600
    k = np.searchsorted(g1["time"], asv["time"][late])
    gap = np.hypot(g1["north"][k] - asv["north"][late], g1["east"][k] - asv["east"][late])
    assert np.median(gap) < 90.0
    for g in ("glider1", "glider2", "glider3"):
        d = read_trajectory_csv(tmp_path / f"{g}_trajectory.csv")
        ok = (asv[f"{g}_usbl_valid"] > 0) & (asv["time"] > 100)
        j = np.searchsorted(d["time"], asv["time"][ok])
        true = np.sqrt((d["north"][j] - asv["north"][ok]) ** 2 + (d["east"][j] - asv["east"][ok])
                       ** 2 + (d["depth"][j] - 1.0) ** 2)
        assert ok.sum() > 50
        # Ping times and log rows differ by up to one step of glider motion (~0.3 m/s x 4 s).
        assert np.median(np.abs(asv[f"{g}_usbl_range_m"][ok] - true)) < 2.5
    assert (tmp_path / "fleet.html").stat().st_size > 1_000_000


def test_integrator_chosen_for_the_plants():
    from augdrake.simconfig import scenario_simulator_config
    scn = load_scenario()
    assert scenario_simulator_config(scn, ["dynamic"]).integration_scheme == "radau3"
    assert scenario_simulator_config(scn, ["kinematic"]).integration_scheme == "runge_kutta3"
    # a fleet of 6-DOF gliders too (the anchored servos keep radau3's Newton iterations
    # converging on the stacked system)
    assert scenario_simulator_config(scn, ["dynamic"] * 10).integration_scheme == "radau3"
    assert scenario_simulator_config(scn, ["dynamic", "kinematic"]).integration_scheme == "radau3"
    scn.simulator = {"integration_scheme": "radau3"}       # the user's choice wins
    assert scenario_simulator_config(scn, ["kinematic"]).integration_scheme == "radau3"


def test_rk3_step_is_capped_at_the_roll_mode_stability_limit():
    from augdrake.linearize import trim_and_linearize
    from augdrake.simconfig import rk3_stable_step, scenario_simulator_config
    from augdrake.vehicles.params import load_vehicle
    field = load_vehicle("field")
    h = rk3_stable_step(field)
    lin = trim_and_linearize(field, ballast_m3=0.5 * field.actuators.ballast_volume_m3.max,
                             pitch_rad=-0.4538)
    fastest = min(lin.eigenvalues(), key=lambda lam: lam.real)
    assert abs(fastest.imag) < 1e-9 and fastest.real < -10.0       # the real roll mode
    # RK3's stability interval on the negative real axis ends at |h lambda| = 2.5127
    assert h * abs(fastest.real) == pytest.approx(2.5127, abs=1e-3)
    scn = load_scenario()
    scn.simulator = {"integration_scheme": "runge_kutta3"}     # the user's choice, capped
    cfg = scenario_simulator_config(scn, ["dynamic"] * 10, [field] * 10)
    assert cfg.integration_scheme == "runge_kutta3" and cfg.max_step_size == pytest.approx(h)
    scn.simulator = None
    # radau3 (one glider), a kinematic fleet and a user's own max step are left alone
    assert scenario_simulator_config(scn, ["dynamic"], [field]).max_step_size == 10.0
    kin = load_vehicle("comet")
    assert scenario_simulator_config(scn, ["kinematic"] * 3, [kin] * 3).max_step_size == 10.0
    scn.simulator = {"max_step_size": 0.5}
    assert scenario_simulator_config(scn, ["dynamic"] * 10, [field] * 10).max_step_size == 0.5


def test_default_run_writes_og1(default_run):
    """The README's run leaves an OG1.0 file of the glider's own record (its dba): one
    measurement per control cycle, GPS fixes only at the surface, the dives in PHASE, and the
    dead-reckoned track near the simulator's truth."""
    import netCDF4
    from augdrake.io.dba import read_dba
    from augdrake.io.og1 import PHASE_ASCENT, PHASE_DESCENT, PHASE_SURFACING
    _, out = default_run
    files = list((out / "glider1").glob("unit_glider1_*_P.nc"))
    assert len(files) == 1
    _, names, _, data = read_dba(out / "glider1" / "bb_yo.dba")
    with netCDF4.Dataset(files[0]) as nc:
        assert len(nc.dimensions["N_MEASUREMENTS"]) == data.shape[0]
        ph = nc["PHASE"][:]
        assert {PHASE_ASCENT, PHASE_DESCENT, PHASE_SURFACING} <= set(ph.tolist())
        fix = ~np.ma.getmaskarray(nc["TIME_GPS"][:])
        assert fix.sum() >= 2
        assert np.all(np.asarray(nc["DEPTH"][:])[fix] < 1.0)      # fixes only at the surface
        lat, lat_true = nc["LATITUDE"][:], nc["LATITUDE_TRUE"][:]
        ok = ~np.ma.getmaskarray(lat) & ~np.ma.getmaskarray(lat_true)
        assert ok.sum() > 0.9 * len(lat)
        # DR error < 200 m: the tide (~0.1 m/s) is unestimated until the first fix, ~1300 s in
        assert np.max(np.abs(lat[ok] - lat_true[ok])) * 111e3 < 200.0
