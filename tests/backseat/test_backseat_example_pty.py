"""The standalone example backseat driver flies the bsd_yo mission over a pty in lockstep: the
mission follows its dive-depth commands from the next cycle on, and two runs are identical."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bsd_sim import DRIVER, INI, Recorder, build_sim  # noqa: E402

from augdrake.backseat import attach_backseat  # noqa: E402

SIM_S = 560.0


def fly(tmp: Path, fetch_ini: bool = False):
    sim, mh = build_sim(tmp)
    rec = Recorder()
    ep = attach_backseat(sim, mh, "glider1", "pty", lockstep=True, timeout_s=5.0,
                         connect_timeout_s=20.0)
    mh.vehicles["glider1"].controller.add_cycle_hook(rec)
    cmd = [sys.executable, str(DRIVER), ep.address, "--max-wall-s", "60"]
    if not fetch_ini:
        cmd += ["--ini", str(INI)]
    bsd = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sim.Initialize()
        sim.AdvanceTo(SIM_S)
    finally:
        ep.close()                       # the driver sees the link close and exits
        try:
            out, err = bsd.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            bsd.kill()
            out, err = bsd.communicate()
    return rec, ep, out, err, bsd.returncode


def dive_turns(rec):
    """(t, depth) of every dive inflection the yo reported."""
    turns = []
    for t, text in rec.events:
        m = re.search(r"inflection at ([\d.]+) m \(dive half", text)
        if m:
            turns.append((t, float(m.group(1))))
    return turns


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return [fly(tmp_path_factory.mktemp(f"run{k}")) for k in range(2)]


def test_mission_follows_the_backseat_dive_depth(runs):
    rec, ep, out, err, rc = runs[0]
    assert rc == 0, err
    cmds = [(float(t), float(d)) for t, d in
            re.findall(r"bsd t=(\d+) dive \d+ bottom .*dive depth -> ([\d.]+) m", out)]
    assert cmds, out
    new = cmds[0][1]
    assert 4.0 <= new <= 9.0           # 14-15 m of water, 8 m clearance
    # the glider received it during cycle k and used it from cycle k+1 on (spec 9.1)
    t_rx = next(t for t, level, text in ep.stats.events
                if text.startswith(f"u_mission_param_a = {new:g} "))
    assert rec.at("u_mission_param_a", t_rx) == 11.0
    assert rec.at("u_mission_param_a", t_rx + 4.0) == new
    turns = dive_turns(rec)
    before = [d for t, d in turns if t <= t_rx]
    after = [d for t, d in turns if t > t_rx + 4.0]
    assert before and after, turns
    assert all(11.0 <= d < 12.0 for d in before)       # the mission's 11 m
    # every later dive turns at the target then in force (within one cycle of descent)
    for t, d in turns:
        if t > t_rx + 4.0:
            target = rec.at("u_mission_param_a", t)
            assert target <= d < target + 1.0, (t, d, target)
    assert max(after) < 10.0
    # the driver's status word arrives every cycle; lockstep never timed out
    assert ep.stats.timeouts == 0
    assert rec.rows[-1][1 + Recorder.NAMES.index("sci_generic_a")] >= 100
    assert ep.stats.waits >= ep.stats.cycles - 1 and ep.stats.cycles >= SIM_S / 4 - 1


def test_lockstep_runs_are_identical(runs):
    (rec1, _, out1, _, _), (rec2, _, out2, _, _) = runs
    assert len(rec1.rows) == len(rec2.rows)
    np.testing.assert_array_equal(np.array(rec1.rows), np.array(rec2.rows))   # NaN == NaN here
    assert rec1.events == rec2.events
    # the driver's decisions (its $BY line races the hangup at the end of the run)
    assert [ln for ln in out1.splitlines() if "$BY" not in ln] == \
        [ln for ln in out2.splitlines() if "$BY" not in ln]


def test_driver_fetches_its_index_map_over_the_link(tmp_path):
    """Without --ini the driver asks for extctl.ini with $FR and acknowledges every $FI
    chunk with $GO; lockstep waits for the transfer, so the run matches the --ini one."""
    global SIM_S
    saved, SIM_S = SIM_S, 200.0
    try:
        rec, ep, out, err, rc = fly(tmp_path, fetch_ini=True)
    finally:
        SIM_S = saved
    assert rc == 0, err
    assert "index map fetched: 14 entries" in out
    assert any("sent extctl.ini" in text for _, _, text in ep.stats.events)
    assert any(r[1 + Recorder.NAMES.index("sci_generic_a")] >= 100 for r in rec.rows)
