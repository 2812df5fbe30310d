"""The 6-DOF roll-moment fit (turnfit._fit_roll_moments) recovers the roll damping and the
sideslip roll of a known glider from the roll it flies: comet's record with its measured
actuators, the roll and heading replaced by a replay of a 'true' vehicle."""

import dataclasses

import numpy as np
import pytest
import yaml

from augdrake import turnfit
from augdrake import config
from augdrake.flightseries import depth_window, find_casts, prepare, replay_dynamic, \
    roll_per_fin, running_mean
from augdrake.io.flightdata import read_flight_csv
from augdrake.vehicles.params import DATA_DIR, load_vehicle

pytestmark = pytest.mark.slow


def test_roll_damping_and_sideslip_roll_are_recovered(test_data):
    d = read_flight_csv(test_data / "flight" / "comet-2016-174_ctd.csv")
    tm = d.time[0] + 0.5 * (d.time[-1] - d.time[0])
    sel = d.time < tm
    d = dataclasses.replace(d, **{f.name: getattr(d, f.name)[sel] for f in
                                  dataclasses.fields(d)
                                  if isinstance(getattr(d, f.name), np.ndarray)})
    v0 = load_vehicle(str(DATA_DIR / "comet_dynamic.yaml"))
    truth = turnfit._with_roll_moments(v0, -1.0, -12.0)
    s = prepare(d, v0.flight_model.pitch_sensor, 1004.0)
    sim = replay_dynamic(s, truth, rtol=1e-4, input_step_s=2.0)
    s = dataclasses.replace(s, data=dataclasses.replace(d, roll=sim["roll"],
                                                        heading=sim["psi"]))
    win = depth_window(s, 10, 35)
    fin_s = running_mean(s.fin, s.t, 30.0)
    sels = [win & (s.theta < 0), win & (s.theta > 0)]
    g_obs = np.array([roll_per_fin(s.t, s.data.roll, fin_s, x) for x in sels])
    assert g_obs[0] < 0 < g_obs[1]          # as the real comet: out of the turn on dives
    start = turnfit._with_roll_moments(truth, 0.0, -5.0)

    def unit(_sim):
        return 1.0

    v, note = turnfit._fit_roll_moments(s, start, fin_s, sels, g_obs, "synthetic", unit,
                                    lambda v, c: v, 6, 0.002)
    assert "guard" not in note
    assert v.damping.K_p_n_m_s_rad == pytest.approx(-12.0, rel=0.15)
    assert v.hull_hydrodynamics.roll_sideslip_per_rad == pytest.approx(-1.0, rel=0.15)
    assert len(find_casts(s)) >= 18
    # the fitted vehicle is plain floats: calibrate --out writes it (numpy scalars once broke
    # the YAML dump)
    yaml.safe_dump(config.to_dict(v))
