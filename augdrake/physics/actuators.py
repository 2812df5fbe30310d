"""Actuator laws (spec glider-model.md section 5), scalar-generic.

Every actuator is a continuous state that moves toward its (clipped) command at a first-order
rate 1/tau, never faster than its rate limit, so commands never jump the dynamics and the
variable-step integrator sees a continuous, piecewise-smooth right-hand side.
"""

from __future__ import annotations

import math

from .scalar import clip


def servo_rate(m, x, command, lo, hi, rate, tau):
    """d/dt of a rate-limited first-order servo at x toward clip(command, lo, hi)."""
    return clip(m, (clip(m, command, lo, hi) - x) / tau, -rate, rate)


def servo_rate_anchored(m, x, x0, command, lo, hi, rate, tau, dt):
    """``servo_rate`` at x, ``dt`` >= 0 seconds after the servo was at ``x0`` with the command
    held since, written so that its derivative in x is -1/tau throughout.

    While the exact solution from x0 is still on its rate-limited ramp (the error above
    rate * tau), the rate is the ramp's plus (ramp - x) / tau: on the exact solution that is
    the rate limit, as ``servo_rate`` gives, but a Newton iteration sees the same slope -1/tau
    as in the servo's proportional band instead of 0. The state law's switch between the two
    slopes made radau3's reused Jacobians wrong (a factor h / tau in the Newton contraction)
    and its iterations fail. Past the ramp, ``servo_rate``'s proportional law."""
    target = clip(m, command, lo, hi)
    e0 = target - x0
    ae = m.abs(e0)
    band = rate * tau
    if ae > band and dt < (ae - band) / rate:
        ramp = rate if e0 > 0.0 else -rate
        return ramp + (x0 + ramp * dt - x) / tau
    # In the band the exact solution stays in it, where servo_rate's clip is inactive; left
    # out, the slope stays -1/tau also a little off the solution (a Newton iterate).
    return (target - x) / tau


def thruster_power_w(m, command, poly, command_max):
    """Electrical power P = a x^2 + b x + c of the clipped command x in [0, command_max].

    Off means off: the idle term c ramps in over the first 1e-3 command units instead of
    jumping at x = 0, so the law stays continuous for the integrator and AutoDiff.
    """
    a, b, c = poly
    x = clip(m, command, 0.0, command_max)
    return m.max(a * x * x + b * x, 0.0) + c * m.min(x / 1e-3, 1.0)


# Below this the thruster draws nothing: after the motor is switched off its first-order
# spin-up state decays exponentially and never reaches 0 exactly, and an implicit integrator's
# Newton solve leaves round-off of either sign (measured: -6e-23 .. +8e-32 W on a mission that
# never ran the thruster). A real motor controller stops drawing current in finite time, and
# the glider's power reading (m_thruster_power = voltage x current, masterdata) is 0 then, so
# the value leaving the plant for the glider's sensors and the logs is cut to 0 here.
THRUSTER_OFF_W = 1e-6


def drawn_power_w(power_w: float) -> float:
    """Electrical power the thruster draws, for its sensors and logs: ``power_w`` (the spin-up
    state), 0 below ``THRUSTER_OFF_W`` (never negative)."""
    return power_w if power_w >= THRUSTER_OFF_W else 0.0


def actuator_disk_thrust_n(m, shaft_power_w, inflow_m_s, rho, disk_area_m2, iterations=8):
    """Thrust T of an ideal propeller (momentum theory) absorbing shaft power P at inflow V.

    P = T (V + s) / 2 with s = sqrt(V^2 + 2T/(rho A)) the far-wake speed; substituting
    T = rho A (s^2 - V^2)/2 gives (s - V)(s + V)^2 = 4P/(rho A), a convex cubic in s >= V that
    Newton's method solves monotonically from s0 = V + (4P/(rho A))^(1/3) >= root. A fixed
    number of iterations keeps the function scalar-generic.
    """
    V = m.max(inflow_m_s, 0.0)
    k = 4.0 * m.max(shaft_power_w, 0.0) / (rho * disk_area_m2)
    s = V + _cbrt(m, k)
    for _ in range(iterations):
        g = (s - V) * (s + V) * (s + V) - k
        dg = (s + V) * (3.0 * s - V)
        s = s - g / m.max(dg, 1e-12)
    return 0.5 * rho * disk_area_m2 * (s * s - V * V)


def _cbrt(m, k):
    if m.is_float:
        return k ** (1.0 / 3.0) if k > 0 else 0.0
    return m.exp(m.log(m.max(k, 1e-300)) / 3.0)


def disk_area(diameter_m: float) -> float:
    return math.pi * diameter_m * diameter_m / 4.0
