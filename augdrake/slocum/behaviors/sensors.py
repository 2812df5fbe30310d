"""Behaviors that fly nothing: sensors_in, sample (spec 11.11), nop_cmds, mission_ender, and
the stand-in for a behavior that is parsed but not simulated."""

from __future__ import annotations

from .base import DS_CLIMBING, DS_DIVING, DS_HOVER, MS_COMPLETED_NORMALLY, Behavior


class SensorsIn(Behavior):
    run_at_once = True

    def on_start(self, eng):
        for k in self.k.values:
            eng.s[k] = self.arg(eng, k)


class Sample(Behavior):
    """Science sampling: no flight effect; switches c_science_all_on (spec 11.11)."""
    run_at_once = True

    def run(self, eng):
        s = eng.s
        bits = self.iarg(eng, "state_to_sample")
        ds = eng.cc_final_mode_prev.get("depth_state", -1)
        at_surface = s["m_depth"] <= s["u_reqd_depth_at_surface"]
        cur = 8 if at_surface else {DS_DIVING: 1, DS_HOVER: 2, DS_CLIMBING: 4}.get(ds, 0)
        on = bool(bits & cur) and self.arg(eng, "min_depth") <= s["m_depth"] <= \
            self.arg(eng, "max_depth")
        name = "c_science_all_on" if self.iarg(eng, "sensor_type") == 0 else "c_extctl_on"
        s[name] = self.arg(eng, "intersample_time") if on else -1.0
        return False


class NopCmds(Behavior):
    run_at_once = True

    def run(self, eng):
        str_ = self.arg(eng, "secs_to_run")
        if str_ >= 0 and eng.t - self.t_start >= str_:
            return True
        for ch in ("pitch", "bpump", "heading", "threng"):
            if self.arg(eng, "nop_" + ch) != 0:
                eng.cmd(ch, 99, 0.0)
        return False


class MissionEnder(Behavior):
    def on_start(self, eng):
        eng.end_mission(MS_COMPLETED_NORMALLY, f"{self.name}: start condition met")


class NotSimulated(Behavior):
    def init(self, eng):
        eng.event(f"behavior {self.name}: not simulated (parsed, never commands)")

    def start_code(self, eng):
        return 5
