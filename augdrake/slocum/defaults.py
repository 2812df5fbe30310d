"""augdrake's firmware tables: every behavior's b_args and every sensor with default and unit,
per firmware profile (spec 8).

The table of profile ``twr-10.5`` is derived from the vendor's release-10.5 masterdata by
``tools/derive_r105_tables.py`` (shipped as ``data/twr-10.5.json``; a test regenerates it from
the vendor file), so it is complete: a name the firmware defines is never unknown. Over it lies
augdrake's own knowledge that masterdata does not carry (the overlay below): allowed codes
(``choices``, spec 10), ranges (``lo``/``hi``), which behaviors are simulated, and the arguments
and sensors the simulator needs that release 10.5 does not define (they are marked
``firmware=False``; a mission that sets one gets a warning naming the table).

Defaults: masterdata wins over the overlay, except where ``_KEEP_SENSOR`` names a spec section
that says otherwise, and for run-time state (``m_``/``c_``/``x_``/``cc_`` sensors), where the
overlay value is the simulator's state before the first sample rather than a setting.
Names are lower case; look-ups are by name alone (units in mission files are documentation).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

TABLE_DIR = Path(__file__).with_name("data")


@dataclass(frozen=True)
class ArgDef:
    default: float
    unit: str
    choices: tuple[int, ...] | None = None
    lo: float | None = None
    hi: float | None = None
    doc: str = ""
    firmware: bool = True          # defined by the firmware's table (else an augdrake extension)
    line: int | None = None        # masterdata line it was derived from
    # the masterdata editor's range hint (masterdata.Entry): outside it is a note, not an error
    hint_lo: float | None = None
    hint_hi: float | None = None

    @property
    def integral(self) -> bool:
        return self.unit in ("enum", "bool", "byte") or self.choices is not None


def _a(default, unit, choices=None, lo=None, hi=None, doc=""):
    return ArgDef(float(default), unit, tuple(choices) if choices is not None else None, lo, hi,
                  doc)


_WHEN = {  # activation arguments shared by most behaviors
    "when_secs": _a(1200, "sec"),
    "when_wpt_dist": _a(10, "m"),
    "when_utc_timestamp": _a(-1, "dtime"),
    "when_utc_on_surface": _a(0, "bool"),
    "when_num_inflections": _a(-1, "nodim"),
}

_AUTOBALLAST = {
    "depth_rate_method": _a(3, "enum"),
    "wait_for_pitch": _a(1, "bool"),
    "wait_for_ballast": _a(100, "sec"),
    "delta_bpump_speed": _a(50, "cc"),
    "delta_bpump_ballast": _a(25, "cc"),
    "time_ratio": _a(1.1, "nodim"),
    "use_sc_model": _a(0, "bool"),
    "thr_reqd_pitch_percent": _a(0, "%"),
    "use_thermal_pump": _a(0, "enum"),
}

# Allowed codes (spec 10.1/10.2); a code not listed is an error in strict mode.
SURFACE_START = (0, 1, 2, 3, 6, 7, 8, 9, 10, 11, 12, 13, 16)
ALL_WHEN = tuple(range(0, 19))


def _dive_climb(prefix: str, sign: int) -> dict[str, ArgDef]:
    """The d_* / c_* argument set of yo (sign -1 dive, +1 climb)."""
    p = prefix
    out = {
        f"{p}target_depth": _a(12 if sign < 0 else 3, "m"),
        f"{p}target_altitude": _a(5 if sign < 0 else -1, "m"),
        f"{p}use_bpump": _a(2, "enum", choices=(0, 1, 2, 3, 5)),
        f"{p}bpump_value": _a(260 * sign, "X"),
        f"{p}use_pitch": _a(3, "enum", choices=(1, 2, 3, 4)),
        f"{p}pitch_value": _a(0.4538 * sign, "X"),
        f"{p}stop_when_hover_for": _a(180, "sec"),
        f"{p}stop_when_stalled_for": _a(240, "sec"),
        f"{p}use_thruster": _a(0, "enum", choices=(0, 1, 2, 3, 4, 5)),
        f"{p}thruster_value": _a(0, "X"),
        f"{p}speed_min": _a(-100 if sign < 0 else 100, "m/s"),
        f"{p}speed_max": _a(100 if sign < 0 else -100, "m/s"),
        f"{p}stop_when_air_pump": _a(0, "bool"),
    }
    out.update({p + k: v for k, v in _AUTOBALLAST.items()})
    return out


def _to(sign: int) -> dict[str, ArgDef]:
    """dive_to / climb_to top-level arguments (internal defaults differ from yo's, spec 8.1)."""
    d = {
        "start_when": _a(0, "enum", choices=(0, 1, 2, 4)),
        "stop_when": _a(5, "enum", choices=ALL_WHEN),
        "end_action": _a(0, "enum", choices=(0, 2)),
        "target_depth": _a(10, "m"),
        "target_altitude": _a(-1, "m"),
        "use_bpump": _a(2, "enum", choices=(0, 1, 2, 3, 5)),
        "bpump_value": _a(260 * sign, "X"),
        "use_pitch": _a(1, "enum", choices=(1, 2, 3, 4)),
        "pitch_value": _a(0, "X"),
        "stop_when_hover_for": _a(180 if sign < 0 else -1, "sec"),
        "stop_when_stalled_for": _a(240, "sec"),
        "stop_when_air_pump": _a(0, "bool"),
        "initial_inflection": _a(1, "bool"),
        "speed_min": _a(100 * sign, "m/s"),
        "speed_max": _a(-100 * sign, "m/s"),
        "use_thruster": _a(0, "enum", choices=(0, 1, 2, 3, 4, 5)),
        "thruster_value": _a(0, "X"),
    }
    d.update(_WHEN)
    d.update(_AUTOBALLAST)
    return d


def _inline_waypoints() -> dict[str, ArgDef]:
    out = {}
    for n in range(8):
        out[f"wpt_units_{n}"] = _a(0, "enum", choices=(0, 1, 2))
        out[f"wpt_x_{n}"] = _a(0, "X")
        out[f"wpt_y_{n}"] = _a(0, "X")
    return out


# The overlay. For an argument the firmware's table defines, its default and unit come from
# the table (the values below agree with release 10.5 and document it); the overlay adds the
# codes, ranges and docs, and whole arguments augdrake needs that the table lacks.
_OVERLAY_BEHAVIORS: dict[str, dict[str, ArgDef]] = {
    "abend": {
        "overdepth": _a(10000, "m", doc="< 0 off; clipped to f_max_working_depth"),
        "overdepth_sample_time": _a(15, "sec"),
        "overtime": _a(-1, "sec", doc="< 0 off"),
        "undervolts": _a(10, "volts"),
        "undervolts_sample_time": _a(60, "sec"),
        "samedepth_for": _a(1800, "sec"),
        "samedepth_for_sample_time": _a(30, "sec"),
        "samedepth_for_surfacing": _a(900, "sec"),
        "stalled_for": _a(1800, "sec"),
        "stalled_for_sample_time": _a(1800, "sec"),
        "no_cop_tickle_for": _a(48600, "sec"),
        "no_cop_tickle_percent": _a(-1, "%"),
        "no_comms_tickle_for": _a(72, "hours"),
        "max_wpt_distance": _a(-1, "m"),
        "vacuum_min": _a(4, "inHg"),
        "vacuum_max": _a(12, "inHg"),
        "vacuum_sample_time": _a(120, "sec"),
        "remaining_charge_min": _a(10, "%"),
        "invalid_gps": _a(10, "nodim"),
        "leakdetect_sample_time": _a(60, "sec"),
        "chk_sensor_reasonableness": _a(1, "bool"),
        "reqd_free_heap": _a(50000, "bytes"),
        "max_allowable_busy_cpu_cycles": _a(75, "cycles"),
        "use_thruster_for_ascent": _a(0, "bool"),
        "check_emergency_battery_active": _a(0, "bool"),
        "eng_pressure_mul": _a(0.9, "nodim"),
        "eng_pressure_sample_time": _a(15, "sec"),
    },
    "surface": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "start_when": _a(12, "enum", choices=SURFACE_START),
        "end_action": _a(1, "enum", choices=(0, 1, 2, 3, 4, 5)),
        **_WHEN,
        "gps_wait_time": _a(300, "sec", lo=0),
        "keystroke_wait_time": _a(300, "sec", lo=0, hi=900),
        "end_wpt_dist": _a(0, "m"),
        "c_use_bpump": _a(2, "enum", choices=(0, 1, 2, 3, 5)),
        "c_bpump_value": _a(1000, "X"),
        "c_use_pitch": _a(3, "enum", choices=(1, 2, 3, 4)),
        "c_pitch_value": _a(0.4538, "X"),
        "c_use_thruster": _a(0, "enum", choices=(0, 1, 2, 3, 4, 5)),
        "c_thruster_value": _a(0, "X"),
        "c_stop_when_air_pump": _a(0, "bool"),
        "gps_postfix_wait_time": _a(60, "sec"),
        "sensor_input_wait_time": _a(10, "sec"),
        "printout_cycle_time": _a(60, "sec"),
        "report_all": _a(0, "bool"),
        "strobe_on": _a(0, "bool"),
        "thruster_burst": _a(0, "bool"),
    },
    "goto_list": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "start_when": _a(0, "enum", choices=(0, 1, 2, 3, 4)),
        "num_waypoints": _a(0, "nodim", lo=0),
        "num_legs_to_run": _a(-1, "nodim"),
        "initial_wpt": _a(-2, "enum"),
        "list_stop_when": _a(7, "enum", choices=(1, 2, 5, 7, 15)),
        "list_when_wpt_dist": _a(10, "m", lo=10),
        "end_action": _a(0, "enum", choices=(0, 6)),
        "primary_wpt": _a(0, "bool"),
        "primary_stop_when": _a(15, "enum", choices=(1, 2, 5, 7, 15)),
        "primary_when_wpt_dist": _a(10, "m"),
        **_inline_waypoints(),
        "utm_zd": _a(19, "byte"),
        "utm_zc": _a(19, "byte"),
    },
    "goto_wpt": {
        "start_when": _a(0, "enum", choices=(0, 1, 2, 4)),
        "stop_when": _a(2, "enum", choices=(1, 2, 5, 7)),
        "when_wpt_dist": _a(0, "m"),
        "wpt_units": _a(0, "enum", choices=(0, 1, 2)),
        "wpt_x": _a(0, "X"),
        "wpt_y": _a(0, "X"),
        "utm_zd": _a(19, "byte"),
        "utm_zc": _a(19, "byte"),
        "end_action": _a(0, "enum", choices=(0, 1, 2, 3, 4, 5)),
        "when_secs": _a(1200, "sec"),
    },
    "yo": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "start_when": _a(2, "enum", choices=(0, 1, 2, 4, 7, 8, 15, 17, 18)),
        "stop_when": _a(5, "enum", choices=(5, 6, 7, 8, 15, 17, 18)),
        "end_action": _a(2, "enum", choices=(0, 2)),
        "start_diving": _a(1, "enum", choices=(0, 1, 2)),
        "num_half_cycles_to_do": _a(-1, "nodim"),
        **_WHEN,
        **_dive_climb("d_", -1),
        **_dive_climb("c_", +1),
    },
    "dive_to": _to(-1),
    "climb_to": _to(+1),
    "prepare_to_dive": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "start_when": _a(0, "enum", choices=(0, 1, 2)),
        "wait_time": _a(720, "sec", lo=0),
        "max_thermal_charge_time": _a(120, "sec"),
    },
    "sensors_in": {
        "c_att_time": _a(-1, "sec"),
        "c_pressure_time": _a(-1, "sec"),
        "c_alt_time": _a(-1, "sec"),
        "u_battery_time": _a(-1, "sec"),
        "u_vacuum_time": _a(-1, "sec"),
        "c_leakdetect_time": _a(-1, "sec"),
        "c_gps_on": _a(0, "bool"),
        "c_science_all_on": _a(-1, "sec"),
        "c_profile_on": _a(-1, "sec"),
        "c_extctl_on": _a(-1, "sec"),
        "c_ctd41cp_on": _a(-1, "sec"),
        "c_bb2f_on": _a(-1, "sec"),
        "c_flntu_on": _a(-1, "sec"),
        "c_oxy3835_on": _a(-1, "sec"),
    },
    "set_heading": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "use_heading": _a(2, "enum", choices=(1, 2, 3, 4, 5)),
        "heading_value": _a(1000.0, "X", doc="1000 = not set"),
        "start_when": _a(0, "enum", choices=(0, 1, 2, 6, 7, 8, 15)),
        "stop_when": _a(5, "enum", choices=(1, 2, 5, 6, 7, 8, 15)),
        "end_action": _a(0, "enum", choices=(0, 2)),
        **_WHEN,
    },
    "drift_at_depth": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "start_when": _a(4, "enum", choices=(0, 1, 2, 3, 4, 6, 7, 8, 9, 10, 13)),
        "stop_when": _a(5, "enum", choices=ALL_WHEN),
        "end_action": _a(0, "enum", choices=(0, 2)),
        **_WHEN,
        "when_secs": _a(180, "sec"),
        "stop_when_hover_for": _a(3600, "sec"),
        "est_time_to_settle": _a(360, "s"),
        "target_depth": _a(100, "m"),
        "target_altitude": _a(20, "m"),
        "target_deadband": _a(5, "m", lo=0),
        "alt_time": _a(120, "s"),
        "depth_ctrl": _a(0, "enum", choices=(0, 1, 2)),
        "bpump_delta_value": _a(1, "cc"),
        "bpump_delay": _a(0, "s"),
        "bpump_deadz_width": _a(30, "cc"),
        "use_pitch": _a(1, "enum", choices=(1, 2, 3, 4)),
        "pitch_value": _a(0, "X"),
        "use_thruster": _a(0, "enum", choices=(0, 1, 2, 3, 4, 5)),
        "thruster_value": _a(0, "X"),
        "enable_steering": _a(0, "bool"),
        "d_use_bpump": _a(2, "enum"), "d_bpump_value": _a(-260, "X"),
        "c_use_bpump": _a(2, "enum"), "c_bpump_value": _a(260, "X"),
        "d_use_pitch": _a(3, "enum"), "d_pitch_value": _a(-0.4538, "X"),
        "c_use_pitch": _a(3, "enum"), "c_pitch_value": _a(0.4538, "X"),
        "depth_pitch_limit": _a(0.174, "rad"),
        "depth_p_gain": _a(-0.15, "nodim"),
        "depth_i_gain": _a(-0.0001, "nodim"),
        "depth_d_gain": _a(0.1, "nodim"),
    },
    "sample": {
        "args_from_file": _a(-1, "enum", lo=-1, hi=99),
        "sensor_type": _a(0, "enum"),
        "state_to_sample": _a(1, "enum", lo=0, hi=15),
        "sample_time_after_state_change": _a(15, "sec"),
        "intersample_time": _a(0, "sec"),
        "nth_yo_to_sample": _a(1, "nodim"),
        "intersample_depth": _a(-1, "m"),
        "min_depth": _a(-5, "m"),
        "max_depth": _a(2000, "m"),
    },
    "nop_cmds": {
        "nop_pitch": _a(0, "bool"),
        "nop_bpump": _a(0, "bool"),
        "nop_heading": _a(0, "bool"),
        "nop_threng": _a(0, "bool"),
        "secs_to_run": _a(-1, "sec"),
        "nop_air_pump": _a(-1, "enum"),
    },
    "mission_ender": {
        "start_when": _a(1, "enum", choices=ALL_WHEN),
        **_WHEN,
    },
}
# Behaviors the engine flies (engine.BEHAVIOR_CLASSES); every other one is parsed and logged
# as not simulated.
SIMULATED = ("abend", "surface", "goto_list", "goto_wpt", "yo", "dive_to", "climb_to",
             "prepare_to_dive", "sensors_in", "set_heading", "drift_at_depth", "sample",
             "nop_cmds", "mission_ender")
