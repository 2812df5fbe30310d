"""GliderDynamics: the 6-DOF hybrid-glider plant with its actuators (spec glider-model.md
sections 2 and 5).

A thin LeafSystem around ``augdrake.physics.plant``: it moves data between ports, the
continuous state and the scalar-generic right-hand side. Defined with TemplateSystem so the
same model is simulated in float, linearized in AutoDiffXd and inspected symbolically.

``define_plant`` is shared with the kinematic ``GliderFlightModel``: both plants have exactly
the same ports and states, so a vehicle file's ``model:`` swaps them in any diagram.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.symbolic import Expression, uninterpreted_function
from pydrake.systems.framework import ContinuousStateIndex, EventStatus, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from augdrake.layouts import (A_BALLAST_M3, A_BATTERY_M, A_FIN_RAD, A_THRUST_N,
                              ACTUATOR_COMMANDS_SIZE, ACTUATOR_STATE_SIZE, W_DENSITY_KG_M3,
                              W_SEAFLOOR_DEPTH_M, WATER_SIZE)
from augdrake.physics import compiled
from augdrake.physics import glider as phys
from augdrake.physics import plant as pp
from augdrake.physics.scalar import math_for
from augdrake.vehicles.params import VehicleParams

PLANT_PORTS_DOC = """Continuous state (16): the 12 rigid-body states [eta, nu] (NED, body
    FRD), then the actuators: battery position (m), ballast volume (m^3), fin angle (rad),
    thruster electrical power (W, its first-order spin-up); all actuators start at 0.

    Inputs (each read once per derivative evaluation): ``actuator_commands`` (4,
    augdrake.layouts.ACTUATOR_COMMAND_FIELDS) and ``water_at_vehicle`` (5, WATER_FIELDS:
    current NED, density, seafloor depth, augdrake.physics.glider.NO_BOTTOM for none). Both
    must be connected: an unconnected current or density would be a silent modelling choice.

    Outputs: ``state`` (the 12 rigid-body states), ``full_state`` (all 16: a state output
    port, read in C++), ``actuator_state`` (5, ACTUATOR_STATE_FIELDS), position_ned (3),
    velocity_ned (3), angle_of_attack_rad (atan2(w_r, u_r), body FRD),
    speed_through_water_m_s, battery_position_m, ballast_volume_m3, fin_angle_rad, thrust_n,
    electrical_power_w (the spin-up state)."""


RIGID_PORTS_DOC = """With ``actuators=False`` the rigid body alone: 12 states (``state``: a
    state output port), inputs ``actuator_state`` (5, ACTUATOR_STATE_FIELDS: positions and
    thrust imposed as they are; the power is not read) and ``water_at_vehicle``; outputs
    ``state``, position_ned, velocity_ned, angle_of_attack_rad, speed_through_water_m_s. For
    model checks that impose the actuators (the paper's verification cases, flight-data
    replays)."""


_SUCCEEDED = EventStatus.Succeeded()


def define_plant(template_name: str, doc: str, make_constants, derivatives, at_thrust, into,
                 rigid_derivatives, rigid_module, anchored_into=None):
    """A TemplateSystem plant: ``make_constants(params)`` once, ``derivatives(m, constants,
    actuator_constants, x, commands, water)`` for the right-hand side, ``at_thrust`` the same
    for a given thrust (the symbolic plant passes an opaque one, see ``_thrust``), ``into``
    the same as ``derivatives`` written into an array (what the float plant compiles);
    ``rigid_derivatives(m, constants, x, battery, ballast, fin, thrust, current, rho,
    seafloor)`` (defined in ``rigid_module``) for the plant without actuators.

    The float plant runs the compiled version of ``into`` (augdrake.physics.compiled:
    the same source, checked equal to the Python float path by
    tests/core/test_compiled_physics.py). The Euler-singularity check, which raises with a
    formatted message, stays in Python.

    ``anchored_into`` (``into`` plus the anchor and the time, e.g.
    ``pp.glider_plant_anchored_into``): the float plant anchors its servos at the start of
    every integrator step (a per-step discrete update of a discrete state of
    ``pp.ANCHOR_SIZE``: the time, the servo positions, the commands) and writes their rates
    so that their Jacobian is -1/tau on the rate-limited ramp as in the proportional band
    (``pp.anchored_servo_rates_into``; the same motion). A fresh context has no anchor (NaN)
    and the state law; AutoDiffXd and Expression plants always use the state law (what
    linearizations want)."""

    @TemplateSystem.define(template_name)
    def Plant_(T):

        class Impl(LeafSystem_[T]):

            def _construct(self, params: VehicleParams, actuators: bool = True,
                           converter=None):
                LeafSystem_[T].__init__(self, converter)
                self._params = params
                self._actuators = actuators
                if not actuators:
                    _construct_rigid(self, T, make_constants(params), rigid_derivatives,
                                     rigid_module)
                    return
                self._c = make_constants(params)
                self._a = pp.ActuatorConstants.from_params(params)
                self._m = math_for(T)
                self._is_float = T is float
                self._symbolic = T is Expression
                self._fast = None
                self._anchored = anchored_into is not None and self._is_float
                fast_into = anchored_into if self._anchored else into
                if self._is_float and compiled.enabled():
                    self._fast = compiled.compile_module(
                        pp, [fast_into.__name__], stripped=["check_euler"])[fast_into.__name__]
                    self._records = (compiled.as_record(self._c), compiled.as_record(self._a))
                    self._xdot = np.zeros(pp.NUM_PLANT_STATES)
                    # Load (or compile) the machine code now, while the diagram is built, not
                    # inside the first derivative evaluation of a run.
                    warm = (*self._records, np.zeros(pp.NUM_PLANT_STATES),
                            np.zeros(ACTUATOR_COMMANDS_SIZE),
                            np.array([0.0, 0.0, 0.0, 1000.0, phys.NO_BOTTOM]))
                    if self._anchored:
                        self._fast(*warm, np.full(pp.ANCHOR_SIZE, np.nan), 0.0, self._xdot)
                    else:
                        # its arguments are always these float64 arrays (the state's and the
                        # ports' copies): the machine code is called without dispatch
                        self._fast = compiled.direct(self._fast, *warm, self._xdot)
                self.DeclareContinuousState(pp.NUM_PLANT_STATES)
                if anchored_into is not None:
                    # Every scalar type has the state (scalar conversion copies contexts
                    # between them); only the float plant updates and reads it.
                    self._anchor = self.DeclareDiscreteState(
                        np.full(pp.ANCHOR_SIZE, np.nan))
                    if self._anchored:
                        self.DeclarePerStepDiscreteUpdateEvent(self._set_anchor)
                self._u_cmd = self.DeclareVectorInputPort("actuator_commands",
                                                          ACTUATOR_COMMANDS_SIZE)
                self._u_water = self.DeclareVectorInputPort("water_at_vehicle", WATER_SIZE)
                xc = {self.xc_ticket()}
                xc_water = {self.xc_ticket(), self._u_water.ticket()}
                # All 16 states straight from the Context in C++ (add_glider slices the
                # rigid-body 12 off it with a C++ Demultiplexer for every other system).
                self.DeclareStateOutputPort("full_state", ContinuousStateIndex(0))
                out = self.DeclareVectorOutputPort
                out("state", pp.RIGID_STATES, self._calc_state, prerequisites_of_calc=xc)
                out("actuator_state", ACTUATOR_STATE_SIZE, self._calc_actuators,
                    prerequisites_of_calc=xc_water)
                out("position_ned", 3, self._calc_position, prerequisites_of_calc=xc)
                out("velocity_ned", 3, self._calc_velocity_ned, prerequisites_of_calc=xc)
                out("angle_of_attack_rad", 1, self._calc_alpha, prerequisites_of_calc=xc_water)
                out("speed_through_water_m_s", 1, self._calc_speed,
                    prerequisites_of_calc=xc_water)
                for name, i in (("battery_position_m", pp.X_BATTERY_M),
                                ("ballast_volume_m3", pp.X_BALLAST_M3),
                                ("fin_angle_rad", pp.X_FIN_RAD),
                                ("electrical_power_w", pp.X_POWER_W)):
                    out(name, 1, self._state_element(i), prerequisites_of_calc=xc)
                out("thrust_n", 1, self._calc_thrust, prerequisites_of_calc=xc_water)

            def _construct_copy(self, other, converter=None):
                Impl._construct(self, other._params, other._actuators, converter=converter)

            @property
            def params(self) -> VehicleParams:
                return self._params

            # -- continuous dynamics -----------------------------------------------------------
            def DoCalcTimeDerivatives(self, context, derivatives_out):
                if not self._actuators:
                    _rigid_derivatives(self, T, context, derivatives_out)
                    return
                x = context.get_continuous_state_vector().CopyToVector()
                cmd = self._u_cmd.Eval(context)
                water = self._u_water.Eval(context)
                if self._fast is not None:
                    theta = x[4]
                    if abs(math.cos(theta)) < phys.GIMBAL_COS:    # the check's call only to fail
                        phys.check_euler(self._m, theta, math.cos(theta))
                    if self._anchored:
                        # The anchor is the plant's only discrete state: the whole-vector
                        # accessor is 0.6 us cheaper than the group's, per evaluation.
                        self._fast(*self._records, x, cmd, water,
                                   context.get_discrete_state_vector().get_value(),
                                   context.get_time(), self._xdot)
                    else:
                        self._fast(*self._records, x, cmd, water, self._xdot)
                    derivatives_out.SetFromVector(self._xdot)
                    return
                if self._is_float:
                    x, cmd, water = x.tolist(), cmd.tolist(), water.tolist()
                if self._symbolic:
                    xdot = at_thrust(self._m, self._c, self._a, x, cmd, water,
                                     self._thrust(x, water))
                elif self._anchored:
                    xdot = [0.0] * pp.NUM_PLANT_STATES
                    anchored_into(self._m, self._c, self._a, x, cmd, water,
                                  context.get_discrete_state(self._anchor).get_value().tolist(),
                                  context.get_time(), xdot)
                else:
                    xdot = derivatives(self._m, self._c, self._a, x, cmd, water)
                derivatives_out.get_mutable_vector().SetFromVector(_as_vector(xdot, T))

            def _set_anchor(self, context, discrete_state):
                # Once per integrator step: the whole-vector accessors of the plant's one
                # discrete state and its leaf continuous state (12 -> 8 us).
                a = discrete_state.get_mutable_value()
                a[0] = context.get_time()
                a[1:4] = context.get_continuous_state_vector().get_value()[
                    pp.X_BATTERY_M:pp.X_FIN_RAD + 1]
                a[4:] = self._u_cmd.Eval(context)
                return _SUCCEEDED

            def _thrust(self, x, water):
                if self._symbolic:
                    # The thrust's fixed-point Newton solve is a deeply nested Expression
                    # that Drake's feedthrough inspection walks unmemoized at every diagram
                    # Build (measured 0.7 s when it was a system of its own); a named
                    # function of power and inflow keeps the dependencies without the tree.
                    return uninterpreted_function("actuator_disk_thrust_n", [
                        x[pp.X_POWER_W], pp.speed_through_water(self._m, x, water)])
                return pp.thrust_at(self._m, self._a, x, water)

            # -- outputs -----------------------------------------------------------------------
            def _state(self, context):
                # float: Python floats (numpy scalar arithmetic costs ~5x more per operation)
                x = context.get_continuous_state_vector().CopyToVector()
                return x.tolist() if self._is_float else x

            def _water(self, context):
                w = self._u_water.Eval(context)
                return w.tolist() if self._is_float else w

            def _calc_state(self, context, output):
                output.SetFromVector(
                    context.get_continuous_state_vector().CopyToVector()[:pp.RIGID_STATES])

            def _calc_position(self, context, output):
                output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[:3])

            def _state_element(self, i):
                def calc(context, output):
                    output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(i))
                return calc

            def _calc_actuators(self, context, output):
                x = self._state(context)
                output.SetFromVector(_as_vector(
                    (x[pp.X_BATTERY_M], x[pp.X_BALLAST_M3], x[pp.X_FIN_RAD],
                     self._thrust(x, self._water(context)), x[pp.X_POWER_W]), T))

            def _calc_thrust(self, context, output):
                _set_scalar(output, self._thrust(self._state(context), self._water(context)), T)

            def _calc_velocity_ned(self, context, output):
                x = self._state(context)
                R = phys.rotation_body_to_ned(self._m, x[3], x[4], x[5])
                u, v, w = x[6], x[7], x[8]
                output.SetFromVector(_as_vector((R[0] * u + R[1] * v + R[2] * w,
                                                 R[3] * u + R[4] * v + R[5] * w,
                                                 R[6] * u + R[7] * v + R[8] * w), T))

            def _relative(self, context):
                w = self._water(context)
                return phys.relative_velocity(self._m, self._state(context), (w[0], w[1], w[2]))

            def _calc_alpha(self, context, output):
                ur, vr, wr, _ = self._relative(context)
                _set_scalar(output, phys.angle_of_attack(self._m, ur, wr), T)

            def _calc_speed(self, context, output):
                ur, vr, wr, _ = self._relative(context)
                _set_scalar(output, self._m.sqrt(ur * ur + vr * vr + wr * wr), T)

            # -- helpers for users -----------------------------------------------------------
            def thrust_at(self, x, water):
                """The thrust (N) ``thrust_n`` and ``actuator_state`` give for the plant state
                ``x`` (16) and the ``water_at_vehicle`` vector: for a reader that already holds
                both (the trajectory log), without a port evaluation and its Python calc."""
                return self._thrust(x, water)

            def get_state_output_port(self):
                return self.GetOutputPort("state")

            def set_initial_state(self, context, x0):
                """Set [eta, nu] (12: the actuators keep their state) or all 16 states in this
                system's context."""
                set_rigid_state(context, x0, T)

        Impl.__doc__ = doc
        return Impl

    return Plant_


