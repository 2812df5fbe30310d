"""Ballast for the deployment: the Baltic-fitted comet in 1024 kg/m3 water cannot dive (and
says so by how many grams), aborts with the firmware's samedepth abort instead of floating for
the rest of the run, and flies once re-ballasted; the shipped Slocum classes fly the default
mission's yo."""

import argparse
import dataclasses
import textwrap

import numpy as np
import pandas as pd
import pytest

from augdrake.cli.scenario import run_check
from augdrake.run import run_scenario
from augdrake.scenario import DEFAULT_SCENARIO, load_scenario
from augdrake.vehicles.ballast import neutral_density, pump_authority, reballast
from augdrake.vehicles.params import load_vehicle

MI = """behavior: abend
    b_arg: overtime(s)          -1
    b_arg: samedepth_for(sec)   600
    b_arg: samedepth_for_sample_time(s) 30
behavior: yo
    b_arg: start_when(enum)      0
    b_arg: d_target_depth(m)    30
    b_arg: c_target_depth(m)     4
    b_arg: d_use_pitch(enum)     3
    b_arg: d_pitch_value(X)     -0.4538
    b_arg: c_use_pitch(enum)     3
    b_arg: c_pitch_value(X)      0.4538
    b_arg: num_half_cycles_to_do(nodim) -1
    b_arg: end_action(enum)      2
behavior: set_heading
    b_arg: use_heading(enum)     1
    b_arg: heading_value(X)      0.0
    b_arg: start_when(enum)      0
"""


def _scenario(tmp_path, vehicle="comet", ballast="", duration_s=1500, water="1024.0"):
    for d in ("missions", "mafiles", "config"):
        (tmp_path / d).mkdir(parents=True, exist_ok=True)
    (tmp_path / "missions" / "t.mi").write_text(MI)
    text = textwrap.dedent(f"""\
        name: ballast_test
        origin: {{lat_deg: 54.26, lon_deg: 7.45}}
        start_utc: "2014-07-24T17:03:00Z"
        duration_s: {duration_s}
        seed: 3
        vehicles:
          - name: g
            vehicle: {vehicle}
            {ballast}
            mission: {{slocum: {{file: missions/t.mi}}}}
        environment:
          water_density_kg_m3: {water}
        outputs: {{sample_period_s: 10.0, plots: false, netcdf: false, sensor_logs: false}}
        """)
    p = tmp_path / "scn.yaml"
    p.write_text(text)
    return p


def test_reballasting_adds_lead_at_fixed_volume():
    """comet (fitted neutral in 1005.5 kg/m3) trimmed for 1024: m_g = 1024 V_g (+1.29 kg of
    lead), V_g unchanged; the 6-DOF file keeps its displaced volume m_dry / rho_ref."""
    k = load_vehicle("comet")
    assert neutral_density(k) == pytest.approx(1005.47, abs=0.01)
    k2 = reballast(k, 1024.0)
    assert k2.flight_model.glider_volume_m3 == k.flight_model.glider_volume_m3
    assert k2.flight_model.glider_mass_kg == pytest.approx(1024.0 * 0.06972)
    assert k2.flight_model.glider_mass_kg - k.flight_model.glider_mass_kg == \
        pytest.approx(1.292, abs=0.002)
    d = load_vehicle("comet_dynamic")
    d2 = reballast(d, 1024.0)

    def volume(p):
        m = p.mass
        return (m.hull_mass_kg + m.battery_mass_kg + m.neutral_ballast_mass_kg) / \
            p.reference_density_kg_m3
    assert volume(d2) == pytest.approx(volume(d), rel=1e-12)
    assert d2.mass.hull_mass_kg - d.mass.hull_mass_kg == pytest.approx(1.293, abs=0.002)
    assert d2.mass.battery_mass_kg == d.mass.battery_mass_kg     # lead, not battery
    # neutral at 20 m: the hull is compressed there (eps p), so a little less lead
    k3 = reballast(k, 1024.0, 20.0)
    assert k3.flight_model.glider_mass_kg == pytest.approx(
        1024.0 * 0.06972 * (1.0 - 5e-10 * 1024.0 * 9.81 * 20.0))