# Parsed and logged as not simulated; never command a channel (spec 11.12). Their three
# activation arguments are defaults only where the firmware table lacks them (pinger_on).
NOT_SIMULATED = ("pinger_on", "comatose", "compass_cal", "badd_b", "bconsci", "oob_abort")
for _name in NOT_SIMULATED:
    _OVERLAY_BEHAVIORS[_name] = {"start_when": _a(6 if _name == "oob_abort" else 0, "enum"),
                        "when_secs": _a(120, "sec"), "end_action": _a(0, "enum")}

# Behaviors whose missing args_from_file file is only a warning (science must not break flight).
MA_OPTIONAL = ("sample",)
# Argument files the firmware writes itself, so a card need not carry them: the under-ice
# response creates goto_l99.ma from the last good GPS fixes (masterdata 10.5 line 594) and
# yo99.ma with c_target_depth from x_stuck_depth (line 592); breadcr.mi reads both.
GENERATED_MA = {"goto_l99.ma": "the glider's under-ice response writes it from the last good "
                               "GPS fixes (masterdata line 594)",
                "yo99.ma": "the glider's under-ice response writes it with c_target_depth "
                           "from x_stuck_depth (masterdata line 592)"}


@dataclass(frozen=True)
class SensorDef:
    default: float
    unit: str
    doc: str = ""
    firmware: bool = True
    line: int | None = None


