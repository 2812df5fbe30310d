"""GliderDynamics: the 6-DOF hybrid-glider plant (spec glider-model.md section 2).

A thin LeafSystem around ``augdrake.physics.glider``: it moves data between ports, the
continuous state and the scalar-generic right-hand side. Defined with TemplateSystem so the
same model is simulated in float, linearized in AutoDiffXd and inspected symbolically.

``define_plant`` is shared with the kinematic ``GliderFlightModel``: both plants have exactly
the same ports and 12-state output, so a vehicle file's ``model:`` swaps them in any diagram.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import ContinuousStateIndex, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from augdrake.physics import compiled
from augdrake.physics import glider as phys
from augdrake.physics.scalar import math_for
from augdrake.vehicles.params import VehicleParams

PLANT_PORTS_DOC = """Inputs: battery_position_m, ballast_volume_m3, fin_angle_rad, thrust_n,
    current_velocity_ned (3), water_density_kg_m3, seafloor_depth_m (the bottom under the
    glider, m + down; optional: unconnected = open water, no bottom). Outputs: state (12), position_ned (3),
    velocity_ned (3), angle_of_attack_rad (atan2(w_r, u_r), body FRD),
    speed_through_water_m_s.

    Every other input must be connected (builders connect explicit constant sources): an
    unconnected current or density would otherwise be a silent modelling choice. Open water
    without a bottom is a real case (verification, linearization, deep water), so the seafloor
    may stay unconnected."""


def define_plant(template_name: str, doc: str, make_constants, derivatives, num_states: int,
                 physics_module=None):
    """A TemplateSystem plant: ``make_constants(params)`` once, ``derivatives(m, constants, x,
    battery, ballast, fin, thrust, current_ned, rho, seafloor)`` for the right-hand side.

    ``physics_module``: the module defining ``derivatives``; the float plant then runs its
    compiled version (augdrake.physics.compiled: the same source, ~20x faster, checked equal to
    the Python float path by tests/core/test_compiled_physics.py). The Euler-singularity check,
    which raises with a formatted message, stays in Python."""

    @TemplateSystem.define(template_name)
    def Plant_(T):

        class Impl(LeafSystem_[T]):

            def _construct(self, params: VehicleParams, converter=None):
                LeafSystem_[T].__init__(self, converter)
                self._params = params
                self._c = make_constants(params)
                self._m = math_for(T)
                self._is_float = T is float
                self._fast = None
                if self._is_float and physics_module is not None and compiled.enabled():
                    self._fast = compiled.compile_module(
                        physics_module, [derivatives.__name__],
                        stripped=["check_euler"])[derivatives.__name__]
                    self._record = compiled.as_record(self._c)
                    # Load (or compile) the machine code now, while the diagram is built, not
                    # inside the first derivative evaluation of a run.
                    self._fast(self._record, np.zeros(num_states), 0.0, 0.0, 0.0, 0.0,
                               np.zeros(3), 1000.0, phys.NO_BOTTOM)
                self.DeclareContinuousState(num_states)
                self._u_battery = self.DeclareVectorInputPort("battery_position_m", 1)
                self._u_ballast = self.DeclareVectorInputPort("ballast_volume_m3", 1)
                self._u_fin = self.DeclareVectorInputPort("fin_angle_rad", 1)
                self._u_thrust = self.DeclareVectorInputPort("thrust_n", 1)
                self._u_current = self.DeclareVectorInputPort("current_velocity_ned", 3)
                self._u_rho = self.DeclareVectorInputPort("water_density_kg_m3", 1)
                self._u_floor = self.DeclareVectorInputPort("seafloor_depth_m", 1)
                self._floor_ctx, self._floor_on = None, False
                xc = {self.xc_ticket()}
                xc_current = {self.xc_ticket(), self._u_current.ticket()}
                # A state output port: read straight from the Context in C++ (the range
                # sensors, navigation sensors, tile monitor and logger all read it).
                self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
                self.DeclareVectorOutputPort("position_ned", 3, self._calc_position,
                                             prerequisites_of_calc=xc)
                self.DeclareVectorOutputPort("velocity_ned", 3, self._calc_velocity_ned,
                                             prerequisites_of_calc=xc)
                self.DeclareVectorOutputPort("angle_of_attack_rad", 1, self._calc_alpha,
                                             prerequisites_of_calc=xc_current)
                self.DeclareVectorOutputPort("speed_through_water_m_s", 1, self._calc_speed,
                                             prerequisites_of_calc=xc_current)

            def _construct_copy(self, other, converter=None):
                Impl._construct(self, other._params, converter=converter)

            @property
            def params(self) -> VehicleParams:
                return self._params

            # -- continuous dynamics -----------------------------------------------------------
            def DoCalcTimeDerivatives(self, context, derivatives_out):
                x = context.get_continuous_state_vector().CopyToVector()
                # .item(): Python floats (cheaper to read than numpy scalars, and for numba's
                # argument typing: measured 5.1 -> 4.7 us for the reads and the compiled call)
                u = (self._u_battery.Eval(context).item(), self._u_ballast.Eval(context).item(),
                     self._u_fin.Eval(context).item(), self._u_thrust.Eval(context).item(),
                     self._u_current.Eval(context), self._u_rho.Eval(context).item(),
                     self._seafloor(context))
                if self._fast is not None:
                    theta = x[4]
                    phys.check_euler(self._m, theta, math.cos(theta))
                    derivatives_out.SetFromVector(np.array(self._fast(self._record, x, *u)))
                    return
                if self._is_float:
                    x = x.tolist()
                xdot = derivatives(self._m, self._c, x, *u)
                derivatives_out.get_mutable_vector().SetFromVector(_as_vector(xdot, T))

            def _seafloor(self, context):
                # Whether the optional port has a value is looked up once per Context, not at
                # every derivative evaluation (measured ~2 us of ~10 us per call)
                if context is not self._floor_ctx:
                    self._floor_ctx = context
                    self._floor_on = self._u_floor.HasValue(context)
                return self._u_floor.Eval(context).item() if self._floor_on else phys.NO_BOTTOM

            # -- outputs -----------------------------------------------------------------------
            def _calc_position(self, context, output):
                output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[:3])

            def _state(self, context):
                # float: Python floats (numpy scalar arithmetic costs ~5x more per operation)
                x = context.get_continuous_state_vector().CopyToVector()
                return x.tolist() if self._is_float else x

            def _calc_velocity_ned(self, context, output):
                x = self._state(context)
                R = phys.rotation_body_to_ned(self._m, x[3], x[4], x[5])
                u, v, w = x[6], x[7], x[8]
                output.SetFromVector(_as_vector((R[0] * u + R[1] * v + R[2] * w,
                                                 R[3] * u + R[4] * v + R[5] * w,
                                                 R[6] * u + R[7] * v + R[8] * w), T))

            def _relative(self, context):
                c = self._u_current.Eval(context)
                return phys.relative_velocity(self._m, self._state(context),
                                              c.tolist() if self._is_float else c)

            def _calc_alpha(self, context, output):
                ur, vr, wr, _ = self._relative(context)
                output.SetFromVector(_as_vector((phys.angle_of_attack(self._m, ur, wr),), T))

            def _calc_speed(self, context, output):
                ur, vr, wr, _ = self._relative(context)
                output.SetFromVector(
                    _as_vector((self._m.sqrt(ur * ur + vr * vr + wr * wr),), T))

            # -- helpers for users -----------------------------------------------------------
            def get_state_output_port(self):
                return self.GetOutputPort("state")

            def set_initial_state(self, context, x0):
                """Set [eta, nu] (12) in this system's context."""
                context.SetContinuousState(np.asarray(x0, dtype=float) if self._is_float
                                           else x0)

        Impl.__doc__ = doc
        return Impl

    return Plant_


def _as_vector(values, T):
    if T is float:
        return np.array(values, dtype=float)
    return np.array([v if not isinstance(v, (float, int)) else T(float(v)) for v in values],
                    dtype=object)


GliderDynamics_ = define_plant(
    "GliderDynamics_", "The 6-DOF glider plant. " + PLANT_PORTS_DOC,
    phys.GliderConstants.from_params, phys.glider_derivatives, phys.NUM_STATES,
    physics_module=phys)
GliderDynamics = GliderDynamics_[None]

__all__ = ["GliderDynamics", "GliderDynamics_", "define_plant"]
