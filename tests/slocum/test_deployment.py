"""A deployment's own settings and state: the vehicle file's Slocum limits under autoexec.mi and
the mission, the stored current estimate and surfacing clock at launch, and the summary's
surfacing/abort counts of a short flown mission."""

import json
import math
import textwrap
from pathlib import Path

import pytest

from augdrake.run import behavior_log_counts, run_scenario
from augdrake.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]

ABEND = """behavior: abend
    b_arg: overtime(s)          {overtime}
    b_arg: samedepth_for(sec)   -1
    b_arg: stalled_for(sec)     -1
"""

YO = """behavior: yo
    b_arg: start_when(enum)      0
    b_arg: d_target_depth(m)    {deep}
    b_arg: c_target_depth(m)     4
    b_arg: d_use_pitch(enum)     3
    b_arg: d_pitch_value(X)     -0.4538
    b_arg: c_use_pitch(enum)     3
    b_arg: c_pitch_value(X)      0.4538
    b_arg: num_half_cycles_to_do(nodim) -1
    b_arg: end_action(enum)      2
"""

HEADING = """behavior: set_heading
    b_arg: use_heading(enum)     1
    b_arg: heading_value(X)      0.0
    b_arg: start_when(enum)      0
"""


def card(tmp_path, mi_text, autoexec=None, name="t.mi"):
    """A flight card (missions/, mafiles/, config/) holding one mission."""
    for d in ("missions", "mafiles", "config"):
        (tmp_path / d).mkdir(parents=True, exist_ok=True)
    if autoexec is not None:
        (tmp_path / "config" / "autoexec.mi").write_text(autoexec)
    p = tmp_path / "missions" / name
    p.write_text(mi_text)
    return p


def scenario(tmp_path, mi_path, *, duration_s=1200, vehicle="comet", extra_vehicle="",
             current=(0.0, 0.0, 0.0)):
    text = textwrap.dedent(f"""\
        name: deployment_test
        origin: {{lat_deg: 54.75, lon_deg: 15.10}}
        start_utc: "2016-06-23T17:51:00Z"
        duration_s: {duration_s}
        seed: 3
        vehicles:
          - name: g
            vehicle: {vehicle}
            mission:
              slocum:
                file: {mi_path}
        """) + textwrap.indent(textwrap.dedent(extra_vehicle), "    ") + textwrap.dedent(f"""\
        environment:
          current_ned_m_s: [{current[0]}, {current[1]}, {current[2]}]
          water_density_kg_m3: 1004.0     # comet's calibration water (Bornholm Basin)
        outputs: {{sample_period_s: 10.0, plots: false, netcdf: false, sensor_logs: false}}
        """)
    p = tmp_path / "scn.yaml"
    p.write_text(text)
    return load_scenario(p)


# ------------------------------------------------------------------ summary counts

def test_summary_counts_each_surfacing_and_each_abort_once(tmp_path):
    """Two timed surfacings (start_when 6 every 240 s underwater, end_action 2) and then the
    abend overtime abort at 1000 s: the summary says 2 surfacings and 1 abort, as the log shows."""
    mi = card(tmp_path, ABEND.format(overtime=1000) + """
behavior: surface
    b_arg: start_when(enum)      6
    b_arg: when_secs(sec)      240
    b_arg: end_action(enum)      2
    b_arg: gps_wait_time(s)    120
    b_arg: sensor_input_wait_time(sec) 10
    b_arg: gps_postfix_wait_time(sec) 20
""" + YO.format(deep=15) + HEADING)
    res = run_scenario(scenario(tmp_path, mi, duration_s=2400), tmp_path / "out",
                       progress=False, plots=False)
    v = res.summary["vehicles"]["g"]
    log = (tmp_path / "out" / "g" / "t.log").read_text().splitlines()
    ups = [ln for ln in log if "SUBSTATE 1 -> 2" in ln]
    assert len(ups) == 2
    assert v["surfacings"] == 2
    assert sum(" ABORT 8 MS_ABORT_OVERTIME" in ln for ln in log) == 1
    assert any("MISSION ENDED status 8" in ln for ln in log)
    assert v["aborts"] == 1 and v["abort_code"] == 8
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["vehicles"]["g"][
        "surfacings"] == 2
    # the surfacing flags of the same run (masterdata m_surfacing, m_surface_depth_reached,
    # x_in_gliderdos), as a backseat listing them in extctl.ini would read them
    import numpy as np
    from augdrake.io.dba import read_dba
    _, names, _, data = read_dba(tmp_path / "out" / "g" / "t.dba")
    col = {k: data[:, i] for i, k in enumerate(names)}
    sub, depth = col["x_surface_substate"], col["m_depth"]
    assert np.array_equal(col["m_surfacing"][sub > 0] == 1, sub[sub > 0] == 1)
    assert np.all(col["m_surface_depth_reached"][sub >= 2] == 1)
    assert np.all(col["m_surface_depth_reached"][(sub == 0) & (depth > 3.0)] == 0)
    in_progress = col["x_mission_status"] == 0
    assert col["m_surfacing"][col["m_present_secs_into_mission"] > 1004][:-1].min() == 1
    assert np.all(col["x_in_gliderdos"][:-1] == 0) and col["x_in_gliderdos"][-1] == 1
    assert in_progress[:-1].all() and col["x_mission_status"][-1] == 8


