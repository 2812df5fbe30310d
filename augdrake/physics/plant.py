"""A plant with its actuators (spec glider-model.md sections 2, 5 and 6), scalar-generic.

The state is the 12 rigid-body states [eta, nu] followed by the actuators' continuous states
(battery position, ballast volume, fin angle, thruster electrical power); the inputs are the
two vectors of ``augdrake.layouts``: ``actuator_commands`` and ``water_at_vehicle``. One
right-hand side per plant model, so the system reads two ports per derivative evaluation and
calls one compiled function (augdrake.physics.compiled) instead of seven port reads and a chain
of actuator systems.

The actuator laws are ``augdrake.physics.actuators``' (rate-limited first-order servos, the
thruster's power target, its first-order spin-up and actuator-disk thrust), unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..layouts import (C_BALLAST_M3, C_BATTERY_M, C_FIN_RAD, C_THRUSTER, W_DENSITY_KG_M3,
                       W_SEAFLOOR_DEPTH_M)
from ..vehicles.params import VehicleParams
from .actuators import (actuator_disk_thrust_n, disk_area, servo_rate, servo_rate_anchored,
                        thruster_power_w)
from .flight_model import FlightConstants, flight_derivatives
from .glider import GliderConstants, glider_derivatives, relative_velocity

RIGID_STATES = 12
# Indices of the actuators' states after the rigid-body ones.
X_BATTERY_M, X_BALLAST_M3, X_FIN_RAD, X_POWER_W = 12, 13, 14, 15
ACTUATOR_STATE_NAMES = ("battery_position_m", "ballast_volume_m3", "fin_angle_rad",
                        "thruster_power_w")
NUM_PLANT_STATES = RIGID_STATES + len(ACTUATOR_STATE_NAMES)
# The servos' anchor (``anchored_servo_rates_into``): the time, the battery, ballast and fin
# positions then, and the four commands (actuator_commands layout) held since.
ANCHOR_SIZE = 1 + 3 + 4


@dataclass(frozen=True)
class ActuatorConstants:
    """The vehicle file's actuator limits and thruster, as plain floats."""
    bat_lo: float
    bat_hi: float
    bat_rate: float
    bat_tau: float
    vb_lo: float
    vb_hi: float
    vb_rate: float
    vb_tau: float
    fin_lo: float
    fin_hi: float
    fin_rate: float
    fin_tau: float
    thr_a: float
    thr_b: float
    thr_c: float
    thr_cmd_max: float
    # 1 / spin_up_time_s: the spin-up is x' = -(1/tau) x + (1/tau) u, the form Drake's
    # FirstOrderLowPassFilter (a LinearSystem) evaluated before it moved into the plant, so
    # the same integrator gives the same bits.
    thr_inv_tau: float
    thr_efficiency: float
    thr_disk_area: float
    # The thrust law's water density: the vehicle's reference density, as before (the
    # separate thruster system had no density input).
    thr_rho: float

    @staticmethod
    def from_params(p: VehicleParams) -> "ActuatorConstants":
        act, t = p.actuators, p.actuators.thruster
        servo = []
        for lim in (act.battery_position_m, act.ballast_volume_m3, act.fin_angle_rad):
            servo += [lim.min, lim.max, lim.rate_per_s, lim.time_constant_s]
        a, b, c = t.power_poly_w
        return ActuatorConstants(*servo, thr_a=a, thr_b=b, thr_c=c, thr_cmd_max=t.command_max,
                                 thr_inv_tau=1.0 / t.spin_up_time_s,
                                 thr_efficiency=t.efficiency,
                                 thr_disk_area=disk_area(t.prop_diameter_m),
                                 thr_rho=p.reference_density_kg_m3)


def actuator_rates(m, a: ActuatorConstants, x, commands):
    """d/dt of the four actuator states toward ``commands`` (actuator_commands layout)."""
    target = thruster_power_w(m, commands[C_THRUSTER], (a.thr_a, a.thr_b, a.thr_c),
                              a.thr_cmd_max)
    return (servo_rate(m, x[X_BATTERY_M], commands[C_BATTERY_M], a.bat_lo, a.bat_hi,
                       a.bat_rate, a.bat_tau),
            servo_rate(m, x[X_BALLAST_M3], commands[C_BALLAST_M3], a.vb_lo, a.vb_hi,
                       a.vb_rate, a.vb_tau),
            servo_rate(m, x[X_FIN_RAD], commands[C_FIN_RAD], a.fin_lo, a.fin_hi, a.fin_rate,
                       a.fin_tau),
            -a.thr_inv_tau * x[X_POWER_W] + a.thr_inv_tau * target)


