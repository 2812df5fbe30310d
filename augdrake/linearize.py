"""Linearization of the glider about a steady glide (spec glider-model.md section 7).

A steady glide is not an equilibrium of the full 12-state: x, y, z keep growing and the yaw
angle psi has no restoring moment. None of them feeds back into the rest (density is an input,
the current is zero), so they are removed exactly, leaving the reduced state
[phi, theta, u, v, w, p, q, r] whose trim *is* an equilibrium. The Jacobians come from Drake's
FirstOrderTaylorApproximation on the AutoDiffXd-converted GliderDynamics: exact, not finite
differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, Demultiplexer,
                                        FirstOrderTaylorApproximation, LinearSystem)

from .physics.glider import STATE_NAMES, GliderConstants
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


def _plant_with_vector_input(params: VehicleParams, rho: float):
    from augdrake.systems.glider_dynamics import GliderDynamics
    b = DiagramBuilder()
    plant = b.AddNamedSystem("plant", GliderDynamics(params))
    demux = b.AddSystem(Demultiplexer(4, 1))
    for i, name in enumerate(INPUT_NAMES):
        b.Connect(demux.get_output_port(i), plant.GetInputPort(name))
    b.Connect(b.AddSystem(ConstantVectorSource([0.0, 0.0, 0.0])).get_output_port(),
              plant.GetInputPort("current_velocity_ned"))
    b.Connect(b.AddSystem(ConstantVectorSource([rho])).get_output_port(),
              plant.GetInputPort("water_density_kg_m3"))
    b.ExportInput(demux.get_input_port(), "inputs")
    b.ExportOutput(plant.GetOutputPort("state"), "state")
    return b.Build()


def linearize_glide(params: VehicleParams, trim: Trim) -> GlideLinearization:
    diagram = _plant_with_vector_input(params, trim.density_kg_m3)
    ctx = diagram.CreateDefaultContext()
    ctx.SetContinuousState(trim.state())
    diagram.get_input_port(0).FixValue(ctx, trim.inputs())
    affine = FirstOrderTaylorApproximation(diagram, ctx)  # the only input and first output
    idx = np.array(REDUCED)
    A = affine.A()[np.ix_(idx, idx)]
    B = affine.B()[idx, :]
    residual = float(np.max(np.abs(affine.f0()[idx] + affine.A()[idx] @ trim.state()
                                   + affine.B()[idx] @ trim.inputs())))
    n = len(idx)
    return GlideLinearization(trim, LinearSystem(A, B, np.eye(n), np.zeros((n, 4))), residual)


def trim_and_linearize(params: VehicleParams, **trim_args) -> GlideLinearization:
    return linearize_glide(params, solve_trim(GliderConstants.from_params(params), **trim_args))
