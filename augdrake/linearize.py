"""Linearization of the glider about a steady glide (spec glider-model.md section 7).

A steady glide is not an equilibrium of the full 12-state: x, y, z keep growing and the yaw
angle psi has no restoring moment. None of them feeds back into the rest (density is an input,
the current is zero), so they are removed exactly, leaving the reduced state
[phi, theta, u, v, w, p, q, r] whose trim *is* an equilibrium. The Jacobians are AutoDiffXd
derivatives of the plant's own right-hand side (augdrake.physics.glider.glider_derivatives,
which GliderDynamics integrates): exact, not finite differences.

The inputs are the actuators' positions and the thrust, held at the trim. The plant system
also integrates its actuators (rate-limited first-order servos and the thruster's spin-up,
augdrake.physics.plant); they are not in this model: at a trim each servo is a first-order
lag, d/dt(position) = (command - position)/tau, far from its rate limit, and the thrust of an
actuator disk has no derivative at zero power, so the linear model takes the positions
themselves as its inputs, as a controller design on it would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import LinearSystem

from .physics.glider import STATE_NAMES, GliderConstants, glider_derivatives
from .physics.scalar import GENERIC
from .physics.trim import Trim, solve_trim
from .vehicles.params import VehicleParams

REDUCED = (3, 4, 6, 7, 8, 9, 10, 11)
REDUCED_NAMES = tuple(STATE_NAMES[i] for i in REDUCED)
INPUT_NAMES = ("battery_position_m", "ballast_volume_m3", "fin_angle_rad", "thrust_n")
NEUTRAL_EXPLANATION = (
    "x, y, z and psi are removed: positions integrate the velocity and yaw has no restoring "
    "moment, so in the full 12-state model they are 4 neutral (zero) eigenvalues; nothing in "
    "the reduced dynamics depends on them.")


@dataclass
class GlideLinearization:
    trim: Trim
    system: LinearSystem  # reduced: x = REDUCED_NAMES, u = INPUT_NAMES, y = x
    residual: float  # max |xdot| of the reduced state at the trim (should be ~0)

    @property
    def A(self):
        return self.system.A()

    @property
    def B(self):
        return self.system.B()

    def eigenvalues(self):
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def mode_labels(self):
        """For each eigenvalue (same order) the reduced states that dominate its eigenvector."""
        ev, vecs = np.linalg.eig(self.A)
        order = np.lexsort((ev.imag, ev.real))
        labels = []
        for k in order:
            mag = np.abs(vecs[:, k])
            mag = mag / (mag.max() or 1.0)
            labels.append("+".join(REDUCED_NAMES[i] for i in np.argsort(-mag) if mag[i] > 0.3))
        return labels


def _jacobians(params: VehicleParams, trim: Trim):
    """(f0, df/dx, df/du) of the rigid-body right-hand side at the trim, with x the 12 states
    and u = INPUT_NAMES (the actuators' positions and the thrust, held)."""
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
    c = GliderConstants.from_params(params)
    z = InitializeAutoDiff(np.concatenate([trim.state(), trim.inputs()])).ravel()
    x, u = z[:12], z[12:]
    xdot = np.array(glider_derivatives(GENERIC, c, x, u[0], u[1], u[2], u[3], (0.0, 0.0, 0.0),
                                       trim.density_kg_m3))
    J = ExtractGradient(xdot)
    return ExtractValue(xdot).ravel(), J[:, :12], J[:, 12:]


def linearize_glide(params: VehicleParams, trim: Trim) -> GlideLinearization:
    f0, A_full, B_full = _jacobians(params, trim)
    idx = np.array(REDUCED)
    A = A_full[np.ix_(idx, idx)]
    B = B_full[idx, :]
    residual = float(np.max(np.abs(f0[idx])))
    n = len(idx)
    return GlideLinearization(trim, LinearSystem(A, B, np.eye(n), np.zeros((n, 4))), residual)


def trim_and_linearize(params: VehicleParams, **trim_args) -> GlideLinearization:
    return linearize_glide(params, solve_trim(GliderConstants.from_params(params), **trim_args))
