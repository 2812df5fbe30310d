"""Range-sensor ping logs of a scenario run, and the mission's c_alt_time on the altimeter.

The runs fly the default scenario's bb_yo.mi (Buzzards Bay, 13-16 m of water over the shipped
Woods Hole DEM) for a few minutes, with a DVL and a multibeam added to the altimeter.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from augdrake.io.dba import read_dba
from augdrake.io.sensor_logs import ALTIMETER_COLUMNS, DVL_COLUMNS, SOUNDING_COLUMNS
from augdrake.io.trajectory import read_trajectory_csv
from augdrake.run import run_scenario
from augdrake.scenario import load_scenario

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def _scenario(tmp_path, *, c_alt_time=None, sensors="altimeter: {period_s: 4.0}",
              duration_s=900):
    """The default scenario's glider and mission with these sensors; ``c_alt_time`` rewrites
    the mission's sensors_in value (a copy of the mission folder)."""
    mission = MISSIONS / "buzzards_bay"
    if c_alt_time is not None:
        copy = tmp_path / "buzzards_bay"
        shutil.copytree(mission, copy)
        mi = copy / "missions" / "bb_yo.mi"
        text = mi.read_text()
        assert "b_arg: c_alt_time(sec)        0" in text
        mi.write_text(text.replace("b_arg: c_alt_time(sec)        0",
                                   f"b_arg: c_alt_time(sec)        {c_alt_time}"))
        mission = copy
    path = tmp_path / "scn.yaml"
    path.write_text(f"""
name: logs
origin: {{lat_deg: 41.545, lon_deg: -70.69}}
start_utc: "2021-04-10T14:52:00Z"
duration_s: {duration_s}
seed: 5
vehicles:
  - name: g1
    vehicle: field
    model: kinematic
    start: {{north_m: 0.0, east_m: 0.0, depth_m: 0.0, heading_deg: 0.0}}
    mission: {{slocum: {{file: {mission / "missions" / "bb_yo.mi"}}}}}
    sensors: {{{sensors}}}
environment:
  current: {{layers: [{{type: uniform, north_mps: 0.05, east_mps: -0.1}}]}}
  bathymetry: {{}}
outputs: {{sample_period_s: 4.0, plots: false, netcdf: false}}
""")
    return load_scenario(path)


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("survey")
    scn = _scenario(tmp, sensors="altimeter: {period_s: 4.0}, dvl: {period_s: 4.0}, "
                                 "multibeam: {period_s: 4.0, beams: 32}")
    res = run_scenario(scn, tmp / "out", progress=False, plots=False)
    return scn, res, tmp / "out"


def test_each_ping_is_one_row_at_its_own_time(survey):
    _, res, out = survey
    pings = 900 // 4             # t = 0, 4, ..., 896: the events at the end time are not run
    alt = read_trajectory_csv(out / "g1" / "altimeter.csv")
    dvl = read_trajectory_csv(out / "g1" / "dvl.csv")
    assert tuple(alt) == ALTIMETER_COLUMNS and tuple(dvl) == DVL_COLUMNS
    for d in (alt, dvl):
        assert len(d["time"]) == pings
        np.testing.assert_array_equal(d["time"], 4.0 * np.arange(pings))
    s = res.summary["vehicles"]["g1"]["sensors"]
    assert s["altimeter"]["pings"] == s["dvl"]["pings"] == s["multibeam"]["pings"] == pings
    # The altimeter log is what the mission saw: every valid row's range is the dba's
    # m_raw_altitude (the held ping; the firmware's rule filters it into m_altitude).
    _, names, _, rows = read_dba(out / "g1" / "bb_yo.dba")
    t_dba = rows[:, names.index("m_present_secs_into_mission")]
    ok = alt["altitude_valid"] > 0.5
    assert ok.sum() > 0.8 * pings
    # the controller at cycle k reads the ping of cycle k - 1
    j = np.searchsorted(t_dba, alt["time"][ok] + 4.0)
    j = j[j < len(t_dba)]
    m_alt = rows[j, names.index("m_raw_altitude")]
    np.testing.assert_allclose(m_alt, alt["altitude_m"][ok][:len(j)], rtol=1e-6)
    assert json.loads((out / "summary.json").read_text())["vehicles"]["g1"]["sensors"] == s


