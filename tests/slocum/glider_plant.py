"""A crude vertical/horizontal kinematic glider used to close the loop around the Slocum
engine in tests (not a model of the engine: it only turns actuator positions into motion)."""

from __future__ import annotations

import copy
import math

import numpy as np

from augdrake.geo import LocalFrame
from augdrake.slocum.engine import SlocumEngine
from augdrake.slocum.mission import deg_to_ddmm


class CrudePlant:
    def __init__(self, lat0, lon0, *, water_depth=20.0, pump_rate=40.0, pump_full=226.0,
                 w_full=0.2, magvar=0.0, current_ne=(0.0, 0.0), heading=0.0):
        self.frame = LocalFrame(lat0, lon0)
        self.n = self.e = 0.0
        self.depth = 0.0
        self.heading = heading            # true
        self.bat = 0.0                    # in, + forward
        self.pump = 0.0                   # cc, + buoyant
        self.fin = 0.0
        self.water_depth = water_depth
        self.pump_rate, self.pump_full, self.w_full = pump_rate, pump_full, w_full
        self.magvar = magvar
        self.cur = current_ne
        self.w = 0.0
        self.U = 0.0
        self.pitch = 0.0
        self.stuck_after = None           # entangled: no motion after this time
        self.thruster_w_per_pct = None    # report m_thruster_power = this * c_thruster_on
        self.thruster_pct = 0.0
        self.t = 0.0

    def __deepcopy__(self, memo):
        new = copy.copy(self)        # all leaves immutable; the pyproj frame is shared
        memo[id(self)] = new
        return new

    def _toward(self, x, target, rate, dt):
        d = target - x
        return target if abs(d) <= rate * dt else x + math.copysign(rate * dt, d)

    def advance(self, cmds, pump_name, dt_total, sub=1.0):
        steps = max(1, int(round(dt_total / sub)))
        dt = dt_total / steps
        for _ in range(steps):
            self.t += dt
            self.bat = self._toward(self.bat, cmds["c_battpos"], 0.15, dt)
            self.pump = self._toward(self.pump, cmds[pump_name], self.pump_rate, dt)
            self.fin = self._toward(self.fin, cmds["c_fin"], 0.1, dt)
            self.thruster_pct = cmds.get("c_thruster_on", 0.0)
            self.pitch = max(-0.8, min(0.8, -1.2565 * self.bat + 0.055))
            if self.stuck_after is not None and self.t >= self.stuck_after:
                self.w = self.U = 0.0
                continue
            w_down = -self.pump / self.pump_full * self.w_full
            if self.depth <= 0.0 and w_down < 0:
                w_down = 0.0
            consistent = (w_down > 0 and self.pitch < -0.05) or (w_down < 0 and self.pitch > 0.05)
            gam = abs(self.pitch) + 0.04
            self.U = min(0.6, abs(w_down) / math.tan(gam)) if consistent else 0.02
            self.w = w_down
            self.depth = min(max(0.0, self.depth + w_down * dt), self.water_depth - 0.3)
            self.heading = (self.heading + self.fin * self.U / 1.5 * dt) % (2 * math.pi)
            self.n += (self.U * math.cos(self.heading) + self.cur[0]) * dt
            self.e += (self.U * math.sin(self.heading) + self.cur[1]) * dt

    def latlon(self):
        lat, lon = self.frame.to_latlon(self.n, self.e)
        return float(lat), float(lon)

    def sensors(self):
        lat, lon = self.latlon()
        alt = self.water_depth - self.depth
        gps = self.depth < 0.3
        s = {
            "m_depth": self.depth, "m_depth_rate": self.w, "m_pitch": self.pitch,
            "m_heading": (self.heading + self.magvar) % (2 * math.pi),
            "m_speed": self.U, "m_lat": deg_to_ddmm(lat), "m_lon": deg_to_ddmm(lon),
            "m_gps_status": 0.0 if gps else 1.0,
            "m_altitude": alt if alt < 100 else -1.0,
            "m_altimeter_status": 0.0 if alt < 100 else 1.0,
            "m_battpos": self.bat, "m_ballast_pumped": self.pump, "m_de_oil_vol": self.pump,
            "m_fin": self.fin,
        }
        if gps:
            s["m_gps_lat"], s["m_gps_lon"] = deg_to_ddmm(lat), deg_to_ddmm(lon)
        if self.thruster_w_per_pct is not None:
            s["m_thruster_power"] = self.thruster_w_per_pct * self.thruster_pct
        return s


def fly(engine: SlocumEngine, plant: CrudePlant, t_end: float, record=None):
    """Close the loop until the mission ends or t_end. Returns (events, rows)."""
    events, rows = [], []
    t = 0.0
    while t <= t_end:
        cmds = engine.step(t, plant.sensors())
        events.extend(engine.events)
        if record:
            rows.append({k: engine.s[k] for k in record} | {"t": t, "true_depth": plant.depth})
        if not engine.running:
            break
        dt = engine.cycle_time
        plant.advance(cmds, engine.pump_c, dt)
        t += dt
    return events, rows


def turning_points(depth):
    """Depths at local extrema of a depth series (ignoring flat runs)."""
    d = np.asarray(depth)
    out = []
    for i in range(1, len(d) - 1):
        if d[i] > d[i - 1] and d[i] >= d[i + 1]:
            out.append(("bottom", i, d[i]))
        elif d[i] < d[i - 1] and d[i] <= d[i + 1]:
            out.append(("top", i, d[i]))
    return out
