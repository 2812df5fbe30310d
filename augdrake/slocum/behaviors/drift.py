"""The drift_at_depth behavior: hover at a depth (spec 11.10)."""

from __future__ import annotations

from .base import DS_CLIMBING, DS_DIVING, DS_HOVER, Behavior, clip


class DriftAtDepth(Behavior):
    def on_start(self, eng):
        self.hovering = False
        self.t_hover = None
        self.t_nudge = eng.t
        self.ierr = 0.0
        self.prev_err = None
        eng.s["x_hover_ballast"] = 0.0

    def run(self, eng):
        s, t = eng.s, eng.t
        depth = s["m_depth"]
        tgt, band = self.arg(eng, "target_depth"), self.arg(eng, "target_deadband")
        ta = self.arg(eng, "target_altitude")
        alt = s["m_altitude"]
        if ta > 0 and s["m_water_depth"] > 0:
            # x_target_hover_depth is "deduced from b_args: target_depth and target_altitude"
            # (masterdata): the shallower of the depth and the altitude target
            tgt = min(tgt, s["m_water_depth"] - ta)
        s["x_target_hover_depth"] = tgt
        too_low = ta > 0 and s["m_altimeter_status"] == 0 and 0 < alt < ta
        if not self.hovering:
            if abs(depth - tgt) <= band or too_low:
                self.hovering, self.t_hover = True, t
                s["x_hover_active"] = 1.0
                eng.event(f"behavior {self.name}: hovering at {depth:.1f} m")
            else:
                ph = "d" if depth < tgt else "c"
                eng.cmd("pitch", self.iarg(eng, ph + "_use_pitch"),
                        self.arg(eng, ph + "_pitch_value"))
                eng.cmd("bpump", self.iarg(eng, ph + "_use_bpump"),
                        self.arg(eng, ph + "_bpump_value"))
                eng.cmd("depth_state", DS_DIVING if ph == "d" else DS_CLIMBING, 0.0)
                return False
        if t - self.t_hover >= self.arg(eng, "stop_when_hover_for"):
            s["x_hover_active"] = 0.0
            return True
        mode = self.iarg(eng, "depth_ctrl")
        err = tgt - depth
        if mode == 2:
            # pitch from a PID on depth error while the thruster gives speed (spec 11.10)
            dt = eng.dt
            self.ierr += err * dt
            derr = 0.0 if self.prev_err is None or dt <= 0 else (err - self.prev_err) / dt
            self.prev_err = err
            lim = self.arg(eng, "depth_pitch_limit")
            pc = clip(self.arg(eng, "depth_p_gain") * err + self.arg(eng, "depth_i_gain")
                      * self.ierr + self.arg(eng, "depth_d_gain") * derr, -lim, lim)
            eng.cmd("pitch", 3, pc)
            eng.cmd("bpump", 2, s["x_hover_ballast"])
        else:
            # nudge the hover ballast against the measured depth rate and depth error
            if t - self.t_nudge >= max(self.arg(eng, "bpump_delay"), eng.dt):
                self.t_nudge = t
                rate = s["m_depth_rate"]
                step = self.arg(eng, "bpump_delta_value")
                if mode == 1:
                    step *= min(10.0, 1.0 + abs(err) / max(band, 1.0))
                if rate > 0.01 or err < -band:
                    s["x_hover_ballast"] += step
                elif rate < -0.01 or err > band:
                    s["x_hover_ballast"] -= step
            eng.cmd("pitch", self.iarg(eng, "use_pitch"), self.arg(eng, "pitch_value"))
            eng.cmd("bpump", 2, s["x_hover_ballast"])
        eng.cmd("depth_state", DS_HOVER, 0.0)
        if self.arg(eng, "use_thruster") != 0:
            eng.cmd("thruster", self.iarg(eng, "use_thruster"), self.arg(eng, "thruster_value"))
        if self.arg(eng, "enable_steering") == 0:
            eng.cmd("heading", 4, 0.0)
        return False

    def on_end(self, eng):
        eng.s["x_hover_active"] = 0.0
