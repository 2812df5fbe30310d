"""Calibration + validation against real Slocum records (comet, shipped in tests/data; the GPL
pitch-servo and deep-glider records from the shared data folder), with
the targets of issue 9 and the reference numbers of the data README."""

import dataclasses

import numpy as np
import pytest

from augdrake.calibrate import calibrate_dynamic, calibrate_kinematic
from augdrake.turnfit import FIN_LIFT_SLOPE_RANGE, ROLL_DAMPING_RANGE, ROLL_SIDESLIP_RANGE
from augdrake.io.flightdata import read_flight_csv
from augdrake.validate import validate
from augdrake.vehicles.flight_params import FlightModelParams, PitchSensor
from augdrake.vehicles.params import DATA_DIR, load_vehicle

pytestmark = pytest.mark.slow


def _comet(test_data):
    return read_flight_csv(test_data / "flight" / "comet-2016-174_ctd.csv")


def _comet_fit(test_data, rho0=1004.0):
    fp = FlightModelParams(glider_volume_m3=69.72e-3, pitch_sensor=PitchSensor(0.86, -0.004))
    return calibrate_kinematic(_comet(test_data), fp, zmin=10, zmax=35, rho0=rho0)


def test_comet_reproduces_published_steady_state_calibration(test_data):
    """README: C_D0 = 0.1496, m_g = 70.103 kg (V_g 69.72 L fixed), RMS_raw 3.92, RMS_60s
    0.31 cm/s, with the depth rate from a constant 1004 kg/m^3 as gliderflight used."""
    kf = _comet_fit(test_data)
    assert kf.params.cd0 == pytest.approx(0.1496, abs=0.001)
    assert kf.params.glider_mass_kg == pytest.approx(70.103, abs=0.01)
    assert 100 * kf.steady["mse"] ** 0.5 == pytest.approx(3.92, abs=0.05)


def test_comet_kinematic_mode_targets(test_data):
    kf = _comet_fit(test_data)
    v = dataclasses.replace(load_vehicle("field"), flight_model=kf.params, model="kinematic")
    m, _, _ = validate(_comet(test_data), v, "kinematic", zmin=10, zmax=35, rho0=1004.0)
    assert m["w_rms60_cm_s"] <= 0.40
    assert m["speed_rms_cm_s"] <= 3.0
    assert abs(m["speed_bias_cm_s"]) < 2.0
    assert m["pitch_rms_deg"] <= 2.0
    assert len(m["casts"]) >= 30
    # Turning (the heading autopilot holds course: per-cast turn rates of ~0.1 deg/s). The
    # fitted law: 0.055 / 0.045 deg/s RMS error on dives / climbs, 5.9 deg heading RMS
    # (0.068 / 0.114 and 8.7 deg without the list term K_l: comet turns opposite ways on
    # dives and climbs at zero fin, -0.06 / +0.12 deg/s, and the law now does too).
    assert kf.turn.gain_alpha is not None and kf.turn.r > 0.6
    assert kf.turn.gain_list > 0
    assert m["turn_zero_fin_model_dive_deg_s"] < 0 < m["turn_zero_fin_model_climb_deg_s"]
    assert m["turn_casts"] >= 30
    assert m["turn_rate_err_dive_deg_s"] <= 0.10 and m["turn_rate_err_climb_deg_s"] <= 0.10
    assert m["heading_rms_deg"] <= 7.0


