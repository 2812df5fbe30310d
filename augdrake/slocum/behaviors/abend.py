"""The abend behavior: the mission's abort conditions (spec 11.1)."""

from __future__ import annotations

from .base import (DS_DIVING, MS_ABORT_LEAK, MS_ABORT_NO_COMMS_TICKLE, MS_ABORT_NO_TICKLE,
                   MS_ABORT_OVERDEPTH, MS_ABORT_OVERTIME, MS_ABORT_SAMEDEPTH_FOR,
                   MS_ABORT_STALLED, MS_ABORT_UNDERVOLTS, MS_ABORT_VACUUM,
                   MS_ABORT_WPT_TOOFAR, Behavior)


class Abend(Behavior):
    run_at_once = True

    def init(self, eng):
        self.t_od = -1e18
        self.t_same_ref = eng.t
        self.same_ref_depth = eng.s["m_depth"]
        self.t_same_check = eng.t
        self.t_moving = eng.t
        self.t_stall_check = eng.t

    def run(self, eng):
        s, t = eng.s, eng.t
        depth = s["m_depth"]
        od = self.arg(eng, "overdepth")
        if od >= 0 and t - self.t_od >= self.arg(eng, "overdepth_sample_time"):
            self.t_od = t
            limit = min(od, s["f_max_working_depth"])
            if depth > limit:
                return eng.abort(MS_ABORT_OVERDEPTH, f"depth {depth:.1f} m > {limit:g} m")
        ot = self.arg(eng, "overtime")
        if ot >= 0 and s["m_present_secs_into_mission"] > ot:
            return eng.abort(MS_ABORT_OVERTIME,
                             f"{s['m_present_secs_into_mission']:.0f} s > {ot:g} s")
        # samedepth_for / stalled_for (spec 11.1: depth unchanged, or no speed, for that long;
        # codes 10 and 27, spec 13.3) rest while the glider sits at the surface on purpose
        # (surfacing, waiting for GPS, before the first dive). Project rule: not while dynamic
        # control is diving it (spec 12.3 direction): a glider too buoyant to leave the
        # surface, pump at full, then aborts with MS_ABORT_SAMEDEPTH_FOR after samedepth_for
        # s, as the vendor's missions expect it to be caught (the stock breadcr.mi / recov.mi
        # comments on samedepth_for), instead of floating for the rest of the run.
        at_surface = depth <= s["u_reqd_depth_at_surface"] and eng.dir != DS_DIVING
        sd = self.arg(eng, "samedepth_for")
        if sd > 0:
            if at_surface:
                self.t_same_ref, self.same_ref_depth = t, depth
            elif t - self.t_same_check >= self.arg(eng, "samedepth_for_sample_time"):
                self.t_same_check = t
                if abs(depth - self.same_ref_depth) > 0.5:
                    self.t_same_ref, self.same_ref_depth = t, depth
                elif t - self.t_same_ref > sd:
                    return eng.abort(MS_ABORT_SAMEDEPTH_FOR,
                                     f"depth within 0.5 m of {self.same_ref_depth:.1f} m for "
                                     f"{t - self.t_same_ref:.0f} s")
        st = self.arg(eng, "stalled_for")
        if st > 0:
            if at_surface or s["m_speed"] >= 0.01:
                self.t_moving = t
            # checked every stalled_for_sample_time (masterdata abend: "how often to check",
            # 1800 s by default), so a stall is caught up to that much after stalled_for
            if t - self.t_stall_check >= self.arg(eng, "stalled_for_sample_time"):
                self.t_stall_check = t
                if t - self.t_moving > st:
                    return eng.abort(MS_ABORT_STALLED, f"m_speed < 0.01 m/s for "
                                     f"{t - self.t_moving:.0f} s")
        nc = self.arg(eng, "no_comms_tickle_for")
        if nc > 0 and s["m_present_time"] - s["m_comms_tickle_timestamp"] > nc * 3600.0:
            return eng.abort(MS_ABORT_NO_COMMS_TICKLE, f"no comms for more than {nc:g} h")
        cop = self.arg(eng, "no_cop_tickle_for")
        if cop > 0 and t - eng.t_last_surface > cop:
            return eng.abort(MS_ABORT_NO_TICKLE, f"watchdog not serviced for {cop:g} s")
        mw = self.arg(eng, "max_wpt_distance")
        if mw > 0 and s["m_dist_to_wpt"] > mw:
            return eng.abort(MS_ABORT_WPT_TOOFAR,
                             f"m_dist_to_wpt {s['m_dist_to_wpt']:.0f} m > {mw:g} m")
        if "m_battery" in eng.provided and s["m_battery"] < self.arg(eng, "undervolts"):
            return eng.abort(MS_ABORT_UNDERVOLTS, f"m_battery {s['m_battery']:.2f} V")
        if not (self.arg(eng, "vacuum_min") <= s["m_vacuum"] <= self.arg(eng, "vacuum_max")):
            return eng.abort(MS_ABORT_VACUUM, f"m_vacuum {s['m_vacuum']:.2f} inHg")
        if s["m_leak"] != 0:
            return eng.abort(MS_ABORT_LEAK, "leak detected")
        return False
