"""The GliderDOS-like console on a running simulation: report/put/get, keystrokes at the
surface dialog, abort, a current changed on the fly, and run/stop from another thread."""

import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bsd_sim import Recorder, build_sim  # noqa: E402

from augdrake.console import Console  # noqa: E402
from augdrake.slocum.engine import MS_ABORT_USER_INTERRUPT  # noqa: E402


def console(tmp_path):
    sim, mh = build_sim(tmp_path)
    con = Console(sim, mh, "glider1")
    rec = Recorder()
    mh.vehicles["glider1"].controller.add_cycle_hook(rec)
    sim.Initialize()
    return sim, mh, con, rec


def test_report_put_get(tmp_path):
    sim, mh, con, rec = console(tmp_path)
    assert con.execute("report ++ m_depth u_mission_param_a") == \
        "reporting: m_depth u_mission_param_a"
    assert con.execute("run 20") == "t = 20 s"
    reports = [ln for ln in con.lines if "m_depth(" in ln]
    assert len(reports) == 5 and all("u_mission_param_a(11)" in ln for ln in reports)
    assert con.execute("put u_mission_param_a 6.5") == "u_mission_param_a = 6.5 (next cycle)"
    assert con.get("u_mission_param_a") == 11.0            # not before the next cycle
    con.execute("run 8")
    assert con.execute("get u_mission_param_a") == "sensor: u_mission_param_a = 6.5"
    assert "u_mission_param_a(6.5)" in con.lines[-1]
    assert rec.at("u_mission_param_a", 16.0) == 11.0 and rec.at("u_mission_param_a", 20.0) == 6.5
    con.execute("report clearall")
    n = len(con.lines)
    con.execute("run 8")
    assert len(con.lines) == n
    assert con.execute("get no_such_sensor").startswith("? ")
    assert con.execute("put m_depth").startswith("? unknown command")
    assert con.execute("frobnicate").startswith("? unknown command")
    assert "report ++" in con.execute("help")
    assert "console: put u_mission_param_a 6.5" in " ".join(t for _, t in rec.events)


def test_status_reports_progress_on_request(tmp_path):
    """The console's progress (simulated time, realtime factor) is in ``status``, asked for,
    not a line redrawn under the user's typing."""
    sim, mh, con, rec = console(tmp_path)
    assert con.status().endswith("; 0 s simulated")       # nothing run yet, no end time
    con.run(40)
    st = con.execute("status")
    assert st.startswith("t = 40 s  glider1: x_mission_status")
    assert "40 s simulated, " in st and "x real time" in st
    con.end_time = 400.0
    assert "40 s of 400 s simulated (10.0 %), " in con.status()
    assert "ETA" not in con.status()          # paused: nothing to estimate


def dialog_run(tmp_path, key):
    """Ask for a surfacing at t = 0 (sci_wants_surface); at the dialog optionally type
    ``key``. Returns (dialog start, dialog end, console, recorder)."""
    sim, mh, con, rec = console(tmp_path)
    con.put("sci_wants_surface", 1)
    t_dialog = None
    while con.time < 900:
        con.run(4)
        if t_dialog is None and con.get("x_in_surface_dialog") == 1:
            t_dialog = con.time
            con.put("sci_wants_surface", 0)               # the surfacing was granted
            if key:
                con.execute(key)
        elif t_dialog is not None and (con.get("x_in_surface_dialog") == 0
                                       or not con.engine().running):
            return t_dialog, con.time, con, rec
    raise AssertionError("no surface dialog")


def test_ctrl_r_resumes_at_the_dialog_and_ctrl_c_ends_the_mission(tmp_path):
    t0, t1, con, _ = dialog_run(tmp_path / "wait", None)
    assert 56 <= t1 - t0 <= 68                             # keystroke_wait_time 60 s
    r0, r1, con_r, rec = dialog_run(tmp_path / "resume", "^R")
    assert r0 == t0                                        # same run up to the dialog
    assert r1 - r0 <= 8                                    # ^R: the next cycle resumes
    assert con_r.engine().running
    assert any("keystroke ^R" in text for _, text in rec.events)
    c0, c1, con_c, _ = dialog_run(tmp_path / "ctrlc", "^C")
    assert c1 - c0 <= 8
    assert not con_c.engine().running
    assert con_c.engine().result == MS_ABORT_USER_INTERRUPT


