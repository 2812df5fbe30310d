"""Steering behaviors: goto_list, goto_wpt (spec 11.3, 11.4) and set_heading."""

from __future__ import annotations

import math

from ..mission import INVALID_LATLON, deg_to_ddmm
from .base import ACTIVE, Behavior, clip, wrap_2pi


class _Nav(Behavior):
    """Common waypoint steering for goto_list / goto_wpt."""

    def aim(self, eng, wx, wy) -> float:
        s = eng.s
        dx, dy = wx - s["m_x_lmc"], wy - s["m_y_lmc"]
        bearing = math.atan2(dx, dy)
        if s["u_use_current_correction"] != 0:
            # crab angle against the current estimate (spec 15.4 project rule)
            sp = max(s["m_avg_speed"], 0.1)
            bperp_x, bperp_y = math.cos(bearing), -math.sin(bearing)
            cross = s["m_water_vx"] * bperp_x + s["m_water_vy"] * bperp_y
            bearing += math.asin(clip(-cross / sp, -1.0, 1.0))
        return wrap_2pi(bearing)

    def metrics(self, eng, wx, wy) -> float:
        s = eng.s
        dist = math.hypot(wx - s["m_x_lmc"], wy - s["m_y_lmc"])
        prev = s["m_dist_to_wpt"]
        dt = eng.dt
        vmg = (prev - dist) / dt if prev >= 0 and dt > 0 else 0.0
        s["m_dist_to_wpt"] = dist
        s["m_vmg_to_wpt"] = vmg
        s["m_time_til_wpt"] = dist / vmg if vmg > 1e-3 else -1.0
        if s["c_wpt_x_lmc"] != wx or s["c_wpt_y_lmc"] != wy or s["c_wpt_lat"] == INVALID_LATLON:
            s["c_wpt_x_lmc"], s["c_wpt_y_lmc"] = wx, wy
            lat, lon = eng.lmc_to_latlon(wx, wy)    # only when the target moves
            s["c_wpt_lat"], s["c_wpt_lon"] = deg_to_ddmm(lat), deg_to_ddmm(lon)
        return dist

    def hit(self, eng, wx, wy) -> None:
        s = eng.s
        s["x_hit_a_waypoint"] = 1.0
        s["x_last_wpt_lat"], s["x_last_wpt_lon"] = s["c_wpt_lat"], s["c_wpt_lon"]


