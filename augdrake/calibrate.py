"""Calibration of the flight models against real glider data (spec glider-model.md sec. 6, 8).

Kinematic mode, as the published steady-state calibration (gliderflight): with the measured
(sensor-corrected) pitch, fit C_D0 and m_g (or V_g, eps) so that the steady-glide vertical
velocity matches the depth rate -dP/dt/(rho g) in least squares over the calibration window;
then fit the trim relation tan(theta) = T1 dV + T2 d_b + T3 (+ T4 p) to steady segments, its
first-order lag to the whole record, and the turn law (fin -> turn rate, with its roll-induced
dive/climb asymmetry) to the heading where the fin moves.

Dynamic mode: the 6-DOF model (augdrake.physics.glider) is driven with the measured battery,
pump and fin histories (augdrake.flightseries.replay_dynamic) and its hull drag scale, lift slope
and neutral-buoyancy density are fitted to the same depth rate; the pitch-trim geometry (z_cg,
battery mass, trim offset) comes from the static moment balance matched to T1, T2, T3; the
turn and the roll then come from augdrake.turnfit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError
from .flightseries import Series, depth_window, modelled_pitch, prepare, replay_dynamic, \
    running_mean, steady_segments, turn_rate
from .io.flightdata import FlightData
from .physics import flight_model as fm
from .turnfit import MIN_FIN_SPREAD_RAD, clip as _clip, fit_yaw_damping, trial as _trial
from .vehicles.flight_params import FlightModelParams
from .vehicles.params import VehicleParams

FIT_NAMES = {"cd0": "cd0", "mg": "glider_mass_kg", "vg": "glider_volume_m3",
             "eps": "compressibility_per_pa", "ah": "hull_lift_slope_per_rad"}
_SCALE = {"cd0": 0.1, "glider_mass_kg": 1.0, "glider_volume_m3": 1e-3,
          "compressibility_per_pa": 1e-10, "hull_lift_slope_per_rad": 1.0}


def steady_w(k: fm.FlightConstants, s: Series, theta=None):
    th = s.theta if theta is None else theta
    return fm.steady_glide(fm.NUMPY, k, th, s.dV, s.p, s.rho)


def fit_steady_state(s: Series, mask, fp: FlightModelParams, fit=("cd0", "mg")):
    """Least-squares fit of the named parameters of the steady-state model to w_obs."""
    names = []
    for f in fit:
        key = f.strip().lower()
        if key not in FIT_NAMES:
            raise InputError(f"unknown fit parameter {f!r} (choose from "
                             f"{', '.join(FIT_NAMES)})", field="--fit")
        names.append(FIT_NAMES[key])
    if not names:
        raise InputError("nothing to fit", field="--fit")
    if "glider_mass_kg" in names and "glider_volume_m3" in names:
        raise InputError("mg and Vg cannot both be fitted: only their ratio (the glider "
                         "density) is observable; fix one", field="--fit")
    # Start at neutral buoyancy in the median water of the window.
    rho_med = float(np.nanmedian(s.rho[mask]))
    start = dataclasses.replace(fp)
    if "glider_mass_kg" in names:
        start.glider_mass_kg = rho_med * fp.glider_volume_m3
    if "glider_volume_m3" in names:
        start.glider_volume_m3 = fp.glider_mass_kg / rho_med
    x0 = np.array([getattr(start, n) for n in names])
    scale = np.array([_SCALE[n] for n in names])
    sel = np.flatnonzero(mask)
    sub = Series(*(getattr(s, f.name)[sel] if isinstance(getattr(s, f.name), np.ndarray)
                   else getattr(s, f.name) for f in dataclasses.fields(Series)))

    def resid(x):
        p = dataclasses.replace(start, **{n: float(v) for n, v in zip(names, x)})
        return steady_w(fm.FlightConstants.from_params(p), sub)[2] - sub.w_obs

    lo = np.array([1e-3 if n == "cd0" else 0.0 for n in names])
    res = least_squares(resid, x0, x_scale=scale, bounds=(lo, np.inf), method="trf")
    out = dataclasses.replace(start, **{n: float(v) for n, v in zip(names, res.x)})
    return out, {"n": int(sel.size), "mse": float(np.mean(res.fun ** 2)),
                 "fitted": dict(zip(names, map(float, res.x)))}


def fit_trim(s: Series, steady, with_pressure=False, t2_prior=0.0):
    """tan(theta) = T1 dV + T2 d_b + T3 (+ T4 p) on the steady samples. When the battery is
    (nearly) collinear with the pump, as on gliders whose battery only flips between dive and
    climb positions, T2 is not identifiable: it is held at t2_prior (the base vehicle's
    value) and T1, T3 are fitted given it."""
    y = np.tan(s.theta[steady])
    cols = [s.dV[steady], s.d_b[steady], np.ones(y.size)]
    if with_pressure:
        cols.append(s.p[steady])
    A = np.column_stack(cols)
    note = ""
    r = np.corrcoef(s.dV[steady], s.d_b[steady])[0, 1] if np.std(s.d_b[steady]) > 0 else 1.0
    if not np.isfinite(r) or abs(r) > 0.995:
        y = y - t2_prior * A[:, 1]
        A = np.delete(A, 1, axis=1)
        coef = np.linalg.lstsq(A, y, rcond=None)[0]
        coef = np.insert(coef, 1, t2_prior)
        A = np.column_stack(cols)
        note = (f"battery collinear with pump on steady segments (r = {r:.3f}): T2 not "
                f"identifiable, held at the base vehicle's {t2_prior:g} /m")
    else:
        coef = np.linalg.lstsq(A, y, rcond=None)[0]
    pred = np.arctan(A @ coef)
    rms = float(np.degrees(np.sqrt(np.mean((pred - s.theta[steady]) ** 2))))
    t4 = float(coef[3]) if with_pressure else 0.0
    return (float(coef[0]), float(coef[1]), float(coef[2]), t4), rms, int(y.size), note


def fit_pitch_lag(k: fm.FlightConstants, s: Series, mask):
    """Lag time constant minimising the pitch RMS (golden search on 1..120 s)."""
    from scipy.optimize import minimize_scalar

    def cost(log_tau):
        th = modelled_pitch(k, s, tau_pitch=math.exp(log_tau))
        return float(np.mean((th[mask] - s.theta[mask]) ** 2))
    r = minimize_scalar(cost, bounds=(math.log(1.0), math.log(120.0)), method="bounded",
                        options={"xatol": 0.02})
    return math.exp(r.x), math.degrees(math.sqrt(r.fun))




@dataclass
class TurnFit:
    gain: float | None         # K
    gain_alpha: float | None   # K_a (roll-induced, dive/climb asymmetric)
    fin0: float | None
    r: float | None            # correlation of modelled and measured turn rate
    note: str = ""
    gain_list: float | None = None   # K_l (the list's turn, dive/climb opposite)


def fit_turn(k: fm.FlightConstants, s: Series, mask) -> TurnFit:
    """psi' = (K + K_a alpha) U (fin - fin0) + K_l alpha U (flight_model.turn_rate) by linear
    regression of the 30 s smoothed heading rate: K and fin0 on [U fin, U], or, where the fin
    moves on dives and on climbs, all of K, K_a, fin0 and K_l on [U fin, U alpha fin, U,
    U alpha]. Parameters the data do not excite are left out (None) with a note: all of them
    when the fin hardly moves, K_a and K_l when the fin moves on dives or on climbs only
    (alpha then only takes one sign)."""
    hd = s.data.heading
    if not np.isfinite(hd).any():
        return TurnFit(None, None, None, None, "no heading column: turn law not fitted")
    psi = np.unwrap(hd)   # the reader fills gaps and undoes long-way interpolation
    rate = turn_rate(s.t, psi)
    al, U, _, _ = steady_w(k, s)
    fin_s = running_mean(s.fin, s.t, 30.0)
    sel = mask & np.isfinite(rate) & np.isfinite(fin_s) & (U > 0.05)
    if sel.sum() < 50:
        return TurnFit(None, None, None, None, f"only {int(sel.sum())} samples in the window: "
                       "turn law not fitted")
    spread = float(np.std(fin_s[sel]))
    if spread < MIN_FIN_SPREAD_RAD:
        return TurnFit(None, None, None, None,
                       f"fin nearly constant in the window (std {math.degrees(spread):.2f} deg "
                       f"< {math.degrees(MIN_FIN_SPREAD_RAD):.0f}): turn gain and fin "
                       "neutral not identifiable, base vehicle's values kept")
    dive, climb = sel & (s.theta < 0), sel & (s.theta > 0)
    note = ""
    if min(np.std(fin_s[dive]) if dive.any() else 0.0,
           np.std(fin_s[climb]) if climb.any() else 0.0) < MIN_FIN_SPREAD_RAD:
        A = np.column_stack([U[sel] * fin_s[sel], U[sel]])
        (K, c), *_ = np.linalg.lstsq(A, rate[sel], rcond=None)
        fin0 = float(np.clip(-c / K, -0.5, 0.5)) if K != 0 else 0.0
        Ka = Kl = None
        pred = K * (U[sel] * (fin_s[sel] - fin0))
        note = ("fin moves on dives or on climbs only: the dive/climb turn asymmetry (K_a) "
                "and the list's turn (K_l) are not identifiable, base vehicle's values kept")
    else:
        # All four at once, linear in (K, K_a, -K fin0, K_l - K_a fin0): fin0 from the first
        # regression alone would take in the list's turn wherever dives and climbs fly at
        # different speeds (alpha U then has a mean).
        u, a = U[sel], al[sel]
        B = np.column_stack([u * fin_s[sel], a * u * fin_s[sel], u, a * u])
        coef, *_ = np.linalg.lstsq(B, rate[sel], rcond=None)
        pred = B @ coef
        K, Ka = float(coef[0]), float(coef[1])
        fin0 = float(np.clip(-coef[2] / K, -0.5, 0.5)) if K != 0 else 0.0
        Kl = float(coef[3] + Ka * fin0)
    r = float(np.corrcoef(pred, rate[sel])[0, 1])
    return TurnFit(float(K), Ka, fin0, r, note, Kl)


@dataclass
class KinematicFit:
    params: FlightModelParams
    steady: dict
    trim_rms_deg: float
    trim_n: int
    trim_note: str
    lag_rms_deg: float
    turn: TurnFit
    notes: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


# Published Slocum parasite drag on the flight model's S = 0.1 m^2 is 0.1-0.2 (Merckelbach et
# al. 2019, gliderflight); an order of magnitude above that is a record the model misreads
# (pressure in the wrong unit, pitch sign flipped, a pump column of another glider).
CD0_PLAUSIBLE_MAX = 1.0
# A steady fit that leaves this much of the record's own vertical velocity unexplained is not
# a calibration. The residual of raw 2 s depth rates is mostly pressure noise: 0.27 on
# comet-2016-174, 0.11 on amadeus-2014-204, 0.07 on sebastian-2014-204; a record with the
# pitch sign or the pump column flipped leaves 1.0.
RESIDUAL_FRACTION_MAX = 0.5


def fit_warnings(fitted: FlightModelParams, info: dict, w_obs) -> list[str]:
    """What makes a kinematic fit not worth writing as a vehicle: said, not refused, so a
    pilot can still look at it."""
    out = []
    rms = float(np.sqrt(info["mse"]))
    w_rms = float(np.sqrt(np.nanmean(np.square(w_obs))))
    if w_rms > 0 and rms > RESIDUAL_FRACTION_MAX * w_rms:
        out.append(f"the steady model leaves {100 * rms:.2f} of the record's {100 * w_rms:.2f} "
                   "cm/s RMS vertical velocity unexplained: check the pressure unit (bar), "
                   "the pitch sign (nose down < 0) and the pump column")
    if fitted.cd0 > CD0_PLAUSIBLE_MAX:
        out.append(f"C_D0 = {fitted.cd0:.4g} is beyond any glider's (Slocum 0.1-0.2, "
                   f"Merckelbach et al. 2019; limit {CD0_PLAUSIBLE_MAX:g})")
    return out


def calibrate_kinematic(data: FlightData, fp: FlightModelParams, *, fit=("cd0", "mg"),
                        zmin=10.0, zmax=None, rho0=None, trim_pressure=False) -> KinematicFit:
    s = prepare(data, fp.pitch_sensor, rho0)
    win = depth_window(s, zmin, zmax)
    if win.sum() < 50:
        raise InputError(f"only {int(win.sum())} samples in the calibration window "
                         f"({zmin}..{zmax} m, |pitch| > 10 deg); too few to fit",
                         file=data.path)
    fitted, info = fit_steady_state(s, win, fp, fit)
    steady = steady_segments(s)
    if steady.sum() < 30:
        raise InputError(f"only {int(steady.sum())} steady samples (actuators still for "
                         "40 s below 3 m); cannot fit the trim relation", file=data.path)
    (t1, t2, t3, t4), trim_rms, ntrim, note = fit_trim(s, steady, trim_pressure,
                                                       fp.pitch_t2_per_m)
    fitted = dataclasses.replace(fitted, pitch_t1_per_m3=t1, pitch_t2_per_m=t2, pitch_t3=t3,
                                 pitch_t4_per_pa=t4)
    k = fm.FlightConstants.from_params(fitted)
    deep = (s.z > 2.0) & np.isfinite(s.theta)
    tau, lag_rms = fit_pitch_lag(k, s, deep)
    fitted = dataclasses.replace(fitted, pitch_time_constant_s=tau)
    turn = fit_turn(k, s, win)
    if turn.gain is not None:
        fitted = dataclasses.replace(fitted, turn_gain_per_m=turn.gain,
                                     fin_neutral_rad=turn.fin0)
    if turn.gain_alpha is not None:
        fitted = dataclasses.replace(fitted, turn_gain_alpha_per_m_rad=turn.gain_alpha,
                                     turn_list_per_m_rad=turn.gain_list)
    return KinematicFit(fitted, info, trim_rms, ntrim, note, lag_rms, turn, list(data.notes),
                        fit_warnings(fitted, info, s.w_obs[win]))


# ------------------------------------------------------------------------------------------
# Dynamic (6-DOF) mode
# ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DynamicBounds:
    """What keeps the 6-DOF calibration physical (issue 22: an earlier fit leaned on a drag
    scale of 3.0, a moment coefficient of flipped sign and a 10.4 kg battery to compensate
    each other). Documented in the README's "Calibration" section as well.

    - drag_scale: hull drag against the drag area the kinematic fit measured (1 = the 6-DOF
      hull polar has the kinematic C_D0 S, polar_from_kinematic); the two models split lift
      and drag differently, not by more than this factor.
    - cm_per_rad: the 6-DOF model has one pitching moment, M_H = 1/2 rho A_h U^2 C_M alpha
      about the CB, so C_M lumps the hull's Munk moment (destabilizing: C_M > 0, the paper's
      hull-only 0.63) and the moment of the lift about the CB (the wings and the hull's
      crossflow lift act aft of the CB on a Slocum: stabilizing, C_M < 0). Its physical range
      is [-C_L x_cp, Munk]: at most the inviscid Munk value 2 (m_w - m_u) / (rho A_h) (2.6
      for the field vehicle; viscous flow only lowers it), at least all the lift (cl_per_rad)
      at lift_centre_aft_max of the hull length behind the CB (1/6: 0.25 m on a 1.5 m hull,
      about where a Slocum's wings sit). A sign "flip" against the paper's 0.63 is the lift
      moment winning, not an error; a value beyond either end is.
    - battery_fraction: the moving pack stays within this factor of the base vehicle's
      (field: 7.8 kg, the paper's eq. 18; a Slocum G2 pitch pack is 9 kg at most).
    - cg_below_cb_m: a Slocum's metacentric height is millimetres (static roll/pitch
      stiffness; Graver 2005: 5-7 mm).
    - density_kg_m3: the neutral density within this of the kinematic fit's m_g / V_g (which
      the depth rate fixes to ~0.01 kg/m^3): +-1 kg/m^3 is +-70 g of buoyancy on comet.
    """
    drag_scale: tuple = (0.5, 2.0)
    lift_centre_aft_max: float = 1.0 / 6.0
    battery_fraction: tuple = (0.5, 1.2)
    cg_below_cb_m: tuple = (0.002, 0.02)
    density_kg_m3: float = 1.0


BOUNDS = DynamicBounds()


def munk_cm(v: VehicleParams, rho: float) -> float:
    """Inviscid Munk moment coefficient of the hull, 2 (m_w - m_u) / (rho A_h), from the
    vehicle's added masses: M = (m_w - m_u) U^2 sin(alpha) cos(alpha) = 1/2 rho A_h U^2 C_M
    alpha at small alpha."""
    from .physics.glider import GliderConstants
    c = GliderConstants.from_params(v)
    m = v.mass.dry_mass_kg
    aw, au = (c.a_w, c.a_u) if c.added_explicit else (c.a_w * m, c.a_u * m)
    return 2.0 * (aw - au) / (rho * math.pi * v.hull.radius_m ** 2)


def dynamic_vehicle_from_trim(base: VehicleParams, fp: FlightModelParams,
                              bounds: DynamicBounds = BOUNDS,
                              t2_identified: bool = False) -> VehicleParams:
    """6-DOF parameters consistent with a kinematic calibration: total mass m_g, neutral
    density m_g / V_g, and the static pitch balance tan(theta) = -x_g / z_g matched to the
    trim relation: T1 = x_w rho / (m z_g) (pumped volume at the tank, x_w ahead of the CB),
    T2 = -m_s / (m z_g) (battery), T3 -> trim offset.

    With the base vehicle's tank lever, T1 gives z_g and T2 then the battery mass. When T2
    was measured (the battery moves on its own, pitch-servo gliders) and the battery that
    implies is outside the bounds, the battery is held at the nearest bound and z_g and the
    tank lever follow from T2 and T1 instead (tank lever kept within the hull's front half):
    the pitch gains of both actuators are then kept, which the glider's pitch needs."""
    m = fp.glider_mass_kg
    rho = m / fp.glider_volume_m3
    x_w = base.ballast.x0_m
    t1, t2 = fp.pitch_t1_per_m3, fp.pitch_t2_per_m
    z_g = x_w * rho / (m * t1) if t1 > 0 else base.mass.cg_below_cb_m
    z_g = _clip(z_g, bounds.cg_below_cb_m)
    m_s = -t2 * m * z_g
    lo, hi = (f * base.mass.battery_mass_kg for f in bounds.battery_fraction)
    ballast = base.ballast
    if not lo <= m_s <= hi:
        if t2_identified and t2 < 0 and t1 > 0:
            m_s = _clip(m_s, (lo, hi))
            z_g = _clip(-m_s / (t2 * m), bounds.cg_below_cb_m)
            x_w = _clip(t1 * m * z_g / rho, (0.1 * base.hull.length_m, 0.5 * base.hull.length_m))
            ballast = dataclasses.replace(base.ballast, x0_m=x_w)
        else:   # T2 held at a prior (not identifiable) or implausible: the base battery
            m_s = base.mass.battery_mass_kg
    dx = -fp.pitch_t3 * z_g
    # The neutral ballast water is folded into the hull (m_w0 = 0): with m_w0 > 0 it would
    # sit at the tank, ahead of the CB, and the static balance above would not hold.
    mass = dataclasses.replace(base.mass, hull_mass_kg=m - m_s, neutral_ballast_mass_kg=0.0,
                               battery_mass_kg=m_s, cg_below_cb_m=z_g, trim_offset_x_m=dx)
    return dataclasses.replace(base, mass=mass, ballast=ballast, model="dynamic",
                               reference_density_kg_m3=m / fp.glider_volume_m3,
                               flight_model=fp)


@dataclass
class DynamicFit:
    vehicle: VehicleParams
    n: int
    mse: float
    fitted: dict
    pitch_bias_deg: float
    notes: list = field(default_factory=list)


def _match_trim(s: Series, v: VehicleParams, target, steady, sim, battery_range, cm_range,
                bounds: DynamicBounds = BOUNDS) -> VehicleParams:
    """One Newton-like step of the 6-DOF trim geometry toward the kinematic trim relation and
    the measured pitch. In a steady glide z_g W sin(theta) + x_g W cos(theta) = M_h, so

        tan(theta) = (M_h / (W cos(theta)) - x_g) / z_g,  M_h = 1/2 rho A U^2 C_M alpha

    (C_M lumps hull, wing and Munk moments). The replayed pitch is regressed like the
    measured one to rescale z_cg (T1), the battery mass (T2) and shift the trim offset (T3);
    the pitch residual's dependence on U^2 alpha (the speed changes with depth in
    stratified water) corrects C_M. Every step is clipped to the bounds."""
    sub = dataclasses.replace(s, theta=sim["theta"])
    (t1, t2, t3, _), _, _, note = fit_trim(sub, steady, t2_prior=target[1])
    T1, T2, T3 = target
    mp = v.mass
    h = v.hull_hydrodynamics
    W = mp.dry_mass_kg * v.gravity_m_s2
    area = math.pi * v.hull.radius_m ** 2
    th = sim["theta"][steady]
    X = (0.5 * s.rho[steady] * area * sim["U"][steady] ** 2 * -sim["alpha"][steady]
         / (W * mp.cg_below_cb_m * np.cos(th)))
    e = np.tan(s.theta[steady]) - np.tan(th)
    A = np.column_stack([s.dV[steady], np.ones(e.size), X])
    dcm = float(np.linalg.lstsq(A, e, rcond=None)[0][2])
    z_g = _clip(mp.cg_below_cb_m * (t1 / T1 if t1 > 0 and T1 > 0 else 1.0),
                bounds.cg_below_cb_m)
    m_s = mp.battery_mass_kg
    if not note and T2 != 0 and t2 != 0:
        m_s = _clip(m_s * T2 / t2, battery_range)
    dx = mp.trim_offset_x_m + (t3 - T3) * z_g
    total = mp.hull_mass_kg + mp.battery_mass_kg
    return dataclasses.replace(
        v, mass=dataclasses.replace(mp, cg_below_cb_m=z_g, battery_mass_kg=m_s,
                                    hull_mass_kg=total - m_s, trim_offset_x_m=dx),
        hull_hydrodynamics=dataclasses.replace(
            h, cm_per_rad=_clip(h.cm_per_rad + dcm, cm_range)))


def polar_from_kinematic(v: VehicleParams, fp: FlightModelParams, speed=0.3) -> VehicleParams:
    """Hull polar of the 6-DOF model equal to the kinematic polar: same drag area at zero
    incidence and same induced drag and lift on the hull area (the linear heave damping Z_w
    already supplies part of the lift at the typical speed)."""
    h = v.hull_hydrodynamics
    A = math.pi * v.hull.radius_m ** 2
    S = fp.reference_area_m2
    ds = S * fp.cd0 / (A * h.cd0)
    cd2 = S * fp.cd1_per_rad2 / (A * ds)
    rho = fp.glider_mass_kg / fp.glider_volume_m3
    cl = (S * (fp.hull_lift_slope_per_rad + fp.wing_lift_slope_per_rad) / A
          + 2.0 * v.damping.Z_w_n_s_m / (rho * speed * A))
    return dataclasses.replace(v, hull_hydrodynamics=dataclasses.replace(
        h, drag_scale=ds, cd_alpha2_per_rad2=cd2, cl_per_rad=max(cl, 0.5), cl_per_rad2=0.0))


class _Replayer:
    """The vertical-plane replay used by the calibration, every failure (the Euler
    singularity when a trial geometry pitches the glider vertical, an integrator that gives
    up) turned into a one-line InputError that says which stage and trial values failed."""

    def __init__(self, s: Series, file: str, input_step_s: float):
        self.s, self.file, self.step, self.count = s, file, input_step_s, 0

    def __call__(self, v: VehicleParams, stage: str) -> dict:
        self.count += 1
        try:
            sim = replay_dynamic(self.s, v, rtol=1e-4, lateral=False,
                                 input_step_s=self.step)
        except (RuntimeError, ArithmeticError) as e:   # EulerSingularityError is one
            raise InputError(f"6-DOF calibration failed in the {stage} ({_trial(v)}): "
                             f"{str(e).splitlines()[0]}", file=self.file) from None
        if not np.all(np.isfinite(sim["w_up"])):
            raise InputError(f"6-DOF calibration failed in the {stage} ({_trial(v)}): the "
                             "replay diverged (non-finite velocity)", file=self.file)
        return sim


def _fit_trim_geometry(s, v, target, sel, replay, ranges, bounds, iters, tol_deg):
    """Iterate _match_trim until the steady-segment pitch RMS changes by less than tol_deg
    in a step (the stopping test; the first steps can overshoot, so a worse step does not
    stop it); returns the best (vehicle, rms_deg), the iterations and whether it converged."""
    best, prev = None, None
    for i in range(iters):
        sim = replay(v, "trim-geometry fit")
        rms = float(np.degrees(np.sqrt(np.mean((sim["theta"] - s.theta)[sel] ** 2))))
        if best is None or rms < best[0]:
            best = (rms, v)
        if prev is not None and abs(prev - rms) < tol_deg:
            return best[1], best[0], i + 1, True
        prev = rms
        v = _match_trim(s, v, target, sel, sim, *ranges, bounds)
    return best[1], best[0], iters, False


def _polish_trim_geometry(s, v, sel, replay, battery_range, cm_range, bounds, fit_battery,
                          xtol=2e-3, max_nfev=40):
    """Least squares of the replayed pitch against the measured one on sel over the trim
    geometry (z_cg, trim offset, C_M and, where T2 was measured, the battery mass) within
    the bounds, from the Newton-like steps' result; stops when a step changes them by less
    than xtol of their scales (z_cg and battery relative, the offset in mm, C_M about 1).
    Returns (vehicle, rms_deg, evaluations, converged)."""
    mp, h = v.mass, v.hull_hydrodynamics
    total = mp.hull_mass_kg + mp.battery_mass_kg
    zg0, ms0 = mp.cg_below_cb_m, mp.battery_mass_kg

    def vehicle(z):
        m_s = _clip(z[1] * ms0, battery_range) if fit_battery else ms0
        return dataclasses.replace(
            v, mass=dataclasses.replace(mp, cg_below_cb_m=float(z[0] * zg0),
                                        battery_mass_kg=m_s, hull_mass_kg=total - m_s,
                                        trim_offset_x_m=float(z[2] * 1e-3)),
            hull_hydrodynamics=dataclasses.replace(h, cm_per_rad=float(z[3])))

    def resid(z):
        return (replay(vehicle(z), "trim-geometry fit")["theta"] - s.theta)[sel]

    # (the battery's bounds widened by 1e-9 so a start at a bound is feasible; vehicle clips)
    lo = [bounds.cg_below_cb_m[0] / zg0, battery_range[0] / ms0 - 1e-9, -np.inf, cm_range[0]]
    hi = [bounds.cg_below_cb_m[1] / zg0, battery_range[1] / ms0 + 1e-9, np.inf, cm_range[1]]
    z0 = np.clip([1.0, 1.0, mp.trim_offset_x_m * 1e3, h.cm_per_rad], lo, hi)
    # Steps of 1 % (0.01 mm of trim offset, 0.01 of C_M) stay above the integrator's noise.
    res = least_squares(resid, z0, diff_step=1e-2, bounds=(lo, hi), xtol=xtol, ftol=1e-6,
                        gtol=1e-8, max_nfev=max_nfev)
    rms = float(np.degrees(np.sqrt(np.mean(res.fun ** 2))))
    return vehicle(res.x), rms, int(res.nfev), res.status != 0


def calibrate_dynamic(data: FlightData, base: VehicleParams, fp: FlightModelParams, *,
                      zmin=10.0, zmax=None, rho0=None, bounds: DynamicBounds = BOUNDS,
                      trim_iters=8, trim_tol_deg=0.02, xtol=2e-3, max_nfev=30,
                      input_step_s=2.0, t2_identified=False, turn=True) -> DynamicFit:
    """Calibrate the 6-DOF model on a record, with the measured actuators replayed.

    fp is a kinematic calibration of the same record; it gives the glider density,
    compressibility, the starting polar and the trim relation. The trim geometry (z_cg,
    battery mass, trim offset, C_M) is matched to the trim relation on the steady segments in
    the window until the pitch RMS changes by less than trim_tol_deg per step, then fitted to
    the measured pitch on all steady segments by least squares (_polish_trim_geometry, with
    its own step test); then the hull drag scale and
    neutral density are fitted by least squares to the depth rate in the calibration window,
    stopping when a step changes them by less than xtol (relative, on the drag scale over its
    kinematic value and the density in kg/m^3 about 1); max_nfev is only a guard, and
    hitting it is reported. All parameters stay within ``bounds`` (DynamicBounds). The
    replays resample the actuators to input_step_s (the pump moves at ~40 cc/s: 2 s keeps
    its ramps). t2_identified: the
    kinematic fit measured the battery gain T2 (no trim note), see dynamic_vehicle_from_trim.
    turn: also fit the yaw damping and the fin lift slope to the measured heading and roll
    (fit_yaw_damping) where the fin moves; the vertical-plane fit above does not depend on
    them.
    """
    s = prepare(data, fp.pitch_sensor, rho0)
    win = depth_window(s, zmin, zmax)
    if win.sum() < 50:
        raise InputError(f"only {int(win.sum())} samples in the calibration window; too few "
                         "for the 6-DOF fit", file=data.path)
    steady = steady_segments(s)
    trim_sel = steady & win if (steady & win).sum() > 100 else steady
    replay = _Replayer(s, data.path, input_step_s)
    battery_range = tuple(f * base.mass.battery_mass_kg for f in bounds.battery_fraction)
    v = polar_from_kinematic(dynamic_vehicle_from_trim(base, fp, bounds, t2_identified), fp)
    cm_range = (-v.hull_hydrodynamics.cl_per_rad * bounds.lift_centre_aft_max
                * v.hull.length_m, munk_cm(v, float(np.nanmedian(s.rho))))
    v = dataclasses.replace(v, hull_hydrodynamics=dataclasses.replace(
        v.hull_hydrodynamics, cm_per_rad=_clip(v.hull_hydrodynamics.cm_per_rad, cm_range)))
    ds0 = v.hull_hydrodynamics.drag_scale
    target = (fp.pitch_t1_per_m3, fp.pitch_t2_per_m, fp.pitch_t3)
    v, _, n_trim, _ = _fit_trim_geometry(
        s, v, target, trim_sel, replay, (battery_range, cm_range), bounds, trim_iters,
        trim_tol_deg)
    # The steps above match the trim relation's gains; the pitch itself is then fitted by
    # least squares on all steady samples below 3 m (those fit_trim and validate's pitch RMS
    # use): the shallow ends of the casts, in the lightest water, are where the speed and with
    # it the hydrodynamic moment change most, which fixes C_M (amadeus: out-of-sample pitch
    # RMS 1.46 -> 1.28 deg). Starting from the w-window steps keeps comet's geometry, whose
    # all-samples Newton steps went to the C_M bound and cost w RMS60 0.295 -> 0.321 cm/s.
    v, trim_rms, n_lsq, trim_ok = _polish_trim_geometry(
        s, v, steady, replay, battery_range, cm_range, bounds, t2_identified)
    notes = [] if trim_ok else [f"trim geometry: least squares stopped at its guard of "
                                f"{n_lsq} evaluations (pitch RMS {trim_rms:.2f} deg)"]
    h0 = v.hull_hydrodynamics
    pinned = [n for n, x, r in (("cm_per_rad", h0.cm_per_rad, cm_range),
                                ("cg_below_cb_m", v.mass.cg_below_cb_m, bounds.cg_below_cb_m),
                                ("battery_mass_kg", v.mass.battery_mass_kg, battery_range))
              # (the least squares stays strictly inside: 1e-4 of the range is at the bound)
              if min(x - r[0], r[1] - x) <= 1e-4 * (r[1] - r[0])]
    if pinned:
        notes.append(f"trim geometry at a bound (DynamicBounds): {', '.join(pinned)}")

    # Drag scale and neutral density only: they set the speed, and leave the pitch (matched
    # above) nearly alone; the lift slope would move alpha and with it the pitch moments.
    # Fitted as z = (drag_scale / ds0, 1 + (rho_ref - rho_k) / 1 kg/m^3), both ~1, so the
    # relative step test (|dz| < xtol (xtol + |z|)) means 0.2 % of the drag and 0.002 kg/m^3
    # of density (in raw units the 1000 kg/m^3 would swallow any drag step).
    rho_k = fp.glider_mass_kg / fp.glider_volume_m3

    def vehicle(z):
        hh = dataclasses.replace(h0, drag_scale=float(z[0] * ds0))
        return dataclasses.replace(v, hull_hydrodynamics=hh,
                                   reference_density_kg_m3=float(rho_k + z[1] - 1.0))

    def resid(z):
        return (replay(vehicle(z), "drag/density fit")["w_up"] - s.w_obs)[win]

    lo = [bounds.drag_scale[0], 1.0 - bounds.density_kg_m3]
    hi = [bounds.drag_scale[1], 1.0 + bounds.density_kg_m3]
    z0 = np.clip([h0.drag_scale / ds0, 1.0 + v.reference_density_kg_m3 - rho_k], lo, hi)
    # Steps of 1 % of the drag and 0.01 kg/m^3 stay well above the integrator's noise.
    res = least_squares(resid, z0, diff_step=[1e-2, 1e-2], bounds=(lo, hi), xtol=xtol,
                        ftol=1e-6, gtol=1e-8, max_nfev=max_nfev)
    if res.status == 0:
        notes.append(f"drag/density fit stopped at its guard of {max_nfev} evaluations "
                     "without meeting the stopping test")
    at_bound = [n for n, x, a, b in zip(("drag_scale", "reference_density_kg_m3"), res.x,
                                        lo, hi) if min(x - a, b - x) < 1e-6]
    if at_bound:
        notes.append(f"at a bound (DynamicBounds): {', '.join(at_bound)}")
    v = vehicle(res.x)
    if turn:
        # The rudder's zero is the kinematic turn law's fin0 (fit_turn: fitted beside the
        # list's turn, on both directions' fins); the turn's slope, list and roll follow.
        v = dataclasses.replace(v, fin=dataclasses.replace(v.fin,
                                                           neutral_rad=fp.fin_neutral_rad))
        v, turn_note = fit_yaw_damping(s, v, win, data.path)
        if turn_note:
            notes.append(turn_note)
    sim = replay(v, "final replay")
    pb = float(np.degrees(np.nanmean(sim["theta"][win] - s.theta[win])))
    r = (sim["w_up"] - s.w_obs)[win]
    hh = v.hull_hydrodynamics
    return DynamicFit(v, int(win.sum()), float(np.mean(r ** 2)),
                      {"drag_scale": hh.drag_scale, "cd_alpha2_per_rad2": hh.cd_alpha2_per_rad2,
                       "cl_per_rad": hh.cl_per_rad, "cm_per_rad": hh.cm_per_rad,
                       "reference_density_kg_m3": v.reference_density_kg_m3,
                       "cg_below_cb_m": v.mass.cg_below_cb_m,
                       "battery_mass_kg": v.mass.battery_mass_kg,
                       "trim_offset_x_m": v.mass.trim_offset_x_m,
                       "cg_lateral_m": v.mass.cg_lateral_m,
                       "yaw_damping_n_m_s_rad": v.damping.N_r_n_m_s_rad,
                       "roll_damping_n_m_s_rad": v.damping.K_p_n_m_s_rad,
                       "roll_sideslip_per_rad": v.hull_hydrodynamics.roll_sideslip_per_rad,
                       "fin_lift_slope_per_rad": v.fin.lift_slope_per_rad,
                       "fin_neutral_rad": v.fin.neutral_rad,
                       "trim_pitch_rms_deg": trim_rms, "trim_steps": n_trim,
                       "trim_lsq_nfev": n_lsq,
                       "nfev": int(res.nfev), "replays": replay.count}, pb,
                      notes + [f"drag/density fit: {res.message}"])
