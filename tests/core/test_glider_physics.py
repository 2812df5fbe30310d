"""One model, many scalar types; conservation; symmetry; currents."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff, ExtractGradient
from pydrake.symbolic import Expression, Variable

from augdrake.physics.glider import (EulerSingularityError, GliderConstants,
                                     glider_derivatives, spheroid_added_mass_ratios)
from augdrake.physics.scalar import FLOAT, GENERIC
from augdrake.vehicles.params import load_vehicle

C = GliderConstants.from_params(load_vehicle("verification"))


def random_case(rng):
    x = rng.normal(size=12) * np.array([10, 10, 10, .3, .4, 3, .4, .05, .05, .05, .05, .05])
    x[6] = abs(x[6]) + 0.1
    u = (rng.uniform(-.02, .02), rng.uniform(-2e-4, 2e-4), rng.uniform(-.4, .4),
         rng.uniform(0, 2))
    cur = tuple(rng.normal(size=3) * 0.2)
    return x, u, cur, rng.uniform(1020, 1028)


def test_float_namespace_equals_generic_to_1e10():
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, u, cur, rho = random_case(rng)
        a = glider_derivatives(FLOAT, C, list(x), *u, cur, rho)
        b = glider_derivatives(GENERIC, C, list(x), *u, cur, rho)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)


def test_autodiff_gradient_matches_finite_differences():
    rng = np.random.default_rng(2)
    x, u, cur, rho = random_case(rng)
    xad = InitializeAutoDiff(x)
    ad = glider_derivatives(GENERIC, C, [xad[i, 0] for i in range(12)], *u, cur, rho)
    J = np.vstack([ExtractGradient(np.array([[v]]))[0] if isinstance(v, AutoDiffXd)
                   else np.zeros(12) for v in ad])
    h = 1e-6
    for j in range(12):
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd = (np.array(glider_derivatives(FLOAT, C, list(xp), *u, cur, rho))
              - np.array(glider_derivatives(FLOAT, C, list(xm), *u, cur, rho))) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-7)


def test_symbolic_expression_evaluates_to_float_result():
    rng = np.random.default_rng(3)
    x, u, cur, rho = random_case(rng)
    vs = [Variable(f"x{i}") for i in range(12)]
    ex = glider_derivatives(GENERIC, C, [Expression(v) for v in vs], *u, cur, rho)
    env = {v: float(val) for v, val in zip(vs, x)}
    got = [e.Evaluate(env) for e in ex]
    np.testing.assert_allclose(got, glider_derivatives(FLOAT, C, list(x), *u, cur, rho),
                               rtol=1e-12, atol=1e-12)


def _energy(c, x, battery, ballast, rho):
    """Kinetic energy with M = M_RB + M_A plus the gravity/buoyancy potential."""
    from augdrake.physics.glider import mass_and_cg
    m, xg = mass_and_cg(c, battery, ballast, rho)
    # Build M numerically by probing the solve: M^-1 e_k via derivatives with a pure force is
    # awkward, so assemble it from the same block formulas the model uses.
    zg = c.z_g
    ixx, iyy, izz = c.i_xx * m, c.i_yy * m, c.i_zz * m
    au, av, aw, ap, aq, ar = (c.a_u * m, c.a_v * m, c.a_w * m, c.a_p * m, c.a_q * m, c.a_r * m)
    S = np.array([[0, -zg, 0], [zg, 0, -xg], [0, xg, 0]])
    MRB = np.block([[m * np.eye(3), -m * S], [m * S, np.diag([ixx, iyy, izz])]])
    T = np.block([[np.eye(3), S], [np.zeros((3, 3)), np.eye(3)]])
    MA = T @ np.diag([au, av, aw, ap, aq, ar]) @ T.T
    nu = np.asarray(x[6:])
    phi, th = x[3], x[4]
    # Potential: weight acts at the CG, buoyancy at the CB (origin); depth z is down.
    R = np.array([[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0, math.cos(th)]])
    Rx = np.array([[1, 0, 0], [0, math.cos(phi), -math.sin(phi)], [0, math.sin(phi), math.cos(phi)]])
    rg_ned = (R @ Rx) @ np.array([xg, 0, zg])
    W = m * c.grav
    B = (c.m_h + c.m_s + c.m_w0) * c.grav
    V = -(W - B) * x[2] - W * rg_ned[2]
    return 0.5 * nu @ (MRB + MA) @ nu + V


def test_energy_conserved_without_dissipation():
    """Damping, hull polar and fin removed: the Kirchhoff body in a potential conserves energy."""
    from dataclasses import replace
    from scipy.integrate import solve_ivp
    c = replace(C, d_u=0, d_v=0, d_w=0, d_p=0, d_q=0, d_r=0, cd0=0, cd2=0, cl1=0, cl2=0, cm1=0,
                fin_cla=0, fin_cd0=0)
    x0 = np.array([0, 0, 10, 0.2, 0.3, 0.1, 0.3, 0.05, -0.02, 0.05, -0.03, 0.02])
    f = lambda t, x: glider_derivatives(FLOAT, c, list(x), 0.005, 0.0, 0.0, 0.0, (0, 0, 0), 1024)
    sol = solve_ivp(f, (0, 60), x0, rtol=1e-10, atol=1e-12)
    e0 = _energy(c, x0, 0.005, 0.0, 1024)
    e1 = _energy(c, sol.y[:, -1], 0.005, 0.0, 1024)
    assert abs(e1 - e0) < 1e-6 * max(1.0, abs(e0))
    # ... and it is not trivially constant: the state really moved.
    assert np.linalg.norm(sol.y[:, -1] - x0) > 0.1


def test_mirror_symmetry_of_fin():
    """A port fin command gives the mirror image (y, phi, psi, v, p, r -> minus) of starboard."""
    from scipy.integrate import solve_ivp
    x0 = np.zeros(12)
    x0[2], x0[6] = 20.0, 0.4
    runs = []
    for fin in (0.2, -0.2):
        f = lambda t, x: glider_derivatives(FLOAT, C, list(x), 0.01, 1e-4, fin, 0.5, (0, 0, 0), 1024)
        runs.append(solve_ivp(f, (0, 40), x0, rtol=1e-10, atol=1e-12).y[:, -1])
    a, b = runs
    mirror = np.array([1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1])
    np.testing.assert_allclose(a, mirror * b, atol=1e-8)
    assert a[5] > 0.05  # + fin turns to starboard (heading increases)


def test_uniform_current_is_a_moving_frame():
    """A neutral glider at rest *relative to the water* stays so and is carried at exactly the
    current velocity (Galilean invariance of the hydrodynamics; spec 2.6)."""
    cur = (0.15, -0.1, 0.02)
    x = [3.0, -2.0, 12.0, 0.1, 0.2, 1.0, 0, 0, 0, 0, 0, 0]
    from augdrake.physics.glider import rotation_body_to_ned
    R = rotation_body_to_ned(FLOAT, x[3], x[4], x[5])
    # body velocity = R^T v_c
    x[6:9] = [R[0] * cur[0] + R[3] * cur[1] + R[6] * cur[2],
              R[1] * cur[0] + R[4] * cur[1] + R[7] * cur[2],
              R[2] * cur[0] + R[5] * cur[1] + R[8] * cur[2]]
    c = GliderConstants.from_params(load_vehicle("verification"))
    # Trimmed so the CG is under the CB at this attitude? No: use zero restoring by levelling.
    x[3] = x[4] = 0.0
    R = rotation_body_to_ned(FLOAT, 0.0, 0.0, x[5])
    x[6:9] = [R[0] * cur[0] + R[3] * cur[1], R[1] * cur[0] + R[4] * cur[1], cur[2]]
    d = glider_derivatives(FLOAT, c, x, 0.0, 0.0, 0.0, 0.0, cur, 1024.0)
    np.testing.assert_allclose(d[:3], cur, atol=1e-12)
    np.testing.assert_allclose(d[6:], 0.0, atol=1e-12)
    # The same body velocity in still water is not an equilibrium: drag decelerates it.
    d0 = glider_derivatives(FLOAT, c, x, 0.0, 0.0, 0.0, 0.0, (0, 0, 0), 1024.0)
    assert np.max(np.abs(d0[6:])) > 1e-4


def test_heavier_water_means_more_buoyancy():
    x = [0.0] * 12
    x[2] = 10.0
    light = glider_derivatives(FLOAT, C, x, 0, 0, 0, 0, (0, 0, 0), 1020.0)
    dense = glider_derivatives(FLOAT, C, x, 0, 0, 0, 0, (0, 0, 0), 1028.0)
    assert light[8] > 0 > dense[8]  # w' > 0 = sinking in lighter water


def test_euler_singularity_fails_loudly():
    x = [0.0] * 12
    x[4] = math.pi / 2
    with pytest.raises(EulerSingularityError, match="singular"):
        glider_derivatives(FLOAT, C, x, 0, 0, 0, 0, (0, 0, 0), 1024.0)


def test_spheroid_added_mass_matches_paper_eq19():
    """With the true eccentricity, a = 0.75, b = 0.105 gives the paper's eq. 19 non-dimensional
    values 0.035, 0.935, 0.166 (spec 2.3); on the verification hull (a = 1.0) the paper's
    e = 1 - (b/a)^2 form differs from it by < 3 % in heave."""
    k_u, k_w, k_q = spheroid_added_mass_ratios(0.75, 0.105, "true")
    assert k_u == pytest.approx(0.035, abs=0.001)
    assert k_w == pytest.approx(0.935, abs=0.002)
    assert k_q / 0.75 ** 2 == pytest.approx(0.166, abs=0.002)
    paper = spheroid_added_mass_ratios(1.0, 0.105, "paper")
    true = spheroid_added_mass_ratios(1.0, 0.105, "true")
    assert abs(paper[1] / true[1] - 1) < 0.03


def test_free_surface_floats_the_glider():
    """Pumped out at the surface the glider floats with the CB just under the surface (the
    submerged fraction balances the weight) instead of flying out of the water."""
    from scipy.integrate import solve_ivp
    from augdrake.physics.glider import submerged_fraction
    vb = -1.576e-4
    f = lambda t, x: glider_derivatives(FLOAT, C, list(x), 0.0, vb, 0.0, 0.0, (0, 0, 0), 1024.0)
    x0 = np.zeros(12)
    x0[2] = 2.0
    z = solve_ivp(f, (0, 400), x0, method="Radau", rtol=1e-8, atol=1e-10).y[2, -1]
    m_total = C.m_h + C.m_s + 1024.0 * vb
    assert submerged_fraction(FLOAT, C.surface_band, z) == pytest.approx(m_total / (C.m_h + C.m_s), abs=1e-6)
    assert 0.0 < z < 0.105  # CB within one hull radius under the surface
    assert submerged_fraction(FLOAT, C.surface_band, 0.2) == 1.0 and submerged_fraction(
        FLOAT, C.surface_band, -0.2) == 0.0