def test_behavior_log_counts_a_climb_that_sank_back_as_one_surfacing():
    """... and a surface that re-arms at the surface and starts again as none."""
    lines = ["1.0 10.0 behavior surface_1: STATE Waiting for Activation -> Active",
             "2.0 20.0 behavior surface_1: SUBSTATE 1 -> 2",
             "3.0 30.0 behavior surface_1: sank to 3.5 m at the surface, climbing again",
             "3.0 30.0 behavior surface_1: SUBSTATE 2 -> 1",
             "4.0 40.0 behavior surface_1: SUBSTATE 1 -> 2",
             "5.0 50.0 behavior surface_1: STATE Active -> Waiting for Activation",
             "6.0 60.0 behavior surface_1: SUBSTATE 1 -> 2",
             "6.5 65.0 behavior surface_1: STATE Active -> Waiting for Activation",
             "6.5 65.0 behavior surface_1: start condition still true: surfacing again",
             "6.5 65.0 behavior surface_1: STATE Waiting for Activation -> Active",
             "6.5 65.0 behavior surface_1: SUBSTATE 1 -> 2",
             "7.0 70.0 ABORT 7 MS_ABORT_OVERDEPTH: depth 31.0 m > 30 m (at depth 31.0 m)",
             "8.0 80.0 MISSION ENDED status 7 MS_ABORT_OVERDEPTH: abort sequence reached the "
             "surface"]
    assert behavior_log_counts(lines) == dict(waypoints_reached=0, surfacings=2, aborts=1)


# ------------------------------------------------------------------ the vehicle's settings

from augdrake.errors import InputError  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.mission import load_mission  # noqa: E402
from augdrake.vehicles.params import load_vehicle  # noqa: E402


def test_a_40_m_shelf_mission_flies_without_the_masterdata_30_m_overdepth_abort(tmp_path):
    """No autoexec.mi: before, f_max_working_depth fell to masterdata's 30 m and the abend
    (overdepth 10000, clipped to it) aborted the 40 m yo at 30 m. The comet vehicle file is a
    shallow glider: 200 m."""
    mi = card(tmp_path, ABEND.format(overtime=-1) + YO.format(deep=40) + HEADING)
    res = run_scenario(scenario(tmp_path, mi, duration_s=900), tmp_path / "out",
                       progress=False, plots=False)
    v = res.summary["vehicles"]["g"]
    assert v["abort_code"] is None and v["aborts"] == 0
    assert 39.0 < v["max_depth_m"] < 44.0
    assert v["inflections"] >= 2


def _engine(tmp_path, mi_sensors="", autoexec=None, vehicle=None, masterdata=None):
    mi = card(tmp_path, mi_sensors + ABEND.format(overtime=-1) + YO.format(deep=40) + HEADING,
              autoexec=autoexec)
    md = None
    if masterdata is not None:
        md = tmp_path / "masterdata"
        md.write_text(masterdata)
    m = load_mission(mi, masterdata=md)
    return SlocumEngine(m, vehicle_sensors=vehicle)


