"""Issue 23 live: `augdrake simulate --backseat pty --lockstep` while a backseat on the real
pseudo-terminal sends the three sentences that used to end the run ($FR/$FW + 300 characters,
$MD with 400-digit numbers, $SW,2:1e30,3:-1e30). Each is answered $ER, logged in the link's
and the mission's logs, and the run completes (exit 0) with the backseat's good values
applied."""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bsd_sim import SCENARIO  # noqa: E402
from test_backseat_garbage import Client  # noqa: E402

from augdrake.slocum.extctl import frame  # noqa: E402

HOSTILE = {
    "fr": "FR," + "a" * 300,
    "fw": "FW," + "b" * 300,
    "md": "MD," + "9" * 400 + "," + "9" * 400,
    "sw": "SW,2:1e30,3:-1e30",
}


def _backseat(link: Path, res: dict, errors: list):
    c = Client(lambda: os.open(str(link), os.O_RDWR | os.O_NOCTTY))
    try:
        t0 = time.monotonic()
        while not link.exists() and time.monotonic() - t0 < 60:
            time.sleep(0.05)
        c.open()
        res["hello"] = c.until_sd()
        c.exchange(frame("SW,4:1"))          # a heartbeat: the link-up cycle sends two $SD
        for key, body in HOSTILE.items():
            res[key] = c.exchange(frame(body))
        res["good"] = c.exchange(frame("SW,0:12.5"))
        res["after"] = c.exchange(frame("SW,4:3"))
    except Exception as e:  # reported by the test
        errors.append(e)
    finally:
        c.close()


def test_the_issue_sentences_over_a_pty_are_answered_and_the_run_completes(tmp_path):
    link, out = tmp_path / "extctl", tmp_path / "out"
    sim = subprocess.Popen(
        [sys.executable, "-m", "augdrake.cli.main", "simulate", str(SCENARIO), "--duration",
         "120", "--out", str(out), "--no-plots", "--backseat", "pty", "--backseat-link",
         str(link), "--lockstep", "--json-summary"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    res, errors = {}, []
    th = threading.Thread(target=_backseat, args=(link, res, errors), daemon=True)
    th.start()
    try:
        stdout, stderr = sim.communicate(timeout=300)
    finally:
        if sim.poll() is None:
            sim.kill()
        th.join(timeout=30)
    assert sim.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert not errors, errors

    def er(key):
        return [ln for ln in res[key] if ln.startswith("$ER")]
    assert er("fr")[0].startswith("$ER,file not found,aaaa")
    assert "$FI*0F" in res["fr"]                       # the transfer is closed as for a miss
    assert er("fw")[0].startswith("$ER,bad file name,bbbb")
    assert er("md")[0].startswith("$ER,bad MD,9999")
    assert [e.split(":")[0] for e in er("sw")] == ["$ER,value refused,2 u_mission_param_c",
                                                   "$ER,value refused,3 u_mission_param_d"]
    assert er("good") == [] and er("after") == []
    log = (out / "glider1" / "extctl.log").read_text()
    for text in ("rejected: file not found: " + "a" * 300, "rejected: bad file name: " + "b" * 300,
                 "rejected: bad MD: " + "9" * 400,
                 "rejected: value refused: 2 u_mission_param_c: goto_wpt wpt_x: 1e+30",
                 "rejected: value refused: 3 u_mission_param_d: goto_wpt wpt_y: -1e+30",
                 "u_mission_param_a = 12.5 (next cycle)"):
        assert text in log, text
    mlog = (out / "glider1" / "bsd_yo.log").read_text()
    assert "extctl: rejected: value refused" in mlog
    summary = json.loads(stdout)
    assert summary["vehicles"]["_backseat"]["connects"] == 1
    assert not any(p.name.startswith("bbbb") for p in out.rglob("*"))
