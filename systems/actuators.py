"""Actuator systems: battery drive, buoyancy pump, fin servo and thruster.

Each holds one continuous state (the physical actuator position or power) that follows its
command through ``augdrake.physics.actuators``; limits and rates come from the vehicle file.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from augdrake.physics import actuators as law
from augdrake.physics.scalar import math_for
from augdrake.vehicles.params import ServoLimits, ThrusterParams


@TemplateSystem.define("RateLimitedServo_")
def RateLimitedServo_(T):

    class Impl(LeafSystem_[T]):
        """Input ``<quantity>_cmd_<unit>``, output ``<quantity>_<unit>`` (no feedthrough)."""

        def _construct(self, limits: ServoLimits, quantity: str, unit: str, initial=0.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (limits, quantity, unit, initial)
            self._lim = limits
            self._m = math_for(T)
            self.DeclareContinuousState(1)
            self._cmd = self.DeclareVectorInputPort(f"{quantity}_cmd_{unit}", 1)
            self.DeclareVectorOutputPort(f"{quantity}_{unit}", 1, self._calc_output,
                                         prerequisites_of_calc={self.xc_ticket()})
            self._initial = float(np.clip(initial, limits.min, limits.max))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def SetDefaultState(self, context, state):
            state.get_mutable_continuous_state().SetFromVector([T(self._initial)])

        def DoCalcTimeDerivatives(self, context, derivatives):
            lim = self._lim
            x = context.get_continuous_state_vector().GetAtIndex(0)
            xdot = law.servo_rate(self._m, x, self._cmd.Eval(context)[0], lim.min, lim.max,
                                  lim.rate_per_s, lim.time_constant_s)
            derivatives.get_mutable_vector().SetAtIndex(0, xdot)

        def _calc_output(self, context, output):
            output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))

    return Impl


RateLimitedServo = RateLimitedServo_[None]


def BatteryDrive(limits: ServoLimits, initial=0.0):
    """Moving battery: ``battery_position_cmd_m`` -> ``battery_position_m`` (+ forward)."""
    return RateLimitedServo(limits, "battery_position", "m", initial)


def BuoyancyPump(limits: ServoLimits, initial=0.0):
    """Buoyancy engine: ``ballast_volume_cmd_m3`` -> ``ballast_volume_m3`` (V_b, + heavier)."""
    return RateLimitedServo(limits, "ballast_volume", "m3", initial)


def FinServo(limits: ServoLimits, initial=0.0):
    """Fin/rudder: ``fin_angle_cmd_rad`` -> ``fin_angle_rad`` (+ turns to starboard)."""
    return RateLimitedServo(limits, "fin_angle", "rad", initial)


@TemplateSystem.define("Thruster_")
def Thruster_(T):

    class Impl(LeafSystem_[T]):
        """Thruster: command (volts or watts, per the vehicle file) -> electrical power state
        (first-order spin-up) -> thrust by momentum theory at the current speed through water.

        Inputs ``thruster_cmd``, ``speed_through_water_m_s``; outputs ``electrical_power_w``
        (state only) and ``thrust_n`` (state + speed). Never watts as newtons.
        """

        def _construct(self, params: ThrusterParams, water_density_kg_m3=1025.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (params, water_density_kg_m3)
            self._p = params
            self._rho = water_density_kg_m3
            self._area = law.disk_area(params.prop_diameter_m)
            self._m = math_for(T)
            self.DeclareContinuousState(1)
            self._cmd = self.DeclareVectorInputPort("thruster_cmd", 1)
            self._speed = self.DeclareVectorInputPort("speed_through_water_m_s", 1)
            self.DeclareVectorOutputPort("electrical_power_w", 1, self._calc_power,
                                         prerequisites_of_calc={self.xc_ticket()})
            self.DeclareVectorOutputPort(
                "thrust_n", 1, self._calc_thrust,
                prerequisites_of_calc={self.xc_ticket(), self._speed.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            p = self._p
            P = context.get_continuous_state_vector().GetAtIndex(0)
            target = law.thruster_power_w(self._m, self._cmd.Eval(context)[0], p.power_poly_w,
                                          p.command_max)
            derivatives.get_mutable_vector().SetAtIndex(0, (target - P) / p.spin_up_time_s)

        def _calc_power(self, context, output):
            output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))

        def _calc_thrust(self, context, output):
            P = context.get_continuous_state_vector().GetAtIndex(0)
            output.SetAtIndex(0, law.actuator_disk_thrust_n(
                self._m, self._p.efficiency * P, self._speed.Eval(context)[0], self._rho,
                self._area))

    return Impl


Thruster = Thruster_[None]