def test_pump_authority_in_grams():
    """At full pump (230 cc in) the Baltic comet is still 1056 g (kinematic) / 1059 g (6-DOF)
    buoyant in 1024 kg/m3; in its own water it can dive and climb; a glider trimmed 2 kg
    heavy cannot climb."""
    for name, grams in (("comet", 1056), ("comet_dynamic", 1059)):
        msgs = pump_authority(load_vehicle(name), lambda d: 1024.0, 30.0)
        assert len(msgs) == 1 and msgs[0].startswith("cannot dive at the surface")
        assert f"still {grams} g buoyant" in msgs[0]
        assert pump_authority(load_vehicle(name), lambda d: 1005.5, 30.0) == []
        assert pump_authority(reballast(load_vehicle(name), 1024.0), lambda d: 1024.0,
                              30.0) == []
    heavy = reballast(load_vehicle("comet"), 1005.5 + 2.0 / 0.06972)
    msgs = pump_authority(heavy, lambda d: 1005.5, 30.0)
    assert len(msgs) == 1 and msgs[0].startswith("cannot climb at the surface")
    # a deep glider neutral at the surface (pump 0) in constant water: its hull shrinks
    # 308 cc at 1000 m, more than the 270 cc pump
    deep = load_vehicle("slocum_deep")
    assert pump_authority(deep, lambda d: 1025.0, 1000.0) == []
    msgs = pump_authority(reballast(deep, 1025.0), lambda d: 1025.0, 1000.0)
    assert len(msgs) == 1 and msgs[0].startswith("cannot climb below")


def test_neutral_at_depth_in_the_scenario_water(tmp_path):
    """ballast: {neutral_at_depth_m: 20} in a profile 1020 -> 1026 kg/m3 over 40 m: neutral in
    1023 kg/m3 with the hull compressed by the pressure at 20 m."""
    p = _scenario(tmp_path, ballast="ballast: {neutral_at_depth_m: 20}", water="1024.0")
    text = p.read_text().replace("water_density_kg_m3: 1024.0", "water: {type: profile, "
                                 "depth_m: [0, 40], density_kg_m3: [1020.0, 1026.0]}")
    p.write_text(text)
    scn = load_scenario(p)
    v = scn.vehicle_params(scn.vehicles[0])
    assert v.flight_model.glider_mass_kg == pytest.approx(
        1023.0 * 0.06972 * (1.0 - 5e-10 * 1023.0 * 9.81 * 20.0), rel=1e-9)
    assert v.reference_density_kg_m3 == pytest.approx(1023.0)


def test_bad_ballast_section_is_one_line_error(tmp_path):
    from augdrake.errors import InputError
    p = _scenario(tmp_path, ballast="ballast: {neutral_density_kg_m3: 1024, "
                                    "neutral_at_depth_m: 5}")
    with pytest.raises(InputError) as e:
        load_scenario(p)
    assert "exactly one of" in str(e.value) and "scn.yaml" in str(e.value)


def test_unballasted_comet_is_flagged_and_aborts_samedepth(tmp_path, capsys):
    """scenario check and the run's start say 'cannot dive ... by 1056 g'; the run, pump at full
    and still at the surface, ends with MS_ABORT_SAMEDEPTH_FOR (10) once samedepth_for (600 s)
    has passed, not at the end of its 4 h."""
    p = _scenario(tmp_path, duration_s=4 * 3600)
    assert run_check(argparse.Namespace(scenario=str(p))) == 0
    out = capsys.readouterr().out
    assert "WARNING: vehicle g (comet, kinematic, dive target 30 m) cannot dive at the " \
           "surface" in out and "still 1056 g buoyant in 1024.0 kg/m3" in out
    res = run_scenario(load_scenario(p), tmp_path / "out", progress=False, plots=False)
    assert "cannot dive at the surface" in capsys.readouterr().err
    v = res.summary["vehicles"]["g"]
    assert v["abort_code"] == 10
    log = (tmp_path / "out" / "g" / "t.log").read_text()
    assert "ABORT 10 MS_ABORT_SAMEDEPTH_FOR" in log
    tr = pd.read_csv(tmp_path / "out" / "g_trajectory.csv")
    assert tr.depth_m.max() < 1.0
    assert 600.0 < tr.time_s.iloc[-1] < 700.0


@pytest.mark.parametrize("vehicle,w_dive,w_climb", [("comet", -0.162, 0.178),
                                                    ("comet_dynamic", -0.174, 0.175)])