def anchored_servo_rates_into(m, a: ActuatorConstants, x, commands, anchor, t, out):
    """Overwrite the three servos' rates in ``out`` with ``servo_rate_anchored`` from
    ``anchor`` = (t0, battery, ballast and fin positions at t0, the commands then) and return
    True; leave ``out`` and return False when the anchor does not hold (none: t0 NaN; t
    before t0; the commands changed since). The plant anchors at the start of every
    integrator step, so within a step the servos' Jacobian is -1/tau whatever their phase;
    the thruster's spin-up is linear already."""
    dt = t - anchor[0]
    if not dt >= 0.0:
        return False
    for i in range(4):
        if commands[i] != anchor[4 + i]:
            return False
    out[X_BATTERY_M] = servo_rate_anchored(m, x[X_BATTERY_M], anchor[1], commands[C_BATTERY_M],
                                           a.bat_lo, a.bat_hi, a.bat_rate, a.bat_tau, dt)
    out[X_BALLAST_M3] = servo_rate_anchored(m, x[X_BALLAST_M3], anchor[2],
                                            commands[C_BALLAST_M3], a.vb_lo, a.vb_hi,
                                            a.vb_rate, a.vb_tau, dt)
    out[X_FIN_RAD] = servo_rate_anchored(m, x[X_FIN_RAD], anchor[3], commands[C_FIN_RAD],
                                         a.fin_lo, a.fin_hi, a.fin_rate, a.fin_tau, dt)
    return True


def speed_through_water(m, x, water):
    """|v_r| (m/s) for the plant state and the water vector (its first three: the current)."""
    ur, vr, wr, _ = relative_velocity(m, x, (water[0], water[1], water[2]))
    return m.sqrt(ur * ur + vr * vr + wr * wr)


def thrust_at(m, a: ActuatorConstants, x, water):
    """Thrust (N) of the thruster at its electrical power state and the vehicle's speed
    through the water (actuator-disk momentum theory; never watts as newtons)."""
    power = x[X_POWER_W]
    if m.is_float and power <= 0.0:
        # Exactly what the general law gives at zero power (s = V, T = 0), without the speed
        # through the water: most of a glider's life is unpowered.
        return 0.0
    return actuator_disk_thrust_n(m, a.thr_efficiency * power,
                                  speed_through_water(m, x, water), a.thr_rho,
                                  a.thr_disk_area)


def rigid_inputs(x, water, thrust_n):
    """What a rigid-body right-hand side takes after its state: the actuators' positions from
    the plant state, the thrust, and the water (current, density, seafloor)."""
    return (x[X_BATTERY_M], x[X_BALLAST_M3], x[X_FIN_RAD], thrust_n,
            (water[0], water[1], water[2]), water[W_DENSITY_KG_M3], water[W_SEAFLOOR_DEPTH_M])


def glider_plant_at_thrust(m, c: GliderConstants, a: ActuatorConstants, x, commands, water,
                           thrust_n):
    """The 6-DOF plant's 16 rates for a given thrust (``glider_plant_derivatives`` computes
    it; the symbolic plant passes an opaque one)."""
    return (glider_derivatives(m, c, x, *rigid_inputs(x, water, thrust_n))
            + actuator_rates(m, a, x, commands))


def glider_plant_derivatives(m, c: GliderConstants, a: ActuatorConstants, x, commands, water):
    """Time derivative of the 6-DOF plant's 16 states (tuple of scalars of x's type)."""
    return glider_plant_at_thrust(m, c, a, x, commands, water, thrust_at(m, a, x, water))


def flight_plant_at_thrust(m, k: FlightConstants, a: ActuatorConstants, x, commands, water,
                           thrust_n):
    """The kinematic plant's 16 rates for a given thrust."""
    return (flight_derivatives(m, k, x, *rigid_inputs(x, water, thrust_n))
            + actuator_rates(m, a, x, commands))


def flight_plant_derivatives(m, k: FlightConstants, a: ActuatorConstants, x, commands, water):
    """Time derivative of the kinematic plant's 16 states."""
    return flight_plant_at_thrust(m, k, a, x, commands, water, thrust_at(m, a, x, water))


def glider_plant_into(m, c: GliderConstants, a: ActuatorConstants, x, commands, water, out):
    """``glider_plant_derivatives`` written into the array ``out``: the compiled float plant
    fills a buffer it owns instead of boxing a 16-tuple and copying it into a new array at
    every derivative evaluation."""
    r = glider_plant_derivatives(m, c, a, x, commands, water)
    for i in range(NUM_PLANT_STATES):
        out[i] = r[i]


def flight_plant_into(m, k: FlightConstants, a: ActuatorConstants, x, commands, water, out):
    """``flight_plant_derivatives`` written into the array ``out``."""
    r = flight_plant_derivatives(m, k, a, x, commands, water)
    for i in range(NUM_PLANT_STATES):
        out[i] = r[i]


def glider_plant_anchored_into(m, c: GliderConstants, a: ActuatorConstants, x, commands,
                               water, anchor, t, out):
    """``glider_plant_into`` with the servos' rates from ``anchored_servo_rates_into`` when
    the anchor holds at ``t``."""
    glider_plant_into(m, c, a, x, commands, water, out)
    anchored_servo_rates_into(m, a, x, commands, anchor, t, out)
