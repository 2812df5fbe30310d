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
battery mass, trim offset) comes from the static moment balance matched to T1, T2, T3.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError
from .flightseries import Series, cast_turn_rates, depth_window, find_casts, modelled_pitch, \
    prepare, replay_dynamic, roll_per_fin, running_mean, steady_segments, turn_on_fin, turn_rate
from .io.flightdata import FlightData
from .physics import flight_model as fm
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


# Below this spread of the (30 s smoothed) fin angle the turn law is not identifiable: the
# heading changes then come from currents and compass error, not the rudder.
MIN_FIN_SPREAD_RAD = math.radians(1.0)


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
    A = np.column_stack([U[sel] * fin_s[sel], U[sel]])
    (K, c), *_ = np.linalg.lstsq(A, rate[sel], rcond=None)
    fin0 = float(np.clip(-c / K, -0.5, 0.5)) if K != 0 else 0.0
    e = U[sel] * (fin_s[sel] - fin0)
    dive, climb = sel & (s.theta < 0), sel & (s.theta > 0)
    note = ""
    if min(np.std(fin_s[dive]) if dive.any() else 0.0,
           np.std(fin_s[climb]) if climb.any() else 0.0) < MIN_FIN_SPREAD_RAD:
        Ka = Kl = None
        pred = K * e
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


def _clip(x, lo_hi):
    return float(min(max(x, lo_hi[0]), lo_hi[1]))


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


def _trial(v: VehicleParams) -> str:
    return (f"drag_scale {v.hull_hydrodynamics.drag_scale:.3g}, C_M "
            f"{v.hull_hydrodynamics.cm_per_rad:.3g}, z_cg {v.mass.cg_below_cb_m * 1e3:.2f} mm, "
            f"battery {v.mass.battery_mass_kg:.2f} kg, rho_ref "
            f"{v.reference_density_kg_m3:.2f} kg/m^3")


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


# Yaw damping N_r range (N m s/rad): the spec (glider-model.md 2.5) leaves N_r open ("choose
# physically sensible values"; the field vehicle has -12); two orders of magnitude around it.
YAW_DAMPING_RANGE = (-200.0, -2.0)

# Fin lift slope range (1/rad): the Slocum rudder is a low-aspect-ratio plate (span about its
# chord), ~pi AR / 2 by slender-wing theory (1.6 at AR 1; 1.0 is AR 0.64); no section beats the
# thin-airfoil 2 pi. The field vehicle has 3.0.
FIN_LIFT_SLOPE_RANGE = (1.0, 2.0 * math.pi)

# Lateral CG offset y_g range (m, + starboard): a list of up to ~20 deg at comet's z_cg
# (7.7 mm). Its turn at zero fin, climbs less dives, over the turn per fin, is ~270 rad/m
# (comet_dynamic before the list: y_g 0.5 mm lists it 3.7-4.0 deg and turns it +0.081 deg/s
# on climbs, -0.057 on dives, against 0.018 (deg/s)/deg of fin): the secant's first slope.
# Fitted to within LIST_TOL (0.05 deg of fin).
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
        raise InputError(f"6-DOF calibration failed in the {stage} ({_trial(v)}, N_r "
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
    # trim would turn both the same way). It is matched as the fin angle that turns as much
    # (list_fin): the yaw damping scales both alike, so the list need not wait for it.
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
            v.damping, N_r_n_m_s_rad=_clip(v.damping.N_r_n_m_s_rad / c, YAW_DAMPING_RANGE)))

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
                y_g = _clip(y_g + e_list / slope, CG_LATERAL_RANGE)
            k, cla = 1.0, v.fin.lift_slope_per_rad
            if "dive" in g_obs:
                g_mod = roll_per_fin(s.t, sim["roll"], fin_s, sels["dive"])
                if g_mod * g_obs["dive"] > 0:
                    k = g_obs["dive"] / g_mod
                    cla = _clip(cla * k, FIN_LIFT_SLOPE_RANGE)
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
        new = np.array([_clip(a, r) for a, r in zip(x + step, ranges)])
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
