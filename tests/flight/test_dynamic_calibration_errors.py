"""The 6-DOF calibration's failures are one-line errors, and its bounds hold."""

import dataclasses
import math

import numpy as np
import pytest

from augdrake.calibrate import BOUNDS, _Replayer, munk_cm
from augdrake.errors import InputError
from augdrake.flightseries import prepare
from augdrake.io.flightdata import FlightData
from augdrake.vehicles.params import load_vehicle


def _record(n=600):
    t = np.arange(float(n))
    pumped = np.full(n, -230e-6)
    z = np.full(n, 20.0)
    return FlightData(path="rec.csv", time=t, pressure=z * 1e4, pitch=np.full(n, -0.4),
                      pumped=pumped, battery=np.zeros(n), fin=np.zeros(n),
                      heading=np.zeros(n), roll=np.zeros(n), depth=z,
                      density=np.full(n, 1025.0), speed_dvl=None, columns={}, notes=[])


def test_a_trial_that_flies_vertical_is_a_one_line_error():
    """A trim offset 30 cm forward pitches the glider straight down: the Euler singularity
    (once a traceback, and no YAML) becomes an InputError naming the stage and the trial."""
    v = load_vehicle("field")
    v = dataclasses.replace(v, mass=dataclasses.replace(v.mass, trim_offset_x_m=0.3))
    d = _record()
    rep = _Replayer(prepare(d, v.flight_model.pitch_sensor), d.path, 2.0)
    with pytest.raises(InputError) as e:
        rep(v, "trim-geometry fit")
    msg = e.value.one_line()
    assert msg.startswith("rec.csv: 6-DOF calibration failed in the trim-geometry fit")
    assert "Euler" in msg and "\n" not in msg


def test_munk_bound_from_the_added_masses():
    """field: Z_wdot -48.57 kg, X_udot -1.82 kg, hull radius 0.105 m: 2 * 46.75 / (1025 *
    pi * 0.105^2) = 2.64, above the paper's hull-only 0.63."""
    v = load_vehicle("field")
    assert munk_cm(v, 1025.0) == pytest.approx(2 * 46.75 / (1025 * math.pi * 0.105 ** 2),
                                               rel=1e-3)
    assert munk_cm(v, 1025.0) > v.hull_hydrodynamics.cm_per_rad > 0
    assert BOUNDS.battery_fraction[1] * v.mass.battery_mass_kg < 10.4   # issue 22's battery
