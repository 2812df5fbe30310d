"""Steady-glide trim of the 6-DOF model (spec glider-model.md section 7).

A steady wings-level glide has phi = v = p = q = r = 0 and constant (theta, u, w): three
unknowns for the three longitudinal equations u' = w' = q' = 0. Instead of theta one can fix a
desired pitch and solve for the battery offset that holds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .glider import GliderConstants, glider_derivatives
from .scalar import FLOAT


@dataclass
class Trim:
    battery_m: float
    ballast_m3: float
    thrust_n: float
    pitch_rad: float
    u_m_s: float
    w_m_s: float
    density_kg_m3: float
    depth_m: float = 100.0  # any depth below the free surface: the glide does not depend on it

    @property
    def angle_of_attack_rad(self) -> float:
        return math.atan2(self.w_m_s, self.u_m_s)

    @property
    def glide_angle_rad(self) -> float:
        """Flight-path angle below the horizon (+ = descending)."""
        return self.angle_of_attack_rad - self.pitch_rad

    @property
    def speed_m_s(self) -> float:
        return math.hypot(self.u_m_s, self.w_m_s)

    def state(self) -> np.ndarray:
        x = np.zeros(12)
        x[2], x[4], x[6], x[8] = self.depth_m, self.pitch_rad, self.u_m_s, self.w_m_s
        return x

    def inputs(self) -> np.ndarray:
        """[battery_m, ballast_m3, fin_rad, thrust_n]."""
        return np.array([self.battery_m, self.ballast_m3, 0.0, self.thrust_n])


class TrimError(RuntimeError):
    pass


def _accels(c, theta, u, w, battery, ballast, thrust, rho):
    x = [0.0, 0.0, 100.0, 0.0, theta, 0.0, u, 0.0, w, 0.0, 0.0, 0.0]
    d = glider_derivatives(FLOAT, c, x, battery, ballast, 0.0, thrust, (0.0, 0.0, 0.0), rho)
    return d[6], d[8], d[10]


def solve_trim(c: GliderConstants, *, ballast_m3: float, thrust_n: float = 0.0,
               battery_m: float | None = None, pitch_rad: float | None = None,
               rho: float | None = None, tol: float = 1e-12) -> Trim:
    """Steady glide for the given inputs; give exactly one of ``battery_m`` or ``pitch_rad``."""
    if (battery_m is None) == (pitch_rad is None):
        raise ValueError("give exactly one of battery_m or pitch_rad")
    rho = c.rho_ref if rho is None else rho
    descending = ballast_m3 > 0 or (ballast_m3 == 0 and (battery_m or 0) > 0) or (
        pitch_rad is not None and pitch_rad < 0)
    sgn = -1.0 if descending else 1.0
    best = None
    for u0 in (0.3, 0.6, 0.15):
        for th0 in (0.4, 0.2, 0.05):
            w0 = 0.01 if descending else -0.01
            if battery_m is not None:
                x0 = [sgn * th0, u0, w0]

                def f(z):
                    return _accels(c, z[0], z[1], z[2], battery_m, ballast_m3, thrust_n, rho)
            else:
                x0 = [0.0, u0, w0]

                def f(z):
                    return _accels(c, pitch_rad, z[1], z[2], z[0], ballast_m3, thrust_n, rho)
            try:
                sol = least_squares(f, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                    bounds=([-1.4 if battery_m is not None else -0.2, 0.0, -1.0],
                                            [1.4 if battery_m is not None else 0.2, 5.0, 1.0]))
            except ValueError:
                continue
            res = float(np.max(np.abs(f(sol.x))))
            if best is None or res < best[0]:
                best = (res, sol.x)
            if res < tol:
                break
        if best and best[0] < tol:
            break
    if best is None or best[0] > 1e-8:
        raise TrimError(f"no steady glide found for ballast={ballast_m3} m^3, thrust={thrust_n} N"
                        f" (residual {best[0] if best else float('nan'):.2e})")
    z = best[1]
    if battery_m is not None:
        return Trim(battery_m, ballast_m3, thrust_n, float(z[0]), float(z[1]), float(z[2]), rho)
    return Trim(float(z[0]), ballast_m3, thrust_n, pitch_rad, float(z[1]), float(z[2]), rho)
