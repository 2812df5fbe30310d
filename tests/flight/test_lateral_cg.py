"""The 6-DOF model's lateral CG offset y_g (mass.cg_lateral_m): it lists the glider by about
y_g / z_cg and turns a diving and a climbing glider opposite ways at zero fin, the turn at zero
fin the comet record shows (-0.04 deg/s on dives, +0.07 on climbs, with its +3.7 deg roll)."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from augdrake.physics import glider as phys
from augdrake.physics.scalar import FLOAT, GENERIC
from augdrake.vehicles.params import load_vehicle


def _steady(y_g, battery_m, ballast_m3, rho=1005.8, fin_rad=0.0):
    v = load_vehicle("comet_dynamic")
    # the list alone: the file's own fin neutral (-0.35 deg) set to zero
    v = dataclasses.replace(v, mass=dataclasses.replace(v.mass, cg_lateral_m=y_g),
                            fin=dataclasses.replace(v.fin, neutral_rad=0.0))
    c = phys.GliderConstants.from_params(v)

    def f(t, x):
        return phys.glider_derivatives(FLOAT, c, list(x), battery_m, ballast_m3, fin_rad, 0.0,
                                       (0.0, 0.0, 0.0), rho)
    sol = solve_ivp(f, (0.0, 600.0), [0, 0, 100.0, 0, 0, 0, 0.2, 0, 0, 0, 0, 0],
                    rtol=1e-8, atol=1e-10, dense_output=True)
    ts = np.linspace(400.0, 600.0, 201)
    X = sol.sol(ts)
    w = float(np.mean(np.gradient(X[2], ts)))
    return (w, math.degrees(float(np.mean(X[3]))),
            math.degrees(np.polyfit(ts, np.unwrap(X[5]), 1)[0]))


def test_lateral_cg_lists_the_glider_and_turns_dives_and_climbs_apart():
    y_g = 5e-4
    z_g = load_vehicle("comet_dynamic").mass.cg_below_cb_m
    w_d, roll_d, turn_d = _steady(y_g, 0.008, 2e-4)      # nose down, heavy: a dive
    w_c, roll_c, turn_c = _steady(y_g, -0.008, -2e-4)    # nose up, light: a climb
    assert w_d > 0.05 and w_c < -0.05
    # the list: y_g / z_cg (3.7 deg) within the pitch's cos(theta) and the turn's roll
    for roll in (roll_d, roll_c):
        assert roll == pytest.approx(math.degrees(y_g / z_g), rel=0.15)
    # listed to starboard, the diving glider turns to port and the climbing one to starboard
    assert turn_d < -0.03 and turn_c > 0.03
    # and none of it without the offset
    for dive in (True, False):
        _, roll0, turn0 = _steady(0.0, 0.008 if dive else -0.008, 2e-4 if dive else -2e-4)
        assert abs(roll0) < 1e-6 and abs(turn0) < 1e-6


def test_lateral_cg_moments_on_autodiff_as_on_float():
    from pydrake.autodiffutils import AutoDiffXd
    c = dataclasses.replace(phys.GliderConstants.from_params(load_vehicle("field")), y_g=4e-4)
    x = [10.0, 5.0, 30.0, 0.05, -0.4, 1.0, 0.3, 0.04, 0.02, 0.01, 0.005, 0.02]
    ref = phys.glider_derivatives(FLOAT, c, x, 0.005, 1e-4, 0.1, 0.0, (0.1, 0.0, 0.0), 1025.0)
    ad = phys.glider_derivatives(GENERIC, c, [AutoDiffXd(xi) for xi in x], 0.005, 1e-4, 0.1,
                                 0.0, (0.1, 0.0, 0.0), 1025.0)
    assert [a.value() for a in ad] == pytest.approx(list(ref), rel=1e-12, abs=1e-15)
    # the roll and yaw accelerations move, by the restoring moments y_g W cos(theta)cos(phi)
    # and y_g W sin(theta)
    c0 = dataclasses.replace(c, y_g=0.0)
    base = phys.glider_derivatives(FLOAT, c0, x, 0.005, 1e-4, 0.1, 0.0, (0.1, 0.0, 0.0), 1025.0)
    changed = {i for i in range(12) if ref[i] != base[i]}
    assert changed <= {7, 9, 11} and {9, 11} <= changed


def test_shipped_vehicles_have_no_lateral_offset_but_comet_dynamic():
    for name in ("field", "slocum_shallow", "slocum_deep", "comet"):
        assert load_vehicle(name).mass.cg_lateral_m == 0.0


def test_a_listed_glider_spirals_faster_on_dives_than_on_climbs():
    """Issue 22's North Sea spiral: fin held at 11.6 deg, -10 deg of roll on dives and climbs,
    the glider turned 0.96 deg/s on dives and 0.26 on climbs. comet_dynamic (fitted in the
    Baltic on another glider) listed to -10 deg: 0.67 / 0.18 deg/s, the same 3.7 : 1 (without
    a list 0.33 / 0.87: the other way round, as the roll rate p = -sin(theta) psi' rolls it)."""
    z_g = load_vehicle("comet_dynamic").mass.cg_below_cb_m
    y_g = -math.radians(10.0) * z_g
    fin = math.radians(11.6)
    _, roll_d, turn_d = _steady(y_g, 0.008, 2e-4, fin_rad=fin)
    _, roll_c, turn_c = _steady(y_g, -0.008, -2e-4, fin_rad=fin)
    assert roll_d == pytest.approx(-10.0, abs=1.5) and roll_c == pytest.approx(-10.0, abs=1.5)
    assert turn_d > 2.5 * turn_c > 0
    assert 0.4 < turn_d < 1.5


def test_the_fin_neutral_is_the_fin_that_flies_straight():
    """fin.neutral_rad (the kinematic turn law's fin0, which calibrate gives the 6-DOF model):
    at that fin the rudder makes no side force; at zero fin the glider turns as one with a
    neutral of 0 does at minus that fin."""
    v = load_vehicle("comet_dynamic")
    v = dataclasses.replace(v, mass=dataclasses.replace(v.mass, cg_lateral_m=0.0))
    shifted = dataclasses.replace(v, fin=dataclasses.replace(v.fin, neutral_rad=0.05))
    zero = dataclasses.replace(v, fin=dataclasses.replace(v.fin, neutral_rad=0.0))
    x = [0, 0, 30.0, 0.0, -0.4, 0.0, 0.3, 0.0, 0.02, 0.0, 0.0, 0.0]

    def f(p, fin):
        c = phys.GliderConstants.from_params(p)
        return phys.glider_derivatives(FLOAT, c, x, 0.008, 2e-4, fin, 0.0, (0, 0, 0), 1005.8)
    straight = f(shifted, 0.05)
    assert straight[9:] == pytest.approx(f(zero, 0.0)[9:], abs=1e-15)
    assert f(shifted, 0.0) == pytest.approx(f(zero, -0.05), rel=1e-12, abs=1e-15)
    assert abs(f(shifted, 0.0)[11]) > 1e-4          # and it does turn there
