"""Benchmarks (f)/(g) (issue 24): the shipped synthetic shelf DEM is what its script writes, the
flight card matches the field glider, and the yo turns 3-4 m above the DEM by the altimeter."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from augdrake.environment.dem import DemConfig, load_dem
from augdrake.geo import LocalFrame
from augdrake.run import read_trajectory_csv, run_scenario
from augdrake.scenario import load_scenario

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _make_shelf_dem():
    spec = importlib.util.spec_from_file_location("make_shelf_dem",
                                                  BENCH / "make_shelf_dem.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_shipped_dem_is_the_script_output(tmp_path):
    mod = _make_shelf_dem()
    out = mod.write(tmp_path / "shelf.nc")
    shipped = BENCH / "scenarios" / "shelf" / "shelf_dem.nc"
    assert out.read_bytes() == shipped.read_bytes()
    assert shipped.stat().st_size < 1_000_000
    dem = load_dem(DemConfig(file=shipped), LocalFrame(*mod.ORIGIN))
    d = dem.depth[np.isfinite(dem.depth)]
    assert 34.0 < d.min() < 36.0 and 44.0 < d.max() < 47.0
    # the slope runs north-west (shallow) to south-east (deep)
    assert dem.depth_at(8000.0, -8000.0) < 37.5 < 42.5 < dem.depth_at(-8000.0, 8000.0)


def test_flight_cards_match_the_field_glider():
    for name in ("f_shelf_kinematic.yaml", "g_shelf_dynamic.yaml"):
        assert load_scenario(BENCH / "scenarios" / name).actuator_limit_warnings() == []


def test_kinematic_yo_turns_on_the_altimeter_3_to_4_m_off_the_bottom(tmp_path):
    scn = load_scenario(BENCH / "scenarios" / "f_shelf_kinematic.yaml")
    res = run_scenario(scn, tmp_path, duration_s=2400.0, progress=False, plots=False)
    v = res.summary["vehicles"]["glider1"]
    assert v["seafloor_contacts"] == 0 and v["aborts"] == 0
    d = read_trajectory_csv(tmp_path / "glider1_trajectory.csv")
    z = np.asarray(d["depth"])
    dem = load_dem(scn.environment.bathymetry, LocalFrame(41.05, -70.55))
    alt = dem.depth_at(np.asarray(d["north"]), np.asarray(d["east"])) - z
    i = np.arange(1, len(z) - 1)
    bottom = i[(z[i] >= z[i - 1]) & (z[i] > z[i + 1]) & (z[i] > 20.0)]
    top = i[(z[i] <= z[i - 1]) & (z[i] < z[i + 1]) & (z[i] > 1.0) & (z[i] < 20.0)]
    assert len(bottom) >= 3 and len(top) >= 2
    assert np.all((alt[bottom] > 3.0) & (alt[bottom] < 4.0))     # d_target_altitude 4 m
    assert np.all((z[top] > 3.0) & (z[top] < 5.0))               # c_target_depth 6 m
