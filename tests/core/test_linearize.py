"""Trim and linearization: exact (AutoDiff) Jacobians, stable reduced model, CLI JSON."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from augdrake.linearize import REDUCED, trim_and_linearize
from augdrake.physics.glider import GliderConstants, glider_derivatives
from augdrake.physics.scalar import FLOAT
from augdrake.physics.trim import solve_trim
from augdrake.vehicles.params import load_vehicle

V = load_vehicle("verification")
C = GliderConstants.from_params(V)


def test_trim_is_a_steady_glide():
    t = solve_trim(C, ballast_m3=1.576e-4, pitch_rad=math.radians(-26))
    d = glider_derivatives(FLOAT, C, list(t.state()), t.battery_m, t.ballast_m3, 0.0, 0.0,
                           (0, 0, 0), t.density_kg_m3)
    assert max(abs(d[i]) for i in REDUCED) < 1e-10
    assert d[2] > 0  # sinking
    assert 0.1 < t.speed_m_s < 1.0 and 0 < math.degrees(t.angle_of_attack_rad) < 5
    # Given the battery instead, the same trim comes back.
    t2 = solve_trim(C, ballast_m3=1.576e-4, battery_m=t.battery_m)
    assert t2.pitch_rad == pytest.approx(t.pitch_rad, abs=1e-9)


def test_trim_reproduces_verification_case5_steady_state():
    t = solve_trim(C, ballast_m3=0.0, thrust_n=1.0, battery_m=0.017995)
    assert math.degrees(t.pitch_rad) == pytest.approx(-24.9, abs=0.1)


def test_linearization_matches_finite_differences():
    lin = trim_and_linearize(V, ballast_m3=1.576e-4, pitch_rad=math.radians(-26))
    t = lin.trim
    x0, u0 = t.state(), t.inputs()

    def f(x, u):
        d = glider_derivatives(FLOAT, C, list(x), u[0], u[1], u[2], u[3], (0, 0, 0),
                               t.density_kg_m3)
        return np.array(d)[list(REDUCED)]

    h = 1e-6
    A_fd = np.zeros((8, 8))
    for j, i in enumerate(REDUCED):
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        A_fd[:, j] = (f(xp, u0) - f(xm, u0)) / (2 * h)
    B_fd = np.zeros((8, 4))
    for j, hu in enumerate((1e-7, 1e-9, 1e-6, 1e-5)):
        up, um = u0.copy(), u0.copy()
        up[j] += hu
        um[j] -= hu
        B_fd[:, j] = (f(x0, up) - f(x0, um)) / (2 * hu)
    np.testing.assert_allclose(lin.A, A_fd, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(lin.B, B_fd, rtol=1e-4, atol=1e-4 * np.abs(B_fd).max())


def test_reduced_model_stable_at_dive_trim():
    lin = trim_and_linearize(V, ballast_m3=1.576e-4, pitch_rad=math.radians(-26))
    ev = lin.eigenvalues()
    assert np.all(ev.real < 0)
    # A lightly damped phugoid-like pitch/heave oscillation exists (period 10-60 s).
    osc = [e for e in ev if abs(e.imag) > 1e-6]
    assert osc and all(10 < 2 * math.pi / abs(e.imag) < 60 for e in osc)


def test_lqr_pitch_design_on_the_linear_model():
    """Spec section 7: an LQR designed on the reduced model stabilizes it faster."""
    from pydrake.systems.controllers import LinearQuadraticRegulator
    lin = trim_and_linearize(V, ballast_m3=1.576e-4, pitch_rad=math.radians(-26))
    A, B = lin.A, lin.B[:, :1]  # battery only
    Q = np.diag([1, 100, 1, 1, 1, 1, 10, 1])
    K, _ = LinearQuadraticRegulator(A, B, Q, np.array([[1e4]]))
    cl = np.linalg.eigvals(A - B @ K)
    assert np.all(cl.real < 0)
    # The pitch oscillation decays at least twice as fast under the LQR battery servo.
    osc = lambda ev: min(e.real for e in ev if abs(e.imag) > 1e-6)  # noqa: E731
    assert osc(cl) < 2 * osc(np.linalg.eigvals(A))


def test_cli_json():
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "linearize", "--json"],
                       capture_output=True, text=True, check=True)
    d = json.loads(r.stdout)
    assert set(["trim", "A", "B", "eigenvalues"]) <= set(d)
    assert d["trim"]["pitch_deg"] == pytest.approx(-26.0)
    assert len(d["A"]) == 8 and len(d["B"][0]) == 4
    assert all(re < 0 for re, im in d["eigenvalues"]) and d["stable"]
    assert "psi" in d["neutral_modes"]