def test_dvl_bottom_track_error_is_the_beam_noise(survey):
    _, res, out = survey
    d = read_trajectory_csv(out / "g1" / "dvl.csv")
    bt = d["mode"] == 1.0
    assert bt.mean() > 0.95                            # 13-16 m of water: always in range
    err = np.array([d["vx_m_s"] - d["true_u_m_s"], d["vy_m_s"] - d["true_v_m_s"],
                    d["vz_m_s"] - d["true_w_m_s"]])[:, bt]
    rms = np.sqrt(np.mean(err ** 2, axis=1))
    # Least squares on 4 Janus beams 30 deg off vertical, sigma 0.005 m/s per beam:
    # sigma / (sqrt(2) sin 30) horizontally, sigma / (2 cos 30) vertically.
    expect = 0.005 * np.array([1 / (math.sqrt(2) * 0.5)] * 2 + [1 / (2 * math.cos(math.pi / 6))])
    np.testing.assert_allclose(rms, expect, rtol=0.25)
    np.testing.assert_allclose(res.summary["vehicles"]["g1"]["sensors"]["dvl"]
                               ["bottom_track_rms_error_m_s"], rms, rtol=1e-6)
    # the altitude is the mean slant range times cos 30 deg
    ranges = np.array([d[f"range_{k}_m"] for k in (1, 2, 3, 4)])[:, bt]
    np.testing.assert_allclose(d["altitude_m"][bt], ranges.mean(axis=0) * math.cos(math.pi / 6),
                               rtol=1e-6)


def test_soundings_lie_on_the_dem_and_in_wgs84(survey):
    scn, res, out = survey
    s = read_trajectory_csv(out / "g1" / "multibeam_soundings.csv")
    assert tuple(s) == SOUNDING_COLUMNS
    assert len(s["time"]) > 100 * 32                   # most beams of most pings return
    assert set(np.unique(s["beam"])) <= set(range(32))
    from augdrake.environment.dem import load_dem
    from augdrake.geo import LocalFrame
    frame = LocalFrame(scn.origin.lat_deg, scn.origin.lon_deg)
    dem = load_dem(scn.environment.bathymetry, frame)
    res_m = s["depth"] - dem.depth_at(s["north"], s["east"])
    assert abs(np.nanmean(res_m)) < 0.02                # unbiased on a real, sloping DEM
    assert np.nanstd(res_m) < 0.1                       # sigma 0.05 m + 0.2 % of ~15-30 m
    mb = res.summary["vehicles"]["g1"]["sensors"]["multibeam"]
    assert mb["soundings"] == len(s["time"])
    assert mb["depth_minus_dem_std_m"] == pytest.approx(float(np.nanstd(res_m)), rel=1e-6)
    lat, lon = frame.to_latlon(s["north"], s["east"])
    np.testing.assert_allclose(s["latitude"], lat, atol=1e-7)
    np.testing.assert_allclose(s["longitude"], lon, atol=1e-7)


