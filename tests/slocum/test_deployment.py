"""A deployment's own settings and state: the vehicle file's Slocum limits under autoexec.mi and
the mission, the stored current estimate and surfacing clock at launch, and the summary's
surfacing/abort counts of a short flown mission."""

import json
import math
import textwrap
from pathlib import Path

import pytest

from augdrake.run import behavior_log_counts, run_scenario
from augdrake.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]

ABEND = """behavior: abend
    b_arg: overtime(s)          {overtime}
    b_arg: samedepth_for(sec)   -1
    b_arg: stalled_for(sec)     -1
"""

YO = """behavior: yo
    b_arg: start_when(enum)      0
    b_arg: d_target_depth(m)    {deep}
    b_arg: c_target_depth(m)     4
    b_arg: d_use_pitch(enum)     3
    b_arg: d_pitch_value(X)     -0.4538
    b_arg: c_use_pitch(enum)     3
    b_arg: c_pitch_value(X)      0.4538
    b_arg: num_half_cycles_to_do(nodim) -1
    b_arg: end_action(enum)      2
"""

HEADING = """behavior: set_heading
    b_arg: use_heading(enum)     1
    b_arg: heading_value(X)      0.0
    b_arg: start_when(enum)      0
"""


def card(tmp_path, mi_text, autoexec=None, name="t.mi"):
    """A flight card (missions/, mafiles/, config/) holding one mission."""
    for d in ("missions", "mafiles", "config"):
        (tmp_path / d).mkdir(exist_ok=True)
    if autoexec is not None:
        (tmp_path / "config" / "autoexec.mi").write_text(autoexec)
    p = tmp_path / "missions" / name
    p.write_text(mi_text)
    return p


def scenario(tmp_path, mi_path, *, duration_s=1200, vehicle="comet", extra_vehicle="",
             current=(0.0, 0.0, 0.0)):
    text = textwrap.dedent(f"""\
        name: deployment_test
        origin: {{lat_deg: 54.75, lon_deg: 15.10}}
        start_utc: "2016-06-23T17:51:00Z"
        duration_s: {duration_s}
        seed: 3
        vehicles:
          - name: g
            vehicle: {vehicle}
            mission:
              slocum:
                file: {mi_path}
        """) + textwrap.indent(textwrap.dedent(extra_vehicle), "    ") + textwrap.dedent(f"""\
        environment:
          current_ned_m_s: [{current[0]}, {current[1]}, {current[2]}]
          water_density_kg_m3: 1004.0     # comet's calibration water (Bornholm Basin)
        outputs: {{sample_period_s: 10.0, plots: false, netcdf: false, sensor_logs: false}}
        """)
    p = tmp_path / "scn.yaml"
    p.write_text(text)
    return load_scenario(p)


# ------------------------------------------------------------------ summary counts

def test_summary_counts_each_surfacing_and_each_abort_once(tmp_path):
    """Two timed surfacings (start_when 6 every 240 s underwater, end_action 2) and then the
    abend overtime abort at 1000 s: the summary says 2 surfacings and 1 abort, as the log shows."""
    mi = card(tmp_path, ABEND.format(overtime=1000) + """
behavior: surface
    b_arg: start_when(enum)      6
    b_arg: when_secs(sec)      240
    b_arg: end_action(enum)      2
    b_arg: gps_wait_time(s)    120
    b_arg: sensor_input_wait_time(sec) 10
    b_arg: gps_postfix_wait_time(sec) 20
""" + YO.format(deep=15) + HEADING)
    res = run_scenario(scenario(tmp_path, mi, duration_s=2400), tmp_path / "out",
                       progress=False, plots=False)
    v = res.summary["vehicles"]["g"]
    log = (tmp_path / "out" / "g" / "t.log").read_text().splitlines()
    ups = [ln for ln in log if "SUBSTATE 1 -> 2" in ln]
    assert len(ups) == 2
    assert v["surfacings"] == 2
    assert sum(" ABORT 8 MS_ABORT_OVERTIME" in ln for ln in log) == 1
    assert any("MISSION ENDED status 8" in ln for ln in log)
    assert v["aborts"] == 1 and v["abort_code"] == 8
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["vehicles"]["g"][
        "surfacings"] == 2


def test_behavior_log_counts_a_climb_that_sank_back_as_one_surfacing():
    lines = ["1.0 10.0 behavior surface_1: STATE Waiting for Activation -> Active",
             "2.0 20.0 behavior surface_1: SUBSTATE 1 -> 2",
             "3.0 30.0 behavior surface_1: sank to 3.5 m at the surface, climbing again",
             "3.0 30.0 behavior surface_1: SUBSTATE 2 -> 1",
             "4.0 40.0 behavior surface_1: SUBSTATE 1 -> 2",
             "5.0 50.0 behavior surface_1: STATE Active -> Waiting for Activation",
             "6.0 60.0 behavior surface_1: SUBSTATE 1 -> 2",
             "7.0 70.0 ABORT 7 MS_ABORT_OVERDEPTH: depth 31.0 m > 30 m (at depth 31.0 m)",
             "8.0 80.0 MISSION ENDED status 7 MS_ABORT_OVERDEPTH: abort sequence reached the "
             "surface"]
    assert behavior_log_counts(lines) == dict(waypoints_reached=0, surfacings=2, aborts=1)