@pytest.mark.parametrize("name", ["comet", "comet_dynamic"])
def test_shipped_comet_vehicles_validate(test_data, name):
    v = load_vehicle(str(DATA_DIR / f"{name}.yaml"))
    assert v.model == ("dynamic" if name.endswith("dynamic") else "kinematic")
    m, _, _ = validate(_comet(test_data), v, v.model, zmin=10, zmax=35, rho0=1004.0)
    assert m["w_rms60_cm_s"] <= 0.40 and m["speed_rms_cm_s"] <= 3.0
    assert m["pitch_rms_deg"] <= 1.5
    # Turning: comet_dynamic's yaw damping is fitted to the rudder's turn (N_r -15.1 N m s/rad
    # with the fin lift slope 1.0) and its list (y_g 0.18 mm) to the turn at zero fin, its fin
    # neutral the kinematic law's fin0: 0.072 / 0.036 deg/s on dives / climbs, heading RMS
    # 6.4 deg (5.8 with the neutral at 0; 10.6 with N_r fitted to the casts'
    # mean turn rates); comet (kinematic law): 0.055 / 0.045, 5.9 deg (0.068 / 0.114 and 8.7
    # before its list term K_l).
    assert m["turn_rate_err_dive_deg_s"] <= 0.10 and m["turn_rate_err_climb_deg_s"] <= 0.15
    assert m["heading_rms_deg"] <= 7.0
    if v.model == "dynamic":
        # the rudder's turn in the window: measured 0.044 / 0.079 (deg/s)/deg, the file
        # 0.056 / 0.070 (0.020 / 0.025 with N_r fitted to the casts' mean turn rates)
        for d in ("dive", "climb"):
            assert m[f"turn_per_fin_model_{d}"] == pytest.approx(m[f"turn_per_fin_obs_{d}"],
                                                                  rel=0.3)
        # The roll per fin, measured -0.0124 / +0.0349 rad/rad on dives / climbs; the file
        # (K_p -4.5, C_l,beta -0.376) -0.0131 / +0.0344 (before the roll moments: -0.036 /
        # -0.025, the fin's roll alone).
        assert m["roll_per_fin_model_dive"] < 0 < m["roll_per_fin_model_climb"]
        for d in ("dive", "climb"):
            assert m[f"roll_per_fin_model_{d}"] == pytest.approx(m[f"roll_per_fin_obs_{d}"],
                                                                 abs=0.006)


@pytest.mark.parametrize("name", ["amadeus-2014-204", "sebastian-2014-204"])
def test_pitch_servo_gliders_kinematic(shared_data, name):
    """README: m_g = 60 kg fixed, V_g 58.68 L, C_D0 0.137/0.138; pitch RMS target 2 deg."""
    d = read_flight_csv(shared_data / "flight" / f"{name}_ctd.csv")
    kf = calibrate_kinematic(d, FlightModelParams(glider_mass_kg=60.0), fit=("cd0", "vg"))
    assert kf.params.glider_volume_m3 == pytest.approx(58.68e-3, abs=0.05e-3)
    assert kf.params.cd0 == pytest.approx(0.138, abs=0.01)
    v = dataclasses.replace(load_vehicle("field"), flight_model=kf.params, model="kinematic")
    m, _, _ = validate(d, v, "kinematic")
    assert m["pitch_rms_deg"] <= 2.0
    assert m["w_rms60_cm_s"] <= 1.0


def test_ammonite_deep_glider_compressibility(shared_data):
    """README: V_g 58.34 L, eps 5.28e-10 /Pa, C_D0 0.095; trim T4 1.89 /kbar."""
    d = read_flight_csv(shared_data / "flight" / "ammonite-2008-028_flightinput.csv")
    kf = calibrate_kinematic(d, FlightModelParams(glider_mass_kg=60.0),
                             fit=("cd0", "vg", "eps"), trim_pressure=True)
    p = kf.params
    assert p.glider_volume_m3 == pytest.approx(58.34e-3, abs=0.1e-3)
    assert p.compressibility_per_pa == pytest.approx(5.28e-10, rel=0.15)
    assert p.pitch_t4_per_pa * 1e8 == pytest.approx(1.89, rel=0.2)
    v = dataclasses.replace(load_vehicle("field"), flight_model=p, model="kinematic")
    m, _, _ = validate(d, v, "kinematic")
    assert m["w_rms60_cm_s"] <= 1.0 and m["pitch_rms_deg"] <= 1.0


def _half(d, first):
    """The first or second half of a record by time (calibrate on one, validate on the
    other: the out-of-sample numbers of issue 22)."""
    tm = d.time[0] + 0.5 * (d.time[-1] - d.time[0])
    sel = d.time < tm if first else d.time >= tm
    return dataclasses.replace(d, **{f.name: getattr(d, f.name)[sel]
                                     for f in dataclasses.fields(d)
                                     if isinstance(getattr(d, f.name), np.ndarray)})


_SETUPS = {
    "comet-2016-174": (FlightModelParams(glider_volume_m3=69.72e-3,
                                         pitch_sensor=PitchSensor(0.86, -0.004)),
                       ("cd0", "mg"), dict(zmin=10, zmax=35, rho0=1004.0)),
    "amadeus-2014-204": (FlightModelParams(glider_mass_kg=60.0), ("cd0", "vg"), {}),
    "sebastian-2014-204": (FlightModelParams(glider_mass_kg=60.0), ("cd0", "vg"), {}),
}


