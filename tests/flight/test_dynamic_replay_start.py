"""A 6-DOF replay of a record cut mid-cast starts in the glide, not at rest (the
out-of-sample halves of issue 22 start at depth: from rest the 6-DOF spent its first minute
accelerating, 10-20 cm/s of w error, while the kinematic replay starts gliding)."""

import dataclasses

import numpy as np
import pytest

from augdrake.flightseries import GLIDE_START_MIN_DEPTH_M, prepare, replay_dynamic
from augdrake.io.flightdata import read_flight_csv
from augdrake.vehicles.params import DATA_DIR, load_vehicle

pytestmark = pytest.mark.slow


def test_submerged_record_starts_gliding(test_data):
    v = load_vehicle(str(DATA_DIR / "comet_dynamic.yaml"))
    d = read_flight_csv(test_data / "flight" / "comet-2016-174_ctd.csv")
    z = d.pressure / (np.nanmedian(d.density) * 9.81)
    # 30 min of record from the first sample below 20 m on a dive after the first hour
    i0 = int(np.flatnonzero((d.time > d.time[0] + 3600.0) & (z > 20.0)
                            & (np.gradient(z) > 0))[0])
    sel = slice(i0, int(np.searchsorted(d.time, d.time[i0] + 1800.0)))
    part = dataclasses.replace(d, **{f.name: getattr(d, f.name)[sel]
                                     for f in dataclasses.fields(d)
                                     if isinstance(getattr(d, f.name), np.ndarray)})
    s = prepare(part, v.flight_model.pitch_sensor, 1004.0)
    assert s.z[0] > GLIDE_START_MIN_DEPTH_M
    sim = replay_dynamic(s, v, lateral=False)
    first = s.t < s.t[0] + 30.0
    # measured: diving at ~10 cm/s; the model within 2 cm/s of it from the first sample on
    assert np.mean(s.w_obs[first]) < -0.05
    assert abs(sim["w_up"][0] - np.mean(s.w_obs[first])) < 0.02
    assert abs(np.mean(sim["w_up"][first] - s.w_obs[first])) < 0.02
    assert sim["theta"][0] == pytest.approx(s.theta[0])        # the record's first pitch