def test_abort_from_the_console(tmp_path):
    sim, mh, con, rec = console(tmp_path)
    con.run(200)                                           # diving by now
    assert con.get("m_depth") > 2.0
    assert con.execute("abort") == "abort queued"
    con.run(8)
    eng = con.engine()
    assert eng.status == "aborting" and eng.abort_code == MS_ABORT_USER_INTERRUPT


def east_of(mh, sim):
    g = mh.vehicles["glider1"].glider
    return g.state_at(sim.get_context())[:2]


def test_current_changed_on_the_fly(tmp_path):
    sim, mh, con, _ = console(tmp_path / "a")
    cur = mh.vehicles["glider1"].environment.current_system
    port = cur.GetOutputPort("current_velocity_ned")
    ctx = cur.GetMyContextFromRoot(sim.get_context())
    base = np.array(port.Eval(ctx))
    con.run(40)
    p40 = east_of(mh, sim)
    con.set_current(1.0, 90.0, ramp_s=20.0)            # 1 m/s toward east, ramped over 20 s
    v40 = port.Eval(cur.GetMyContextFromRoot(sim.get_context()))
    assert np.allclose(v40, base, atol=0.02)           # the ramp starts from the tide
    con.run(60)
    p100 = east_of(mh, sim)
    assert np.allclose(port.Eval(cur.GetMyContextFromRoot(sim.get_context())), [0, 1.0, 0],
                       atol=1e-12)
    # the reference run keeps the tide
    sim2, mh2, con2, _ = console(tmp_path / "b")
    con2.run(100)
    ref = east_of(mh2, sim2) - p40
    drift = (p100 - p40) - ref
    # integral of the ramp weight over 60 s is 50 s
    assert drift[1] == pytest.approx(50.0 * (1.0 - base[1]), abs=6.0)
    assert abs(drift[0] + 50.0 * base[0]) < 6.0
    con.set_current(0.5, 0.0, add=True, ramp_s=0.0)   # a step: fine for a small change
    con.run(4)                                         # (from the next step on)
    t = con.time
    v = port.Eval(cur.GetMyContextFromRoot(sim.get_context()))
    tide = cur.source.base.velocity_ned(t, *east_of(mh, sim), 0.0)
    assert np.allclose(v[:2], np.asarray(tide)[:2] + [0.5, 0.0], atol=1e-3)
    tide_source = cur.source.base
    assert con.execute("current off") == "current: back to the scenario's"
    assert cur.source.new is tide_source               # ramping back to the tide
    con.run(8)


def test_run_in_a_thread_with_put_and_stop_from_another(tmp_path):
    sim, mh, con, rec = console(tmp_path)
    sim.set_target_realtime_rate(200.0)                    # 4 s cycles every 20 ms
    th = threading.Thread(target=con.run, args=(5000.0,), daemon=True)
    th.start()
    def wait_for(cond, timeout_s=30.0):
        # Wall-clock pacing is only a ceiling: on a loaded machine the run can be slower.
        t0 = time.monotonic()
        while not cond() and time.monotonic() - t0 < timeout_s:
            time.sleep(0.02)
        return cond()

    try:
        assert wait_for(lambda: con.running and con.time > 120.0)
        assert con.execute("put u_mission_param_b 3") == "u_mission_param_b = 3 (next cycle)"
        con.execute("current 0.2 180")                     # queued for the sim thread
        assert wait_for(lambda: con.get("u_mission_param_b") == 3.0)
        assert con.execute("stop") == "stopping"
    finally:
        con.stop()
        th.join(timeout=10)
    assert not th.is_alive()
    assert 100 < con.time < 5000
    assert any(ln.startswith("current: 0.200 m/s toward 180") for ln in con.lines)
    assert math.isclose(con.get("u_mission_param_b"), 3.0)


def test_console_command_script(tmp_path, capsys):
    """``augdrake console --script``: the same commands from a file, then quit."""
    from bsd_sim import SCENARIO

    from augdrake.cli.main import main
    script = tmp_path / "cmds.txt"
    script.write_text("report ++ u_mission_param_a\nrun 8\nput u_mission_param_a 5\nrun 8\n"
                      "get u_mission_param_a\nstatus\nquit\nrun 1000\n")
    rc = main(["console", str(SCENARIO), "--rate", "0", "--script", str(script),
               "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "sensor: u_mission_param_a = 5" in out
    assert "u_mission_param_a(11)" in out and "u_mission_param_a(5)" in out
    assert "t = 16 s" in out.splitlines()[-1]            # 'quit' ended it before 'run 1000'
    assert (tmp_path / "out" / "glider1" / "bsd_yo.log").exists()