def _s(default, unit, doc=""):
    return SensorDef(float(default), unit, doc)


_OVERLAY_SENSORS: dict[str, SensorDef] = {
    # user settings
    "u_cycle_time": _s(4, "sec"),
    "u_low_power_cycle_time": _s(-1, "sec"),
    "u_reqd_depth_at_surface": _s(2, "m"),
    "u_use_current_correction": _s(1, "nodim"),
    "u_max_water_speed": _s(2.8, "m/s"),
    "u_min_altimeter": _s(2, "m"),
    "u_max_altimeter": _s(100, "m"),
    "u_angle_of_attack": _s(0.0436, "rad"),
    "u_avg_speed_alpha": _s(0.001, "nodim"),
    "u_coast_time": _s(7.5, "sec"),
    "u_gps_min_wait_time": _s(120, "sec"),
    "u_gps_reqd_valid_fixes": _s(6, "nodim"),
    "u_adj_overshoot": _s(0, "bool"),
    "u_max_inflection_overshoot": _s(25, "m"),
    "u_hovering_frac_nom_dive_rate": _s(0.25, "nodim"),
    "u_pitch_ap_gain": _s(-3.0, "1/rad"),
    "u_pitch_ap_dgain": _s(1.0, "s/rad"),
    "u_pitch_ap_deadband": _s(0.0524, "rad"),
    "u_pitch_max_delta_battpos": _s(0.20, "in"),
    "u_use_pitch_servo_memory": _s(1, "bool"),
    "u_hd_fin_ap_gain": _s(1.5, "1/rad"),
    "u_hd_fin_ap_igain": _s(0.02, "1/rad-sec"),
    "u_hd_fin_ap_dgain": _s(-4.0, "s/rad"),
    "u_hd_fin_ap_hardover_holdoff": _s(120, "sec"),
    "u_hd_fin_ap_inflection_holdoff": _s(-1, "sec"),
    "u_heading_deadband": _s(0.087, "rad"),
    "u_heading_rate_deadband": _s(0.0087, "rad/s"),
    "u_ap_thruster_delta_cmd": _s(10, "%"),
    "u_thruster_ap_period": _s(30, "sec"),
    "u_thruster_inflection_holdoff": _s(1, "bool"),
    "u_thruster_burst_volts": _s(6, "volts"),
    "u_thruster_burst_secs": _s(15, "sec"),
    "u_abort_c_battpos": _s(1000, "in", doc="1000 = not set: -x_battpos_max"),
    "u_abort_cycle_time": _s(15, "sec"),
    "u_mission_mode": _s(0, "X"),
    "u_mission_mode_clear": _s(0, "bool"),
    "u_bar_per_meter": _s(0.1, "bar/m"),
    # factory limits and calibrations
    "f_max_working_depth": _s(30, "m"),
    "f_crush_depth": _s(225, "m"),
    "f_nominal_dive_rate": _s(0.19, "m/s"),
    "f_battpos_safety_max": _s(0.5, "in"),
    "f_battpos_deadzone_width": _s(0.05, "in"),
    "f_pitch_battpos_cal_m": _s(-1.2565, "rad/in"),
    "f_pitch_battpos_cal_b": _s(0.055, "rad"),
    "f_ballast_pumped_safety_max": _s(268, "cc"),
    "f_ballast_pumped_deadz_width": _s(42, "cc"),
    "f_de_oil_vol_safety_max": _s(290, "cc"),
    "f_de_oil_vol_deadz_width": _s(30, "cc"),
    "f_fin_safety_max": _s(0.47, "rad"),
    "f_fin_deadzone_width": _s(0.02, "rad"),
    "f_fin_offset": _s(0, "rad"),
    "f_thruster_max_v": _s(9, "volts"),
    "f_thruster_power_min": _s(1, "watt"),
    "f_thruster_power_max": _s(10, "watt"),
    "f_thruster_v1": _s(0.0994, "m/s/V"),
    "f_thruster_v0": _s(-0.0164, "m/s"),
    # measured (inputs; defaults until the first sample)
    "m_present_time": _s(0, "timestamp"),
    "m_present_secs_into_mission": _s(0, "sec"),
    "m_mission_start_time": _s(0, "timestamp"),
    "m_cycle_number": _s(0, "nodim"),
    "m_depth": _s(0, "m"),
    "m_pressure": _s(0, "bar"),
    "m_depth_rate": _s(0, "m/s"),
    "m_altitude": _s(-1, "m"),
    "m_altimeter_status": _s(1, "enum"),
    "m_water_depth": _s(-1, "m"),
    "m_pitch": _s(0, "rad"),
    "m_roll": _s(0, "rad"),
    "m_heading": _s(0, "rad"),
    "m_hdg_rate": _s(0, "rad/s"),
    "m_battpos": _s(0, "in"),
    "m_de_oil_vol": _s(0, "cc"),
    "m_ballast_pumped": _s(0, "cc"),
    "m_fin": _s(0, "rad"),
    "m_speed": _s(0, "m/s"),
    "m_avg_speed": _s(0.25, "m/s"),
    "m_lat": _s(69696969, "lat"),
    "m_lon": _s(69696969, "lon"),
    "m_gps_lat": _s(69696969, "lat"),
    "m_gps_lon": _s(69696969, "lon"),
    "m_gps_status": _s(1, "enum"),
    "m_gps_mag_var": _s(0, "rad"),
    "m_x_lmc": _s(0, "m"),
    "m_y_lmc": _s(0, "m"),
    "m_water_vx": _s(0, "m/s"),
    "m_water_vy": _s(0, "m/s"),
    "m_water_vel_dir": _s(0, "rad"),
    "m_water_vel_mag": _s(0, "m/s"),
    "m_thruster_power": _s(0, "watt"),
    "m_battery": _s(15, "volts"),
    "m_vacuum": _s(7, "inHg"),
    "m_leak": _s(0, "bool"),
    "m_console_cd": _s(0, "bool"),
    "m_comms_tickle_timestamp": _s(0, "timestamp"),
    "m_dist_to_wpt": _s(-1, "m"),
    "m_vmg_to_wpt": _s(0, "m/s"),
    "m_time_til_wpt": _s(-1, "sec"),
    "m_num_half_yos_in_segment": _s(0, "nodim"),
    "m_tot_num_inflections": _s(0, "nodim"),
    "m_num_dc_in_segment": _s(0, "nodim"),
    "m_inflection_depth": _s(0, "m"),
    "m_avg_upward_inflection_overshoot": _s(0, "m"),
    "x_last_inflection_overshoot": _s(0, "m"),
    "m_hdg_error": _s(0, "rad"),
    "m_hdg_ierror": _s(0, "rad-sec"),
    "m_hdg_derror": _s(0, "rad/s"),
    "m_pitch_error": _s(0, "rad"),
    "sci_wants_surface": _s(0, "enum"),
    # commanded
    "c_battpos": _s(0, "in"),
    "c_de_oil_vol": _s(0, "cc"),
    "c_ballast_pumped": _s(0, "cc"),
    "c_fin": _s(0, "rad"),
    "c_heading": _s(0, "rad"),
    "c_pitch": _s(0, "rad"),
    "c_roll": _s(0, "rad"),
    "c_thruster_on": _s(0, "%"),
    "c_gps_on": _s(0, "bool"),
    "c_air_pump": _s(0, "bool"),
    "c_wpt_lat": _s(69696969, "lat"),
    "c_wpt_lon": _s(69696969, "lon"),
    "c_wpt_x_lmc": _s(0, "m"),
    "c_wpt_y_lmc": _s(0, "m"),
    "c_dive_target_depth": _s(0, "m"),
    "c_climb_target_depth": _s(0, "m"),
    "c_dive_battpos": _s(1000, "in"),
    "c_climb_battpos": _s(1000, "in"),
    "c_alt_time": _s(-1, "sec"),
    "c_science_all_on": _s(-1, "sec"),
    "c_extctl_on": _s(-1, "sec"),
    # computed
    "x_mission_status": _s(0, "enum"),
    "x_surface_active": _s(0, "nodim"),
    "x_in_surface_dialog": _s(0, "bool"),
    "x_yo_active": _s(0, "bool"),
    "x_inflecting": _s(0, "bool"),
    "x_hit_a_waypoint": _s(0, "bool"),
    "x_last_wpt_lat": _s(69696969, "lat"),
    "x_last_wpt_lon": _s(69696969, "lon"),
    "x_lmc_xy_source": _s(0, "enum"),
    "x_cycle_time": _s(4, "sec"),
    "x_hover_ballast": _s(0, "cc"),
    "x_surface_substate": _s(0, "enum"),
    # surfacing flags (masterdata: diveclimb.c "Lens penetration sensors"; the GliderDOS flag)
    "m_surfacing": _s(0, "bool", doc="set true while approaching the surface"),
    "m_surface_depth_reached": _s(0, "bool", doc="reached u_reqd_depth_at_surface"),
    "x_in_gliderdos": _s(0, "bool", doc="true: in GliderDOS, not in a mission"),
}
for _i in range(24):
    _OVERLAY_SENSORS[f"u_mission_param_{chr(ord('a') + _i)}"] = _s(0, "X")