def test_settings_precedence_masterdata_vehicle_autoexec_mission(tmp_path):
    comet = load_vehicle("comet").slocum_sensors()
    assert comet["f_max_working_depth"] == 200.0 and comet["f_crush_depth"] == 225.0
    # the battery limit is the hardware's: +-0.0254 m = 1 in travel, 0.95 in after the dead zone
    assert comet["f_battpos_safety_max"] == 1.0
    md = "sensor: f_max_working_depth(m) 30.0\nsensor: f_crush_depth(m) 225.0\n"
    e = _engine(tmp_path / "a", vehicle=comet, masterdata=md)
    assert e.s["f_max_working_depth"] == 200.0          # vehicle file > masterdata
    assert e.s["x_battpos_max"] == pytest.approx(0.95)
    e = _engine(tmp_path / "b", vehicle=comet, masterdata=md,
                autoexec="sensor: f_max_working_depth(m) 100\n")
    assert e.s["f_max_working_depth"] == 100.0          # autoexec.mi > vehicle file
    assert e.s["f_crush_depth"] == 225.0
    e = _engine(tmp_path / "c", "sensor: f_max_working_depth(m) 50\n", vehicle=comet,
                autoexec="sensor: f_max_working_depth(m) 100\n")
    assert e.s["f_max_working_depth"] == 50.0           # the mission > autoexec.mi
    assert _engine(tmp_path / "d").s["f_max_working_depth"] == 30.0   # nothing: masterdata's


def test_vehicle_file_slocum_section_per_class_and_bad_names(tmp_path):
    text = (REPO / "augdrake" / "vehicles" / "data" / "comet.yaml").read_text()
    p = tmp_path / "deep.yaml"
    p.write_text(text + "slocum:\n  glider_class: deep\n  sensors:\n"
                 "    f_max_working_depth: 950\n    u_reqd_depth_at_surface: 4\n")
    s = load_vehicle(p).slocum_sensors()
    assert s["f_max_working_depth"] == 950.0 and s["f_crush_depth"] == 1200.0
    assert s["u_reqd_depth_at_surface"] == 4.0
    p.write_text(text + "slocum:\n  sensors:\n    m_depth: 3\n")
    with pytest.raises(InputError) as e:
        load_vehicle(p)
    assert e.value.file == str(p) and "slocum.sensors.m_depth" in e.value.one_line()
    assert "not a glider setting" in e.value.one_line()


# ------------------------------------------------------------------ the state at launch

GOTO_NORTH = """behavior: goto_wpt
    b_arg: start_when(enum)      0
    b_arg: stop_when(enum)       7
    b_arg: when_wpt_dist(m)     10
    b_arg: wpt_units(enum)       0
    b_arg: wpt_x(X)              0
    b_arg: wpt_y(X)           3000
"""


def _first_cycles(out, n=3):
    from augdrake.io.dba import read_dba
    _, names, _, data = read_dba(next((out / "g").glob("*.dba")))
    col = {k: data[:n, i] for i, k in enumerate(names)}
    return col


def _crab_deg(vx, vy, speed=0.25):
    """Spec 15.4: toward a waypoint due (magnetic) north, b_perp = (1, 0)."""
    return math.degrees(math.asin(-vx / speed)) % 360.0


@pytest.mark.parametrize("how", ["mission", "scenario"])
def test_stored_current_estimate_steers_from_the_first_cycle(tmp_path, how):
    """m_water_vx 0.1 m/s (east) toward a waypoint due north: the crab angle asin(-0.1/0.25)
    = -23.6 deg from the first cycle (c_heading 336.4), and the DR adds it (the estimate was
    silently reset to 0 before and the glider headed 0 deg)."""
    lines = "sensor: m_water_vx(m/s) 0.1\nsensor: m_water_vy(m/s) -0.05\n"
    state = "slocum_state: {m_water_vx: 0.1, m_water_vy: -0.05}\n"
    mi = card(tmp_path, (lines if how == "mission" else "") + ABEND.format(overtime=-1)
              + GOTO_NORTH + YO.format(deep=20))
    res = run_scenario(scenario(tmp_path, mi, duration_s=60,
                                extra_vehicle=state if how == "scenario" else ""),
                       tmp_path / "out", progress=False, plots=False)
    assert res.summary["error"] is None
    col = _first_cycles(tmp_path / "out")
    assert col["m_water_vx"][0] == pytest.approx(0.1)
    assert col["m_water_vy"][0] == pytest.approx(-0.05)
    want = _crab_deg(0.1, -0.05)
    assert want == pytest.approx(336.42, abs=0.01)
    assert math.degrees(col["c_heading"][0]) == pytest.approx(want, abs=0.01)


