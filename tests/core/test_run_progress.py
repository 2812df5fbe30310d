"""Progress on long runs, the end of a run at the end of its missions, and the summary's
set-up / loop / process times (issue 20, item 3)."""

import io
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from augdrake.io.trajectory import read_trajectory_csv
from augdrake.progress import Progress, runs_line, stream_wants_progress
from augdrake.run import run_scenario
from augdrake.scenario import MISSIONS_DIR, load_scenario

YO = MISSIONS_DIR / "yo_open_loop.yaml"

# abend, set_heading and sensors_in only: nothing drives the pitch, so the mission aborts
# with MS_ABORT_PITCH_IS_IDLE at its first cycle (spec section 9.3) and, already at the
# surface, ends at once: the run that used to drift on for the whole duration.
IDLE_MI = """behavior: abend
behavior: set_heading
    b_arg: use_heading(enum) 4
    b_arg: heading_value(X) 0
behavior: sensors_in
"""


def _idle_scenario(tmp_path, extra=""):
    shutil.copytree(MISSIONS_DIR / "woods_hole", tmp_path / "card")
    (tmp_path / "card" / "missions" / "idle.mi").write_text(IDLE_MI)
    p = tmp_path / "idle.yaml"
    p.write_text(f"""name: idle
origin: {{lat_deg: 41.52, lon_deg: -70.67}}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 300
{extra}vehicles:
  - name: glider1
    vehicle: field
    mission:
      slocum: {{file: card/missions/idle.mi}}
environment:
  current_ned_m_s: [0.1, 0.0, 0.0]
outputs: {{sample_period_s: 4.0, plots: false, netcdf: false}}
""")
    return p