# Channels of the layered controller (spec 9.3).
CHANNELS = ("heading", "pitch", "bpump", "thruster", "threng", "inflection", "depth_state",
            "mission_status")
for _ch in CHANNELS:
    _OVERLAY_SENSORS[f"cc_{_ch}_mode"] = _s(-1, "enum")
    _OVERLAY_SENSORS[f"cc_{_ch}_value"] = _s(0, "X")
    _OVERLAY_SENSORS[f"cc_final_{_ch}_mode"] = _s(-1, "enum")
    _OVERLAY_SENSORS[f"cc_final_{_ch}_value"] = _s(0, "X")

DEREF_BASE = 1_000_000
DEREF_COUNT = 24


def deref_name(value: float) -> str | None:
    """The u_mission_param_* sensor a b_arg value refers to, or None for a literal value.
    Raises ValueError for a reference beyond u_mission_param_x."""
    if value < DEREF_BASE:
        return None
    k = int(round(value)) - DEREF_BASE
    if k >= DEREF_COUNT or value != round(value):
        raise ValueError(f"value {value:g} looks like a u_mission_param reference but only "
                         f"{DEREF_BASE}..{DEREF_BASE + DEREF_COUNT - 1} (u_mission_param_a.._x) "
                         "exist")
    return f"u_mission_param_{chr(ord('a') + k)}"