def test_mission_line_beats_the_stored_estimate_and_zero_stays_zero(tmp_path):
    mi = card(tmp_path, "sensor: m_water_vx(m/s) -0.05\n" + ABEND.format(overtime=-1)
              + GOTO_NORTH + YO.format(deep=20))
    res = run_scenario(scenario(tmp_path, mi, duration_s=20, extra_vehicle=(
        "slocum_state: {m_water_vx: 0.1, m_water_vy: 0.02}\n")), tmp_path / "out",
        progress=False, plots=False)
    assert res.summary["error"] is None
    col = _first_cycles(tmp_path / "out")
    assert col["m_water_vx"][0] == pytest.approx(-0.05)      # the mission's line
    assert col["m_water_vy"][0] == pytest.approx(0.02)       # the stored record
    assert math.degrees(col["c_heading"][0]) == pytest.approx(_crab_deg(-0.05, 0.0),
                                                              abs=0.01)


def test_time_since_surface_resumes_the_surfacing_timers(tmp_path):
    """A surface every 600 s underwater (start_when 6) and a no-comms surface after 900 s
    (start_when 12): launched 450 s after the last surfacing, the first fires at 150 s, not
    600 s; the comms clock is 450 s old at launch."""
    mi = card(tmp_path, ABEND.format(overtime=-1) + """
behavior: surface
    b_arg: start_when(enum)      6
    b_arg: when_secs(sec)      600
    b_arg: end_action(enum)      2
""" + YO.format(deep=20) + HEADING)
    for state, want in ((None, 600.0), (450.0, 152.0)):
        extra = f"slocum_state: {{time_since_surface_s: {state}}}\n" if state else ""
        out = tmp_path / f"out{state}"
        run_scenario(scenario(tmp_path, mi, duration_s=700, extra_vehicle=extra), out,
                     progress=False, plots=False)
        log = (out / "g" / "t.log").read_text().splitlines()
        t_first = next(float(ln.split()[1]) for ln in log
                       if "surface_2: STATE Waiting for Activation -> Active" in ln)
        assert t_first == pytest.approx(want, abs=4.0)
        col = _first_cycles(out, 1)
        assert col["m_present_time"][0] - col["m_comms_tickle_timestamp"][0] == \
            pytest.approx(state or 0.0)


# ------------------------------------------------------------------ the surface posture

SURFACE_EVERY_240 = """
behavior: surface
    b_arg: start_when(enum)      6
    b_arg: when_secs(sec)      240
    b_arg: end_action(enum)      2
    b_arg: gps_wait_time(s)    120
    b_arg: sensor_input_wait_time(sec) 60
    b_arg: gps_postfix_wait_time(sec) 60
"""


def test_at_the_surface_the_battery_forward_puts_the_nose_down(tmp_path, shared_data):
    """Battery forward = nose down (spec 12.2, glider-model.md). The comet's battery travels
    +-1 in; the firmware's limit was masterdata's 0.45 in, where the full buoyant pump in the
    nose still held it +9 deg nose up. With the vehicle's own limit (0.95 in) it lies nose
    down as the real comet did at the surface (comet-2016-174: median -7.5 deg, battery
    1.43 in, pump +230 cc)."""
    import numpy as np
    import pandas as pd
    from augdrake.io.dba import read_dba
    mi = card(tmp_path, ABEND.format(overtime=-1) + SURFACE_EVERY_240 + YO.format(deep=15)
              + HEADING)
    run_scenario(scenario(tmp_path, mi, duration_s=600), tmp_path / "out", progress=False,
                 plots=False)
    _, names, _, data = read_dba(tmp_path / "out" / "g" / "t.dba")
    col = {k: data[:, i] for i, k in enumerate(names)}
    at = (col["x_surface_substate"] >= 3) & (col["x_surface_substate"] <= 5)
    assert at.sum() > 20
    assert np.allclose(col["c_battpos"][at], 0.95)
    pitch = np.degrees(np.median(col["m_pitch"][at]))
    assert -12.0 < pitch < -4.0
    real = pd.read_csv(shared_data / "flight" / "comet-2016-174_eng.csv",
                       usecols=["m_depth", "m_pitch"]).ffill()
    real_pitch = np.degrees(np.median(real["m_pitch"][real["m_depth"] < 0.7]))
    assert real_pitch == pytest.approx(-7.5, abs=0.5)
    assert pitch == pytest.approx(real_pitch, abs=4.0)