@pytest.mark.parametrize("c_alt_time, spacing", [(-1, None), (12, 12.0)])
def test_c_alt_time_spaces_the_pings_or_leaves_them_to_the_firmware(tmp_path, c_alt_time,
                                                                     spacing):
    scn = _scenario(tmp_path, c_alt_time=c_alt_time, duration_s=600)
    res = run_scenario(scn, tmp_path / "out", progress=False, plots=False)
    alt = read_trajectory_csv(tmp_path / "out" / "g1" / "altimeter.csv")
    _, names, _, rows = read_dba(tmp_path / "out" / "g1" / "bb_yo.dba")
    col = {n: rows[:, names.index(n)] for n in ("c_alt_time", "x_alt_time", "m_depth",
                                                "m_present_time")}
    status = rows[:, names.index("m_altimeter_status")]
    assert np.all(col["c_alt_time"] == c_alt_time)
    if spacing is None:
        # -1 (sensors_in's default): the firmware's x_alt_time runs the altimeter in the yo's
        # dives (3 m altitude target) below u_alt_min_depth, off while climbing
        n = res.summary["vehicles"]["g1"]["sensors"]["altimeter"]["pings"]
        assert n == len(alt["time"]) and 20 <= n < 600 // 4 * 0.8
        assert set(np.unique(col["x_alt_time"])) >= {-1.0, 0.0}
        t = col["m_present_time"] - col["m_present_time"][0]
        # each ping obeys the spacing of the controller's cycle at the same instant (Drake runs
        # the controller's unrestricted update before the altimeter's discrete one)
        at = np.searchsorted(t, alt["time"])
        assert np.all(col["x_alt_time"][at[at < len(t)]] >= 0)
        assert np.any(status == 0)
    else:
        np.testing.assert_array_equal(np.diff(alt["time"]), spacing)
        assert len(alt["time"]) == 600 // 12             # t = 0, 12, ..., 588


def test_sensor_logs_can_be_turned_off(tmp_path):
    scn = _scenario(tmp_path, sensors="altimeter: {period_s: 4.0}, dvl: {period_s: 4.0}",
                    duration_s=60)
    scn.outputs.sensor_logs = False
    res = run_scenario(scn, tmp_path / "out", progress=False, plots=False)
    assert not list((tmp_path / "out" / "g1").glob("*.csv"))
    assert "sensors" not in res.summary["vehicles"]["g1"]
    assert (tmp_path / "out" / "g1" / "bb_yo.dba").exists()    # the mission log stays


def test_range_sensors_are_in_the_navigation_suite_also_for_a_yo(tmp_path):
    """The sensors concern is one system per vehicle: the altimeter and the DVL ping inside
    ``<name>/navigation`` (a yo vehicle gets one for them), the multibeam renders in its own."""
    from augdrake.diagrams.mission import build_mission_diagram
    path = tmp_path / "yo.yaml"
    path.write_text("""
name: yo_sensors
origin: {lat_deg: 41.545, lon_deg: -70.69}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 60
vehicles:
  - name: g1
    vehicle: field
    model: kinematic
    start: {north_m: 0.0, east_m: 0.0, depth_m: 3.0, heading_deg: 0.0}
    mission:
      yo:
        dive_to_m: 10.0
        climb_to_m: 3.0
        dive: {battery_position_m: 0.0091, ballast_volume_m3: 1.576e-4}
        climb: {battery_position_m: -0.0095, ballast_volume_m3: -1.576e-4}
    sensors: {altimeter: {period_s: 4.0}, dvl: {period_s: 2.0}, multibeam: {beams: 16}}
environment:
  bathymetry: {}
""")
    diagram, mh = build_mission_diagram(load_scenario(path))
    names = {s.get_name() for s in diagram.GetSystems()}
    assert {"g1/navigation", "g1/multibeam"} <= names
    assert not names & {"g1/altimeter", "g1/dvl"}
    h = mh.vehicles["g1"]
    suite = h.navigation.systems["suite"]
    assert h.sensors["altimeter"] is suite.altimeter and h.sensors["dvl"] is suite.dvl
    from pydrake.systems.analysis import Simulator
    sim = Simulator(diagram)
    mh.install(sim)
    sim.AdvanceTo(8.5)
    ctx = suite.GetMyContextFromRoot(sim.get_context())
    reading = suite.GetOutputPort("altimeter_reading").Eval(ctx)
    assert reading[1] == 1.0 and reading[2] == 8.0 and 5.0 < reading[0] < 20.0
    assert suite.GetOutputPort("dvl_mode").Eval(ctx)[0] == 1.0        # bottom track
    assert suite.altimeter.renders + suite.altimeter.skips == 3        # pings at 0, 4, 8 s
