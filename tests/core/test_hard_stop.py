"""Ctrl-C works whatever the integrator is doing (issue 23): a run stuck inside a step, in C
code where no Python signal handler can run, still stops on SIGINT then SIGTERM, and keeps the
rows it wrote."""

import signal
import subprocess
import sys
import time

from augdrake.io.trajectory import read_trajectory_csv

# The current layer blocks in libc's sleep (C code, no Python bytecode) from t = 300 s on:
# the integrator is stuck inside a derivative evaluation, as with a spinning model.
STUCK = '''
import ctypes, sys
from augdrake.environment import currents
from augdrake.run import run_scenario
from augdrake.scenario import load_scenario
libc = ctypes.CDLL(None)
real = currents.UniformCurrent.velocity_ned
def stuck(self, t, n, e, d):
    if t > 300.0:
        print("STUCK", flush=True)
        libc.sleep(600)
    return real(self, t, n, e, d)
currents.UniformCurrent.velocity_ned = stuck
run_scenario(load_scenario(sys.argv[1]), sys.argv[2], progress=False, plots=False)
'''


def test_sigint_then_sigterm_stops_a_stuck_run_and_keeps_its_rows(tmp_path, yo_scenario):
    scn = tmp_path / "yo.yaml"
    scn.write_text(yo_scenario(layer="{type: uniform, north_mps: 0.1, east_mps: 0.0}",
                               duration_s=3600))
    script = tmp_path / "stuck.py"
    script.write_text(STUCK)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, str(script), str(scn), str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        if p.stdout.readline().strip() != "STUCK":     # blocks until the run is stuck
            raise AssertionError(f"the run ended before it was stuck: {p.communicate()[1]}")
        p.send_signal(signal.SIGINT)          # asks for a stop at the end of the step: none comes
        time.sleep(0.5)
        assert p.poll() is None
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)    # a bound for a broken build, not a measurement
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "stuck in a step" in err and "Traceback" not in err
    d = read_trajectory_csv(out / "glider1_trajectory.csv")
    # rows every 10 s up to the stuck step, the last one complete
    assert 25 <= len(d["time"]) and 250.0 <= d["time"][-1] <= 300.0
