"""The Slocum engine flown in closed loop around a crude kinematic glider (glider_plant.py):
stock mission end to end, arbitration consequences, abort paths, autopilots, SI boundary."""

import copy
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from glider_plant import CrudePlant, fly, turning_points  # noqa: E402

from augdrake.io.dba import read_dba  # noqa: E402
from augdrake.slocum import engine as E  # noqa: E402
from augdrake.slocum.engine import SlocumEngine, actuator_commands, sensors_from_status  # noqa
from augdrake.slocum.mission import ddmm_to_deg, load_mission  # noqa: E402
from augdrake.slocum.mlog import MissionLog  # noqa: E402
from augdrake.status import STATUS_INDEX, STATUS_SIZE  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
WH = REPO / "missions" / "woods_hole"
LAT0, LON0 = 41.52, -70.68


def wh_card(tmp_path, mi_text, profile="twr-10.5"):
    """A flight card with the Woods Hole mafiles/config and our own .mi."""
    for d in ("mafiles", "config"):
        shutil.copytree(WH / d, tmp_path / d)
    (tmp_path / "missions").mkdir()
    p = tmp_path / "missions" / "t.mi"
    p.write_text(mi_text)
    return load_mission(p, profile=profile)


@pytest.fixture(scope="module")
def stock_run(tmp_path_factory):
    m = load_mission(WH / "missions" / "wh_yo.mi")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, water_depth=20.0, magvar=m.sensor("m_gps_mag_var"))
    out = tmp_path_factory.mktemp("log")
    log = None
    events, hits = [], []
    t = 0.0
    while t < 30000:
        cmds = eng.step(t, plant.sensors())
        if log is None:
            log = MissionLog(out, eng)
        log.record(eng)
        events.extend(eng.events)
        if eng.s["x_hit_a_waypoint"]:
            hits.append((t, plant.latlon()))
        if not eng.running:
            break
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        t += eng.cycle_time
    log.close()
    tags, names, units, data = read_dba(out / "wh_yo.dba")
    col = {n: data[:, i] for i, n in enumerate(names)}
    return m, eng, events, hits, col, (out / "wh_yo.log").read_text()


def test_stock_mission_ends_normally_with_the_end_of_list_surface(stock_run):
    m, eng, events, hits, col, logtext = stock_run
    assert eng.result == E.MS_COMPLETED_NORMALLY
    assert col["x_mission_status"][-1] == -1
    assert "behavior surface_2: STATE Active -> Mission Complete" in logtext
    # the end-of-list surface fired only after goto_list completed
    t_done = next(t for t, e in events if e == "behavior goto_list_6: STATE Active -> Complete")
    t_s2 = next(t for t, e in events
                if e == "behavior surface_2: STATE Waiting for Activation -> Active")
    assert t_s2 >= t_done


def test_stock_mission_yos_between_target_depths(stock_run):
    m, eng, events, hits, col, _ = stock_run
    tp = turning_points(col["m_depth"])
    surf = col["x_surface_active"] > 0
    # turns not caused by a surfacing (a timed surface may interrupt a dive)
    bottoms = [d for k, i, d in tp if k == "bottom" and not surf[i:i + 3].any()]
    tops = [d for k, i, d in tp if k == "top" and d > 0.5 and not surf[i:i + 3].any()]
    assert len(bottoms) > 60 and len([1 for k, i, d in tp if k == "bottom"]) < len(bottoms) + 8
    # d_target_depth 15 m: one 4 s cycle of 0.2 m/s overshoot at most (plus the turn)
    assert min(bottoms) >= 15.0 and max(bottoms) <= 16.5
    # c_target_depth 3 m
    assert min(tops) >= 1.5 and max(tops) <= 3.0
    assert col["m_depth"].max() < 20.0 - 0.3 + 1e-9
    yo_d = [float(e.split("at ")[1].split(" m")[0]) for _, e in events
            if "inflection at" in e and "dive half" in e]
    yo_c = [float(e.split("at ")[1].split(" m")[0]) for _, e in events
            if "inflection at" in e and "climb half" in e]
    assert min(yo_d) >= 15.0 and max(yo_c) <= 3.0
    infl = [e for _, e in events if "inflection at" in e]
    assert len(infl) >= 2 * len(bottoms) - 4