def test_the_battery_goes_forward_once_the_pump_is_up(tmp_path):
    """A surface that starts within u_reqd_depth_at_surface just after a dive inflection
    (pump still heavy): the climb pitch holds the battery aft until the pump is at its
    maximum, then the battery goes forward; the glider does not dive again ("sank back")."""
    import sys
    sys.path.insert(0, str(Path(__file__).parent))
    from glider_plant import CrudePlant
    mi = card(tmp_path, ABEND.format(overtime=-1) + """
behavior: surface
    b_arg: start_when(enum)      0
    b_arg: end_action(enum)      0
    b_arg: c_use_pitch(enum)     3
    b_arg: c_pitch_value(X)      0.4538
""" + HEADING)
    eng = SlocumEngine(load_mission(mi), vehicle_sensors=load_vehicle("comet").slocum_sensors())
    plant = CrudePlant(54.75, 15.10, water_depth=40.0)
    plant.depth, plant.pump = 1.0, -226.0            # at the top of a yo, heavy
    rows, events, t = [], [], 0.0
    while t < 120.0:
        cmds = eng.step(t, plant.sensors())
        events += [e for _, e in eng.events]
        rows.append((t, plant.pump, cmds["c_battpos"], plant.depth))
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        t += eng.cycle_time
    up = next(k for k, r in enumerate(rows) if r[1] >= eng.pump_max - 10.0)
    assert up > 2                                    # 40 cc/s: ~11 s to go 452 cc
    assert all(r[2] < 0 for r in rows[:up])          # aft: nose up (servo toward +26 deg)
    assert all(r[2] == pytest.approx(0.95) for r in rows[up + 1:])
    assert max(r[3] for r in rows) < 1.5             # heavy for ~11 s, then up again
    assert not any("sank" in e for e in events)


# ------------------------------------------------------------------ the surface dialog

SHELF = ABEND.format(overtime=-1) + """
behavior: surface
    b_arg: start_when(enum)      {start_when}
    b_arg: when_secs(sec)      300
    b_arg: end_action(enum)      1
    b_arg: gps_wait_time(s)    120
    b_arg: keystroke_wait_time(sec) 60
behavior: set_heading
    b_arg: use_heading(enum)     1
    b_arg: heading_value(X)      0.0
    b_arg: start_when(enum)      0
behavior: yo
    b_arg: start_when(enum)      2
    b_arg: d_target_depth(m)    30
    b_arg: c_target_depth(m)     4
    b_arg: num_half_cycles_to_do(nodim) {halves}
    b_arg: end_action(enum)      {yo_end}
behavior: prepare_to_dive
    b_arg: start_when(enum)      0
    b_arg: wait_time(s)        120
behavior: sensors_in
"""


def _fly_shelf(tmp_path, **kw):
    from augdrake.io.dba import read_dba
    mi = card(tmp_path, SHELF.format(**kw))
    res = run_scenario(scenario(tmp_path, mi, duration_s=1500), tmp_path / "out",
                       progress=False, plots=False)
    log = (tmp_path / "out" / "g" / "t.log").read_text()
    _, names, _, data = read_dba(tmp_path / "out" / "g" / "t.dba")
    return res.summary["vehicles"]["g"], log, {k: data[:, i] for i, k in enumerate(names)}


def test_dialog_timeout_over_a_finished_yo_surfaces_again_instead_of_pitch_idle(tmp_path):
    """Stock surfac03.ma (start_when 2, end_action 1) over a yo that has finished (one yo,
    end_action 0): the dialog times out after keystroke_wait_time 60 s and the surface
    resumes (spec 10.2). Before, the pitch channel was idle at the end of that cycle and the
    mission aborted at once with MS_ABORT_PITCH_IS_IDLE (3); now the surface, whose start
    condition still holds, calls again from the surface."""
    import numpy as np
    v, log, col = _fly_shelf(tmp_path, start_when=2, halves=2, yo_end=0)
    assert v["abort_code"] is None and v["aborts"] == 0 and v["mission_status"] == "running"
    assert "MS_ABORT_PITCH_IS_IDLE" not in log
    assert log.count("SUBSTATE 5 -> 7") >= 2                     # two dialogs ...
    assert log.count("SUBSTATE 7 -> 10") >= 2                    # ... both timed out
    assert "start condition still true: surfacing again" in log
    t = col["m_present_secs_into_mission"]
    t_done = next(float(ln.split()[1]) for ln in log.splitlines()
                  if "yo_4: STATE Active -> Complete" in ln)
    assert np.max(col["m_depth"][t > t_done + 30.0]) < 2.0         # it stays at the surface
    assert v["surfacings"] == 1                                    # ... after one surfacing