def _construct_rigid(self, T, constants, rigid_derivatives, rigid_module):
    self._c = constants
    self._m = math_for(T)
    self._is_float = T is float
    self._rigid = rigid_derivatives
    self._fast = None
    if self._is_float and compiled.enabled():
        name = rigid_derivatives.__name__
        self._fast = compiled.compile_module(rigid_module, [name],
                                             stripped=["check_euler"])[name]
        self._record = compiled.as_record(constants)
    self.DeclareContinuousState(pp.RIGID_STATES)
    self._u_act = self.DeclareVectorInputPort("actuator_state", ACTUATOR_STATE_SIZE)
    self._u_water = self.DeclareVectorInputPort("water_at_vehicle", WATER_SIZE)
    xc = {self.xc_ticket()}
    xc_water = {self.xc_ticket(), self._u_water.ticket()}
    self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
    out = self.DeclareVectorOutputPort
    out("position_ned", 3, self._calc_position, prerequisites_of_calc=xc)
    out("velocity_ned", 3, self._calc_velocity_ned, prerequisites_of_calc=xc)
    out("angle_of_attack_rad", 1, self._calc_alpha, prerequisites_of_calc=xc_water)
    out("speed_through_water_m_s", 1, self._calc_speed, prerequisites_of_calc=xc_water)


