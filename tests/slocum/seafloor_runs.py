"""Helpers for the seafloor / altimeter flights: a small yo flight card written by the test, a
scenario over a flat or the shipped DEM bottom, and what a run leaves (summary, dba, log)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from augdrake.io.dba import read_dba
from augdrake.run import run_scenario
from augdrake.scenario import load_scenario

# Written for these tests (not a Teledyne file): abend, a surfacing that never comes in a test
# run, heading east; then the test's own behaviors.
MI_HEAD = """behavior: abend
    b_arg: overdepth(m)          60.0
{abend}
behavior: surface
    b_arg: start_when(enum)        12
    b_arg: when_secs(sec)        7200
    b_arg: end_action(enum)         1
behavior: set_heading
    b_arg: use_heading(bool)        1
    b_arg: heading_value(X)      1.57
"""
# ... and a yo between 3 m and ``dive``.
YO_MI = MI_HEAD + """behavior: yo
    b_arg: start_when(enum)         0
    b_arg: num_half_cycles_to_do(nodim) -1
    b_arg: d_target_depth(m)     {dive}
    b_arg: d_target_altitude(m)  {alt}
    b_arg: c_target_depth(m)        3
    b_arg: d_use_pitch(enum)        3
    b_arg: d_pitch_value(X)   -0.4538
    b_arg: c_use_pitch(enum)        3
    b_arg: c_pitch_value(X)    0.4538
    b_arg: end_action(enum)         2
{yo}
behavior: sensors_in
{sensors_in}
"""

SCENARIO = """name: {name}
origin: {{lat_deg: {lat}, lon_deg: {lon}}}
start_utc: "2021-04-10T14:52:00Z"
duration_s: {duration}
seed: 3
vehicles:
  - name: g
    vehicle: {vehicle}
{model}    start: {{north_m: 0.0, east_m: 0.0, depth_m: 0.0, heading_deg: 90.0}}
    mission:
      slocum:
        file: {mission}
{sensors}environment:
  bathymetry: {bathymetry}
outputs: {{plots: false, netcdf: false, sample_period_s: 4.0}}
"""
ALTIMETER = "    sensors:\n      altimeter: {{period_s: 4.0, max_range_m: 60.0{extra}}}\n"
WOODS_HOLE = (41.545, -70.69)         # the default scenario's origin: 13-16 m of water


def write_card(root: Path, *, dive=12, alt=3, yo="", abend="", sensors_in="") -> Path:
    (root / "missions").mkdir(parents=True)
    (root / "mafiles").mkdir()
    p = root / "missions" / "yo.mi"
    p.write_text(YO_MI.format(dive=dive, alt=alt, yo=yo, abend=abend, sensors_in=sensors_in))
    return p


def write_scenario(tmp_path: Path, mission: Path, *, bathymetry="{flat_depth_m: 10}",
                   duration=1200, origin=WOODS_HOLE, vehicle="field", kinematic=False,
                   altimeter=True) -> Path:
    """``altimeter``: False for none, True for the default one, or a dict of settings added to
    it (e.g. ``{"dropout": 0.0}``)."""
    extra = "".join(f", {k}: {v}" for k, v in altimeter.items()) if isinstance(altimeter, dict) \
        else ""
    sensors = ALTIMETER.format(extra=extra) if altimeter else ""
    text = SCENARIO.format(name="seafloor", lat=origin[0], lon=origin[1], duration=duration,
                           vehicle=vehicle, model="    model: kinematic\n" if kinematic else "",
                           mission=mission, sensors=sensors,
                           bathymetry=bathymetry)
    scn_path = tmp_path / "scenario.yaml"
    scn_path.write_text(text)
    return scn_path


def fly(tmp_path: Path, mission: Path, **scenario):
    """Run the scenario (``write_scenario``'s options); returns (summary of vehicle g, dba
    columns dict, log lines, output folder)."""
    scn_path = write_scenario(tmp_path, mission, **scenario)
    out = tmp_path / "out"
    res = run_scenario(load_scenario(scn_path), out, progress=False, plots=False)
    v = json.loads((out / "summary.json").read_text())["vehicles"]["g"]
    assert res.summary["error"] is None
    dba = next((out / "g").glob("*.dba"))
    _, names, _, data = read_dba(dba)
    cols = {n: data[:, i] for i, n in enumerate(names)}
    cols["t"] = cols["m_present_time"] - cols["m_present_time"][0]
    log = next((out / "g").glob("*.log")).read_text().splitlines()
    return v, cols, log, out


def dive_inflections(log) -> list[float]:
    """Depths (m) at which the yo's dive halves ended."""
    return [float(m.group(1)) for ln in log
            if (m := re.search(r"inflection at ([\d.]+) m \(dive half", ln))]


def altimeter_pings(out: Path) -> np.ndarray:
    """(time, altitude, valid) rows of the altimeter's ping log."""
    lines = (out / "g" / "altimeter.csv").read_text().splitlines()[1:]
    return np.array([[float(v) for v in ln.split(",")] for ln in lines]).reshape(-1, 3)
