"""Slocum-style dead reckoning and the depth-averaged current estimate (pure, Drake-free).

Implements slocum.md section 15: Local Mission Coordinates (x east, y *magnetic* north), the
firmware's speed estimate from depth rate and pitch, DR along the compass heading with the
current estimate added when ``u_use_current_correction`` is on, the reset to GPS at the
surface, and the ``x_dr_state`` machine that turns the DR-vs-first-fix error into
``m_water_vx/vy`` with the post-fix surface-drift correction.

Everything is computed from what the glider measures (m_depth, m_pitch, m_heading, GPS fixes),
never from truth: DR differs from truth exactly as much as its assumptions are wrong. The one
exception is a *logged* truth, the time-averaged current along the underwater path, kept in
separate fields so tests can score the estimate.

The state is a flat float vector (fields below) so a Drake system can hold it as discrete
state; :func:`nav_advance` is idempotent at a fixed time, which lets the Drake system publish
the value the next update will store (no one-cycle lag for the controller).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .config import check

NAV_FIELDS: tuple[tuple[str, str], ...] = (
    ("t_prev", "time of the previous update (s)"),
    ("depth_prev", "m_depth at the previous update (m)"),
    ("depth_rate", "m_depth_rate, + descending (m/s)"),
    ("speed", "m_speed, horizontal speed estimate (m/s)"),
    ("speed_estimated", "m_is_speed_estimated: 1 while coasting or on the thruster estimate"),
    ("x_lmc", "m_x_lmc (m, east-ish: LMC x)"),
    ("y_lmc", "m_y_lmc (m, magnetic north)"),
    ("dr_state", "x_dr_state: 0 start, 1 underwater, 2 awaiting fix, 3 awaiting post-fix, "
                 "4 awaiting dive"),
    ("xy_source", "x_lmc_xy_source: 3 GPS, 2 DR, 1 DR with estimated speed, -1 surface no fix"),
    ("t_dive", "a: dive start (s)"),
    ("t_surface", "b: surfacing time (s)"),
    ("dr_time", "m_dr_time = b - a (s)"),
    ("dr_surf_x", "m_dr_surf_x_lmc"),
    ("dr_surf_y", "m_dr_surf_y_lmc"),
    ("t_fix", "c: first fix time (s)"),
    ("dr_fix_time", "m_dr_fix_time = c - b (s)"),
    ("gps_fix_x", "m_gps_fix_x_lmc"),
    ("gps_fix_y", "m_gps_fix_y_lmc"),
    ("ini_err_x", "m_dr_x_ini_err"),
    ("ini_err_y", "m_dr_y_ini_err"),
    ("prior_vx", "x_prior_seg_water_vx"),
    ("prior_vy", "x_prior_seg_water_vy"),
    ("water_vx", "m_water_vx, LMC x (m/s)"),
    ("water_vy", "m_water_vy, LMC y (m/s)"),
    ("initial_water_vx", "m_initial_water_vx"),
    ("initial_water_vy", "m_initial_water_vy"),
    ("final_water_vx", "m_final_water_vx"),
    ("final_water_vy", "m_final_water_vy"),
    ("surf_water_vx", "m_surf_water_vx (surface drift)"),
    ("surf_water_vy", "m_surf_water_vy"),
    ("last_gps_time", "time of the latest fix used (s)"),
    ("last_gps_x", "latest fix, LMC x"),
    ("last_gps_y", "latest fix, LMC y"),
    ("last_gps_depth", "m_depth at the latest fix (m)"),
    ("avg_speed_dive", "m_avg_speed while diving (m/s)"),
    ("avg_speed_climb", "m_avg_speed while climbing (m/s)"),
    ("coast_since", "time the speed estimate started coasting (s); NaN when not"),
    ("coast_speed", "speed at the start of coasting (m/s)"),
    ("n_estimates", "number of completed current estimates"),
    ("dive_x", "LMC x where the segment started"),
    ("dive_y", "LMC y where the segment started"),
    ("true_cur_int_n", "truth: integral of the current, north, underwater (m)"),
    ("true_cur_int_e", "truth: integral of the current, east, underwater (m)"),
    ("true_cur_time", "truth: time integrated (s)"),
    ("true_avg_vn", "truth: mean current north over the last dive (m/s), for scoring"),
    ("true_avg_ve", "truth: mean current east over the last dive (m/s), for scoring"),
)
NAV_NAMES = tuple(f[0] for f in NAV_FIELDS)
NAV_INDEX = {n: i for i, n in enumerate(NAV_NAMES)}
NAV_SIZE = len(NAV_FIELDS)
globals().update({f"N_{n.upper()}": i for n, i in NAV_INDEX.items()})

UNDERWATER, AWAIT_FIX, AWAIT_POSTFIX, AWAIT_DIVE, START = 1, 2, 3, 4, 0


@dataclass
class NavConfig:
    cycle_time_s: float = field(default=4.0, metadata=check(gt=0, doc="u_cycle_time"))
    angle_of_attack_rad: float = field(default=math.radians(2.5), metadata=check(
        min=0, max=0.5, doc="u_angle_of_attack"))
    min_pitch_rad: float = field(default=math.radians(11.0), metadata=check(
        gt=0, doc="below this |pitch| the depth-rate speed is not trusted"))
    coast_time_s: float = field(default=7.5, metadata=check(min=0, doc="u_coast_time"))
    avg_speed_alpha: float = field(default=0.001, metadata=check(
        min=0, max=1, doc="u_avg_speed_alpha per update"))
    initial_avg_speed_m_s: float = field(default=0.25, metadata=check(min=0))
    thruster_speed_m_s: float = field(default=0.5, metadata=check(
        min=0, doc="m_thruster_est_speed used while the thruster runs at shallow pitch"))
    use_current_correction: bool = field(default=True, metadata=check(
        doc="u_use_current_correction"))
    max_water_speed_m_s: float = field(default=2.8, metadata=check(gt=0, doc="u_max_water_speed"))
    surface_depth_m: float = field(default=0.5, metadata=check(
        min=0, doc="m_depth at or below this: surfaced (ends the DR segment); like the GPS "
                   "antenna depth, so the climb is dead-reckoned until the fixes can start"))
    dive_depth_m: float = field(default=2.0, metadata=check(
        min=0, doc="m_depth above this: diving (hysteresis over surface_depth_m)"))
    min_postfix_time_s: float = field(default=1.0, metadata=check(
        min=0, doc="shorter post-fix intervals keep the initial estimate"))
    calc_water_vel_min_dist_m: float = field(default=0.0, metadata=check(
        min=0, doc="u_calc_water_vel_min_dist: no estimate from shorter DR segments (0 = off)"))

    def validate(self):
        from .errors import InputError
        if self.dive_depth_m <= self.surface_depth_m:
            raise InputError("dive_depth_m must be > surface_depth_m", field="dive_depth_m")


def lmc_from_ne(north, east, mag_var_rad: float):
    """True (north, east) -> LMC (x, y) with y = magnetic north (slocum.md 15.1);
    mag_var = m_gps_mag_var = -declination."""
    c, s = math.cos(mag_var_rad), math.sin(mag_var_rad)
    return east * c + north * s, -east * s + north * c


def ne_from_lmc(x, y, mag_var_rad: float):
    """LMC (x, y) -> true (north, east)."""
    c, s = math.cos(mag_var_rad), math.sin(mag_var_rad)
    return x * s + y * c, x * c - y * s


def speed_from_depth_rate(depth_rate, pitch_rad, angle_of_attack_rad):
    """m_speed = |m_depth_rate| / tan(|m_pitch| + u_angle_of_attack) (slocum.md 15.2)."""
    return abs(depth_rate) / math.tan(abs(pitch_rad) + angle_of_attack_rad)


def nav_initial_state(cfg: NavConfig, x_lmc: float = 0.0, y_lmc: float = 0.0,
                      depth_m: float = 0.0, t: float = 0.0,
                      water_vxy: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """``water_vxy``: the current estimate the glider holds at launch (m_water_vx/vy, LMC,
    m/s): the DR uses it from the first step and it is the prior of the first new estimate,
    as on a glider that keeps its estimate from one mission or segment to the next."""
    s = np.full(NAV_SIZE, np.nan)
    s[N_T_PREV], s[N_DEPTH_PREV], s[N_DEPTH_RATE] = t, depth_m, 0.0
    s[N_SPEED], s[N_SPEED_ESTIMATED] = 0.0, 0.0
    s[N_X_LMC], s[N_Y_LMC] = x_lmc, y_lmc
    s[N_DR_STATE], s[N_XY_SOURCE] = START, 0.0
    s[N_WATER_VX], s[N_WATER_VY] = _clip_speed(float(water_vxy[0]), float(water_vxy[1]),
                                               cfg.max_water_speed_m_s)
    s[N_PRIOR_VX] = s[N_PRIOR_VY] = 0.0
    s[N_LAST_GPS_TIME] = -np.inf
    s[N_AVG_SPEED_DIVE] = s[N_AVG_SPEED_CLIMB] = cfg.initial_avg_speed_m_s
    s[N_COAST_SPEED] = 0.0
    s[N_N_ESTIMATES] = 0.0
    s[N_TRUE_CUR_INT_N] = s[N_TRUE_CUR_INT_E] = s[N_TRUE_CUR_TIME] = 0.0
    return s


def _clip_speed(vx, vy, vmax):
    mag = math.hypot(vx, vy)
    if mag > vmax:
        return vx * vmax / mag, vy * vmax / mag
    return vx, vy


def nav_advance(cfg: NavConfig, s: np.ndarray, t: float, depth_m: float, pitch_rad: float,
                heading_mag_rad: float, gps_valid: bool, gps_x: float, gps_y: float,
                thruster_on: bool = False, true_current_ne=None) -> np.ndarray:
    """One firmware navigation step at time t from the measured values.

    ``gps_x/gps_y``: the fix in LMC (see :func:`lmc_from_ne`), used only if ``gps_valid``.
    ``true_current_ne``: optional truth (vn, ve) at the vehicle, only for the logged score.
    """
    # A list of Python floats inside, an array out: the same IEEE arithmetic as on the array's
    # items, without numpy scalar overhead on every read and write (~50 of them per step).
    s = s.tolist()
    nav_step(cfg, s, t, depth_m, pitch_rad, heading_mag_rad, gps_valid, gps_x, gps_y,
             thruster_on, true_current_ne)
    return np.array(s)


def nav_step(cfg: NavConfig, s: list, t: float, depth_m: float, pitch_rad: float,
             heading_mag_rad: float, gps_valid: bool, gps_x: float, gps_y: float,
             thruster_on: bool = False, true_current_ne=None) -> None:
    """:func:`nav_advance` on a list of Python floats, in place (for callers that keep the
    state as a list: no array round trip per step)."""
    below = depth_m > cfg.dive_depth_m
    state = s[N_DR_STATE]

    # Leaving the surface. The DR position is that of the latest fix, so the segment starts
    # there: the first step integrates from the latest fix (its time and depth) to now, and
    # the descent between the antenna going under and the dive being recognised is not lost.
    if state != UNDERWATER and below:
        if state == AWAIT_POSTFIX:
            state = _finalize(cfg, s, t)
        if state != AWAIT_FIX:   # diving again without a fix continues the old segment
            if math.isfinite(s[N_LAST_GPS_TIME]) and s[N_LAST_GPS_TIME] < t:
                s[N_T_PREV], s[N_DEPTH_PREV] = s[N_LAST_GPS_TIME], s[N_LAST_GPS_DEPTH]
            s[N_T_DIVE] = s[N_T_PREV]
            s[N_DIVE_X], s[N_DIVE_Y] = s[N_X_LMC], s[N_Y_LMC]
            s[N_TRUE_CUR_INT_N] = s[N_TRUE_CUR_INT_E] = s[N_TRUE_CUR_TIME] = 0.0
        state = UNDERWATER
        s[N_DR_STATE] = state

    dt = t - s[N_T_PREV]

    if dt > 1e-9:
        rate = (depth_m - s[N_DEPTH_PREV]) / dt
        s[N_DEPTH_RATE] = rate
        ap = abs(pitch_rad)
        diving = pitch_rad < 0.0
        if ap >= cfg.min_pitch_rad and not thruster_on:
            speed = speed_from_depth_rate(rate, ap, cfg.angle_of_attack_rad)
            s[N_SPEED_ESTIMATED] = 0.0
            s[N_COAST_SINCE] = np.nan
            k = N_AVG_SPEED_DIVE if diving else N_AVG_SPEED_CLIMB
            s[k] += cfg.avg_speed_alpha * (speed - s[k])
        elif thruster_on:
            speed = cfg.thruster_speed_m_s
            s[N_SPEED_ESTIMATED] = 1.0
            s[N_COAST_SINCE] = np.nan
        else:
            if math.isnan(s[N_COAST_SINCE]):
                s[N_COAST_SINCE] = s[N_T_PREV]
                s[N_COAST_SPEED] = s[N_AVG_SPEED_DIVE if diving else N_AVG_SPEED_CLIMB]
            frac = 1.0 - (t - s[N_COAST_SINCE]) / cfg.coast_time_s if cfg.coast_time_s > 0 \
                else 0.0
            speed = s[N_COAST_SPEED] * max(frac, 0.0)
            s[N_SPEED_ESTIMATED] = 1.0
        if state != UNDERWATER:
            speed = 0.0  # at the surface the position comes from GPS, not from DR
        s[N_SPEED] = speed
        if state == UNDERWATER:
            vx = speed * math.sin(heading_mag_rad)
            vy = speed * math.cos(heading_mag_rad)
            if cfg.use_current_correction:
                vx += s[N_WATER_VX]
                vy += s[N_WATER_VY]
            s[N_X_LMC] += vx * dt
            s[N_Y_LMC] += vy * dt
            s[N_XY_SOURCE] = 1.0 if s[N_SPEED_ESTIMATED] else 2.0
            if true_current_ne is not None:
                s[N_TRUE_CUR_INT_N] += true_current_ne[0] * dt
                s[N_TRUE_CUR_INT_E] += true_current_ne[1] * dt
                s[N_TRUE_CUR_TIME] += dt
        s[N_T_PREV], s[N_DEPTH_PREV] = t, depth_m

    # Surface transitions, chained so that a repeat call at the same t changes nothing.
    if state == UNDERWATER and depth_m <= cfg.surface_depth_m:
        state = AWAIT_FIX
        s[N_T_SURFACE] = t
        s[N_DR_TIME] = t - s[N_T_DIVE]
        s[N_DR_SURF_X], s[N_DR_SURF_Y] = s[N_X_LMC], s[N_Y_LMC]
        s[N_XY_SOURCE] = -1.0
        if s[N_TRUE_CUR_TIME] > 0.0:
            s[N_TRUE_AVG_VN] = s[N_TRUE_CUR_INT_N] / s[N_TRUE_CUR_TIME]
            s[N_TRUE_AVG_VE] = s[N_TRUE_CUR_INT_E] / s[N_TRUE_CUR_TIME]
    if gps_valid and state != UNDERWATER:
        s[N_X_LMC], s[N_Y_LMC] = gps_x, gps_y
        s[N_XY_SOURCE] = 3.0
        s[N_LAST_GPS_TIME], s[N_LAST_GPS_X], s[N_LAST_GPS_Y] = t, gps_x, gps_y
        s[N_LAST_GPS_DEPTH] = depth_m
        if state == AWAIT_FIX:
            state = AWAIT_POSTFIX
            s[N_T_FIX] = t
            s[N_DR_FIX_TIME] = t - s[N_T_SURFACE]
            s[N_GPS_FIX_X], s[N_GPS_FIX_Y] = gps_x, gps_y
            s[N_PRIOR_VX], s[N_PRIOR_VY] = s[N_WATER_VX], s[N_WATER_VY]
            s[N_INI_ERR_X] = gps_x - s[N_DR_SURF_X]
            s[N_INI_ERR_Y] = gps_y - s[N_DR_SURF_Y]
            vx, vy = _estimate(cfg, s, s[N_INI_ERR_X], s[N_INI_ERR_Y])
            s[N_WATER_VX] = s[N_INITIAL_WATER_VX] = vx
            s[N_WATER_VY] = s[N_INITIAL_WATER_VY] = vy
        if state == AWAIT_POSTFIX and t - s[N_T_FIX] >= s[N_DR_FIX_TIME]:
            state = _finalize(cfg, s, t)
    s[N_DR_STATE] = state


def _estimate(cfg: NavConfig, s, err_x, err_y):
    """Current from a DR error over the time underwater, plus the prior when the DR already
    used it; clipped to u_max_water_speed keeping the direction. Too short a segment (in
    time, or in DR distance below u_calc_water_vel_min_dist) keeps the current estimate."""
    T = s[N_DR_TIME]
    seg = math.hypot(s[N_DR_SURF_X] - s[N_DIVE_X], s[N_DR_SURF_Y] - s[N_DIVE_Y])
    if not T > 0.0 or (cfg.calc_water_vel_min_dist_m > 0.0
                       and not seg >= cfg.calc_water_vel_min_dist_m):
        return s[N_WATER_VX], s[N_WATER_VY]
    vx, vy = err_x / T, err_y / T
    if cfg.use_current_correction:
        vx += s[N_PRIOR_VX]
        vy += s[N_PRIOR_VY]
    return _clip_speed(vx, vy, cfg.max_water_speed_m_s)


def _finalize(cfg: NavConfig, s, t) -> int:
    """3 -> 4: remove the surface drift between surfacing and the first fix, extrapolated
    from the drift between the first fix and the latest (post-)fix."""
    d = s[N_LAST_GPS_TIME]
    postfix_time = d - s[N_T_FIX]
    if postfix_time >= cfg.min_postfix_time_s and postfix_time > 0.0:
        drift_x = s[N_LAST_GPS_X] - s[N_GPS_FIX_X]
        drift_y = s[N_LAST_GPS_Y] - s[N_GPS_FIX_Y]
        s[N_SURF_WATER_VX], s[N_SURF_WATER_VY] = drift_x / postfix_time, drift_y / postfix_time
        taf = s[N_DR_FIX_TIME] / postfix_time
        err_x = s[N_INI_ERR_X] - drift_x * taf
        err_y = s[N_INI_ERR_Y] - drift_y * taf
        vx, vy = _estimate(cfg, s, err_x, err_y)
        s[N_WATER_VX] = vx
        s[N_WATER_VY] = vy
    s[N_FINAL_WATER_VX], s[N_FINAL_WATER_VY] = s[N_WATER_VX], s[N_WATER_VY]
    s[N_N_ESTIMATES] += 1.0
    return AWAIT_DIVE
