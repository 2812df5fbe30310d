"""`augdrake simulate --backseat pty --lockstep` with the standalone example driver."""

import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_simulate_cli_with_example_backseat_in_lockstep(tmp_path):
    link = tmp_path / "extctl"
    sim = subprocess.Popen(
        [sys.executable, "-m", "augdrake.cli.main", "simulate",
         str(REPO / "examples" / "bsd_scenario.yaml"), "--duration", "900", "--out",
         str(tmp_path / "out"), "--no-plots", "--backseat", "pty", "--backseat-link",
         str(link), "--lockstep", "--json-summary"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not link.exists() and time.monotonic() - t0 < 60:
            time.sleep(0.1)
        drv = subprocess.run([sys.executable, str(REPO / "examples" / "backseat_driver.py"),
                              str(link)], capture_output=True, text=True, timeout=180)
        out, err = sim.communicate(timeout=180)
    finally:
        if sim.poll() is None:
            sim.kill()
    assert sim.returncode == 0, err
    import json
    s = json.loads(out)
    assert s["vehicles"]["_backseat"]["connects"] >= 1
    assert s["vehicles"]["_backseat"]["timeouts"] == 0
    assert "dive depth ->" in drv.stdout + drv.stderr   # the driver moved the dive target
