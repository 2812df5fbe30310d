"""The 6-DOF model's sideslip roll moment (physics.glider.sideslip_roll_moment): sign, size and
that it is absent at its default."""

import dataclasses

import pytest

from augdrake.physics import glider as phys
from augdrake.physics.scalar import FLOAT
from augdrake.vehicles.params import load_vehicle


def _roll_accel(c, v):
    x = [0.0] * 12
    x[2], x[6], x[7] = 20.0, 0.3, v
    return phys.glider_derivatives(FLOAT, c, x, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 1025.0)[9]


def test_sideslip_to_starboard_rolls_to_port_by_the_coefficient():
    c0 = phys.GliderConstants.from_params(load_vehicle("field"))
    c1 = dataclasses.replace(c0, roll_sideslip=-3.3)
    v = 0.03
    assert phys.sideslip_roll_moment(FLOAT, c0, 1025.0, 0.09, 0.3, v, 0.0) == 0.0
    k = phys.sideslip_roll_moment(FLOAT, c1, 1025.0, 0.3 ** 2 + v ** 2, 0.3, v, 0.0)
    # 1/2 rho A_h U^2 C_l,beta beta: -58.3 kg/rad (Bhatta's K_MR) times U^2 beta
    assert k == pytest.approx(-58.3 * (0.3 ** 2 + v ** 2) * 0.0997, rel=0.01)
    # in the equations of motion it is a roll moment and nothing else: only p' changes
    base = phys.glider_derivatives(FLOAT, c0, [0, 0, 20, 0, 0, 0, .3, v, 0, 0, 0, 0], 0.0,
                                   0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 1025.0)
    with_k = phys.glider_derivatives(FLOAT, c1, [0, 0, 20, 0, 0, 0, .3, v, 0, 0, 0, 0], 0.0,
                                     0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 1025.0)
    assert _roll_accel(c1, v) < _roll_accel(c0, v)
    changed = [i for i in range(12) if with_k[i] != base[i]]
    assert 9 in changed and set(changed) <= {7, 9, 11}   # the lateral block's coupled solve


def test_default_vehicle_has_no_sideslip_roll():
    assert load_vehicle("field").hull_hydrodynamics.roll_sideslip_per_rad == 0.0
    assert phys.GliderConstants.from_params(load_vehicle("field")).roll_sideslip == 0.0


def test_sideslip_roll_same_on_autodiff_as_on_float():
    """The generic path (linearization) carries the term as the float one does."""
    from pydrake.autodiffutils import AutoDiffXd

    from augdrake.physics.scalar import GENERIC
    c = dataclasses.replace(phys.GliderConstants.from_params(load_vehicle("field")),
                            roll_sideslip=-3.3)
    x = [10.0, 5.0, 30.0, 0.05, -0.4, 1.0, 0.3, 0.04, 0.02, 0.01, 0.005, 0.02]
    ref = phys.glider_derivatives(FLOAT, c, x, 0.005, 1e-4, 0.1, 0.0, (0.1, 0.0, 0.0), 1025.0)
    ad = phys.glider_derivatives(GENERIC, c, [AutoDiffXd(xi) for xi in x], 0.005, 1e-4, 0.1,
                                 0.0, (0.1, 0.0, 0.0), 1025.0)
    assert [a.value() for a in ad] == pytest.approx(list(ref), rel=1e-12, abs=1e-15)
