"""GliderFlightModel: the kinematic (steady-glide flight-model) mode, spec section 6.

Same ports as GliderDynamics, so a vehicle file's ``model: kinematic`` swaps it into any
diagram. The physics is ``augdrake.physics.flight_model.flight_derivatives`` (scalar-generic;
TemplateSystem gives float, AutoDiffXd and Expression versions).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from augdrake.physics import flight_model as fmp
from augdrake.physics.glider import rotation_body_to_ned, relative_velocity
from augdrake.physics.scalar import math_for
from augdrake.vehicles.params import VehicleParams


@TemplateSystem.define("GliderFlightModel_")
def GliderFlightModel_(T):

    class Impl(LeafSystem_[T]):
        """Inputs: battery_position_m, ballast_volume_m3, fin_angle_rad, thrust_n,
        current_velocity_ned (3), water_density_kg_m3. Outputs: state (12), position_ned (3),
        velocity_ned (3), angle_of_attack_rad (FRD, atan2(w_r, u_r)), speed_through_water_m_s.
        """

        def _construct(self, params: VehicleParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._params = params
            self._k = fmp.FlightConstants.from_params(params.flight_model, params.gravity_m_s2)
            self._m = math_for(T)
            self._is_float = T is float
            self.DeclareContinuousState(fmp.NUM_STATES)
            self._u_battery = self.DeclareVectorInputPort("battery_position_m", 1)
            self._u_ballast = self.DeclareVectorInputPort("ballast_volume_m3", 1)
            self._u_fin = self.DeclareVectorInputPort("fin_angle_rad", 1)
            self._u_thrust = self.DeclareVectorInputPort("thrust_n", 1)
            self._u_current = self.DeclareVectorInputPort("current_velocity_ned", 3)
            self._u_rho = self.DeclareVectorInputPort("water_density_kg_m3", 1)
            xc = {self.xc_ticket()}
            xc_current = {self.xc_ticket(), self._u_current.ticket()}
            self.DeclareVectorOutputPort("state", fmp.NUM_STATES, self._calc_state,
                                         prerequisites_of_calc=xc)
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

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            if self._is_float:
                x = x.tolist()
            xdot = fmp.flight_derivatives(
                self._m, self._k, x,
                self._u_battery.Eval(context)[0], self._u_ballast.Eval(context)[0],
                self._u_fin.Eval(context)[0], self._u_thrust.Eval(context)[0],
                self._u_current.Eval(context), self._u_rho.Eval(context)[0])
            derivatives.get_mutable_vector().SetFromVector(_as_vector(xdot, T))

        def _calc_state(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

        def _calc_position(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[:3])

        def _calc_velocity_ned(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            R = rotation_body_to_ned(self._m, x[3], x[4], x[5])
            u, v, w = x[6], x[7], x[8]
            output.SetFromVector(_as_vector((R[0] * u + R[1] * v + R[2] * w,
                                             R[3] * u + R[4] * v + R[5] * w,
                                             R[6] * u + R[7] * v + R[8] * w), T))

        def _relative(self, context):
            x = context.get_continuous_state_vector().CopyToVector()
            return relative_velocity(self._m, x, self._u_current.Eval(context))

        def _calc_alpha(self, context, output):
            ur, vr, wr, _ = self._relative(context)
            output.SetFromVector(_as_vector((self._m.atan2(wr, ur),), T))

        def _calc_speed(self, context, output):
            ur, vr, wr, _ = self._relative(context)
            output.SetFromVector(_as_vector((self._m.sqrt(ur * ur + vr * vr + wr * wr),), T))

        def get_state_output_port(self):
            return self.GetOutputPort("state")

        def set_initial_state(self, context, x0):
            """Set the 12-state; fmp.steady_state gives a consistent steady glide."""
            context.SetContinuousState(np.asarray(x0, dtype=float) if self._is_float else x0)

    return Impl


def _as_vector(values, T):
    if T is float:
        return np.array(values, dtype=float)
    return np.array([v if not isinstance(v, (float, int)) else T(float(v)) for v in values],
                    dtype=object)


GliderFlightModel = GliderFlightModel_[None]

__all__ = ["GliderFlightModel", "GliderFlightModel_"]