# --------------------------------------------------------------------------------------------
# The derived firmware table under the overlay, and the profiles (spec 8.2)

# Settings (u_/f_) whose masterdata default the spec overrides; every other setting takes the
# masterdata value.
_KEEP_SENSOR = {
    "u_angle_of_attack": "spec 15.2: a fixed angle of attack stands in for the firmware's own "
                         "calculation (masterdata u_calc_angle_of_attack 1; its 0 is the value "
                         "before the first calculation)",
    "u_ap_thruster_delta_cmd": "spec 12.5: thruster depth-rate steps of 10 % (masterdata 5)",
    "f_thruster_max_v": "spec 12.5: mode 2 is % of 9 V (masterdata 9.7)",
    "f_battpos_safety_max": "spec 12.2/12.6: battery travel +-0.45 in = 0.5 - 0.05 (masterdata "
                            "0.45 - 0.068 would give +-0.382 in)",
    "f_battpos_deadzone_width": "see f_battpos_safety_max",
}
# Run-time state: the overlay value is the simulator's state before the first sample (for
# example m_gps_status 1 "no fix yet", m_vacuum 7 inHg so the vacuum check does not fire
# before the first reading), not a firmware setting.
_STATE_PREFIXES = ("m_", "c_", "x_", "cc_")


def _entry_arg(e: dict) -> ArgDef:
    ch = e.get("choices")
    return ArgDef(float(e["default"]), e.get("unit", ""), tuple(ch) if ch else None,
                  doc=e.get("doc", ""), line=e.get("line"), hint_lo=e.get("min"),
                  hint_hi=e.get("max"))