def test_reballasted_comet_dives_and_climbs_in_1024(tmp_path, capsys, vehicle, w_dive, w_climb):
    """The same run with ballast: {neutral_density_kg_m3: 1024}: no warning, yo 4-30 m with
    median vertical speed (m/s, + up) on dives and climbs between 8 and 26 m as measured."""
    p = _scenario(tmp_path, vehicle=vehicle, ballast="ballast: {neutral_density_kg_m3: 1024}",
                  duration_s=1500)
    assert run_check(argparse.Namespace(scenario=str(p))) == 0
    assert "WARNING" not in capsys.readouterr().out
    res = run_scenario(load_scenario(p), tmp_path / "out", progress=False, plots=False)
    v = res.summary["vehicles"]["g"]
    assert v["abort_code"] is None
    tr = pd.read_csv(tmp_path / "out" / "g_trajectory.csv")
    assert tr.depth_m.max() > 29.0
    mid = (tr.depth_m > 8) & (tr.depth_m < 26)
    dives = tr.vertical_speed_m_s[mid & (tr.ballast_volume_m3 > 1e-4)]
    climbs = tr.vertical_speed_m_s[mid & (tr.ballast_volume_m3 < -1e-4)]
    assert len(dives) > 20 and len(climbs) > 20
    assert np.median(dives) == pytest.approx(w_dive, abs=0.015)
    assert np.median(climbs) == pytest.approx(w_climb, abs=0.015)


@pytest.mark.parametrize("vehicle,min_inflections", [("slocum_shallow", 8), ("slocum_deep", 2)])
def test_shipped_classes_fly_the_default_yo(tmp_path, vehicle, min_inflections):
    """The default scenario (bb_yo.mi, yo 2-11 m in Buzzards Bay) flown 15 min by each class:
    no pump warning, it dives below 8 m and inflects (the deep glider's 2 cc/s oil pump makes
    its turns slow)."""
    scn = load_scenario(DEFAULT_SCENARIO)
    scn.vehicles[0] = dataclasses.replace(scn.vehicles[0], vehicle=vehicle)
    assert scn.pump_authority_warnings() == []
    res = run_scenario(scn, tmp_path / "out", duration_s=900, progress=False, plots=False)
    v = res.summary["vehicles"]["glider1"]
    assert v["abort_code"] is None
    tr = pd.read_csv(tmp_path / "out" / "glider1_trajectory.csv")
    assert tr.depth_m.max() > 8.0
    assert v["inflections"] >= min_inflections
    sl = load_vehicle(vehicle).slocum_sensors()
    assert sl["f_max_working_depth"] == (200.0 if vehicle == "slocum_shallow" else 1000.0)


def test_autoexec_pump_limit_beyond_the_vehicle_is_flagged(tmp_path):
    """A deep glider's autoexec.mi letting the firmware command 260 cc on a 230 cc pump: every
    inflection would wait out its 900 s pump timeout, blind to the altimeter (it went to the
    bottom of 40 m water). The shipped benchmark card now matches its vehicle; a copy of it
    with the old 290 cc safety maximum is flagged, naming the autoexec lines."""
    import shutil
    from pathlib import Path
    bench = Path(__file__).resolve().parents[2] / "benchmarks" / "scenarios"
    assert load_scenario(bench / "b_shelf_40.yaml").actuator_limit_warnings() == []
    shutil.copytree(bench / "flightcard", tmp_path / "flightcard")
    shutil.copy(bench / "b_shelf_40.yaml", tmp_path / "b.yaml")
    auto = tmp_path / "flightcard" / "config" / "autoexec.mi"
    auto.write_text(auto.read_text().replace("f_de_oil_vol_safety_max(cc)  260",
                                             "f_de_oil_vol_safety_max(cc)  290"))
    tide = bench.parent.parent / "missions" / "buzzards_bay" / "data"
    text = (tmp_path / "b.yaml").read_text().replace(
        "../../missions/buzzards_bay/data/ACT1951_1_Annual_2021.csv",
        str(tide / "ACT1951_1_Annual_2021.csv"))
    (tmp_path / "b.yaml").write_text(text)
    (w,) = load_scenario(tmp_path / "b.yaml").actuator_limit_warnings()
    assert "x_de_oil_vol_max 260 cc" in w and "autoexec.mi:6" in w and "230 cc" in w
