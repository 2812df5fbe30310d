"""Actuator systems: battery drive, buoyancy pump, fin servo and thruster.

Each holds one continuous state (the physical actuator position or power) that follows its
command through ``augdrake.physics.actuators``; limits and rates come from the vehicle file.
"""

from __future__ import annotations

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.symbolic import Variable
from pydrake.systems.primitives import FirstOrderLowPassFilter, SymbolicVectorSystem
from pydrake.systems.scalar_conversion import TemplateSystem

from augdrake.physics import actuators as law
from augdrake.physics.scalar import GENERIC, math_for
from augdrake.vehicles.params import Actuators, ServoLimits, ThrusterParams


def servo_leaf(limits: ServoLimits, quantity: str, unit: str) -> SymbolicVectorSystem:
    """A rate-limited first-order servo, x' = clip((clip(cmd, min, max) - x)/tau, -rate, rate),
    as one Drake C++ ``SymbolicVectorSystem`` whose dynamics are the expression that
    ``augdrake.physics.actuators.servo_rate`` builds from symbolic variables (the same law,
    written once). Input ``u0`` = the command, output ``y0`` = the state (no feedthrough): the
    Diagrams below give the ports their names.

    One leaf instead of a chain of six primitives (two saturations, two gains, an adder and an
    integrator) matters in big diagrams: every continuous-state change invalidates each
    primitive's cache, and with ten gliders that bookkeeping outgrew the CPU's caches
    (whole-diagram derivative 449 -> 251 us, measured on benchmark (d)'s diagram). Scalar
    conversion (AutoDiffXd, Expression) is Drake's own.
    """
    x, cmd = Variable(f"{quantity}_{unit}"), Variable(f"{quantity}_cmd_{unit}")
    rate = law.servo_rate(GENERIC, x, cmd, limits.min, limits.max, limits.rate_per_s,
                          limits.time_constant_s)
    return SymbolicVectorSystem(state=[x], input=[cmd], dynamics=[rate], output=[x])


def RateLimitedServo(limits: ServoLimits, quantity: str, unit: str):
    """One servo (:func:`servo_leaf`) in a Diagram that names its ports: input
    ``<quantity>_cmd_<unit>``, output ``<quantity>_<unit>`` (the state: no feedthrough)."""
    b = DiagramBuilder()
    position = b.AddNamedSystem("position", servo_leaf(limits, quantity, unit))
    b.ExportInput(position.get_input_port(0), f"{quantity}_cmd_{unit}")
    b.ExportOutput(position.get_output_port(0), f"{quantity}_{unit}")
    diagram = b.Build()
    diagram.set_name(quantity)
    return diagram


# (leaf name, quantity, unit, Actuators field) of a glider's three servos
SERVOS = (("battery", "battery_position", "m", "battery_position_m"),
          ("pump", "ballast_volume", "m3", "ballast_volume_m3"),
          ("fin", "fin_angle", "rad", "fin_angle_rad"))


def Servos(actuators: Actuators):
    """A glider's battery drive, buoyancy pump and fin servo (:func:`servo_leaf` each, leaves
    ``battery``, ``pump``, ``fin``) in one Diagram: inputs ``battery_position_cmd_m``,
    ``ballast_volume_cmd_m3``, ``fin_angle_cmd_rad``; outputs ``battery_position_m``,
    ``ballast_volume_m3``, ``fin_angle_rad``.

    One Diagram for the three rather than a :func:`RateLimitedServo` each: every nested
    Diagram adds a context level that each state and time change walks, and three of them per
    glider cost benchmark (d) (ten gliders) 18 % of its run time (0.5 h: 20.4 -> 16.9 s)."""
    b = DiagramBuilder()
    for leaf, quantity, unit, field_name in SERVOS:
        s = b.AddNamedSystem(leaf, servo_leaf(getattr(actuators, field_name), quantity, unit))
        b.ExportInput(s.get_input_port(0), f"{quantity}_cmd_{unit}")
        b.ExportOutput(s.get_output_port(0), f"{quantity}_{unit}")
    diagram = b.Build()
    diagram.set_name("servos")
    return diagram


def set_servo_position(servo, root_context, value: float):
    """Set a servo's current position (e.g. to start a glider mid-mission)."""
    servo.GetMyMutableContextFromRoot(root_context).SetContinuousState([value])


def BatteryDrive(limits: ServoLimits):
    """Moving battery: ``battery_position_cmd_m`` -> ``battery_position_m`` (+ forward)."""
    return RateLimitedServo(limits, "battery_position", "m")


def BuoyancyPump(limits: ServoLimits):
    """Buoyancy engine: ``ballast_volume_cmd_m3`` -> ``ballast_volume_m3`` (V_b, + heavier)."""
    return RateLimitedServo(limits, "ballast_volume", "m3")