def _merge_arg(fw: ArgDef, own: ArgDef) -> ArgDef:
    """Masterdata default, unit, line and (where the file lists them) codes; the overlay's
    codes where it does not, range and doc."""
    return replace(fw, choices=fw.choices if fw.choices is not None else own.choices,
                   lo=own.lo, hi=own.hi, doc=own.doc or fw.doc)


def _merge_behaviors(table: dict) -> dict[str, dict[str, ArgDef]]:
    out: dict[str, dict[str, ArgDef]] = {}
    for name in list(table) + [b for b in _OVERLAY_BEHAVIORS if b not in table]:
        fw = {k: _entry_arg(e) for k, e in table.get(name, {}).get("args", {}).items()}
        own = _OVERLAY_BEHAVIORS.get(name, {})
        args = {k: _merge_arg(a, own[k]) if k in own else a for k, a in fw.items()}
        for k, a in own.items():
            if k not in fw:
                args[k] = replace(a, firmware=False)
        out[name] = args
    return out


def _merge_sensors(table: dict, keep) -> dict[str, SensorDef]:
    out = {k: SensorDef(float(e["default"]), e.get("unit", ""), e.get("doc", ""), True,
                        e.get("line")) for k, e in table.items()}
    for k, own in _OVERLAY_SENSORS.items():
        fw = out.get(k)
        if fw is None:
            out[k] = replace(own, firmware=False)
        elif k in keep or k.startswith(_STATE_PREFIXES):
            out[k] = replace(fw, default=own.default)
    return out