def test_dialog_timeout_resumes_the_yo(tmp_path):
    """A surface every 300 s (start_when 6, end_action 1) over a looping yo: after the dialog
    times out the yo dives again to its 30 m target."""
    import numpy as np
    v, log, col = _fly_shelf(tmp_path, start_when=6, halves=-1, yo_end=2)
    assert v["abort_code"] is None
    t_resume = next(float(ln.split()[1]) for ln in log.splitlines()
                    if "surface_2: STATE Active -> Waiting for Activation" in ln)
    t = col["m_present_secs_into_mission"]
    assert np.max(col["m_depth"][t > t_resume]) > 28.0


# ------------------------------------------------------------------ hybrid flight

HYBRID_YO = """sensor: u_mission_param_a(X) -0.4538
sensor: u_mission_param_b(X)  0.4538
""" + ABEND.format(overtime=-1) + HEADING + """behavior: yo
    b_arg: start_when(enum)      0
    b_arg: d_target_depth(m)    18
    b_arg: c_target_depth(m)     4
    b_arg: d_use_pitch(enum)     3
    b_arg: d_pitch_value(X)     {dp}
    b_arg: c_use_pitch(enum)     3
    b_arg: c_pitch_value(X)     {cp}
    b_arg: num_half_cycles_to_do(nodim) -1
    b_arg: end_action(enum)      2
    b_arg: d_use_thruster(enum)  {mode}
    b_arg: d_thruster_value(X)   {dv}
    b_arg: c_use_thruster(enum)  {mode}
    b_arg: c_thruster_value(X)   {cv}
"""


@pytest.mark.parametrize("mode,dv,cv", [(2, 50, 50), (3, 0.3, -0.3), (4, 6, 6)])
def test_pitch_given_as_mission_param_references_flies_the_thruster_like_literals(
        tmp_path, mode, dv, cv):
    """Issue 21's report: d_/c_pitch_value as u_mission_param references with a thruster
    mode froze the battery (climb +11 deg) and never ran the thruster. Flown here with the
    references and with the same numbers as literals: the same commands every cycle, the
    climbs reach the 26 deg servo target and the thruster runs (not reproduced in augdrake:
    both fly alike)."""
    import sys
    import numpy as np
    sys.path.insert(0, str(Path(__file__).parent))
    from glider_plant import CrudePlant, fly
    runs = {}
    for how, dp, cp in (("ref", 1000000, 1000001), ("literal", -0.4538, 0.4538)):
        mi = card(tmp_path / how, HYBRID_YO.format(dp=dp, cp=cp, mode=mode, dv=dv, cv=cv))
        eng = SlocumEngine(load_mission(mi, profile="bsd"))
        plant = CrudePlant(54.75, 15.10, water_depth=40.0)
        plant.thruster_w_per_pct = 0.2
        _, rows = fly(eng, plant, 1500, record=["c_battpos", "m_pitch", "c_thruster_on",
                                                "c_pitch"])
        runs[how] = rows
    assert runs["ref"] == runs["literal"]
    r = runs["ref"]
    climb = np.array([x["m_pitch"] for x in r if x["c_pitch"] > 0])
    assert np.degrees(np.percentile(climb, 90)) == pytest.approx(26.0, abs=2.0)
    assert max(x["c_thruster_on"] for x in r) > 0.0


def test_a_reference_nothing_has_set_is_reported_when_the_behavior_starts(tmp_path):
    """The likely cause of the report: references to u_mission_param values the backseat
    never delivered fly as 0; the climb then servos to 0 deg with the battery at its forward
    limit. The mission log says so when the yo starts; a put (extctl $SW) counts as set."""
    text = HYBRID_YO.format(dp=1000000, cp=1000001, mode=4, dv=6, cv=6)
    mi = card(tmp_path / "unset", text.split("\n", 2)[2])       # no sensor lines
    eng = SlocumEngine(load_mission(mi, profile="bsd"))
    eng.put("u_mission_param_a", -0.4538)
    eng.step(0.0, {"m_depth": 0.0})
    ev = [e for _, e in eng.events]
    assert "unset reference: yo_3 c_pitch_value reads u_mission_param_b, which nothing has " \
           "set yet: flown as 0" in ev
    assert not any("d_pitch_value reads" in e for e in ev)
    mi = card(tmp_path / "set", text)
    eng = SlocumEngine(load_mission(mi, profile="bsd"))
    eng.step(0.0, {"m_depth": 0.0})
    assert not any("nothing has set" in e for _, e in eng.events)