def test_progress_line_does_not_change_the_run(tmp_path, capsys):
    """The progress line is drawn from the monitor, which only reads the time: the same
    steps and the same bits with and without it (chunked AdvanceTo calls would not be)."""
    scn = load_scenario(YO)
    a = run_scenario(scn, tmp_path / "a", duration_s=240.0, progress=True, plots=False)
    err = capsys.readouterr().err
    b = run_scenario(scn, tmp_path / "b", duration_s=240.0, progress=False, plots=False)
    assert capsys.readouterr().err == ""
    assert (tmp_path / "a" / "glider1_trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "glider1_trajectory.csv").read_bytes()
    assert a.summary["steps"] == b.summary["steps"] > 10
    # rewritten in place, ends on a newline, at the run's end: 240 s of 240 s
    assert err.startswith("\r[") and err.endswith("\n") and "\n" not in err[:-1]
    last = err.rsplit("\r", 1)[1]
    assert "0.07 h of 0.07 h simulated" in last and "x real time" in last and "ETA 0 s" in last
    assert a.summary["end"] == "duration"      # an open-loop yo has no end of its own


def test_run_ends_with_its_missions_unless_asked_to_drift(tmp_path):
    scn = load_scenario(_idle_scenario(tmp_path))
    assert scn.after_mission == "stop"
    stop = run_scenario(scn, tmp_path / "stop", progress=False)
    s = stop.summary
    assert s["end"] == "missions ended" and s["simulated_s"] < 10.0 and s["duration_s"] == 300
    v = s["vehicles"]["glider1"]
    assert v["mission_status"] == "ended" and v["abort_code"] == 3   # MS_ABORT_PITCH_IS_IDLE
    drift = run_scenario(scn, tmp_path / "drift", progress=False, after_mission="drift")
    assert drift.summary["end"] == "duration" and drift.summary["simulated_s"] == 300.0
    a = read_trajectory_csv(tmp_path / "stop" / "glider1_trajectory.csv")
    b = read_trajectory_csv(tmp_path / "drift" / "glider1_trajectory.csv")
    # the same run up to the stop: every row but the last (logged at the stop time itself)
    n = len(a["time"]) - 1
    assert n >= 1 and len(b["time"]) > 60
    for k in a:
        np.testing.assert_array_equal(a[k][:n], b[k][:n])
    # drifting in the 0.1 m/s current after the end: about 30 m north in 300 s
    assert 20.0 < b["north"][-1] - b["north"][0] < 40.0
    # the scenario field says the same as the argument
    p = _idle_scenario(tmp_path / "f", extra="after_mission: drift\n")
    again = run_scenario(load_scenario(p), tmp_path / "f" / "out", progress=False)
    assert again.summary["end"] == "duration" and again.summary["simulated_s"] == 300.0


def test_surge_and_sway_are_through_the_water(tmp_path):
    """Drifting with a 0.1 m/s current (the mission over at once): once settled (pitched up
    40 deg at the surface) the glider moves north at the current's speed over ground and is
    at rest in the water; u/v/w say the latter, as surge/sway/heave mean (over ground, the
    surge would read 0.1 cos 40 deg = 0.077 m/s)."""
    p = _idle_scenario(tmp_path, extra="after_mission: drift\n")
    p.write_text(p.read_text().replace("netcdf: false", "netcdf: true"))
    run_scenario(load_scenario(p), tmp_path / "o", duration_s=120.0, progress=False)
    d = read_trajectory_csv(tmp_path / "o" / "glider1_trajectory.csv")
    late = d["time"] >= 90.0
    assert late.sum() >= 5 and np.all(np.abs(d["pitch"][late] - 40.0) < 2.0)
    for k in ("u", "v", "w", "speed_through_water"):
        np.testing.assert_allclose(d[k][late], 0.0, atol=1e-3)
    dn = np.diff(d["north"][late]) / np.diff(d["time"][late])
    np.testing.assert_allclose(dn[np.isfinite(dn)], 0.1, atol=1e-3)
    from scipy.io import netcdf_file
    with netcdf_file(tmp_path / "o" / "glider1_trajectory.nc", "r", mmap=False) as nc:
        assert nc.variables["u"].long_name == b"body surge velocity through the water"
        assert nc.variables["fin_angle"].units == b"degree"
    header = (tmp_path / "o" / "glider1_trajectory.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,north_m,east_m,depth_m,latitude_deg,")
    assert ",fin_angle_deg,thrust_N,thruster_power_W" in header


def test_bad_after_mission_names_the_line(tmp_path):
    p = _idle_scenario(tmp_path, extra="after_mission: swim\n")
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "simulate", str(p)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "idle.yaml:5" in r.stderr and "after_mission" in r.stderr


def test_summary_times_apart(tmp_path):
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "simulate",
                        str(_idle_scenario(tmp_path)), "--out", str(tmp_path / "o"),
                        "--after-mission", "drift", "--duration", "120"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    # set-up, loop and outputs are parts of the run; the process holds the run and imports
    assert s["setup_s"] > 0 and s["loop_s"] > 0 and s["outputs_s"] >= 0
    assert s["setup_s"] + s["loop_s"] + s["outputs_s"] <= s["run_s"] <= s["process_s"]
    assert s["realtime_factor"] == pytest.approx(120.0 / s["loop_s"])
    assert s["realtime_factor_process"] == pytest.approx(120.0 / s["process_s"])
    line = r.stdout.splitlines()[0]
    assert "2.0 min" not in line and "120.0 s simulated (ended: the duration)" in line
    assert "set-up" in line and "simulation loop" in line and "whole process" in line
    assert r.stderr.count("\r") == 0        # not a terminal: no progress line


def test_progress_line_format_and_terminal_rule():
    out = io.StringIO()
    assert not stream_wants_progress(out)          # not a terminal
    wall = [100.0]
    p = Progress(3600.0, True, stream=out, clock=lambda: wall[0])
    wall[0] = 110.0                                # 10 s of wall time later
    p.update(1800.0)
    wall[0] = 110.2
    p.update(2000.0)                               # within 0.5 s of the last: not drawn
    wall[0] = 120.0
    p.close(3600.0)
    first, last = out.getvalue().split("\r")[1:]
    # 1800 s simulated in 10 s of wall time: 180x, 1800 s more to go at that rate: 10 s
    assert "0.50 h of 1.00 h simulated" in first and "180x real time" in first
    assert "ETA 10 s" in first
    assert last.startswith("[####################] 1.00 h of 1.00 h") and last.endswith("\n")
    assert "180x real time  ETA 0 s" in last
    quiet = io.StringIO()
    q = Progress(10.0, False, stream=quiet)
    q.update(5.0)
    q.close()
    assert quiet.getvalue() == ""
    runs = io.StringIO()
    wall[0] = 0.0
    b = Progress(10, True, stream=runs, describe=runs_line(2), start=2,
                 clock=lambda: wall[0])
    wall[0] = 60.0
    b.update(6)             # 4 runs in 60 s: 4 to go, 60 s
    assert "6/10 runs done (2 finished before), 1 min 00 s elapsed, ETA 1 min 00 s" in \
        runs.getvalue()


def test_track_plot_says_start_and_end_in_its_legend(tmp_path, monkeypatch):
    """The markers are explained in words in the legend (once for all tracks), not by
    marker codes in the title."""
    from augdrake.io import plots
    kept, save = [], plots._save
    monkeypatch.setattr(plots, "_save", lambda fig, path: (kept.append(fig), save(fig, path)))
    t = np.arange(5.0)
    tracks = {n: dict(time=t, north=t * k, east=t) for k, n in ((1.0, "glider1"),
                                                                (2.0, "glider2"))}
    plots.track_figure(tracks, tmp_path / "track.png", title="two")
    (fig,) = kept
    ax = fig.axes[0]
    assert ax.get_title() == "two"
    assert [x.get_text() for x in ax.get_legend().get_texts()] == \
        ["glider1", "start", "end", "glider2"]
    assert (tmp_path / "track.png").stat().st_size > 5_000