@dataclass(frozen=True)
class Profile:
    """One firmware's tables and language switches (spec 8.2)."""
    name: str
    table: str                          # as warnings name it: "the twr-10.5 masterdata table"
    behaviors: dict
    sensors: dict
    firmware_behaviors: frozenset       # behaviors the firmware table defines
    mission_params: bool                # u_mission_param_a..x exist (values >= 1e6 refer)
    mode_bits: bool                     # code 15 is the mission-mode bit test (spec 10.1)


# bsd (newer firmware) adds the backseat parameters and mode bits (spec 8.2) and the extctl
# proglet's start sensor c_extctl_on, switched by sensors_in (spec 2, 17.3); release 10.5
# defines none of them.
_BSD_SENSORS = tuple(f"u_mission_param_{chr(ord('a') + i)}" for i in range(24)) + (
    "u_mission_mode", "u_mission_mode_clear", "c_extctl_on")


def build_profile(name: str, table: dict, label: str, *, keep: bool = True) -> Profile:
    """A profile from a derived table (``twr-10.5.json`` or a user masterdata read by
    masterdata.read_masterdata) under the overlay. ``name`` "bsd" adds the backseat sensors
    and the mode-bit code 15 (plus 5, never, which mode-bit behaviors pair with it) to every
    start_when/stop_when list (spec 8.2, 10.1, 18). ``keep`` False (a user's masterdata):
    the file's settings win over the spec's choices in ``_KEEP_SENSOR``."""
    behaviors = _merge_behaviors(table.get("behaviors", {}))
    sensors = _merge_sensors(table.get("sensors", {}), _KEEP_SENSOR if keep else {})
    bsd = name == "bsd"
    if bsd:
        for k in _BSD_SENSORS:
            sensors[k] = replace(sensors[k], firmware=True)
        sin = behaviors["sensors_in"]
        sin["c_extctl_on"] = replace(sin["c_extctl_on"], firmware=True)
        for args in behaviors.values():
            # a mode-bit behavior takes its mask in when_secs (spec 18), whatever the family
            if "start_when" in args and "when_secs" in args:
                args["when_secs"] = replace(args["when_secs"], firmware=True)
            for k in ("start_when", "stop_when"):
                a = args.get(k)
                if a is not None and a.choices is not None:
                    args[k] = replace(a, choices=tuple(sorted(set(a.choices) | {5, 15})))
    return Profile(name, label, behaviors, sensors,
                   frozenset(table.get("behaviors", {})), mission_params=bsd, mode_bits=bsd)


