"""The surface behavior and the surface posture it shares with prepare_to_dive (spec 11.2)."""

from __future__ import annotations

from .base import (ACTIVE, DS_CLIMBING, MISSION_COMPLETE, MS_ABORT_USER_INTERRUPT,
                   MS_COMPLETED_NORMALLY, WAITING, Behavior)


def _posture(eng, b) -> None:
    """Surface posture (spec 11.2): buoyancy max, battery full forward (antenna up), fin 0.

    The battery goes forward only once the pump is at its maximum (project rule, the
    pump-first order of spec 12.3 for a glider turning upward): a surface that starts just
    after a dive inflection near the top finds the pump still heavy, and the battery forward
    then would dive the glider again. Until then the climb's own pitch (``c_use_pitch`` /
    ``c_pitch_value`` of a surface behavior, else the battery held where it is) stays."""
    eng.cmd("bpump", 2, 1000.0)
    if eng.pump_at_max() or not b.has("c_use_pitch"):
        eng.cmd("pitch", 1, eng.s["x_battpos_max"])
    else:
        eng.cmd("pitch", b.iarg(eng, "c_use_pitch"), b.arg(eng, "c_pitch_value"))
    eng.cmd("heading", 4, 0.0)
    eng.cmd("depth_state", DS_CLIMBING, 0.0)
    eng.s["c_gps_on"] = 1.0
    eng.s["c_air_pump"] = 1.0


