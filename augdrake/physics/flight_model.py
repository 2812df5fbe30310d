"""Kinematic (steady-glide flight-model) mode, spec glider-model.md section 6, scalar-generic.

The published steady-state model (gliderflight, Merckelbach et al. 2019):
  F_B = g rho (V_g (1 - eps p) + dV),  F_g = m_g g,
  L = 1/2 rho S U^2 (a_w + a_h) alpha,  D = 1/2 rho S U^2 (C_D0 + C_D1 alpha^2),
  alpha = (C_D0 + C_D1 alpha^2) / ((a_h + a_w) tan(theta + alpha)),
  U^2 = 2 (F_B - F_g) sin(theta + alpha) / (rho S (C_D0 + C_D1 alpha^2)),
  w = U sin(theta + alpha) (up).
Here ``alpha`` has gliderflight's sign (same sign as pitch, path angle gamma = theta + alpha);
the body-frame (FRD) angle of attack atan2(w_r, u_r) used by the 6-DOF model is -alpha.

A thrust T along the body x axis enters the along-path balance,
  D = B' sin(gamma) + T cos(alpha),  B' = F_B - F_g,
while alpha still comes from the polar equation; this neglects the thrust's component across
the path, T sin(alpha) (~4 % of T at alpha = 2.5 deg), which would otherwise make alpha depend
on U (and on the branch of a quartic).

Every function takes a math namespace ``m`` first: ``scalar.FLOAT`` (python floats),
``scalar.GENERIC`` (AutoDiffXd / Expression) or ``NUMPY`` below (whole time series at once for
calibration). Only branch-free arithmetic is used so all three run the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..vehicles.flight_params import FlightModelParams
from .glider import (CONTACT_RAMP_M, _rotation, check_euler, euler_kinematics,
                     seafloor_penetration, submerged_fraction)

# numpy arrays as the "scalar": one model evaluation over a whole data set.
NUMPY = SimpleNamespace(
    sin=np.sin, cos=np.cos, tan=np.tan, atan2=np.arctan2, asin=np.arcsin, sqrt=np.sqrt,
    exp=np.exp, log=np.log, min=np.minimum, max=np.maximum, abs=np.abs, is_float=False,
)

# Newton iterations for alpha: residual < 1e-6 rad for 1 < |theta| < 85 deg when
# C_D0 >= 0.12 (tests/flight/test_flight_physics.py). With lower C_D0 the polar has no unique
# root below |theta| ~ 8 deg (stall); alpha then stays bounded but is not a root.
_NEWTON_ITERS = 16
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
NUM_STATES = 12
GRAVITY = 9.81
# sqrt(v + eps) - sqrt(eps): exactly 0 at v = 0 with a finite derivative there (AutoDiff).
_EPS_DRIFT = 1e-14
_SQRT_EPS_DRIFT = math.sqrt(_EPS_DRIFT)
# Seafloor contact (s): a penetration is pushed back out with this time constant.
_CONTACT_TAU = 0.5
# Seafloor contact (m): the horizontal motion is gone once the hull is this far in. Far less
# than CONTACT_RAMP_M, because the glider rests where the remaining downward rate balances the
# push-out, a few mm in: with one common weight it would still slide at ~10 % of its speed.
_CONTACT_GRIP_M = 0.001


@dataclass(frozen=True)
class FlightConstants:
    m_g: float
    V_g: float
    eps: float
    cd0: float
    cd1: float
    a: float          # a_h + a_w
    S: float
    t1: float
    t2: float
    t3: float
    t4: float
    tau_pitch: float
    k_turn: float
    fin0: float
    tau_turn: float
    tau_v: float
    grav: float = GRAVITY
    # Free surface (m): the displaced volume fades over |z| < surface_band, so a buoyant glider
    # floats at the surface instead of climbing out of the water; 0 = none (the default, e.g. for
    # calibration on submerged data). The plant sets the hull radius, as the 6-DOF model does.
    surface_band: float = 0.0
    # The hull's lowest point below the CB (m): the plant sets the hull radius; 0 = a point.
    belly: float = 0.0
    # Roll-induced share of the turn (rad/s per (m/s rad rad)); see turn_rate.
    k_turn_alpha: float = 0.0
    # The list's turn (rad/s per (m/s rad)); see turn_rate.
    k_turn_list: float = 0.0

    @staticmethod
    def from_params(p: FlightModelParams, gravity: float = GRAVITY) -> "FlightConstants":
        return FlightConstants(
            m_g=p.glider_mass_kg, V_g=p.glider_volume_m3, eps=p.compressibility_per_pa,
            cd0=p.cd0, cd1=p.cd1_per_rad2,
            a=p.hull_lift_slope_per_rad + p.wing_lift_slope_per_rad, S=p.reference_area_m2,
            t1=p.pitch_t1_per_m3, t2=p.pitch_t2_per_m, t3=p.pitch_t3, t4=p.pitch_t4_per_pa,
            tau_pitch=p.pitch_time_constant_s, k_turn=p.turn_gain_per_m,
            fin0=p.fin_neutral_rad, tau_turn=p.turn_time_constant_s,
            tau_v=p.velocity_time_constant_s, grav=gravity,
            k_turn_alpha=p.turn_gain_alpha_per_m_rad, k_turn_list=p.turn_list_per_m_rad)

    def replace(self, **kw) -> "FlightConstants":
        d = dict(self.__dict__)
        d.update(kw)
        return FlightConstants(**d)


def net_buoyancy(m, k: FlightConstants, pumped_m3, pressure_pa, rho, submerged=1.0):
    """F_B - F_g (N, + up). pumped_m3 is the Slocum pumped volume dV = -V_b; ``submerged``:
    the fraction of the displaced volume under water (free surface)."""
    return k.grav * (rho * (k.V_g * (1.0 - k.eps * pressure_pa) + pumped_m3) * submerged
                     - k.m_g)


def solve_alpha(m, k: FlightConstants, theta):
    """Angle of attack (gliderflight sign, same as pitch) of the steady glide at pitch theta.

    The polar gives pitch explicitly as a decreasing, convex function of alpha > 0,
    theta(alpha) = atan2(C_D(alpha), (a_h + a_w) alpha) - alpha, so Newton on
    f = theta(alpha) - |theta| from the left converges monotonically, without overshoot, for
    any pitch. The polar alone fixes alpha, as in the published model; thrust enters the
    along-path balance only (steady_glide).
    """
    a, cd0, cd1 = k.a, k.cd0, k.cd1
    tha = m.sqrt(theta * theta + 1e-10)
    al = 0.0 * theta + 1e-4
    for _ in range(_NEWTON_ITERS):
        cd = cd0 + cd1 * al * al
        x = a * al
        f = m.atan2(cd, x) - al - tha
        df = (x * 2.0 * cd1 * al - cd * a) / (x * x + cd * cd) - 1.0
        al = m.max(al - f / df, 1e-6)
    return al * theta / tha


def steady_glide(m, k: FlightConstants, theta, pumped_m3, pressure_pa, rho, thrust=0.0,
                 submerged=1.0):
    """(alpha, U, w_up, u_horizontal) of the steady glide; U = 0 where the balance has no
    forward solution (pitch and buoyancy of opposite sign, e.g. at inflections)."""
    nb = net_buoyancy(m, k, pumped_m3, pressure_pa, rho, submerged)
    al = solve_alpha(m, k, theta)
    g = theta + al
    sg, cg = m.sin(g), m.cos(g)
    drag = nb * sg + thrust * m.cos(al)
    cd = k.cd0 + k.cd1 * al * al
    U2 = m.max(2.0 * drag / (rho * k.S * cd), 0.0)
    # sqrt(U2 + tiny) - sqrt(tiny): finite derivative at U = 0 for AutoDiff.
    U = m.sqrt(U2 + 1e-14) - 1e-7
    return al, U, U * sg, U * cg


def trim_pitch(m, k: FlightConstants, pumped_m3, battery_m, pressure_pa):
    """The calibrated pitch the glider settles to: tan(theta) = T1 dV + T2 d_b + T3 + T4 p."""
    return m.atan2(k.t1 * pumped_m3 + k.t2 * battery_m + k.t3 + k.t4 * pressure_pa, 1.0)


def turn_rate(m, k: FlightConstants, fin_rad, speed, alpha=0.0):
    """Steady heading rate (rad/s, + to starboard) for fin angle ``fin_rad`` at speed U and
    angle of attack alpha (same sign as the pitch): psi' = (K + K_a alpha) U (fin - fin0).

    K is the rudder's yaw. The fin also rolls the glider (roll ~ fin), and a rolled glider's
    lift L ~ U^2 alpha has a horizontal share L sin(phi) that turns the path at
    L sin(phi) / (m U) ~ U alpha (fin - fin0). alpha flips sign between dive and climb, so
    this share adds to the rudder's turn on one and subtracts on the other: the dive/climb
    asymmetry of a spiral (issue 22: 0.96 deg/s on dives, 0.26 on climbs at one fin angle).
    A list phi_0 tilts the lift the same way at any fin: + K_l alpha U (comet-2016-174 turns
    -0.04 deg/s on dives and +0.07 on climbs at zero fin)."""
    return ((k.k_turn + k.k_turn_alpha * alpha) * speed * (fin_rad - k.fin0)
            + k.k_turn_list * alpha * speed)


def flight_derivatives(m, k: FlightConstants, x, battery_m, ballast_m3, fin_rad, thrust_n,
                       current_ned, rho, seafloor_m=1.0e9, pressure_pa=None):
    """Time derivative of the 12-state [x, y, z, phi, theta, psi, u, v, w, p, q, r] (same
    meaning as the 6-DOF state: NED position, Z-Y-X Euler angles, body velocities over ground,
    body rates) for the kinematic mode.

    Pitch relaxes to the trim relation with tau_pitch, heading turns at the fin's turn rate
    (lagged by tau_turn), roll to zero; body velocities and rates follow their steady-glide
    targets with the short tau_v, so the imposed motion is continuous and the state output
    has no direct feedthrough. The position moves with nu, which includes the current.
    pressure_pa defaults to the hydrostatic rho g z (a replay can pass the measured one).

    Seafloor contact (``seafloor_m``, the depth of the bottom under the glider; 1e9 = none):
    the kinematic model has no forces, so contact is a constraint on the motion. As the hull's
    lowest point (``k.belly`` below the CB) goes into the bottom, weights rising from 0 to 1
    (over _CONTACT_GRIP_M for the horizontal part, CONTACT_RAMP_M for the downward part)
    remove the horizontal and downward parts of both the position rate and the velocity
    targets (the glider stops and rests; rising is never held back) and push a penetration out
    with _CONTACT_TAU. Both are 0 off the bottom: free flight is unchanged.
    """
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    if pressure_pa is None:
        pressure_pa = rho * k.grav * m.max(x[2], 0.0)
    cf, sf = m.cos(phi), m.sin(phi)
    ct, st = m.cos(theta), m.sin(theta)
    cp, sp = m.cos(psi), m.sin(psi)
    check_euler(m, theta, ct)
    R = _rotation(cf, sf, ct, st, cp, sp)

    pumped = -ballast_m3
    sub = submerged_fraction(m, k.surface_band, x[2])
    al, U, _, _ = steady_glide(m, k, theta, pumped, pressure_pa, rho, thrust_n, sub)
    # Body velocity relative to the water: FRD angle of attack is -alpha.
    ur_t = U * m.cos(al)
    wr_t = -U * m.sin(al)
    # Stalled (no forward glide: net buoyancy and path of opposite sign, e.g. a buoyant glider
    # in the nose-down surface attitude): the share of the net buoyancy the glide balance
    # cannot carry moves the hull vertically against its broadside drag (the polar at 90 deg),
    # instead of freezing it where it stalled. Zero, and continuous, wherever the glide exists.
    nb = net_buoyancy(m, k, pumped, pressure_pa, rho, sub)
    stall = m.max(-(nb * m.sin(theta + al) + thrust_n * m.cos(al)), 0.0)
    cd90 = k.cd0 + k.cd1 * (0.5 * math.pi) * (0.5 * math.pi)
    drift = m.sqrt(2.0 * stall / (rho * k.S * cd90) + _EPS_DRIFT) - _SQRT_EPS_DRIFT
    cn, ce, cd = current_ned
    cd = cd - drift * nb / m.sqrt(nb * nb + 1e-12)   # NED: rising (nb > 0) is -z
    u_t = ur_t + R[0] * cn + R[3] * ce + R[6] * cd
    v_t = R[1] * cn + R[4] * ce + R[7] * cd
    w_t = wr_t + R[2] * cn + R[5] * ce + R[8] * cd
    pen = seafloor_penetration(m, k.belly, x[2], seafloor_m)
    s_c = m.min(pen / CONTACT_RAMP_M, 1.0)
    grip = m.min(pen / _CONTACT_GRIP_M, 1.0)
    push = pen / _CONTACT_TAU
    dn, de, dd = _contact_cut(m, s_c, grip, push, R[0] * u_t + R[1] * v_t + R[2] * w_t,
                              R[3] * u_t + R[4] * v_t + R[5] * w_t,
                              R[6] * u_t + R[7] * v_t + R[8] * w_t)
    u_t = u_t - (R[0] * dn + R[3] * de + R[6] * dd)
    v_t = v_t - (R[1] * dn + R[4] * de + R[7] * dd)
    w_t = w_t - (R[2] * dn + R[5] * de + R[8] * dd)

    th_trim = trim_pitch(m, k, pumped, battery_m, pressure_pa)
    theta_dot_t = (th_trim - theta) / k.tau_pitch
    # psi' is lagged toward its steady turn rate: body r_t = psi'_t cos(theta) (phi ~ 0),
    # the turn lag tau_turn acts on r itself.
    q_t = theta_dot_t
    r_t = turn_rate(m, k, fin_rad, U, al) * ct
    tv = k.tau_v
    eta = euler_kinematics(R, sf, cf, st, ct, u, v, w, p, q, r)
    pn, pe, pd = _contact_cut(m, s_c, grip, push, eta[0], eta[1], eta[2])
    return (eta[0] - pn, eta[1] - pe, eta[2] - pd) + eta[3:] + (
            (u_t - u) / tv, (v_t - v) / tv, (w_t - w) / tv,
            (-phi / tv - p) / tv, (q_t - q) / tv, (r_t - r) / k.tau_turn)


def _contact_cut(m, s_c, grip, push, vn, ve, vd):
    """What seafloor contact takes away from a NED velocity (vn, ve, vd): its horizontal part
    (weight ``grip``) and its downward part plus the push-out rate ``push`` (weight s_c)."""
    return grip * vn, grip * ve, s_c * (m.max(vd, 0.0) + push)


def steady_state(m, k: FlightConstants, position_ned, theta, psi, pumped_m3, rho,
                 pressure_pa=None, current_ned=(0.0, 0.0, 0.0)):
    """A consistent 12-state at pitch theta, heading psi (for initial conditions)."""
    if pressure_pa is None:
        pressure_pa = rho * k.grav * max(position_ned[2], 0.0)
    al, U, _, _ = steady_glide(m, k, theta, pumped_m3, pressure_pa, rho)
    ct, st, cp, sp = m.cos(theta), m.sin(theta), m.cos(psi), m.sin(psi)
    cn, ce, cd = current_ned
    # R^T c with phi = 0.
    ucb = cp * ct * cn + sp * ct * ce - st * cd
    vcb = -sp * cn + cp * ce
    wcb = cp * st * cn + sp * st * ce + ct * cd
    return (position_ned[0], position_ned[1], position_ned[2], 0.0, theta, psi,
            U * m.cos(al) + ucb, vcb, -U * m.sin(al) + wcb, 0.0, 0.0, 0.0)
