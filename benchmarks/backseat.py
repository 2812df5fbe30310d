"""Benchmark: the extctl backseat link on the backseat-driven example scenario.

Cases (examples/bsd_scenario.yaml, the full diagram: 6-DOF plant, tide, DEM, altimeter):
- ``no backseat``: the same mission with nobody on the link (the baseline);
- ``lockstep pty`` / ``lockstep tcp``: the example driver (a separate Python process) answers
  every $SD burst and the simulator waits for it: ms per cycle over the baseline and the
  realtime factor with the backseat attached;
- ``paced Nx``: free-running with ``Simulator.set_target_realtime_rate(N)``: the measured rate;
- codec: us per framed sentence out and per parsed sentence in.

``--sim-s`` simulated seconds per case (default 1800), ``--paced-s`` for the paced case,
``--json`` one JSON object.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "examples" / "bsd_scenario.yaml"
DRIVER = REPO / "examples" / "backseat_driver.py"
INI = REPO / "examples" / "bsd_card" / "science" / "config" / "extctl.ini"


def build(log_dir):
    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import load_scenario
    from augdrake.simconfig import make_simulator, simulator_config_from_dict
    scn = load_scenario(SCENARIO)
    diagram, mh = build_mission_diagram(scn, log_dir=Path(log_dir))
    sim = make_simulator(diagram, simulator_config_from_dict(scn.simulator))
    mh.install(sim)
    return sim, mh


def case(sim_s: float, transport: str | None, *, lockstep=True, rate=None):
    from augdrake.backseat import attach_backseat
    with tempfile.TemporaryDirectory() as tmp:
        sim, mh = build(tmp)
        ep = bsd = None
        if transport is not None:
            ep = attach_backseat(sim, mh, "glider1", transport, lockstep=lockstep,
                                 timeout_s=5.0, connect_timeout_s=20.0, realtime_factor=rate)
            addr = ep.address if transport == "pty" else "tcp:" + ep.address
            bsd = subprocess.Popen([sys.executable, str(DRIVER), addr, "--ini", str(INI),
                                    "--max-wall-s", "600"], stdout=subprocess.DEVNULL)
            if not lockstep:
                ep._wait_connection(20.0)
        sim.Initialize()
        t0 = time.perf_counter()
        sim.AdvanceTo(sim_s)
        wall = time.perf_counter() - t0
        row = {"sim_s": sim_s, "wall_s": wall, "realtime_factor": sim_s / wall}
        if ep is not None:
            st = ep.stats
            row |= {"cycles": st.cycles, "timeouts": st.timeouts,
                    "wait_ms_per_cycle": 1e3 * st.wait_s / max(st.cycles, 1),
                    "bytes_out": st.bytes_out, "bytes_in": st.bytes_in}
            ep.close()
            bsd.wait(timeout=20)
        for h in mh.vehicles.values():
            h.controller.close_log()
        return row


def codec(n=20000):
    from augdrake.slocum.extctl import ExtctlSession, frame, load_extctl_ini, parse_line
    body = "SD,6:1618066320,7:12.625,8:3.25,9:1.5708,10:4133.3483,11:-7041.6877"
    t = time.perf_counter()
    for _ in range(n):
        frame(body)
    t_frame = (time.perf_counter() - t) / n
    line = frame(body).decode()
    t = time.perf_counter()
    for _ in range(n):
        parse_line(line)
    t_parse = (time.perf_counter() - t) / n
    s = ExtctlSession(load_extctl_ini(INI))
    data = frame("SW,0:6.5,1:2,2:-7041.6877,3:4133.3483") * 100
    t = time.perf_counter()
    for _ in range(n // 100):
        s.feed(data)
        s.take_pending()
    t_sw = (time.perf_counter() - t) / n
    return {"frame_us": t_frame * 1e6, "parse_us": t_parse * 1e6, "sw_feed_us": t_sw * 1e6}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sim-s", type=float, default=1800.0)
    p.add_argument("--paced-s", type=float, default=200.0)
    p.add_argument("--rate", type=float, default=100.0, help="paced case real-time factor")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    case(200.0, None)           # warm-up: first-use costs (imports, DEM tiles) out of the baseline
    res = {"no backseat": case(a.sim_s, None),
           "lockstep pty": case(a.sim_s, "pty"),
           "lockstep tcp": case(a.sim_s, "tcp"),
           f"paced {a.rate:g}x pty": case(a.paced_s, "pty", lockstep=False, rate=a.rate),
           "codec": codec()}
    base = res["no backseat"]["wall_s"]
    for k in ("lockstep pty", "lockstep tcp"):
        r = res[k]
        r["overhead_ms_per_cycle"] = 1e3 * (r["wall_s"] - base) / r["cycles"]
    if a.json:
        print(json.dumps(res, indent=1))
        return
    for k, r in res.items():
        print(f"{k:18s} " + "  ".join(f"{n} {v:.4g}" if isinstance(v, float) else f"{n} {v}"
                                       for n, v in r.items()))


if __name__ == "__main__":
    main()