@pytest.fixture(scope="module")
def out_of_sample(request):
    """Both modes calibrated on each record's first half and validated on its second (one
    fit per dataset for the module: the 6-DOF fit takes ~0.5-1 min on comet)."""
    cache = {}

    def get(name):
        if name not in cache:
            fp, fit, win = _SETUPS[name]
            # comet ships with the tests; the pitch-servo records are in the shared folder only
            data = request.getfixturevalue("test_data" if name.startswith("comet")
                                           else "shared_data")
            d = read_flight_csv(data / "flight" / f"{name}_ctd.csv")
            a, b = _half(d, True), _half(d, False)
            kf = calibrate_kinematic(a, fp, fit=fit, **win)
            df = calibrate_dynamic(a, load_vehicle("field"), kf.params, **win,
                                   t2_identified=not kf.trim_note)
            vk = dataclasses.replace(load_vehicle("field"), flight_model=kf.params,
                                     model="kinematic")
            mk, _, _ = validate(b, vk, "kinematic", **win)
            md, _, _ = validate(b, df.vehicle, "dynamic", **win)
            cache[name] = (kf, df, mk, md)
        return cache[name]
    return get


def test_comet_dynamic_mode_out_of_sample(out_of_sample):
    """Issue 22: the 6-DOF mode's out-of-sample w RMS60 and pitch RMS no worse than the
    kinematic mode's, pitch <= 1.5 deg; measured (second half): 6-DOF 0.289 cm/s and 0.392 deg,
    kinematic 0.313 cm/s and 0.526 deg. The fit converges by its stopping tests within the
    bounds, C_M negative (lift moment aft of the CB) but inside its physical range."""
    kf, df, mk, md = out_of_sample("comet-2016-174")
    assert df.vehicle.model == "dynamic"
    assert not any("guard" in n for n in df.notes), df.notes
    assert df.fitted["battery_mass_kg"] == pytest.approx(7.8)      # T2 not identifiable
    assert 0.002 <= df.fitted["cg_below_cb_m"] <= 0.02
    assert md["w_rms60_cm_s"] <= mk["w_rms60_cm_s"]
    assert md["pitch_rms_deg"] <= min(mk["pitch_rms_deg"], 1.5)
    assert md["w_rms60_all_gt3m_cm_s"] < mk["w_rms60_all_gt3m_cm_s"]   # the inflections
    assert md["speed_rms_cm_s"] <= 4.0 and mk["speed_rms_cm_s"] <= 4.0
    # The fin's roll on dives is a third of the base vehicle's: the lift slope goes to its
    # lower bound (FIN_LIFT_SLOPE_RANGE), and the yaw damping to -15.5 N m s/rad for the
    # rudder's turn (base -12).
    assert df.fitted["fin_lift_slope_per_rad"] == pytest.approx(FIN_LIFT_SLOPE_RANGE[0])
    assert -25.0 < df.fitted["yaw_damping_n_m_s_rad"] < -12.0
    # The rudder's turn, (deg/s) per deg of fin on the second half: measured 0.041 / 0.086
    # on dives / climbs, modelled 0.058 / 0.068 (0.021 / 0.024 when N_r was fitted to the
    # casts' mean turn rates: a waypoint turn took the model 2.5-3x as long).
    for d in ("dive", "climb"):
        assert md[f"turn_per_fin_model_{d}"] == pytest.approx(md[f"turn_per_fin_obs_{d}"],
                                                              rel=0.45)
    # The list: comet turns at zero fin -0.094 deg/s on dives and +0.156 on climbs; a lateral
    # CG offset of 0.16 mm (fitted on the first half) turns the model -0.120 / +0.084 and
    # lists it 1.1 deg (comet's roll sensor reads 3.7: the rest is the sensor's offset).
    assert 5e-5 < df.fitted["cg_lateral_m"] < 1e-3
    # and says what the roll sensor reads beyond the list: comet's +3.7 deg against 1.2
    note = next(n for n in df.notes if "the list fitted to the turn" in n)
    offset = float(note.split("an offset of about ")[1].split(" deg")[0])
    assert 1.5 < offset < 3.5, note
    for who in ("obs", "model"):
        assert md[f"turn_zero_fin_{who}_dive_deg_s"] < -0.05
        assert md[f"turn_zero_fin_{who}_climb_deg_s"] > 0.05
    # Turning out of sample: 0.087 / 0.029 deg/s on dives / climbs, heading RMS 5.9 deg
    # against the kinematic law's 6.6 (11.1 and 9.9 without the lists and the rudder's turn).
    assert md["turn_rate_err_dive_deg_s"] <= 0.10 and md["turn_rate_err_climb_deg_s"] <= 0.10
    assert md["heading_rms_deg"] <= min(7.0, mk["heading_rms_deg"])
    # The roll: the glider rolls out of a rudder turn on dives and into it on climbs
    # (measured on the second half -0.0154 / +0.0378 rad per rad of fin). The fin alone
    # rolls the model out of it on both (-0.0194 / +0.0007 before the roll moments); with
    # the roll damping (K_p -4.0 N m s/rad, strip theory -4.7) and the sideslip roll
    # (C_l,beta -0.39 m/rad) fitted on the first half: -0.0096 / +0.0309.
    assert md["roll_per_fin_obs_dive"] < 0 < md["roll_per_fin_obs_climb"]
    assert md["roll_per_fin_model_dive"] < 0 < md["roll_per_fin_model_climb"]
    assert md["roll_per_fin_model_climb"] >= 0.5 * md["roll_per_fin_obs_climb"]
    assert ROLL_DAMPING_RANGE[0] < df.fitted["roll_damping_n_m_s_rad"] < ROLL_DAMPING_RANGE[1]
    assert df.fitted["roll_damping_n_m_s_rad"] != -5.0            # the base vehicle's
    assert ROLL_SIDESLIP_RANGE[0] < df.fitted["roll_sideslip_per_rad"] < 0.0


