"""Depth behaviors: yo, dive_to / climb_to (spec 11.5) and prepare_to_dive."""

from __future__ import annotations

from .base import DS_CLIMBING, DS_DIVING, Behavior, clip
from .surface import _posture


class _Prefixed(dict):
    """name -> '<phase>_<name>', each made once: p() runs ~12 times a cycle."""

    def __init__(self, phase):
        super().__init__()
        self.phase = phase

    def __missing__(self, name):
        full = self[name] = f"{self.phase}_{name}"
        return full


_PHASE_ARG = {"d": _Prefixed("d"), "c": _Prefixed("c")}


class Yo(Behavior):
    """Alternates dive and climb halves (spec 11.5)."""
    prefixes = ("d_", "c_")

    def init(self, eng):
        self.phase = "d"
        self.half = 0
        self.t_phase = eng.t
        self.t_quiet = None
        self.overshoot_from = None      # depth where the last dive ended (tracking the turn)
        self.overshoot_max = 0.0
        self.n_overshoots = 0

    def on_start(self, eng):
        sd = self.iarg(eng, "start_diving") if self.has("start_diving") else 1
        if sd == 1:
            self.phase = "d"
        elif sd == 0:
            self.phase = "c"
        self.half = 0
        self._new_phase(eng)
        eng.s["x_yo_active"] = 1.0

    def _new_phase(self, eng):
        self.t_phase = eng.t
        self.t_quiet = None
        eng.s["c_dive_target_depth" if self.phase == "d" else "c_climb_target_depth"] = \
            self.target_depth(eng)

    def p(self, eng, name):
        return self.arg(eng, _PHASE_ARG[self.phase][name])

    def target_depth(self, eng):
        d = self.p(eng, "target_depth")
        s = eng.s
        if self.phase == "d" and s["u_adj_overshoot"] != 0:
            # start the turn early by the depth the last turns lost (spec 11.5)
            d -= clip(s["m_avg_upward_inflection_overshoot"], 0.0,
                      s["u_max_inflection_overshoot"])
        return d

    def _track_overshoot(self, eng):
        """Depth lost between the dive inflection and the bottom of the turn."""
        s = eng.s
        if self.overshoot_from is None:
            return
        self.overshoot_max = max(self.overshoot_max, s["m_depth"])
        if s["m_depth_rate"] < -0.02 and s["x_inflecting"] == 0:
            ov = self.overshoot_max - self.overshoot_from
            prev = s["m_avg_upward_inflection_overshoot"]
            s["m_avg_upward_inflection_overshoot"] = ov if self.n_overshoots == 0 else \
                0.5 * (prev + ov)
            self.n_overshoots += 1
            s["x_last_inflection_overshoot"] = ov
            self.overshoot_from = None

    def reached(self, eng) -> bool:
        s = eng.s
        depth = s["m_depth"]
        alt = s["m_altitude"]
        alt_ok = (s["m_altimeter_status"] == 0 and s["u_min_altimeter"] <= alt
                  <= s["u_max_altimeter"])
        if self.phase == "d":
            ta = self.p(eng, "target_altitude")
            if depth >= self.target_depth(eng) or (ta > 0 and alt_ok and alt <= ta):
                return True
        else:
            ta = self.p(eng, "target_altitude")
            if depth <= self.target_depth(eng) or (ta > 0 and alt_ok and alt >= ta):
                return True
        # hover / stall timeouts, counted only away from the surface and outside inflections
        quiet = (abs(s["m_depth_rate"]) < s["u_hovering_frac_nom_dive_rate"]
                 * s["f_nominal_dive_rate"] or s["m_speed"] < 0.01)
        if (quiet and s["x_inflecting"] == 0 and depth > s["u_reqd_depth_at_surface"]):
            if self.t_quiet is None:
                self.t_quiet = eng.t
            q = eng.t - self.t_quiet
            hv, stl = self.p(eng, "stop_when_hover_for"), self.p(eng, "stop_when_stalled_for")
            if (hv > 0 and q >= hv) or (stl > 0 and q >= stl):
                eng.event(f"behavior {self.name}: {'dive' if self.phase == 'd' else 'climb'} "
                          f"ended by hover/stall timeout at {depth:.1f} m")
                if self.phase == "d":
                    # "set by behavior dive_to when it crashes into bottom" (masterdata
                    # m_aground_water_depth): a dive that stops short of its targets
                    s["m_aground_water_depth"] = depth
                return True
        else:
            self.t_quiet = None
        return False

    def _count_inflection(self, eng):
        s = eng.s
        self.half += 1
        s["m_num_half_yos_in_segment"] += 1
        s["m_tot_num_inflections"] += 1
        s["m_num_dc_in_segment"] += 1
        s["m_inflection_depth"] = s["m_depth"]
        eng.event(f"behavior {self.name}: inflection at {s['m_depth']:.1f} m "
                  f"({'dive' if self.phase == 'd' else 'climb'} half {self.half} done)")

    def half_limit(self, eng) -> int:
        return self.iarg(eng, "num_half_cycles_to_do")

    def run(self, eng):
        self._track_overshoot(eng)
        if self.reached(eng):
            self._count_inflection(eng)
            if self.phase == "d":
                self.overshoot_from = self.overshoot_max = eng.s["m_depth"]
            nh = self.half_limit(eng)
            if nh >= 0 and self.half >= nh:
                return True
            self.phase = "c" if self.phase == "d" else "d"
            self._new_phase(eng)
        self.write(eng)
        return False

    def write(self, eng):
        eng.cmd("pitch", int(round(self.p(eng, "use_pitch"))), self.p(eng, "pitch_value"))
        eng.cmd("bpump", int(round(self.p(eng, "use_bpump"))), self.p(eng, "bpump_value"))
        eng.cmd("thruster", int(round(self.p(eng, "use_thruster"))),
                self.p(eng, "thruster_value"))
        eng.cmd("depth_state", DS_DIVING if self.phase == "d" else DS_CLIMBING, 0.0)

    def on_end(self, eng):
        eng.s["x_yo_active"] = 0.0


class DiveClimbTo(Yo):
    """Top-level dive_to / climb_to: one half of a yo with un-prefixed arguments."""

    def __init__(self, spec):
        super().__init__(spec)
        self.fixed_phase = "d" if spec.name == "dive_to" else "c"

    def on_start(self, eng):
        self.phase = self.fixed_phase
        self.half = 0
        self._new_phase(eng)

    def p(self, eng, name):
        return self.arg(eng, name)

    def half_limit(self, eng):
        return 1


class PrepareToDive(Behavior):
    def on_start(self, eng):
        self.gps_good_s = 0.0

    def run(self, eng):
        s = eng.s
        if s["m_gps_status"] == 0:
            self.gps_good_s += eng.dt
        else:
            self.gps_good_s = 0.0
        if self.gps_good_s >= s["u_gps_reqd_valid_fixes"] or \
                eng.t - self.t_start >= self.arg(eng, "wait_time"):
            eng.event(f"behavior {self.name}: done "
                      f"({'GPS fix' if self.gps_good_s > 0 else 'wait_time elapsed'})")
            return True
        _posture(eng, self)
        return False