class Surface(Behavior):
    def init(self, eng):
        self.sub = 0
        self.t_sub = eng.t
        self.hold_heading = 0.0
        self.dialog_done = False
        self.t_fix = None
        self.fixes = 0              # cycles with a valid fix since the surfacing began
        self.fixes_before = 0       # ... when substate 10 began

    def can_start(self, eng):
        xa = eng.s["x_surface_active"]
        return xa == 0 or xa == self.id

    def _go(self, eng, sub):
        if sub != self.sub:
            eng.event(f"behavior {self.name}: SUBSTATE {self.sub} -> {sub}")
        self.sub, self.t_sub = sub, eng.t
        eng.s["x_surface_substate"] = float(sub)

    def on_start(self, eng):
        eng.s["x_surface_active"] = float(self.id)
        self.hold_heading = eng.s["m_heading"]
        self.t_fix = None
        self._go(eng, 1)

    def run(self, eng):
        s, t = eng.s, eng.t
        dt_sub = t - self.t_sub
        if self.sub == 1:
            if s["m_depth"] <= s["u_reqd_depth_at_surface"]:
                eng.surfaced()
                self._go(eng, 2)
                _posture(eng, self)
                return False
            else:
                eng.cmd("pitch", self.iarg(eng, "c_use_pitch"), self.arg(eng, "c_pitch_value"))
                eng.cmd("bpump", self.iarg(eng, "c_use_bpump"), self.arg(eng, "c_bpump_value"))
                eng.cmd("thruster", self.iarg(eng, "c_use_thruster"),
                        self.arg(eng, "c_thruster_value"))
                eng.cmd("depth_state", DS_CLIMBING, 0.0)
                if eng.cc_mode["heading"] == -1:
                    eng.cmd("heading", 1, self.hold_heading)
                return False
        if self.sub in (2, 3, 4, 5, 9, 10) and \
                s["m_depth"] > s["u_reqd_depth_at_surface"] + 1.0:
            # Sank back (project rule): without an air bladder model the posture alone may
            # not hold the glider up; climb again rather than wait for a GPS that cannot come.
            eng.event(f"behavior {self.name}: sank to {s['m_depth']:.1f} m at the surface, "
                      "climbing again")
            self._go(eng, 1)
            return self.run(eng)
        gps_ok = s["m_gps_status"] == 0
        if gps_ok and self.t_fix is None:
            self.t_fix = t
        if gps_ok and self.sub >= 2:
            self.fixes += 1
        if self.sub == 2 and dt_sub >= self.arg(eng, "sensor_input_wait_time"):
            self._go(eng, 3)
        elif self.sub == 3:
            wait = max(self.arg(eng, "gps_wait_time"), s["u_gps_min_wait_time"])
            if gps_ok or dt_sub >= wait:
                if not gps_ok:
                    eng.event(f"behavior {self.name}: no GPS fix after {dt_sub:.0f} s")
                self._go(eng, 4)
        elif self.sub == 4:
            if s["m_console_cd"] != 0 or dt_sub >= 120.0:
                self._go(eng, 5)
        elif self.sub == 5:
            if s.get("x_dr_state", 0.0) == 4 or dt_sub >= self.arg(eng, "gps_postfix_wait_time"):
                ea = self.end_action(eng)
                if ea in (1, 5) or (ea == 4 and not self.dialog_done):
                    s["x_in_surface_dialog"] = 1.0
                    self.wait_until = t + self.arg(eng, "keystroke_wait_time")
                    self._go(eng, 7)
                else:
                    self._leave_dialog(eng)
        elif self.sub == 7:
            key = eng.take_key()
            if key == "^E":
                self.wait_until += 300.0
            elif key == "^F":
                eng.reread()
            if key in ("^R", "^P") or t >= self.wait_until:
                s["x_in_surface_dialog"] = 0.0
                self.dialog_done = True
                if t >= self.wait_until and self.end_action(eng) == 5 and key is None:
                    eng.end_mission(MS_COMPLETED_NORMALLY, f"{self.name}: dialog timed out")
                    return False
                self._leave_dialog(eng)
            elif key == "^C":
                s["x_in_surface_dialog"] = 0.0
                eng.end_mission(MS_ABORT_USER_INTERRUPT, f"{self.name}: ^C at the dialog")
                return False
        elif self.sub == 9:
            if dt_sub >= s["u_thruster_burst_secs"]:
                self._await_final_fix(eng)
        elif self.sub == 10:
            if self.fixes > self.fixes_before or \
                    dt_sub >= self.arg(eng, "gps_postfix_wait_time"):
                if self.fixes == self.fixes_before:
                    eng.event(f"behavior {self.name}: no final GPS fix after {dt_sub:.0f} s")
                self._go(eng, 13)
        elif self.sub == 13:
            ea = self.end_action(eng)
            if ea == 3 and not (s["m_dist_to_wpt"] > self.arg(eng, "end_wpt_dist")):
                pass            # drift at the surface until the current carries us away
            else:
                return True
        _posture(eng, self)
        if self.sub == 9:
            # from the cycle it starts in: volts -> % of the battery voltage (mode 1, spec 12.5)
            eng.cmd("thruster", 1, 100.0 * s["u_thruster_burst_volts"]
                    / max(s["m_battery"], 1e-3))
        return False

    def end_action(self, eng):
        ea = super().end_action(eng)
        if ea == 4 and self.dialog_done:
            return 2
        return ea

    def _leave_dialog(self, eng):
        """After the GPS waits and any dialog: the thruster burst (substate 9) when the
        surfacing ends in another dive, a thruster is installed and ``thruster_burst`` is set;
        then the final GPS fix (substate 10: the next fix, or ``gps_postfix_wait_time`` as the
        spec's "short timeout", a project rule) so the dive starts from a fresh position."""
        if self.iarg(eng, "thruster_burst") and eng.thruster_installed and \
                self.end_action(eng) != 0:
            self._go(eng, 9)
        else:
            self._await_final_fix(eng)

    def _await_final_fix(self, eng):
        self._go(eng, 10)
        self.fixes_before = self.fixes      # substate 10 ends at the next one

    def finish(self, eng):
        super().finish(eng)
        if self.state == WAITING and eng.status == "running":
            self._rearm_now(eng)

    def _rearm_now(self, eng):
        """A surface that resumes (end_action 1 after the dialog times out, 2, 3, 4) is
        Waiting again (spec 9.2) and its start_when is tested at once, in this sweep, against
        the lower behaviors as always: a ``start_when 2`` surface over a yo that has finished
        ("Come up briefly if yo finishes ... we surface and hopefully yo restarts", stock
        surfac03.ma) stays at the surface and calls again, as the glider does, instead of
        leaving the pitch channel idle for the end-of-sweep check (MS_ABORT_PITCH_IS_IDLE).
        A surface whose condition does not hold now (a timer, no-comms) stays Waiting."""
        if self.can_start(eng) and eng.when(self, self.start_code(eng), start=True):
            eng.event(f"behavior {self.name}: start condition still true: surfacing again")
            self.set_state(eng, ACTIVE)
            self.t_start = eng.t
            self.on_start(eng)
            self.run(eng)

    def on_end(self, eng):
        eng.t_surface_end = eng.t
        eng.s["x_surface_active"] = 0.0
        eng.s["x_surface_substate"] = 0.0
        ea = self.end_action(eng)
        self.sub = 0
        if ea == 0:
            eng.end_mission(MS_COMPLETED_NORMALLY, f"{self.name}: surfaced, end_action 0")
            self.set_state(eng, MISSION_COMPLETE)
        elif ea in (1, 2, 3, 4, 5):
            self.set_state(eng, WAITING)