def test_stock_mission_reaches_each_waypoint_and_surfaces_there(stock_run):
    m, eng, events, hits, col, _ = stock_run
    wpts = m.behaviors[5].waypoints
    assert len(hits) == 3
    from augdrake.geo import distance_m
    for (t, (lat, lon)), w in zip(hits, wpts):
        assert distance_m(lat, lon, w.lat_deg, w.lon_deg) < 50.0 + 1.0
    reached = [e for _, e in events if "reached waypoint" in e]
    assert [r.split("reached waypoint ")[1][0] for r in reached] == ["0", "1", "2"]
    for t, _ in hits:
        start = [tt for tt, e in events
                 if e == "behavior surface_3: STATE Waiting for Activation -> Active"]
        assert t in start


def test_stock_mission_surfaces_on_schedule_and_gets_gps(stock_run):
    m, eng, events, hits, col, _ = stock_run
    starts = [t for t, e in events if e.endswith("surface_4: STATE Waiting for Activation -> "
                                                 "Active")]
    ends_any = sorted(t for t, e in events if "surface_" in e and "STATE Active ->" in e)
    assert len(starts) >= 4
    for t in starts:
        prev_end = max([0.0] + [e for e in ends_any if e < t])
        # 30 min of underwater time since the previous surfacing, to the cycle
        assert 1800.0 <= t - prev_end < 1800.0 + 4.0 + 1e-9
    # every surfacing reaches the top and gets a GPS fix while the surface behavior is active
    active = col["x_surface_active"] > 0
    edges = np.flatnonzero(np.diff(active.astype(int)))
    spans = list(zip(edges[::2] + 1, edges[1::2] + 1))
    n_starts = len([e for _, e in events if "surface_" in e and "Waiting for Activation -> "
                    "Active" in e])
    assert n_starts >= 9 and len(spans) >= n_starts - 2   # back-to-back surfacings merge
    for a, b in spans:
        assert col["m_depth"][a:b].min() < 0.3
        assert (col["m_gps_status"][a:b] == 0).any()


def test_pitch_servo_holds_commanded_pitch(stock_run):
    m, eng, events, hits, col, _ = stock_run
    diving = (col["cc_final_depth_state_mode"] == E.DS_DIVING) & (col["x_inflecting"] == 0) \
        & (col["m_depth"] > 6) & (col["m_depth"] < 14)
    err = col["m_pitch"][diving] - (-0.4538)
    assert diving.sum() > 100
    assert np.percentile(np.abs(err), 95) <= 0.0524 + 0.02


def test_log_round_trip_units_and_header(stock_run, tmp_path):
    from augdrake.io.dba import DbaWriter
    p = tmp_path / "x.dba"
    with DbaWriter(p, ["m_present_time", "m_depth", "x_inflecting"],
                   ["timestamp", "m", "bool"]) as w:
        w.write_row([1767225600.123456, 12.3456789, 1.0])
        w.write_row([1767225604.0, float("nan"), 0.0])
    tags, names, units, data = read_dba(p)
    assert tags["sensors_per_cycle"] == "3" and units == ["timestamp", "m", "bool"]
    assert data[0, 0] == pytest.approx(1767225600.123456, abs=1e-5) and data[0, 1] == pytest.approx(12.34568, rel=1e-7)
    assert math.isnan(data[1, 1])
    m, eng, events, hits, col, _ = stock_run
    assert np.all(np.diff(col["m_present_time"]) == 4.0)


# ------------------------------------------------------------------ arbitration (spec 9.3)