@pytest.mark.parametrize("name", ["amadeus-2014-204", "sebastian-2014-204"])
def test_pitch_servo_gliders_dynamic_out_of_sample(out_of_sample, name):
    """The battery moves in casts, so T2 is measured and the battery mass, z_cg and tank
    lever come from T1 and T2 within the bounds (amadeus: battery at its 1.2x bound, 9.36 kg;
    sebastian: C_M at its lift-moment bound). Measured out of sample (6-DOF / kinematic):
    amadeus w RMS60 0.772 / 0.863 cm/s, pitch 1.261 / 1.288 deg; sebastian 0.587 / 0.721
    cm/s, 0.889 / 0.975 deg (before the glide start, the pitch least squares and the fin fit
    the 6-DOF had 0.93 / 0.89 cm/s and 1.51 / 0.94 deg)."""
    kf, df, mk, md = out_of_sample(name)
    assert not kf.trim_note
    # 4 + 3 (amadeus) and 4 + 4 (sebastian) casts in the first half: the roll moments are
    # not fitted to slopes that few casts give (they stay the base vehicle's)
    assert any("roll damping and sideslip roll not identifiable" in n for n in df.notes)
    assert df.fitted["roll_sideslip_per_rad"] == 0.0
    assert df.fitted["fin_neutral_rad"] == kf.params.fin_neutral_rad   # the turn law's fin0
    assert md["pitch_rms_deg"] <= 1.5
    assert md["w_rms60_cm_s"] <= mk["w_rms60_cm_s"]
    # heading RMS 6-DOF / kinematic: amadeus 20.2 / 24.1 deg, sebastian 10.3 / 11.1 (21.5
    # before the rudder's turn and the list: its zero-fin turns, +0.19 / -0.23 deg/s, are a
    # list's; amadeus' -0.11 / -0.11 a rudder trim's, its fin neutral 3.0 deg, which took its
    # climbs' turn-rate error from 0.112 to 0.070 deg/s)
    assert md["heading_rms_deg"] <= min(30.0, mk["heading_rms_deg"])
    assert md["turn_rate_err_climb_deg_s"] <= 0.25
    lo, hi = (f * 7.8 for f in (0.5, 1.2))
    assert lo <= df.fitted["battery_mass_kg"] <= hi
    assert FIN_LIFT_SLOPE_RANGE[0] <= df.fitted["fin_lift_slope_per_rad"] <= \
        FIN_LIFT_SLOPE_RANGE[1]


@pytest.mark.parametrize("name", ["amadeus-2014-204", "sebastian-2014-204"])
def test_pitch_servo_gliders_dynamic_no_worse_than_kinematic(out_of_sample, name):
    """Issue 22's target on the pitch-servo gliders (numbers in the test above; amadeus'
    pitch has 0.027 deg to spare, 0.006 before the fin neutral)."""
    kf, df, mk, md = out_of_sample(name)
    assert md["w_rms60_cm_s"] <= mk["w_rms60_cm_s"]
    assert md["pitch_rms_deg"] <= min(mk["pitch_rms_deg"], 1.5)
