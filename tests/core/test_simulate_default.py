"""The minimal mission runner and the README's default run."""

import json
import subprocess
import sys

import numpy as np
import pytest

from augdrake.io.trajectory import read_trajectory_csv
from augdrake.run import run_scenario
from augdrake.scenario import MISSIONS_DIR, load_scenario

YO = MISSIONS_DIR / "yo_open_loop.yaml"


@pytest.fixture(scope="module")
def run600(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    scn = load_scenario(YO)
    return run_scenario(scn, out, duration_s=900.0, progress=False), out


def test_yo_between_target_depths(run600):
    res, out = run600
    d = read_trajectory_csv(out / "glider1_trajectory.csv")
    after_first = d["time"] > 200
    z = d["depth"][after_first]
    # Inflects at the 4 s control cycle after crossing: a little past the targets.
    assert 18.0 <= z.max() < 20.0
    assert 1.5 < z.min() <= 3.0
    v = res.summary["vehicles"]["glider1"]
    assert v["dives"] >= 3
    pitch = d["pitch"][after_first]
    steady = np.abs(np.abs(pitch) - 26) < 1.5
    assert steady.mean() > 0.5  # most of the time at the +-26 deg trim
    # The work the integrator did, not the wall time (benchmarks/ measure speed): 900 s in
    # 428 steps and 7,364 derivative evaluations today; a regression that makes the
    # variable-step integrator crawl (a discontinuous right-hand side) shows here.
    assert res.summary["steps"] < 1000 and res.summary["derivative_evaluations"] < 15_000


def test_outputs_written(run600):
    res, out = run600
    from scipy.io import netcdf_file
    with netcdf_file(out / "glider1_trajectory.nc", "r", mmap=False) as nc:
        assert nc.Conventions == b"CF-1.8"
        depth = nc.variables["depth"]
        assert depth.positive == b"down"
        rows = read_trajectory_csv(out / "glider1_trajectory.csv")
        np.testing.assert_array_equal(nc.variables["depth"][:], rows["depth"])
    s = json.loads((out / "summary.json").read_text())
    assert s["simulated_s"] == pytest.approx(900.0)
    assert (out / "glider1_depth.png").stat().st_size > 10_000
    assert (out / "track.png").stat().st_size > 10_000


def test_deterministic(tmp_path):
    scn = load_scenario(YO)
    a = run_scenario(scn, tmp_path / "a", duration_s=300.0, progress=False, plots=False)
    b = run_scenario(scn, tmp_path / "b", duration_s=300.0, progress=False, plots=False)
    assert (tmp_path / "a" / "glider1_trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "glider1_trajectory.csv").read_bytes()
    assert a.summary["steps"] == b.summary["steps"]


def test_bad_scenario_key(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(YO.read_text().replace("duration_s: 3600", "duraton_s: 3600"))
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "simulate", str(p)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "duraton_s: unknown key" in r.stderr
    assert "Traceback" not in r.stderr