def _rigid_derivatives(self, T, context, derivatives_out):
    x = context.get_continuous_state_vector().CopyToVector()
    a = self._u_act.Eval(context)
    w = self._u_water.Eval(context)
    if self._is_float:
        a, w = a.tolist(), w.tolist()
    args = (a[A_BATTERY_M], a[A_BALLAST_M3], a[A_FIN_RAD], a[A_THRUST_N], (w[0], w[1], w[2]),
            w[W_DENSITY_KG_M3], w[W_SEAFLOOR_DEPTH_M])
    if self._fast is not None:
        phys.check_euler(self._m, x[4], math.cos(x[4]))
        derivatives_out.SetFromVector(np.array(self._fast(self._record, x, *args)))
        return
    xdot = self._rigid(self._m, self._c, x.tolist() if self._is_float else x, *args)
    derivatives_out.get_mutable_vector().SetFromVector(_as_vector(xdot, T))


def set_rigid_state(context, x0, T=float):
    """Set a plant's [eta, nu] (12) in its own ``context``, keeping the actuators' states; a
    16-vector sets them too."""
    x0 = np.asarray(x0, dtype=float) if T is float else np.asarray(x0)
    if len(x0) == pp.NUM_PLANT_STATES:
        context.SetContinuousState(x0)
        return
    if len(x0) != pp.RIGID_STATES:
        raise ValueError(f"a plant state has {pp.RIGID_STATES} (or {pp.NUM_PLANT_STATES}) "
                         f"entries, got {len(x0)}")
    x = context.get_continuous_state_vector().CopyToVector()
    x[:pp.RIGID_STATES] = x0
    context.SetContinuousState(x)


def _set_scalar(output, value, T) -> None:
    """A size-1 output: for float one binding call, not an array made and converted (the
    speed through the water is read every tick; measured 1.2 -> 0.4 us)."""
    if T is float:
        output.SetAtIndex(0, value)
    else:
        output.SetFromVector(_as_vector((value,), T))


def _as_vector(values, T):
    if T is float:
        return np.array(values, dtype=float)
    return np.array([v if not isinstance(v, (float, int)) else T(float(v)) for v in values],
                    dtype=object)


GliderDynamics_ = define_plant(
    "GliderDynamics_", "The 6-DOF glider plant with its actuators. " + PLANT_PORTS_DOC
    + "\n\n    " + RIGID_PORTS_DOC,
    phys.GliderConstants.from_params, pp.glider_plant_derivatives, pp.glider_plant_at_thrust,
    pp.glider_plant_into, phys.glider_derivatives, phys,
    anchored_into=pp.glider_plant_anchored_into)
GliderDynamics = GliderDynamics_[None]

__all__ = ["GliderDynamics", "GliderDynamics_", "RIGID_PORTS_DOC", "define_plant",
           "set_rigid_state"]