class GotoList(_Nav):
    def init(self, eng):
        self.wpts = tuple(eng.waypoint_lmc(w) for w in self.k.spec.waypoints)
        self.i = 0
        self.waiting_f = False
        self.legs = 0

    def on_start(self, eng):
        self.legs = 0
        self.waiting_f = False
        self.i = self._initial(eng)
        eng.event(f"behavior {self.name}: first waypoint {self.i}")

    def reload(self, eng):
        """After ^F: new waypoints; an active list re-picks its waypoint (spec 5.3)."""
        self.wpts = tuple(eng.waypoint_lmc(w) for w in self.k.spec.waypoints)
        if self.state == ACTIVE:
            self.on_start(eng)

    def _closest(self, eng):
        x, y = eng.s["m_x_lmc"], eng.s["m_y_lmc"]
        w = self.wpts
        n = len(w)
        if eng.initial_wpt_rule == "midpoint" and n > 1:
            # the waypoint after the closest leg midpoint (training-text reading, spec 11.3)
            j = min(range(n), key=lambda k: math.hypot(
                (w[k][0] + w[(k + 1) % n][0]) / 2 - x, (w[k][1] + w[(k + 1) % n][1]) / 2 - y))
            return (j + 1) % n
        return min(range(n), key=lambda j: math.hypot(w[j][0] - x, w[j][1] - y))

    def _initial(self, eng):
        iw = self.iarg(eng, "initial_wpt")
        n = len(self.wpts)
        if 0 <= iw < n:
            return iw
        if iw == -1:
            s = eng.s
            for j, w in enumerate(self.k.spec.waypoints):
                lat, lon = eng.lmc_to_latlon(*self.wpts[j])
                if (abs(deg_to_ddmm(lat) - s["x_last_wpt_lat"]) < 1e-3
                        and abs(deg_to_ddmm(lon) - s["x_last_wpt_lon"]) < 1e-3):
                    return (j + 1) % n
            eng.event(f"behavior {self.name}: initial_wpt -1 without an achieved waypoint in "
                      "the list; using the closest")
        return self._closest(eng)

    def _stop(self, eng, dist) -> bool:
        code = self.iarg(eng, "list_stop_when")
        if code == 7:
            return dist < self.arg(eng, "list_when_wpt_dist")
        if code == 15:
            return dist > self.arg(eng, "list_when_wpt_dist")
        return eng.when(self, code, start=False)

    def run(self, eng):
        if self.waiting_f:
            return False                 # end_action 6: heading idle until ^F
        n = len(self.wpts)
        wx, wy = self.wpts[self.i]
        dist = self.metrics(eng, wx, wy)
        if self._stop(eng, dist):
            self.hit(eng, wx, wy)
            self.legs += 1
            eng.event(f"behavior {self.name}: reached waypoint {self.i} "
                      f"(dist {dist:.1f} m, leg {self.legs})")
            nl = self.iarg(eng, "num_legs_to_run")
            if (nl > 0 and self.legs >= nl) or (nl == -2 and self.i == n - 1):
                if self.end_action(eng) == 6:
                    self.waiting_f = True
                    eng.event(f"behavior {self.name}: list done, waiting for ^F")
                    return False
                return True
            self.i = (self.i + 1) % n
            wx, wy = self.wpts[self.i]
            eng.s["m_dist_to_wpt"] = -1.0
            self.metrics(eng, wx, wy)
        eng.cmd("heading", 1, self.aim(eng, wx, wy))
        return False


class GotoWpt(_Nav):
    def on_start(self, eng):
        self.wpt = None
        self.rejected = None
        self.wpt = self._target(eng)

    def _target(self, eng):
        """The target in LMC; a target a backseat moved somewhere that cannot be flown to
        (u_mission_param lat 1e308, a UTM easting outside a zone: mission.waypoint_problem)
        is refused with one event per bad target and the last good one kept (issue 23: the
        backseat is another computer, whatever it sends the glider flies on)."""
        from ..mission import Waypoint, waypoint_problem
        w = Waypoint(self.arg(eng, "wpt_x"), self.arg(eng, "wpt_y"),
                     self.iarg(eng, "wpt_units"), utm_zd=self.iarg(eng, "utm_zd"),
                     utm_zc=self.iarg(eng, "utm_zc"))
        problem = waypoint_problem(w)
        if problem is None:
            self.rejected = None
            return eng.waypoint_lmc(w)
        if self.rejected != (w.x, w.y):
            self.rejected = (w.x, w.y)
            keep = "keeping the previous target" if self.wpt else "no target: heading idle"
            eng.event(f"behavior {self.name}: target rejected: {problem}; {keep}")
        return self.wpt

    def run(self, eng):
        if self.k.refs:                   # a BSD may move the target every cycle
            self.wpt = self._target(eng)
        if self.wpt is None:
            return False
        wx, wy = self.wpt
        dist = self.metrics(eng, wx, wy)
        if self.iarg(eng, "stop_when") == 7 and dist < self.arg(eng, "when_wpt_dist"):
            self.hit(eng, wx, wy)
            return True
        eng.cmd("heading", 1, self.aim(eng, wx, wy))
        return False

    def stop_code(self, eng):
        code = super().stop_code(eng)
        return 0 if code == 7 else code    # handled in run() so the hit is flagged


class SetHeading(Behavior):
    def run(self, eng):
        eng.cmd("heading", self.iarg(eng, "use_heading"), self.arg(eng, "heading_value"))
        return False