def test_yo_waits_for_prepare_to_dive_and_surface_fires_when_yo_finishes(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
    b_arg: overdepth(m) 30
behavior: surface
    b_arg: start_when(enum) 2       # pitch idle: fires when the yo below finishes
    b_arg: end_action(enum) 0
    b_arg: gps_wait_time(s) 120
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1.0
behavior: yo
    b_arg: num_half_cycles_to_do(nodim) 2
    b_arg: d_target_depth(m) 15
    b_arg: d_bpump_value(X) -226
    b_arg: c_bpump_value(X) 226
    b_arg: end_action(enum) 2
behavior: prepare_to_dive
    b_arg: wait_time(s) 40
behavior: sensors_in
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    events, _ = fly(eng, plant, 3000)
    t = {e: tt for tt, e in reversed(events)}
    t_ptd = t["behavior prepare_to_dive_5: STATE Active -> Complete"]
    t_yo = t["behavior yo_4: STATE Waiting for Activation -> Active"]
    assert t_ptd == t_yo                   # same sweep: pitch idle once ptd has completed
    ends = [tt for tt, e in events if e == "behavior yo_4: STATE Active -> Waiting for "
            "Activation"]
    t_surf = t["behavior surface_2: STATE Waiting for Activation -> Active"]
    assert ends and t_surf == ends[0]      # the cycle the yo finished
    assert eng.result == E.MS_COMPLETED_NORMALLY


def test_lower_behavior_keeps_running_under_an_active_surface(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
behavior: surface
    b_arg: start_when(enum) 9
    b_arg: when_secs(sec) 300
    b_arg: end_action(enum) 0
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1.0
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    events, _ = fly(eng, plant, 3000)
    t_surf = next(t for t, e in events if e.startswith("behavior surface_2: STATE Waiting"))
    assert t_surf == 300.0
    # the yo below is still Active (stepped, overridden) while the surface climbs
    assert eng.behaviors[3].state == E.ACTIVE
    assert eng.result == E.MS_COMPLETED_NORMALLY


def test_idle_stack_aborts_without_prepare_to_dive(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
behavior: set_heading
    b_arg: use_heading(enum) 4
    b_arg: heading_value(X) 0
behavior: sensors_in
""")
    eng = SlocumEngine(m)
    eng.step(0.0, CrudePlant(LAT0, LON0).sensors())
    assert eng.abort_code == E.MS_ABORT_PITCH_IS_IDLE
    assert eng.result == E.MS_ABORT_PITCH_IS_IDLE           # at the surface: ends at once


def test_only_one_surface_active_at_a_time(stock_run):
    m, eng, events, hits, col, _ = stock_run
    active = 0
    for _, e in events:
        if "surface_" in e and "-> Active" in e:
            active += 1
            assert active == 1
        elif "surface_" in e and "STATE Active ->" in e:
            active -= 1


# ------------------------------------------------------------------ aborts (spec 13)

def _abort_run(tmp_path, abend_args, *, water=20.0, stuck_after=None, t_end=6000):
    m = wh_card(tmp_path, f"""behavior: abend
{abend_args}
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1.0
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, water_depth=water)
    plant.stuck_after = stuck_after
    events, rows = fly(eng, plant, t_end, record=["m_depth", "c_battpos", "c_ballast_pumped",
                                                  "c_fin", "x_mission_status"])
    return eng, plant, events, rows


def test_abort_overdepth_runs_the_abort_sequence_to_the_surface(tmp_path):
    eng, plant, events, rows = _abort_run(tmp_path, "    b_arg: overdepth(m) 10\n"
                                          "    b_arg: overdepth_sample_time(s) 4")
    assert eng.abort_code == E.MS_ABORT_OVERDEPTH and eng.result == E.MS_ABORT_OVERDEPTH
    i = next(k for k, r in enumerate(rows) if r["t"] >= [t for t, e in events
                                                          if e.startswith("ABORT 7")][0])
    assert 10.0 < rows[i]["m_depth"] < 11.0                # caught within one cycle
    after = rows[i:]
    xmax = eng.s["x_battpos_max"]
    assert all(r["c_battpos"] == -xmax and r["c_ballast_pumped"] == eng.pump_max
               and r["c_fin"] == 0 for r in after)
    assert np.all(np.diff([r["t"] for r in after]) == 15.0)   # abort cycle time
    assert after[-1]["m_depth"] <= 2.0 and after[-1]["x_mission_status"] == 7


def test_abort_overtime(tmp_path):
    eng, plant, events, rows = _abort_run(tmp_path, "    b_arg: overtime(s) 600")
    t_abort = next(t for t, e in events if e.startswith("ABORT 8"))
    assert 600 < t_abort <= 604
    assert eng.result == E.MS_ABORT_OVERTIME
    assert eng.s["m_present_secs_into_mission"] > 600


@pytest.mark.parametrize("sample, lo, hi", [("", 1796.0, 1808.0), (
    "\n    b_arg: stalled_for_sample_time(sec) 30", 900.0, 934.0)])
def test_abort_stalled_when_entangled(tmp_path, sample, lo, hi):
    # stalled_for is checked every stalled_for_sample_time (masterdata default 1800 s): a stall
    # past 600 s at t = 900 is caught at the first check after it
    eng, plant, events, rows = _abort_run(
        tmp_path, "    b_arg: stalled_for(sec) 600\n    b_arg: samedepth_for(sec) 3000" + sample,
        stuck_after=300.0, t_end=3000)
    t_abort = next(t for t, e in events if e.startswith("ABORT"))
    assert eng.abort_code == E.MS_ABORT_STALLED
    assert lo < t_abort <= hi
    assert eng.status == "aborting"                         # stuck: never reaches the surface


def test_abort_samedepth(tmp_path):
    eng, plant, events, rows = _abort_run(
        tmp_path, "    b_arg: stalled_for(sec) 3000\n    b_arg: samedepth_for(sec) 600",
        stuck_after=300.0, t_end=3000)
    assert eng.abort_code == E.MS_ABORT_SAMEDEPTH_FOR


def test_abort_no_abend_behavior(tmp_path):
    m = wh_card(tmp_path, "behavior: set_heading\n b_arg: use_heading(enum) 1\n"
                          " b_arg: heading_value(X) 1\nbehavior: prepare_to_dive\n")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    plant.depth = 8.0
    events, rows = fly(eng, plant, 2000, record=["x_mission_status"])
    assert events[1][1].startswith("ABORT 31 MS_ABORT_NO_ABEND_BEHAVIOR")
    assert eng.result == 31 and rows[-1]["x_mission_status"] == 31


def test_surface_dialog_keystroke_ctrl_c(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
behavior: surface
    b_arg: start_when(enum) 0
    b_arg: end_action(enum) 1
    b_arg: keystroke_wait_time(sec) 300
behavior: prepare_to_dive
    b_arg: wait_time(s) 2000
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    t = 0.0
    while eng.running and t < 2000:
        cmds = eng.step(t, plant.sensors())
        if eng.s["x_in_surface_dialog"] and not eng.keys:
            eng.keystroke("^C")
        plant.advance(cmds, eng.pump_c, 4.0)
        t += 4.0
    assert eng.result == E.MS_ABORT_USER_INTERRUPT


# ------------------------------------------------------------------ autopilots, aiming, BSD

def _heading_run(tmp_path, heading_value, t_end=1200, magvar=0.0, profile="twr-10.5"):
    m = wh_card(tmp_path, f"""behavior: abend
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) {heading_value}
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""", profile)
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, magvar=magvar, heading=0.0)
    return eng, plant, *fly(eng, plant, t_end, record=["m_heading", "c_fin", "m_hdg_error"])


def test_heading_autopilot_90deg_step_converges(tmp_path):
    eng, plant, events, rows = _heading_run(tmp_path, math.pi / 2)
    err = np.array([E.wrap_pi(r["m_heading"] - math.pi / 2) for r in rows])
    assert abs(err[0]) == pytest.approx(math.pi / 2)
    assert np.all(np.abs(err[-50:]) < 0.12)                 # settled near the deadband
    over = err[err > 0]                                     # started negative (left of it)
    assert over.size == 0 or over.max() < 0.35
    # oscillation does not grow: late peaks no larger than early ones
    assert np.abs(err[150:]).max() <= np.abs(err[40:150]).max() + 1e-9


def test_mission_param_dereference_retargets_every_cycle(tmp_path):
    # references need the u_mission_param sensors: profile bsd (spec 7, 8.2)
    eng, plant, events, rows = _heading_run(tmp_path, 1000000, t_end=8, profile="bsd")
    s = plant.sensors()
    eng.put("u_mission_param_a", 2.0)
    eng.step(12.0, s)
    assert eng.s["c_heading"] == pytest.approx(2.0)
    eng.put("u_mission_param_a", 3.0)
    eng.step(16.0, s)
    assert eng.s["c_heading"] == pytest.approx(3.0)


def test_current_corrected_aiming_crab_angle(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
behavior: goto_wpt
    b_arg: wpt_units(enum) 0
    b_arg: wpt_x(m) 0
    b_arg: wpt_y(m) 5000
    b_arg: stop_when(enum) 7
    b_arg: when_wpt_dist(m) 20
behavior: prepare_to_dive
    b_arg: wait_time(s) 100000
""")
    s = CrudePlant(LAT0, LON0).sensors()
    eng = SlocumEngine(m)
    eng.s["m_avg_speed"] = 0.3
    s |= {"m_water_vx": 0.1, "m_water_vy": 0.0}             # current to the east
    eng.step(0.0, s)
    # waypoint due north (LMC); cross current to the right -> aim left by asin(0.1/0.3)
    assert eng.s["c_heading"] == pytest.approx(E.wrap_2pi(-math.asin(0.1 / 0.3)), abs=1e-9)
    eng.s["u_use_current_correction"] = 0.0
    eng.step(4.0, s)
    assert eng.s["c_heading"] == pytest.approx(0.0, abs=1e-9)
    assert eng.s["m_dist_to_wpt"] == pytest.approx(5000.0, abs=0.5)


def test_goto_list_advance_and_legs_with_inline_box(tmp_path):
    m = load_mission(WH / "missions" / "wh_box.mi")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, magvar=m.sensor("m_gps_mag_var"))
    events, _ = fly(eng, plant, 20000)
    reached = [e.split("reached waypoint ")[1].split()[0] for _, e in events
               if "reached waypoint" in e]
    assert reached == ["0", "1", "2", "3"]                  # num_legs_to_run 4
    assert eng.result == E.MS_COMPLETED_NORMALLY
    # box corners in LMC: LMC is rotated to magnetic north, so the glider's true track is
    # rotated by the variation; the last waypoint is the start
    assert math.hypot(plant.n, plant.e) < 60.0


# ------------------------------------------------------------------ SI boundary, state copy

def test_sensors_from_status_and_actuator_commands():
    g = np.full(STATUS_SIZE, np.nan)
    vals = {"depth_m": 12.5, "pressure_pa": 125000.0, "altitude_m": 7.5, "altitude_valid": 1.0,
            "roll_rad": 0.01, "pitch_rad": -0.4, "heading_rad": 1.0,
            "magnetic_heading_rad": -0.1, "yaw_rate_rad_s": 0.0, "depth_rate_m_s": 0.2,
            "speed_m_s": 0.35, "dr_lat_deg": 41.52, "dr_lon_deg": -70.68, "gps_valid": 0.0,
            "water_vx_m_s": 0.05, "water_vy_m_s": -0.02, "fin_angle_rad": 0.1,
            "battery_position_m": 0.0127, "ballast_volume_m3": 2.0e-4,
            "thruster_power_w": 0.0}
    for k, v in vals.items():
        g[STATUS_INDEX[k]] = v
    s = sensors_from_status(g)
    assert s["m_battpos"] == pytest.approx(0.5)               # inches, + forward
    assert s["m_ballast_pumped"] == pytest.approx(-200.0)     # heavier = pumped in
    assert s["m_pressure"] == pytest.approx(1.25)             # bar
    assert s["m_heading"] == pytest.approx(2 * math.pi - 0.1)
    assert ddmm_to_deg(s["m_lat"]) == pytest.approx(41.52) and s["m_lat"] == pytest.approx(4131.2)
    assert s["m_gps_lat"] == 69696969 and s["m_gps_status"] == 1
    assert s["m_altimeter_status"] == 0 and s["m_altitude"] == 7.5
    m = load_mission(WH / "missions" / "wh_yo.mi")
    eng = SlocumEngine(m)
    eng.step(0.0, s)
    cm = dict(eng.commands, c_battpos=0.5, c_ballast_pumped=200.0, c_fin=-0.2,
              c_thruster_on=50.0)
    bat, vb, fin, thr = actuator_commands(eng, cm)
    assert bat == pytest.approx(0.0127) and vb == pytest.approx(-2.0e-4)
    assert fin == -0.2 and thr == pytest.approx(0.5 * 15.0)       # volts of a 15 V battery
    assert actuator_commands(eng, cm, thruster_command="power",
                             thruster_command_max=10.0)[3] == pytest.approx(5.0)
    with pytest.raises(ValueError):
        actuator_commands(eng, cm, thruster_command="rpm")


def test_engine_deepcopy_is_independent_and_shares_the_mission():
    m = load_mission(WH / "missions" / "wh_yo.mi")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    for k in range(5):
        plant.advance(eng.step(4.0 * k, plant.sensors()), eng.pump_c, 4.0)
    c = copy.deepcopy(eng)
    assert c.mission is eng.mission and c.frame is eng.frame
    assert c.behaviors[0].k is eng.behaviors[0].k
    before = dict(eng.s)
    states = [b.state for b in eng.behaviors]
    c.step(20.0, plant.sensors())
    assert eng.s == before and c.s["m_cycle_number"] == before["m_cycle_number"] + 1
    assert [b.state for b in eng.behaviors] == states
    # the copy is lazy (copy-on-write): changing the source later leaves its copies alone
    c2 = copy.deepcopy(eng)
    eng.put("u_mission_param_a", 7.0)
    eng.keystroke("^C")
    eng.step(20.0, plant.sensors())
    assert c2.s == before and c2.pending_puts == [] and c2.keys == []
    assert eng.s["u_mission_param_a"] == 7.0
    # and a copy of a copy stepped like the first copy gives the same cycle
    c3 = copy.deepcopy(c2)
    c3.step(20.0, plant.sensors())
    assert c2.s == before and c3.s["m_cycle_number"] == c.s["m_cycle_number"]
    assert c3.s == c.s


def _immutable(v) -> bool:
    if type(v) in (tuple, frozenset):
        return all(_immutable(x) for x in v)
    return v is None or type(v) in (bool, int, float, str)


def _check_copy_rule(eng):
    """What the engine's cheap copy relies on (SlocumEngine._own, Behavior.copy): the engine's
    mutable containers are the ones it names, and every other attribute of it and of its
    behaviors is immutable (the shared mission and frame and the static ``k`` aside)."""
    for k, v in vars(eng).items():
        if k in eng._CONTAINERS:
            assert type(v) in (dict, list, set), k
        elif k == "seq":
            assert v is None or all(_immutable(x) for x in vars(v).values())
        elif k not in eng._SHARED and k != "behaviors":
            assert _immutable(v), (k, v)
    for b in eng.behaviors:
        for k, v in vars(b).items():
            assert k == "k" or _immutable(v), (b.name, k, v)


DRIFT_WPT = """behavior: abend
    b_arg: samedepth_for(sec) -1
    b_arg: stalled_for(sec) -1
behavior: surface
    b_arg: start_when(enum) 2
    b_arg: end_action(enum) 0
behavior: goto_wpt
    b_arg: wpt_units(enum) 0
    b_arg: wpt_x(m) 0
    b_arg: wpt_y(m) 5000
    b_arg: stop_when(enum) 7
    b_arg: when_wpt_dist(m) 20
behavior: drift_at_depth
    b_arg: start_when(enum) 0
    b_arg: target_depth(m) 10
    b_arg: target_deadband(m) 2
    b_arg: target_altitude(m) -1
    b_arg: stop_when_hover_for(sec) 600
    b_arg: d_bpump_value(X) -100
    b_arg: c_bpump_value(X) 100
behavior: yo
    b_arg: start_when(enum) 2
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
"""


def test_engine_state_is_immutable_outside_its_named_containers(tmp_path):
    missions = [load_mission(WH / "missions" / f) for f in ("wh_yo.mi", "wh_box.mi", "wh_thr.mi")]
    missions.append(wh_card(tmp_path, DRIFT_WPT))
    flown = set()
    for m in missions:
        eng = SlocumEngine(m)
        plant = CrudePlant(LAT0, LON0, water_depth=20.0, magvar=m.sensor("m_gps_mag_var"))
        t = 0.0
        while t < 6000 and eng.running:
            # a copy stepped, as in the Drake Context: the source must stay as it was
            src, eng = eng, copy.deepcopy(eng)
            before = dict(src.s)
            cmds = eng.step(t, plant.sensors())
            assert src.s == before and src.s is not eng.s
            _check_copy_rule(eng)
            flown |= {type(b).__name__ for b in eng.behaviors if b.state != E.UNINITIATED}
            plant.advance(cmds, eng.pump_c, eng.cycle_time)
            t += eng.cycle_time
    assert {"Abend", "Surface", "GotoList", "GotoWpt", "Yo", "DriftAtDepth", "PrepareToDive",
            "SensorsIn"} <= flown


def test_deep_mission_24h_deep_pump(tmp_path):
    m = load_mission(REPO / "missions" / "deep_1000" / "missions" / "deep.mi")
    eng = SlocumEngine(m)
    assert eng.pump_c == "c_de_oil_vol"
    plant = CrudePlant(39.82, -70.62, water_depth=1000.0, pump_rate=4.0, pump_full=230.0,
                       w_full=0.18, magvar=m.sensor("m_gps_mag_var"))
    events, rows = fly(eng, plant, 86400.0, record=["m_depth"])
    assert eng.status == "running" and eng.abort_code is None
    d = np.array([r["m_depth"] for r in rows])
    yo_d = [float(e.split("at ")[1].split(" m")[0]) for _, e in events
            if "inflection at" in e and "dive half" in e]
    assert len(yo_d) >= 6 and min(yo_d) >= 950.0 and max(yo_d) < 960.0
    assert d.max() < 975.0
    # surface after every full yo (surfac20.ma, start_when 2) plus the waypoint surfacings
    s20 = [t for t, e in events if e == "behavior surface_3: STATE Waiting for Activation -> "
           "Active"]
    yo_done = [t for t, e in events if e == "behavior yo_5: STATE Active -> Waiting for "
               "Activation"]
    s21 = [t for t, e in events if e == "behavior surface_2: STATE Waiting for Activation -> "
           "Active"]
    assert len(s20) >= 4 and len(s21) >= 4
    # a finished yo brings the after-yo surface up in the same cycle, unless the waypoint
    # surface (higher priority) is already active
    for t in yo_done:
        assert t in s20 or any(a <= t for a in s21)
    assert len(yo_done) == len(yo_d)
    assert any("reached waypoint" in e for _, e in events)


def test_abort_uncommanded_motor(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1.0
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    t = 0.0
    while t < 600.0 and eng.running:
        cmds = eng.step(t, plant.sensors())
        if t == 60.0:
            assert eng.status == "running" and eng.s["m_depth"] > 5.0
            plant.bat += 0.6                 # the battery slips forward on its own
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        if t >= 60.0:
            plant.bat = cmds["c_battpos"] + 0.6 if eng.status == "running" else plant.bat
        t += eng.cycle_time
    assert eng.abort_code == E.MS_ABORT_DEVICE_ERROR
    # a healthy flight of the same mission never trips it
    eng2 = SlocumEngine(m)
    events, _ = fly(eng2, CrudePlant(LAT0, LON0), 3000)
    assert eng2.status == "running" and eng2.abort_code is None


def test_profile_switches_stack_idle_initial_wpt_lmc_rotation(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
behavior: goto_list
    b_arg: num_waypoints(nodim) 3
    b_arg: wpt_x_0(m) 0
    b_arg: wpt_y_0(m) 0
    b_arg: wpt_x_1(m) 1000
    b_arg: wpt_y_1(m) 0
    b_arg: wpt_x_2(m) 1000
    b_arg: wpt_y_2(m) 1000
    b_arg: list_when_wpt_dist(m) 20
behavior: mission_ender             # start_when 1: stack idle
behavior: prepare_to_dive
    b_arg: wait_time(s) 100000
""")
    s = CrudePlant(LAT0, LON0).sensors()
    s["m_lat"], s["m_lon"] = 4131.2, -7040.8 + 0.01      # a few m east of the origin
    # the start is ~300 m east of wp0 (the origin): closest = wp0 (300 m, wp1 is 700 m);
    # the closest leg midpoint is that of leg 0-1 (200 m) -> wp1
    for rule, first in (("closest", 0), ("midpoint", 1)):
        eng = SlocumEngine(m, initial_wpt_rule=rule, origin_latlon=(41.52, -70.6834))
        eng.step(0.0, s)
        assert eng.behaviors[1].i == first, rule
    # mission_ender (start_when 1): with "any", pitch/bpump/heading are all commanded here
    # (prepare_to_dive + goto_list), so it waits; it does not fire under either reading
    for rule in ("any", "all"):
        eng = SlocumEngine(m, stack_idle=rule)
        eng.step(0.0, s)
        assert eng.status == "running"
    # LMC rotated to magnetic north vs not
    mv = 0.2548
    a = SlocumEngine(m)
    a.s["m_gps_mag_var"] = mv
    a.step(0.0, s | {"m_gps_mag_var": mv})
    b = SlocumEngine(m, lmc_rotation="none")
    b.step(0.0, s | {"m_gps_mag_var": mv})
    ax, ay = a.latlon_to_lmc(41.53, -70.68)
    bx, by = b.latlon_to_lmc(41.53, -70.68)
    assert bx == pytest.approx(0.0, abs=1e-6) and by == pytest.approx(1110.7, abs=1.0)
    # west variation: true north has magnetic bearing +var (magnetic = true + var)
    assert math.atan2(ax, ay) == pytest.approx(mv, abs=1e-9)
    with pytest.raises(ValueError):
        SlocumEngine(m, stack_idle="some")


def test_nan_inputs_mean_not_updated_and_never_reach_the_commands():
    m = load_mission(WH / "missions" / "wh_yo.mi")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    t = 0.0
    for k in range(60):
        s = plant.sensors()
        if k >= 20:                                   # sensors drop out mid-dive
            s |= {"m_heading": float("nan"), "m_water_vx": float("nan"),
                  "m_pitch": float("nan")}
        cmds = eng.step(t, s)
        assert all(math.isfinite(v) for v in cmds.values()), (k, cmds)
        bat, vb, fin, thr = actuator_commands(eng)
        assert all(math.isfinite(v) for v in (bat, vb, fin, thr))
        plant.advance(cmds, eng.pump_c, 4.0)
        t += 4.0
    assert eng.status == "running"
    assert eng.s["m_water_depth"] == pytest.approx(20.0, abs=0.01)


def test_abort_log_has_one_abort_line_and_15s_rows_when_called_every_4s(tmp_path):
    m = wh_card(tmp_path, """behavior: abend
    b_arg: overdepth(m) 10
    b_arg: overdepth_sample_time(s) 4
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1.0
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    log = None
    t = 0.0
    while t < 1500 and eng.running:          # a periodic 4 s caller, as the LeafSystem is
        cmds = eng.step(t, plant.sensors())
        log = log or MissionLog(tmp_path / "log", eng)
        log.record(eng)
        plant.advance(cmds, eng.pump_c, 4.0)
        t += 4.0
    log.close()
    text = (tmp_path / "log" / "t.log").read_text()
    assert text.count("ABORT 7 MS_ABORT_OVERDEPTH") == 1
    tags, names, units, data = read_dba(tmp_path / "log" / "t.dba")
    tt = data[:, 0] - data[0, 0]
    st = data[:, names.index("x_cycle_time")]
    steps = np.diff(tt)
    assert set(steps[st[1:] == 4.0]) == {4.0}
    assert set(steps[(st[1:] == 15.0) & (st[:-1] == 15.0)]) <= {16.0}   # 15 s on a 4 s clock
    assert len(np.unique(tt)) == len(tt)
