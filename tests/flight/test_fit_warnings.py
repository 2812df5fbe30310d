"""A kinematic fit the steady model cannot explain is said so (a pilot's record with the
pressure in dbar or the pitch sign flipped used to give C_D0 ~ 1e5 without a word)."""

import dataclasses

from augdrake.calibrate import calibrate_kinematic
from augdrake.io.flightdata import read_flight_csv
from augdrake.vehicles.flight_params import FlightModelParams, PitchSensor

FP = FlightModelParams(glider_volume_m3=69.72e-3, pitch_sensor=PitchSensor(0.86, -0.004))


def _fit(d):
    return calibrate_kinematic(d, FP, zmin=10, zmax=35, rho0=1004.0)


def test_comet_fits_without_a_warning_and_a_misread_record_warns(test_data):
    d = read_flight_csv(test_data / "flight" / "comet-2016-174_ctd.csv")
    good = _fit(d)
    assert good.warnings == [] and 0.1 < good.params.cd0 < 0.2
    # pitch logged with the other sign: the glider "dives nose up"
    flipped = _fit(dataclasses.replace(d, pitch=-d.pitch))
    assert any("unexplained" in w for w in flipped.warnings), flipped.warnings
    # the pump column of a glider that pumped the other way round
    pump = _fit(dataclasses.replace(d, pumped=-d.pumped))
    assert pump.warnings, (pump.params.cd0, pump.steady)
