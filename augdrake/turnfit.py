"""The 6-DOF turn from heading and roll data: the stage of ``calibrate.calibrate_dynamic``
that fits the yaw damping, the fin lift slope and the list to the turn, then the roll
moments to the roll on the fin (``fit_yaw_damping``), with the bounds that keep them physical.
The kinematic turn law has its own linear fit (``calibrate.fit_turn``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .errors import InputError
from .flightseries import Series, cast_turn_rates, find_casts, replay_dynamic, roll_per_fin, \
    running_mean, turn_on_fin, turn_rate
from .vehicles.params import VehicleParams

# Below this spread of the (30 s smoothed) fin angle the turn law is not identifiable: the
# heading changes then come from currents and compass error, not the rudder.
MIN_FIN_SPREAD_RAD = math.radians(1.0)


def clip(x, lo_hi):
    return float(min(max(x, lo_hi[0]), lo_hi[1]))


def trial(v: VehicleParams) -> str:
    return (f"drag_scale {v.hull_hydrodynamics.drag_scale:.3g}, C_M "
            f"{v.hull_hydrodynamics.cm_per_rad:.3g}, z_cg {v.mass.cg_below_cb_m * 1e3:.2f} mm, "
            f"battery {v.mass.battery_mass_kg:.2f} kg, rho_ref "
            f"{v.reference_density_kg_m3:.2f} kg/m^3")


# Yaw damping N_r range (N m s/rad): the spec (glider-model.md 2.5) leaves N_r open ("choose
# physically sensible values"; the field vehicle has -12); two orders of magnitude around it.
YAW_DAMPING_RANGE = (-200.0, -2.0)

# Fin lift slope range (1/rad): the Slocum rudder is a low-aspect-ratio plate (span about its
# chord), ~pi AR / 2 by slender-wing theory (1.6 at AR 1; 1.0 is AR 0.64); no section beats the
# thin-airfoil 2 pi. The field vehicle has 3.0.
FIN_LIFT_SLOPE_RANGE = (1.0, 2.0 * math.pi)

# Lateral CG offset y_g range (m, + starboard): a list of up to ~20 deg at comet's z_cg
# (7.7 mm). The secant's first slope of list_fin on y_g is 270 rad/m: the list's turn at zero
# fin, climbs less dives, over the mean of the two turns per fin (comet_dynamic before the
# list: y_g 0.5 mm lists it 3.7-4.0 deg and turns it +0.081 deg/s on climbs, -0.057 on dives,
# against 0.018 (deg/s)/deg of fin). list_fin divides by their sum, so the slope it has is
# about half (~135 rad/m) and the first step goes about twice as far; the secant steps after
# it use the measured slope (comet converged in 5 replays). Fitted to within LIST_TOL (0.05
# deg of list_fin).
CG_LATERAL_RANGE = (-3e-3, 3e-3)
LIST_FIN_PER_M = 270.0
LIST_TOL = math.radians(0.05)

# Roll damping K_p range (N m s/rad): strip theory of a Slocum's wings (span ~1 m, 0.1 m^2,
# lift slope 3.7 /rad) gives -1/2 rho U S b^2 a / 12 = -4.7 at 0.3 m/s (the field vehicle's
# -5); Bhatta's identified Slocum K_p V^2 (Mahmoudian et al. 2010) is -1.8 there. One order
# of magnitude either side of them. (Bhatta's values here and below are quoted from memory of
# that table, not yet checked against the paper; the strip-theory estimate stands alone.)
ROLL_DAMPING_RANGE = (-50.0, -0.2)

# Sideslip roll coefficient C_l,beta range (m/rad on 1/2 rho A_h U^2, physics.glider.
# sideslip_roll_moment): from none to three times Bhatta's identified Slocum K_MR (-3.3 m/rad
# on A_h), with its stable sign only (sideslip to starboard rolls to port: the wing-body
# dihedral effect; the other sign would make a sideslipping glider roll into the slip).
ROLL_SIDESLIP_RANGE = (-10.0, 0.0)

# The roll slopes on dives and on climbs are fitted only with at least this many casts of
# each in the window: on amadeus' first half (3 + 3) the slopes were half the second half's
# and the fitted K_p (-0.8) rolled the second half worse than the base -5 did.
ROLL_MIN_CASTS = 5


def _roll_sensitivity(s: Series, v: VehicleParams, sim, fin_s, sels):
    """d(roll-on-fin slope)/d(C_l,beta, K_p) on each of sels, quasi-statically from a replay:
    the roll a unit of each moment holds against the roll stiffness z_g W cos(theta) (the roll
    mode, ~1 s, is fast against the 30 s means), 1/2 rho A_h U^2 beta and p for a unit
    coefficient; the turn those rolls cause in turn is left to the secant updates."""
    X = sim["state"]
    u, vv, w, p = X[6], X[7], X[8], X[9]
    mp = v.mass
    W = mp.dry_mass_kg * v.gravity_m_s2
    stiff = mp.cg_below_cb_m * W * np.cos(X[4])
    beta = np.arctan2(vv, np.sqrt(u * u + w * w))
    qa = 0.5 * s.rho * math.pi * v.hull.radius_m ** 2 * (u * u + vv * vv + w * w)
    return np.array([[roll_per_fin(s.t, qa * beta / stiff, fin_s, sel),
                      roll_per_fin(s.t, p / stiff, fin_s, sel)] for sel in sels])


def _with_roll_moments(v: VehicleParams, cl_beta, k_p) -> VehicleParams:
    return dataclasses.replace(
        v, damping=dataclasses.replace(v.damping, K_p_n_m_s_rad=float(k_p)),
        hull_hydrodynamics=dataclasses.replace(v.hull_hydrodynamics,
                                               roll_sideslip_per_rad=float(cl_beta)))


def _turn_replay(s: Series, v: VehicleParams, file: str, stage: str):
    try:
        return replay_dynamic(s, v, rtol=1e-4, lateral=True, input_step_s=2.0)
    except (RuntimeError, ArithmeticError) as e:
        raise InputError(f"6-DOF calibration failed in the {stage} ({trial(v)}, N_r "
                         f"{v.damping.N_r_n_m_s_rad:.3g}, fin lift slope "
                         f"{v.fin.lift_slope_per_rad:.3g}, C_l,beta "
                         f"{v.hull_hydrodynamics.roll_sideslip_per_rad:.3g}, K_p "
                         f"{v.damping.K_p_n_m_s_rad:.3g}): {str(e).splitlines()[0]}",
                         file=file) from None


def fit_yaw_damping(s: Series, v: VehicleParams, win, file: str, iters=8, tol=0.03,
                    roll_iters=6, roll_tol=0.003):
    """The 6-DOF turn calibrated from heading and roll, in two stages.

    1. The yaw damping N_r to the rudder's turn, the slope of the 30 s mean turn rate on the
       30 s mean fin (flightseries.turn_per_fin) on dives and on climbs, and the fin lift
       slope to the roll the fin causes on dives. The steady turn rate is the fin's yaw
       moment over the yaw damping, so with c the least-squares factor from modelled to
       measured slopes N_r <- N_r / c. (Fitted to the per-cast mean turn rates, set by the
       casts' small mean fins and by the turn at zero fin, which the model has not, comet's
       6-DOF vehicle turned 0.35-0.37 of the measured rate per fin: 0.15 against 0.39 deg/s
       beyond 5 deg of fin.) The fin's side force, acting above the CB, rolls the glider against
       its roll stiffness, so with k the ratio of measured to modelled slopes of roll on fin
       on dives the lift slope is scaled by k. Repeated until |c - 1| and |k - 1| < tol.
       Only the ratio of fin lift to yaw damping sets the turn; without the roll a too-strong
       fin was balanced by a too-large damping (comet: N_r -67 against the base -12, roll
       per fin 3x the measured), and the fin's drag, above the CB too, then pitched the
       glider up by 0.2-0.3 deg and slowed it whenever the heading autopilot used the rudder.
    2. The roll moments the fin's roll alone lacks, to the roll-on-fin slopes on dives and
       on climbs together. The measured gliders roll out of the turn on dives and into it on
       climbs (slopes of about -0.015 and +0.04 rad/rad); the fin's roll is out of the turn on
       both. The roll damping K_p acts on the roll rate a turning, pitched glider has,
       p = -sin(theta) psi': out of the turn on dives, into it on climbs, the dive/climb
       difference. The sideslip roll C_l,beta (physics.glider.sideslip_roll_moment) is of
       fixed sign, into the turn: it takes the part of the dive roll that even the weakest
       fin of FIN_LIFT_SLOPE_RANGE rolls too much (the roll cannot tell a weaker fin from a
       sideslip roll; the fin's lift slope is tried first, since the fin's drag is what the
       pitch sees). Both are solved for the two slopes by secant (Broyden) steps from a
       quasi-static start (_roll_sensitivity), one full replay per step, N_r following the
       turn rates, until both slopes match within roll_tol; the best replay is kept.
    Returns (vehicle, note); the note says when the data cannot tell (fin nearly constant,
    too few casts, no roll record, the model turning against the measurement) and what it
    kept then."""
    fin_s = running_mean(s.fin, s.t, 30.0)
    if np.nanstd(fin_s[win]) < MIN_FIN_SPREAD_RAD:
        return v, ("6-DOF turn: fin nearly constant in the window: yaw damping, fin lift "
                   "slope and roll moments not identifiable, base vehicle's values kept")
    casts = find_casts(s)
    sels = {"dive": win & (s.theta < 0), "climb": win & (s.theta > 0)}
    moving = [k for k, sel in sels.items()
              if sel.sum() >= 50 and np.nanstd(fin_s[sel]) >= MIN_FIN_SPREAD_RAD]
    # The rudder's turn on each direction where the fin moves (its own intercept each: the
    # turn at zero fin differs between dives and climbs), else on the whole window.
    turn_sels = {k: sels[k] for k in moving} or {"window": win}

    def turn_lines(psi):
        rate = turn_rate(s.t, np.unwrap(psi))
        return {k: turn_on_fin(rate, fin_s, sel) for k, sel in turn_sels.items()}

    obs = turn_lines(s.data.heading)
    t_obs = np.array([line[0] for line in obs.values()])
    # The turn at zero fin, climbs less dives, is what a lateral CG offset sets (a rudder
    # trim would turn both the same way). It is matched as list_fin, that difference over the
    # sum of the dive and climb turns per fin (rad of fin): the yaw damping scales numerator
    # and denominator alike, so the list need not wait for it.
    fit_list = len(moving) == 2

    def list_fin(lines):
        return (lines["climb"][1] - lines["dive"][1]) / (lines["climb"][0] + lines["dive"][0])
    list_obs = list_fin(obs) if fit_list else None
    notes = []
    if not fit_list:
        notes.append("6-DOF turn: the fin moves on dives or on climbs only: the list "
                     "(lateral CG offset) not identifiable, base vehicle's value kept")
    if not np.nanstd(s.data.roll[win]) > 1e-4:
        notes.append("6-DOF turn: no roll record: fin lift slope and roll moments not "
                     "identifiable, base vehicle's values kept")
        moving = []
    elif len(moving) < 2:
        missing = " and ".join(k + "s" for k in sels if k not in moving)
        notes.append(f"6-DOF turn: fin nearly constant on {missing}: " + (
            "the roll damping (the dive/climb difference of the roll) not identifiable, "
            "base vehicle's value kept" if moving else
            "fin lift slope and roll moments not identifiable, base vehicle's values kept"))
    g_obs = {k: roll_per_fin(s.t, s.data.roll, fin_s, sels[k]) for k in moving}

    def turn_factor(sim, lines=None):
        lines = lines or turn_lines(sim["psi"])
        t_mod = np.array([line[0] for line in lines.values()])
        c = float(np.dot(t_mod, t_obs) / np.dot(t_mod, t_mod))
        if c <= 0:
            raise _NotIdentifiable("6-DOF turn: modelled turns against the measured ones: "
                                   "yaw damping not identifiable, base vehicle's value kept")
        return c

    def with_n_r(v, c):
        return dataclasses.replace(v, damping=dataclasses.replace(
            v.damping, N_r_n_m_s_rad=clip(v.damping.N_r_n_m_s_rad / c, YAW_DAMPING_RANGE)))

    base = v
    try:
        # Stage 1: yaw damping, fin lift slope and list.
        k = 1.0
        e_list, prev = 0.0, None
        for _ in range(iters):
            sim = _turn_replay(s, v, file, "yaw-damping fit")
            lines = turn_lines(sim["psi"])
            c = turn_factor(sim, lines)
            y_g = v.mass.cg_lateral_m
            if fit_list:
                # secant, from a first slope measured on comet
                list_mod = list_fin(lines)
                e_list = list_obs - list_mod
                slope = LIST_FIN_PER_M
                if prev is not None and y_g != prev[0]:
                    secant = (list_mod - prev[1]) / (y_g - prev[0])
                    slope = secant if secant > 0 else slope
                prev = (y_g, list_mod)
                y_g = clip(y_g + e_list / slope, CG_LATERAL_RANGE)
            k, cla = 1.0, v.fin.lift_slope_per_rad
            if "dive" in g_obs:
                g_mod = roll_per_fin(s.t, sim["roll"], fin_s, sels["dive"])
                if g_mod * g_obs["dive"] > 0:
                    k = g_obs["dive"] / g_mod
                    cla = clip(cla * k, FIN_LIFT_SLOPE_RANGE)
                else:
                    notes.append("6-DOF turn: modelled roll on dives against the measured "
                                 "one: fin lift slope not identifiable, base vehicle's value "
                                 "kept")
                    g_obs.pop("dive")
            v = dataclasses.replace(with_n_r(v, c),
                                    fin=dataclasses.replace(v.fin, lift_slope_per_rad=cla),
                                    mass=dataclasses.replace(v.mass, cg_lateral_m=y_g))
            if ((abs(c - 1.0) < tol or v.damping.N_r_n_m_s_rad in YAW_DAMPING_RANGE)
                    and (abs(k - 1.0) < tol or cla in FIN_LIFT_SLOPE_RANGE)
                    and (abs(e_list) < LIST_TOL or y_g in CG_LATERAL_RANGE)):
                break
        else:
            notes.append(f"6-DOF turn: yaw damping, fin and list fit stopped at its guard of "
                         f"{iters} replays (turn factor {c:.3f}, roll factor {k:.3f}, list "
                         f"off by {math.degrees(e_list):.3f} deg of fin)")
        # Stage 2: the roll moments, where both slopes are measured (one slope cannot split
        # a fixed-sign moment from a dive/climb-reversing one).
        per_dir = [sum(1 for d, *_ in cast_turn_rates(s, (), casts, win) if d == sign)
                   for sign in (1, -1)]
        if len(g_obs) == 2 and min(per_dir) < ROLL_MIN_CASTS:
            notes.append(f"6-DOF turn: only {per_dir[0]} dives and {per_dir[1]} climbs in the "
                         f"window (< {ROLL_MIN_CASTS} each): roll damping and sideslip roll "
                         "not identifiable, base vehicle's values kept")
        elif len(g_obs) == 2:
            try:
                v, note = _fit_roll_moments(s, v, fin_s, [sels[k] for k in g_obs],
                                            np.array(list(g_obs.values())), file,
                                            turn_factor, with_n_r, roll_iters, roll_tol)
            except _NotIdentifiable:   # a trial turned the model against the data
                note = ("6-DOF turn: a roll-moment trial turned the model against the "
                        "measured turns: roll damping and sideslip roll not identifiable, "
                        "base vehicle's values kept (yaw damping and fin lift slope fitted)")
            if note:
                notes.append(note)
    except _NotIdentifiable as e:
        return base, "; ".join(notes + [str(e)])
    roll_obs = float(np.nanmedian(s.data.roll[win])) if np.isfinite(s.data.roll[win]).any() \
        else math.nan
    if fit_list and abs(roll_obs - math.atan2(v.mass.cg_lateral_m, v.mass.cg_below_cb_m)) > \
            math.radians(0.5):
        # The list holds tan(phi) = y_g / z_cg (roll stiffness against the offset's moment);
        # what the roll sensor reads beyond it the turn does not show: the sensor's offset.
        lst = math.degrees(math.atan2(v.mass.cg_lateral_m, v.mass.cg_below_cb_m))
        notes.append(f"6-DOF turn: the list fitted to the turn at zero fin is {lst:.1f} deg "
                     f"(y_g {v.mass.cg_lateral_m * 1e3:.2f} mm); the roll sensor reads "
                     f"{math.degrees(roll_obs):.1f} deg (median in the window): an offset of "
                     f"about {math.degrees(roll_obs) - lst:.1f} deg")
    cla = v.fin.lift_slope_per_rad
    if "dive" in g_obs and cla in FIN_LIFT_SLOPE_RANGE:
        carried = (" (the sideslip roll carries the rest)"
                   if v.hull_hydrodynamics.roll_sideslip_per_rad < 0 else "")
        notes.append(f"6-DOF turn: fin lift slope at its bound ({cla:.3g} /rad, "
                     f"FIN_LIFT_SLOPE_RANGE): the roll on dives asks for "
                     f"{'less' if k < 1 else 'more'}{carried}")
    if v.mass.cg_lateral_m in CG_LATERAL_RANGE:
        notes.append(f"6-DOF turn: lateral CG offset at its bound ({v.mass.cg_lateral_m:.3g} m, "
                     "CG_LATERAL_RANGE)")
    if v.damping.N_r_n_m_s_rad in YAW_DAMPING_RANGE:
        notes.append(f"6-DOF turn: yaw damping at its bound ({v.damping.N_r_n_m_s_rad:.3g} "
                     "N m s/rad, YAW_DAMPING_RANGE)")
    return v, "; ".join(notes)


class _NotIdentifiable(Exception):
    pass


def _fit_roll_moments(s, v, fin_s, fit_sel, g_obs, file, turn_factor, with_n_r, iters, tol):
    """Stage 2 of fit_yaw_damping: (C_l,beta, K_p) for the measured roll-on-fin slopes g_obs
    on fit_sel (dives, climbs), with N_r following the turn rates; returns the best replayed
    vehicle and a note (bounds, guard)."""
    ranges = (ROLL_SIDESLIP_RANGE, ROLL_DAMPING_RANGE)
    x = np.array([v.hull_hydrodynamics.roll_sideslip_per_rad, v.damping.K_p_n_m_s_rad])
    J = g_prev = dx = None
    best = None
    for i in range(iters):
        sim = _turn_replay(s, v, file, "roll-moment fit")
        c = turn_factor(sim)
        g = np.array([roll_per_fin(s.t, sim["roll"], fin_s, sel) for sel in fit_sel])
        e = g_obs - g
        misfit = float(np.max(np.abs(e)))
        if best is None or misfit < best[0]:
            best = (misfit, v)
        if misfit < tol and abs(c - 1.0) < 0.03:
            break
        if J is None:
            J = _roll_sensitivity(s, v, sim, fin_s, fit_sel)
        elif float(dx @ dx) > 0:
            J = J + np.outer((g - g_prev) - J @ dx, dx) / float(dx @ dx)
        step = np.linalg.lstsq(J, e, rcond=None)[0]
        new = np.array([clip(a, r) for a, r in zip(x + step, ranges)])
        dx, g_prev, x = new - x, g, new
        v = _with_roll_moments(with_n_r(v, c), x[0], x[1])
    misfit, v = best
    notes = []
    if misfit >= tol:
        notes.append(f"6-DOF turn: roll-moment fit stopped at its guard of {iters} replays "
                     f"(best roll-slope misfit {misfit:.4f} rad/rad)")
    cl_beta, k_p = v.hull_hydrodynamics.roll_sideslip_per_rad, v.damping.K_p_n_m_s_rad
    # A sideslip roll of 0 that matches the slopes is "none needed", not a bound reached.
    if cl_beta in ranges[0] and not (cl_beta == 0.0 and misfit < tol):
        notes.append(f"6-DOF turn: sideslip roll C_l,beta at its bound ({cl_beta:.3g})")
    if k_p in ranges[1]:
        notes.append(f"6-DOF turn: roll damping K_p at its bound ({k_p:.3g})")
    return v, "; ".join(notes)
