"""The console's GliderDOS mission commands (issue 21 section 1): ``loadmission FILE`` applies
a sensor-only file, ``run FILE.mi`` starts a mission once the last one ended, ``sequence``
starts several one after the other."""

import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bsd_sim import REPO, Recorder, build_sim  # noqa: E402

from augdrake.console import Console  # noqa: E402

# ends by itself: a surface at once, quitting the mission after its GPS fix (end_action 0)
QUICK = """behavior: abend
    b_arg: overdepth(m) 30
behavior: surface
    b_arg: start_when(enum) 0
    b_arg: end_action(enum) 0
    b_arg: gps_wait_time(s) 120
    b_arg: when_secs(sec) 120
"""


def setup(tmp_path):
    card = tmp_path / "card"
    shutil.copytree(REPO / "missions" / "woods_hole" / "mafiles", card / "mafiles")
    (card / "missions").mkdir()
    (card / "missions" / "setp.mi").write_text(
        "# loadmission file\nsensor: u_reqd_depth_at_surface(m) 3.5\nsensor: sci_generic_a(x) 7\n")
    (card / "missions" / "quick.mi").write_text(QUICK)
    (card / "missions" / "quick2.mi").write_text(QUICK.replace("overdepth(m) 30",
                                                               "overdepth(m) 31"))
    sim, mh = build_sim(tmp_path / "logs")
    con = Console(sim, mh, "glider1", end_time=3000.0)
    rec = Recorder()
    mh.vehicles["glider1"].controller.add_cycle_hook(rec)
    sim.Initialize()
    return card / "missions", sim, con, rec


def test_loadmission_then_run_and_sequence(tmp_path):
    missions, sim, con, rec = setup(tmp_path)
    # while bsd_yo.mi runs: the values arrive with the next cycle
    reply = con.execute(f"loadmission {missions / 'setp.mi'}")
    assert reply == "loadmission setp.mi: 2 sensor(s) (next cycle)"
    con.run(8)
    assert con.get("u_reqd_depth_at_surface") == 3.5 and con.get("sci_generic_a") == 7
    # run FILE.mi is refused while a mission runs; after an abort at the surface it starts
    assert con.execute(f"run {missions / 'quick.mi'}").startswith("? a mission is running")
    con.execute("abort")
    while con.engine().running and con.time < 900:
        con.run(20)                 # the abort sequence back to the surface
    assert not con.engine().running
    assert "setp.mi sets 2 sensor(s) and has no behaviors" in con.execute(
        f"run {missions / 'setp.mi'}")
    reply = con.execute(f"sequence {missions / 'quick.mi'} {missions / 'quick2.mi'}")
    assert reply.startswith("started quick.mi then quick2.mi; t = ")
    assert con.lines.index("mission quick.mi started") < con.lines.index(
        "mission quick2.mi started")
    eng = con.engine()
    assert eng.mission.name == "quick2" and not eng.running and eng.result == -1
    # the loadmission values hold for the new missions too
    assert eng.s["u_reqd_depth_at_surface"] == 3.5
    ended = [ln for ln in con.lines if ln.startswith("mission ended")]
    assert ended == ["mission ended: status 11", "mission ended: status -1",
                     "mission ended: status -1"]     # bsd_yo (abort), quick, quick2 (normal)
    logs = {p.name for p in (tmp_path / "logs" / "glider1").iterdir()}
    assert {"quick.dba", "quick2.dba", "bsd_yo.dba"} <= logs
    # a bare name is looked up in the running card's missions/ folder, case-insensitively
    since = eng.t - eng.t_last_surface
    assert con.execute("run QUICK.MI").startswith("started quick.mi; t = ")
    # the next mission's surfacing clock goes on from quick2's last surfacing, not from launch
    assert con.engine() is not eng and con.engine().since_surface0 == since > 0.0
    assert con.execute("run nosuch.mi").startswith("? no mission file nosuch.mi")