def load_table(name: str = "twr-10.5") -> dict:
    """The shipped derived table (written by tools/derive_r105_tables.py)."""
    return json.loads((TABLE_DIR / f"{name}.json").read_text())


_R105 = load_table("twr-10.5")
PROFILES: dict[str, Profile] = {
    "twr-10.5": build_profile("twr-10.5", _R105, "the twr-10.5 masterdata table"),
    "bsd": build_profile("bsd", _R105, "the bsd table (twr-10.5 masterdata with the backseat "
                                       "parameters and mode bits)"),
}
PROFILE_NAMES = tuple(PROFILES)


def get_profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown firmware profile '{name}' (one of "
                         f"{', '.join(PROFILE_NAMES)})") from None


BEHAVIORS: dict[str, dict[str, ArgDef]] = PROFILES["twr-10.5"].behaviors
SENSORS: dict[str, SensorDef] = PROFILES["twr-10.5"].sensors
# The sensors the simulator models: its controller state starts from these (the other ~2,400
# masterdata sensors are known to the parser and created when a mission sets one).
ENGINE_SENSORS: dict[str, SensorDef] = {k: SENSORS[k] for k in _OVERLAY_SENSORS}


def ma_filename(behavior: str, n: int) -> str:
    """args_from_file naming rule: first six characters of the behavior name + two digits."""
    return f"{behavior[:6]}{n:02d}.ma"
