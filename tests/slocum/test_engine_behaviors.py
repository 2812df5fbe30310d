"""Behaviors beyond the stock mission: drift_at_depth, thruster modes, profile-dependent
code 15, nop_cmds, the thruster mission file."""

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from glider_plant import CrudePlant, fly  # noqa: E402

from augdrake.slocum import engine as E  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.mission import load_mission  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
WH = REPO / "missions" / "woods_hole"
LAT0, LON0 = 41.52, -70.68


def card(tmp_path, text, ma=None, profile="twr-10.5"):
    for d in ("mafiles", "config"):
        shutil.copytree(WH / d, tmp_path / d)
    for name, body in (ma or {}).items():
        (tmp_path / "mafiles" / name).write_text(body)
    (tmp_path / "missions").mkdir()
    p = tmp_path / "missions" / "b.mi"
    p.write_text(text)
    return load_mission(p, profile=profile)


def test_drift_at_depth_hovers_in_band_then_completes(tmp_path):
    m = card(tmp_path, """behavior: abend
    b_arg: samedepth_for(sec) -1
    b_arg: stalled_for(sec) -1
behavior: surface
    b_arg: start_when(enum) 2          # pitch idle: drift_at_depth finished
    b_arg: end_action(enum) 0
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 0
behavior: drift_at_depth
    b_arg: start_when(enum) 0
    b_arg: target_depth(m) 10
    b_arg: target_deadband(m) 2
    b_arg: target_altitude(m) -1
    b_arg: stop_when_hover_for(sec) 1200
    b_arg: bpump_delta_value(cc) 5
    b_arg: d_bpump_value(X) -100
    b_arg: c_bpump_value(X) 100
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, water_depth=40.0)
    events, rows = fly(eng, plant, 4000, record=["m_depth", "x_hover_ballast",
                                                 "cc_final_depth_state_mode"])
    t_hover = next(t for t, e in events if "hovering at" in e)
    hover = [r for r in rows if t_hover + 300 <= r["t"] < t_hover + 1196]
    d = np.array([r["m_depth"] for r in hover])
    assert hover and np.all(np.abs(d - 10.0) <= 2.0 + 0.5)
    assert all(r["cc_final_depth_state_mode"] == E.DS_HOVER for r in hover)
    # the hover ballast settled near neutral (the crude plant is neutral at 0 cc)
    assert abs(hover[-1]["x_hover_ballast"]) <= 20.0
    t_done = next(t for t, e in events if e.startswith("behavior drift_at_depth_4: STATE "
                                                        "Active ->"))
    assert t_done == pytest.approx(t_hover + 1200, abs=4.0)
    assert eng.result == E.MS_COMPLETED_NORMALLY


def test_thruster_power_servo_and_inflection_holdoff():
    m = load_mission(WH / "missions" / "wh_thr.mi")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    plant.thruster_w_per_pct = 0.1              # 10 % -> 1 W
    events, rows = fly(eng, plant, 1100, record=["c_thruster_on", "m_thruster_power",
                                                 "x_inflecting", "cc_final_thruster_mode",
                                                 "m_depth"])
    inflecting = [r for r in rows if r["x_inflecting"] == 1]
    assert inflecting and all(r["c_thruster_on"] == 0 for r in inflecting)
    steady = [r for r in rows if r["t"] > 600 and r["x_inflecting"] == 0]
    assert all(r["cc_final_thruster_mode"] == 4 for r in steady)
    on = np.array([r["c_thruster_on"] for r in steady])
    assert set(np.unique(on)) <= {50.0, 60.0, 70.0}     # 10 % steps around 6 W
    changes = [b["t"] - a["t"] for a, b in zip(rows, rows[1:])
               if b["c_thruster_on"] != a["c_thruster_on"] and a["x_inflecting"] == 0
               and b["x_inflecting"] == 0]
    assert changes


def _bsd_mission(tmp_path, profile):
    return card(tmp_path, """behavior: abend
behavior: set_heading                  # BSD heading while mode bit 1 is set
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1000000
    b_arg: start_when(enum) 15
    b_arg: stop_when(enum) 15
    b_arg: when_secs(sec) 2
    b_arg: when_wpt_dist(m) 100
    b_arg: end_action(enum) 2
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 3.1416
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""", profile=profile)


def test_code_15_is_a_mission_mode_test_in_profile_bsd(tmp_path):
    m = _bsd_mission(tmp_path, "bsd")
    eng = SlocumEngine(m, profile="bsd")
    s = CrudePlant(LAT0, LON0).sensors()
    eng.step(0.0, s)
    assert eng.s["c_heading"] == pytest.approx(3.1416)
    eng.put("u_mission_param_a", 1.5708)
    eng.put("u_mission_mode", 2)                       # $MD,2,2
    eng.step(4.0, s)
    assert eng.behaviors[1].state == E.ACTIVE and eng.s["c_heading"] == pytest.approx(1.5708)
    eng.put("u_mission_mode", 1)                       # bit 1 cleared
    eng.step(8.0, s)
    assert eng.behaviors[1].state == E.WAITING and eng.s["c_heading"] == pytest.approx(3.1416)


def test_code_15_is_a_waypoint_distance_test_in_profile_twr(tmp_path):
    m = _bsd_mission(tmp_path, "twr-10.5")
    eng = SlocumEngine(m)
    s = CrudePlant(LAT0, LON0).sensors()
    eng.put("u_mission_mode", 2)
    eng.step(0.0, s)
    assert eng.behaviors[1].state == E.WAITING       # m_dist_to_wpt -1: not > 100
    eng.s["m_dist_to_wpt"] = 150.0
    eng.step(4.0, s)
    # started on distance > 100 m, and the same test as stop_when ended it in that sweep
    assert [e for _, e in eng.events if e.startswith("behavior set_heading_2")] == [
        "behavior set_heading_2: STATE Waiting for Activation -> Active",
        "behavior set_heading_2: STATE Active -> Waiting for Activation"]


def test_nop_cmds_keeps_the_stack_busy(tmp_path):
    m = card(tmp_path, """behavior: abend
behavior: nop_cmds
    b_arg: nop_pitch(bool) 1
    b_arg: nop_bpump(bool) 1
    b_arg: nop_heading(bool) 1
    b_arg: secs_to_run(sec) 20
""")
    eng = SlocumEngine(m)
    s = CrudePlant(LAT0, LON0).sensors()
    for k in range(5):
        eng.step(4.0 * k, s)
    assert eng.status == "running" and eng.s["cc_final_pitch_mode"] == 99
    eng.step(20.0, s)                                  # secs_to_run spent: stack idle
    assert eng.abort_code == E.MS_ABORT_HEADING_IS_IDLE


BOX = """behavior: abend
behavior: surface
    b_arg: start_when(enum) 3         # heading idle: the list is done
    b_arg: end_action(enum) {surf_end}
    b_arg: gps_wait_time(s) 120
    b_arg: keystroke_wait_time(sec) 300
behavior: goto_list
    b_arg: args_from_file(enum) 40
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
"""

GOTO = """behavior_name=goto_list
<start:b_arg>
    b_arg: num_legs_to_run(nodim) {legs}
    b_arg: initial_wpt(enum) 0
    b_arg: list_when_wpt_dist(m) 30
    b_arg: end_action(enum) {end}
<end:b_arg>
<start:waypoints>
{wpts}
<end:waypoints>
"""


def _ddmm_box(m_east, m_north):
    from augdrake.geo import LocalFrame
    from augdrake.slocum.mission import deg_to_ddmm
    lat, lon = LocalFrame(LAT0, LON0).to_latlon(m_north, m_east)
    return f"{deg_to_ddmm(float(lon)):.4f} {deg_to_ddmm(float(lat)):.4f}"


def test_looping_list_never_fires_the_heading_idle_surface(tmp_path):
    m = card(tmp_path, BOX.format(surf_end=0), {"goto_l40.ma": GOTO.format(
        legs=-1, end=0, wpts="\n".join(_ddmm_box(*p) for p in ((300, 0), (0, 0))))})
    eng = SlocumEngine(m)
    events, _ = fly(eng, CrudePlant(LAT0, LON0), 12000)
    reached = [e for _, e in events if "reached waypoint" in e]
    assert len(reached) >= 6                          # loops 0, 1, 0, 1, ...
    assert not any(e.startswith("behavior surface_2: STATE Waiting") for _, e in events)
    assert eng.status == "running"


def test_ctrl_f_rereads_waypoints_and_restarts_a_waiting_list(tmp_path):
    m = card(tmp_path, BOX.format(surf_end=1),
             {"goto_l40.ma": GOTO.format(legs=1, end=6, wpts=_ddmm_box(300, 0))})
    ma = tmp_path / "mafiles" / "goto_l40.ma"
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0)
    t, pressed = 0.0, False
    events, at_hit = [], []
    while t < 12000 and eng.running:
        cmds = eng.step(t, plant.sensors())
        events.extend(eng.events)
        if any("reached waypoint 0" in e for _, e in eng.events):
            at_hit.append((plant.n, plant.e))
        if eng.s["x_in_surface_dialog"] and not pressed:
            # shore moves the waypoint, then the pilot types ^F, then ^R
            ma.write_text(GOTO.format(legs=1, end=6, wpts=_ddmm_box(0, 300)))
            eng.keystroke("^F")
            eng.keystroke("^R")
            pressed = True
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        t += eng.cycle_time
    text = [e for _, e in events]
    assert "behavior goto_list_3: list done, waiting for ^F" in text
    assert "^F: argument files re-read" in text
    assert text.count("behavior goto_list_3: first waypoint 0") == 2
    # the second leg went to the new waypoint, 300 m north of the start
    hits = [e for e in text if "reached waypoint 0" in e]
    assert len(hits) >= 2
    n, e = at_hit[1]
    assert abs(e) < 100.0 and n > 150.0
    # then the list waits for the next ^F and the heading-idle surface keeps calling in
    # from the surface (its dialog times out, it resumes, heading is still idle)
    assert "behavior surface_2: start condition still true: surfacing again" in text


def test_autoexec_mi_and_ma_sensor_precedence(tmp_path):
    m = card(tmp_path, "sensor: f_max_working_depth(m) 50\nbehavior: abend\n"
                       "behavior: yo\n  b_arg: args_from_file(enum) 11\n",
             {"yo11.ma": "behavior_name=yo\n<start:b_arg>\n"
                         "  sensor: u_reqd_depth_at_surface(m) 3.5\n<end:b_arg>\n"})
    assert m.sensors["f_max_working_depth"].value == 50           # .mi beats autoexec (100)
    assert m.sensors["u_reqd_depth_at_surface"].value == 3.5      # .ma beats autoexec (2)
    assert m.sensors["f_crush_depth"].origin == "autoexec"
    eng = SlocumEngine(m)
    assert eng.s["f_max_working_depth"] == 50 and eng.s["x_battpos_max"] == pytest.approx(0.9)


def test_adjust_for_inflection_overshoot_on_a_slow_deep_pump():
    """u_adj_overshoot: the slow deep pump loses ~10 m per turn; the adjusted dive turns
    earlier so the bottom of the turn lands near d_target_depth."""
    m = load_mission(REPO / "missions" / "deep_1000" / "missions" / "deep.mi")
    bottoms = {}
    for adj in (0.0, 1.0):
        eng = SlocumEngine(m)
        eng.s["u_adj_overshoot"] = adj
        plant = CrudePlant(39.82, -70.62, water_depth=1000.0, pump_rate=2.0, pump_full=260.0,
                           w_full=0.18, magvar=m.sensor("m_gps_mag_var"))
        events, rows = fly(eng, plant, 60000.0, record=["m_depth", "c_dive_target_depth"])
        d = np.array([r["m_depth"] for r in rows])
        peaks = [d[i] for i in range(1, len(d) - 1)
                 if d[i] > 900 and d[i] >= d[i - 1] and d[i] > d[i + 1]]
        bottoms[adj] = peaks
        if adj:
            assert eng.s["m_avg_upward_inflection_overshoot"] > 5.0
            assert min(r["c_dive_target_depth"] for r in rows[-2000:]
                       if r["c_dive_target_depth"] > 0) < 945.0
    assert min(bottoms[0.0]) > 955.0                  # every turn overshoots without it
    late = bottoms[1.0][1:]                           # after the first measured turn
    assert late and all(abs(b - 950.0) < 4.0 for b in late)


SURF_ONLY = """behavior: abend
behavior: surface
    b_arg: start_when(enum) 0
    b_arg: end_action(enum) {end}
    b_arg: gps_wait_time(s) 60
    b_arg: keystroke_wait_time(sec) 20
    b_arg: thruster_burst(bool) {burst}
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
"""


def _substates(events):
    """[(t, from, to)] of the first surface behavior's SUBSTATE events."""
    out = []
    for t, e in events:
        if "SUBSTATE" in e:
            a, b = e.split("SUBSTATE ")[1].split(" -> ")
            out.append((t, int(a), int(b)))
    return out


def test_surface_thruster_burst_then_final_gps_fix(tmp_path):
    """Substates 9 (burst at u_thruster_burst_volts for u_thruster_burst_secs) and 10 (the next
    GPS fix) run after the dialog of a surfacing that ends in another dive (spec 11.2)."""
    m = card(tmp_path, SURF_ONLY.format(end=1, burst=1))
    eng = SlocumEngine(m)
    events, rows = fly(eng, CrudePlant(LAT0, LON0), 600,
                       record=["x_surface_substate", "c_thruster_on", "m_battery"])
    subs = _substates(events)
    path = [b for _, _, b in subs]
    assert path[:8] == [1, 2, 3, 4, 5, 7, 9, 10]
    t9 = next(t for t, _, b in subs if b == 9)
    t10 = next(t for t, _, b in subs if b == 10)
    t13 = next(t for t, a, b in subs if a == 10)
    assert 15.0 <= t10 - t9 < 15.0 + eng.cycle_time        # u_thruster_burst_secs
    assert t13 - t10 == eng.cycle_time                      # GPS valid: the next cycle's fix
    burst = [r for r in rows if r["x_surface_substate"] == 9]
    assert burst and all(r["c_thruster_on"] == pytest.approx(100 * 6.0 / r["m_battery"])
                         for r in burst)                    # 6 V of the battery voltage
    assert all(r["c_thruster_on"] == 0.0 for r in rows if r["x_surface_substate"] != 9)


def test_surface_without_burst_or_ending_the_mission_skips_substate_9(tmp_path):
    for end, burst in ((1, 0), (0, 1)):
        eng = SlocumEngine(card(tmp_path / f"{end}{burst}", SURF_ONLY.format(end=end,
                                                                              burst=burst)))
        events, _ = fly(eng, CrudePlant(LAT0, LON0), 600)
        path = [b for _, _, b in _substates(events)]
        assert 9 not in path and 10 in path
        assert path[path.index(10) + 1] == 13
    assert eng.result == E.MS_COMPLETED_NORMALLY        # end_action 0 after the final fix


def test_final_gps_fix_times_out_without_a_fix(tmp_path):
    eng = SlocumEngine(card(tmp_path, SURF_ONLY.format(end=1, burst=0)))
    plant = CrudePlant(LAT0, LON0)
    sensors = plant.sensors

    def no_fix_in_10():
        s = sensors()
        if eng.s["x_surface_substate"] == 10:
            s["m_gps_status"] = 1.0            # antenna washed over: no fix
        return s
    plant.sensors = no_fix_in_10
    events, _ = fly(eng, plant, 900)
    subs = _substates(events)
    t10 = next(t for t, _, b in subs if b == 10)
    t13 = next(t for t, a, b in subs if a == 10)
    assert 60.0 <= t13 - t10 < 60.0 + eng.cycle_time        # gps_postfix_wait_time
    assert any("no final GPS fix after" in e for _, e in events)


def test_autoballast_falls_back_to_half_the_total_ballast_each_way(tmp_path):
    """use_bpump 0: bpump_value is the total ballast swing (masterdata c_autoballast_volume);
    until autoballast adapts (not simulated, spec 12.1) the glider dives at -half and climbs at
    +half, not at +300 cc on both halves (which never left the surface)."""
    m = card(tmp_path, """behavior: abend
    b_arg: samedepth_for(sec) -1
    b_arg: stalled_for(sec) -1
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 0
behavior: yo
    b_arg: start_when(enum) 0
    b_arg: num_half_cycles_to_do(nodim) 4
    b_arg: d_target_depth(m) 20
    b_arg: c_target_depth(m) 4
    b_arg: d_use_bpump(enum) 0
    b_arg: d_bpump_value(X) 300
    b_arg: c_use_bpump(enum) 0
    b_arg: c_bpump_value(X) 300
    b_arg: end_action(enum) 0
""")
    eng = SlocumEngine(m)
    plant = CrudePlant(LAT0, LON0, water_depth=60.0)
    _, rows = fly(eng, plant, 2000, record=["m_depth", "c_ballast_pumped"])
    # while the yo flies: from its first dive to the end of its four half cycles, after which
    # the mission ends and the glider surfaces with the pump full (226 cc)
    start = next(i for i, r in enumerate(rows) if r["m_depth"] > 2.0)
    end = next(i for i, r in enumerate(rows) if i > start and r["c_ballast_pumped"] > 200)
    pumps = {round(r["c_ballast_pumped"]) for r in rows[start:end]}
    assert pumps == {-150, 150}, pumps
    assert max(r["m_depth"] for r in rows) > 18.0           # it dives


def test_sweep_codes_kept_static_read_as_the_arguments_say(tmp_path):
    """start_when / stop_when / end_action are kept as ints in the behavior's static data
    (base._Static) when they are numbers; a u_mission_param reference is read every cycle."""
    m = card(tmp_path, """behavior: abend
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1.0
    b_arg: stop_when(enum) 1000001        # u_mission_param_b
behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 2.0
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 0
behavior: sensors_in
""", profile="bsd")
    eng = SlocumEngine(m, profile="bsd")
    for b in eng.behaviors:
        for n, code in (("start_when", b.start_code), ("stop_when", b.stop_code),
                        ("end_action", b.end_action)):
            if n not in b.k.refs:
                assert code(eng) == (b.iarg(eng, n) if b.has(n) else 0), (b.name, n)
    assert eng.behaviors[1].k.stop_when is None
    s = CrudePlant(LAT0, LON0).sensors()
    eng.step(0.0, s)
    assert eng.s["c_heading"] == pytest.approx(1.0)
    eng.put("sci_wants_surface", 1)
    eng.step(4.0, s)
    assert eng.behaviors[1].state == E.ACTIVE     # stop_when 0: never (spec 10.1)
    eng.put("u_mission_param_b", 11)              # 11: science wants the surface
    eng.step(8.0, s)
    assert eng.behaviors[1].state == E.COMPLETE and eng.s["c_heading"] == pytest.approx(2.0)