def FinServo(limits: ServoLimits):
    """Fin/rudder: ``fin_angle_cmd_rad`` -> ``fin_angle_rad`` (+ turns to starboard)."""
    return RateLimitedServo(limits, "fin_angle", "rad")


@TemplateSystem.define("ThrusterPowerTarget_")
def ThrusterPowerTarget_(T):

    class Impl(LeafSystem_[T]):
        """``thruster_cmd`` (volts or watts, per the vehicle file) -> ``target_power_w``, the
        electrical power the motor settles to. Depends on the command only, so with a discrete
        controller it is computed once per command change, not per derivative evaluation."""

        def _construct(self, params: ThrusterParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._p = params
            self._m = math_for(T)
            self._cmd = self.DeclareVectorInputPort("thruster_cmd", 1)
            self.DeclareVectorOutputPort("target_power_w", 1, self._calc,
                                         prerequisites_of_calc={self._cmd.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, converter=converter)

        def _calc(self, context, output):
            p = self._p
            output.SetAtIndex(0, law.thruster_power_w(self._m, self._cmd.Eval(context)[0],
                                                      p.power_poly_w, p.command_max))

    return Impl


# float and AutoDiffXd only: the symbolic form of the 8-step Newton solve is a deeply nested
# Expression, and Drake's feedthrough inspection walks it unmemoized when a diagram is built
# (measured: 0.7 s per Build). Without an Expression version Drake assumes feedthrough from
# both inputs, which is the truth here. The plants themselves still convert to Expression.
@TemplateSystem.define("ActuatorDiskThrust_", T_list=(float, AutoDiffXd))
def ActuatorDiskThrust_(T):

    class Impl(LeafSystem_[T]):
        """``electrical_power_w`` and ``speed_through_water_m_s`` -> ``thrust_n`` by momentum
        theory (shaft power = efficiency x electrical power). Never watts as newtons."""

        def _construct(self, params: ThrusterParams, water_density_kg_m3=1025.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (params, water_density_kg_m3)
            self._p = params
            self._rho = water_density_kg_m3
            self._area = law.disk_area(params.prop_diameter_m)
            self._m = math_for(T)
            self._is_float = T is float
            self._power = self.DeclareVectorInputPort("electrical_power_w", 1)
            self._speed = self.DeclareVectorInputPort("speed_through_water_m_s", 1)
            self.DeclareVectorOutputPort("thrust_n", 1, self._calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def _calc(self, context, output):
            P = self._power.Eval(context)[0]
            if self._is_float and P <= 0.0:
                # Exactly what the general law gives at zero power (s = V, T = 0), without
                # pulling the speed through the water: most of a glider's life is unpowered.
                output.SetAtIndex(0, 0.0)
                return
            output.SetAtIndex(0, law.actuator_disk_thrust_n(
                self._m, self._p.efficiency * P, self._speed.Eval(context)[0], self._rho,
                self._area))

    return Impl


def Thruster(params: ThrusterParams, water_density_kg_m3=1025.0):
    """Thruster: ``thruster_cmd`` -> electrical power (first-order spin-up, time constant
    ``spin_up_time_s``) -> ``thrust_n`` at the current ``speed_through_water_m_s``; outputs
    ``electrical_power_w`` (the spin-up state: no feedthrough) and ``thrust_n``.

    A Diagram: the command law and the thrust are small Python TemplateSystems, the spin-up is
    Drake's C++ FirstOrderLowPassFilter, so the only Python left in the derivative loop is the
    thrust output (a constant 0 while the motor is off, as it is most of a glider's life)."""
    b = DiagramBuilder()
    target = b.AddNamedSystem("power_target", ThrusterPowerTarget_[float](params))
    spin_up = b.AddNamedSystem("spin_up", FirstOrderLowPassFilter(params.spin_up_time_s, 1))
    thrust = b.AddNamedSystem("thrust", ActuatorDiskThrust_[float](params,
                                                                 water_density_kg_m3))
    b.Connect(target.get_output_port(), spin_up.get_input_port())
    b.Connect(spin_up.get_output_port(), thrust.GetInputPort("electrical_power_w"))
    b.ExportInput(target.get_input_port(), "thruster_cmd")
    b.ExportInput(thrust.GetInputPort("speed_through_water_m_s"), "speed_through_water_m_s")
    b.ExportOutput(spin_up.get_output_port(), "electrical_power_w")
    b.ExportOutput(thrust.GetOutputPort("thrust_n"), "thrust_n")
    diagram = b.Build()
    diagram.set_name("thruster")
    return diagram
