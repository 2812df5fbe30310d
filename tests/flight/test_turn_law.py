"""The kinematic turn law psi' = (K + K_a alpha) U (fin - fin0) + K_l alpha U: dive/climb
asymmetry, the list's turn, their fit from heading data, and the refusal to fit them where the
fin does not move."""

import dataclasses
import math

import numpy as np
import pytest

from augdrake.calibrate import fit_turn
from augdrake.flightseries import prepare, replay_kinematic
from augdrake.io.flightdata import FlightData
from augdrake.physics import flight_model as fm
from augdrake.vehicles.flight_params import FlightModelParams
from augdrake.vehicles.params import load_vehicle

FP = FlightModelParams(glider_mass_kg=70.1, glider_volume_m3=69.72e-3, cd0=0.15,
                       turn_gain_per_m=0.15, turn_gain_alpha_per_m_rad=-2.0,
                       fin_neutral_rad=0.01, turn_time_constant_s=1e-3,
                       velocity_time_constant_s=1e-3, pitch_time_constant_s=1e-2)


def _record(fin, t_end=4000.0, seed=3, fp=FP):
    """Sawtooth yos (300 s dives and climbs at +-230 cc) on a 1 s base; the heading from the
    law itself (plus compass noise): what the fit must give back."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, 1.0)
    dive = (t // 300) % 2 == 0
    pumped = np.where(dive, -230e-6, 230e-6)
    k = fm.FlightConstants.from_params(fp)
    pitch = np.arctan(k.t1 * pumped + k.t3)
    p = np.full(t.size, 2e5)
    rho = np.full(t.size, 1004.0)
    al, U, _, _ = fm.steady_glide(fm.NUMPY, k, pitch, pumped, p, rho)
    fin = fin(t)
    rate = fm.turn_rate(fm.NUMPY, k, fin, U, al)
    psi = np.mod(np.concatenate([[1.0], 1.0 + np.cumsum(rate[1:])]) +
                 rng.normal(0, 0.002, t.size), 2 * math.pi)
    n = t.size
    return FlightData(path="synthetic", time=t, pressure=p, pitch=pitch, pumped=pumped,
                      battery=np.zeros(n), fin=fin, heading=psi, roll=np.zeros(n),
                      depth=np.full(n, 20.0), density=rho, speed_dvl=None, columns={},
                      notes=[])


def test_turn_rate_differs_on_dives_and_climbs():
    k = fm.FlightConstants.from_params(FP)
    d = _record(lambda t: np.full(t.size, math.radians(11.6)))
    al, U, _, _ = fm.steady_glide(fm.NUMPY, k, d.pitch, d.pumped, d.pressure, d.density)
    rate = np.degrees(fm.turn_rate(fm.NUMPY, k, d.fin, U, al))
    dive, climb = d.pitch < 0, d.pitch > 0
    # alpha < 0 on dives: K_a = -2 adds ~35 % to the rudder's turn there, takes it on climbs
    assert np.mean(rate[dive]) > 1.5 * np.mean(rate[climb]) > 0


def test_fit_recovers_gain_and_asymmetry():
    d = _record(lambda t: 0.12 * np.sin(2 * math.pi * t / 170.0) + 0.03)
    s = prepare(d, FP.pitch_sensor)
    tf = fit_turn(fm.FlightConstants.from_params(FP), s, np.abs(s.theta) > 0.1)
    assert tf.note == ""
    assert tf.gain == pytest.approx(0.15, rel=0.05)
    assert tf.gain_alpha == pytest.approx(-2.0, rel=0.15)
    assert tf.fin0 == pytest.approx(0.01, abs=0.003)


def test_fit_recovers_the_list_and_a_listed_glider_turns_opposite_ways_at_zero_fin():
    fp = dataclasses.replace(FP, turn_list_per_m_rad=0.09)      # comet-2016-174's 0.091
    k = fm.FlightConstants.from_params(fp)
    al, U, _, _ = fm.steady_glide(fm.NUMPY, k, np.array([-0.45, 0.45]), np.array(
        [-230e-6, 230e-6]), np.full(2, 2e5), np.full(2, 1004.0))
    at_fin0 = fm.turn_rate(fm.NUMPY, k, np.full(2, k.fin0), U, al)
    assert at_fin0[0] < 0 < at_fin0[1]          # dive to port, climb to starboard
    d = _record(lambda t: 0.12 * np.sin(2 * math.pi * t / 170.0) + 0.03, fp=fp)
    s = prepare(d, fp.pitch_sensor)
    tf = fit_turn(fm.FlightConstants.from_params(FP), s, np.abs(s.theta) > 0.1)
    assert tf.gain_list == pytest.approx(0.09, rel=0.1)
    assert tf.gain == pytest.approx(0.15, rel=0.05)
    assert tf.gain_alpha == pytest.approx(-2.0, rel=0.15)
    # and none is found where there is none
    d0 = _record(lambda t: 0.12 * np.sin(2 * math.pi * t / 170.0) + 0.03)
    tf0 = fit_turn(fm.FlightConstants.from_params(FP), prepare(d0, FP.pitch_sensor),
                   np.abs(prepare(d0, FP.pitch_sensor).theta) > 0.1)
    assert abs(tf0.gain_list) < 0.01


def test_constant_fin_is_not_identifiable():
    d = _record(lambda t: np.full(t.size, math.radians(11.6)))
    s = prepare(d, FP.pitch_sensor)
    tf = fit_turn(fm.FlightConstants.from_params(FP), s, np.abs(s.theta) > 0.1)
    assert tf.gain is None and tf.gain_alpha is None and "not identifiable" in tf.note


def test_kinematic_replay_heading_follows_the_law():
    d = _record(lambda t: 0.12 * np.sin(2 * math.pi * t / 170.0) + 0.03)
    s = prepare(d, FP.pitch_sensor)
    v = load_vehicle("field")
    sim = replay_kinematic(s, dataclasses.replace(v, flight_model=FP, model="kinematic"))
    err = np.remainder(sim["psi"] - d.heading + math.pi, 2 * math.pi) - math.pi
    assert np.max(np.abs(err)) < math.radians(1.0)      # over 4,000 s: the same law
