"""Flight records prepared for the models, and the replays of both flight modes driven by the
measured actuators. calibrate and validate both build on these (kept here so neither imports
the other)."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .io.flightdata import FlightData
from .physics import flight_model as fm
from .physics import compiled
from .physics import glider as phys
from .physics.scalar import FLOAT
from .vehicles.flight_params import PitchSensor
from .vehicles.params import VehicleParams


@dataclass
class Series:
    """A flight record prepared for the models (SI, corrected pitch, observed w)."""
    data: FlightData
    t: np.ndarray
    p: np.ndarray
    theta: np.ndarray      # corrected pitch
    dV: np.ndarray         # pumped volume, m^3, + buoyant
    d_b: np.ndarray        # battery, m
    fin: np.ndarray
    rho: np.ndarray
    z: np.ndarray          # depth from pressure, m
    w_obs: np.ndarray      # + up, m/s


def prepare(data: FlightData, pitch_sensor: PitchSensor, rho0: float | None = None) -> Series:
    theta = pitch_sensor.gain * data.pitch + pitch_sensor.offset_rad
    rho = data.density
    return Series(data=data, t=data.time, p=data.pressure, theta=theta, dV=data.pumped,
                  d_b=data.battery, fin=data.fin, rho=rho,
                  z=data.pressure / (np.nanmedian(rho) * 9.81),
                  w_obs=data.depth_rate_up(rho0))


def running_mean(x, t, window_s=60.0):
    """Centred box mean over +-window/2 in time (NaN-aware)."""
    ok = np.isfinite(x)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    lo = np.searchsorted(t, t - 0.5 * window_s)
    hi = np.searchsorted(t, t + 0.5 * window_s, side="right")
    cnt = n[hi] - n[lo]
    out = (c[hi] - c[lo]) / np.maximum(cnt, 1)
    out[cnt == 0] = np.nan
    return out


def roll_per_fin(t, roll, fin_s, sel) -> float | None:
    """Slope (rad/rad) of the 30 s mean roll on the 30 s mean fin angle ``fin_s`` over ``sel``
    (the rudder's roll: calibrate's 6-DOF turn fit and validate's turn metrics); None with
    fewer than three samples."""
    r = running_mean(roll, t, 30.0)
    ok = sel & np.isfinite(r) & np.isfinite(fin_s)
    return float(np.polyfit(fin_s[ok], r[ok], 1)[0]) if ok.sum() > 2 else None


def turn_rate(t, psi):
    """The 30 s mean turn rate (rad/s, + to starboard) of an unwrapped heading: what a 30 s
    mean fin angle turns the glider by (the rudder's yaw against the yaw damping settles in
    seconds)."""
    return running_mean(np.gradient(psi) / np.gradient(t), t, 30.0)


def turn_on_fin(rate, fin_s, sel) -> tuple[float, float] | None:
    """The line of the 30 s mean turn rate ``rate`` (:func:`turn_rate`, rad/s) on the 30 s
    mean fin ``fin_s`` (rad) over ``sel``: (slope (rad/s)/rad, intercept rad/s). The slope is
    the rudder's turn, what a waypoint turn at full fin asks of the model; the intercept the
    turn at zero fin (a list turns a diving and a climbing glider opposite ways, a rudder
    trim the same way). None with fewer than three samples."""
    ok = sel & np.isfinite(rate) & np.isfinite(fin_s)
    if ok.sum() <= 2:
        return None
    slope, icpt = np.polyfit(fin_s[ok], rate[ok], 1)
    return float(slope), float(icpt)


def depth_window(s: Series, zmin=10.0, zmax=None, min_pitch_deg=10.0):
    """The steady-flight calibration window: zmin..zmax (default: 5 m above the deepest
    point) and |pitch| > min_pitch_deg (excludes inflections and the surface)."""
    if zmax is None:
        zmax = np.nanmax(s.z) - 5.0
    m = (s.z >= zmin) & (s.z <= zmax) & (np.abs(s.theta) > math.radians(min_pitch_deg))
    return m & np.isfinite(s.w_obs) & np.isfinite(s.theta) & np.isfinite(s.dV)


def _past_window_max(x, t, window_s):
    """max of boolean x over [t - window, t]."""
    c = np.concatenate([[0], np.cumsum(x.astype(int))])
    lo = np.searchsorted(t, t - window_s)
    return (c[np.arange(len(t)) + 1] - c[lo]) > 0


def steady_segments(s: Series, settle_s=40.0, zmin=3.0, min_pitch_deg=10.0):
    """Samples whose pump and battery have not moved in the last settle_s seconds."""
    dt = np.gradient(s.t)
    moving = ((np.abs(np.gradient(s.dV)) / dt > 0.5e-6)
              | (np.abs(np.gradient(s.d_b)) / dt > 0.002 * 0.0254))
    recent = _past_window_max(moving, s.t, settle_s)
    return (~recent & (s.z > zmin) & (np.abs(s.theta) > math.radians(min_pitch_deg))
            & np.isfinite(s.theta))


def modelled_pitch(k: fm.FlightConstants, s: Series, tau_pitch=None, tau_v=None):
    """Pitch of the kinematic mode replayed from the actuators, started from the first
    measured pitch: theta' = q, q' = ((target - theta)/tau_pitch - q)/tau_v as in
    flight_derivatives, sampled exactly (matrix exponential) for the trim target linear
    between samples, as the system sees first-order-hold inputs."""
    from scipy.linalg import expm
    tau_p = k.tau_pitch if tau_pitch is None else tau_pitch
    tv = k.tau_v if tau_v is None else tau_v
    target = fm.trim_pitch(fm.NUMPY, k, s.dV, s.d_b, s.p)
    # Augmented [theta, q, target, d target/dt]: exp(M dt) maps a sample to the next.
    M = np.zeros((4, 4))
    M[0, 1] = 1.0
    M[1, 0] = -1.0 / (tau_p * tv)
    M[1, 1] = -1.0 / tv
    M[1, 2] = 1.0 / (tau_p * tv)
    M[2, 3] = 1.0
    cache = {}
    n = len(s.t)
    th = np.empty(n)
    th[0] = s.theta[0] if np.isfinite(s.theta[0]) else target[0]
    x, q = float(th[0]), 0.0
    dts = np.round(np.diff(s.t), 3)
    for i in range(1, n):
        dt = dts[i - 1]
        E = cache.get(dt)
        if E is None:
            E = cache[dt] = expm(M * dt)[:2].tolist()
        u0 = target[i - 1]
        du = (target[i] - u0) / dt
        x, q = (E[0][0] * x + E[0][1] * q + E[0][2] * u0 + E[0][3] * du,
                E[1][0] * x + E[1][1] * q + E[1][2] * u0 + E[1][3] * du)
        th[i] = x
    return th


def replay_kinematic(s: Series, v: VehicleParams) -> dict:
    """Kinematic mode: pitch from the trim relation with its lag, speed from the steady glide
    at that pitch, then the short velocity lag of flight_derivatives (exact first-order
    filters between samples; the same model GliderFlightModel integrates)."""
    k = fm.FlightConstants.from_params(v.flight_model, v.gravity_m_s2)
    th = modelled_pitch(k, s)
    al, U, w, _ = fm.steady_glide(fm.NUMPY, k, th, s.dV, s.p, s.rho)
    a = np.exp(-np.diff(s.t) / k.tau_v)
    U = _lag(U, a)
    rate = _lag(fm.turn_rate(fm.NUMPY, k, s.fin, U, al), np.exp(-np.diff(s.t) / k.tau_turn))
    return {"theta": th, "alpha": al, "U": U, "w_up": _lag(w, a),
            "psi": _start_heading(s) + _integral(rate, s.t)}


def _start_heading(s: Series) -> float:
    ok = np.flatnonzero(np.isfinite(s.data.heading))
    return float(s.data.heading[ok[0]]) if ok.size else 0.0


def _integral(x, t):
    """Running trapezoidal integral of x over t, 0 at t[0]."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(t))])


def _lag(x, a):
    """First-order lag y' = (x - y)/tau sampled exactly for x linear between samples
    (a = exp(-dt/tau))."""
    y = np.empty_like(x)
    y[0] = x[0]
    b = np.where(a < 1.0, (1.0 - a) / np.maximum(-np.log(np.maximum(a, 1e-300)), 1e-300), 1.0)
    for i in range(1, len(x)):
        # exact for a ramp: y1 = a y0 + (1-a) x0 + (1 - b) (x1 - x0), b = (1-a)/(dt/tau)
        y[i] = a[i - 1] * y[i - 1] + (1.0 - a[i - 1]) * x[i - 1] + (1.0 - b[i - 1]) * (
            x[i] - x[i - 1])
    return y


class _Inputs:
    """Linear interpolation of the measured actuator histories at any time."""

    def __init__(self, t, *cols):
        self.t = t.tolist()
        self.cols = [np.asarray(c, dtype=float).tolist() for c in cols]
        self.n = len(self.t)

    def __call__(self, tq):
        i = min(max(bisect.bisect_right(self.t, tq) - 1, 0), self.n - 2)
        t0, t1 = self.t[i], self.t[i + 1]
        f = min(max((tq - t0) / (t1 - t0), 0.0), 1.0)
        return [c[i] + f * (c[i + 1] - c[i]) for c in self.cols]


def _derivatives(c):
    """glider_derivatives(x, battery, ballast, fin, rho) with no thrust and no current: the
    numba-compiled float path when available (the same source, tests/core/
    test_compiled_physics.py; ~20x cheaper per call), else the Python float path. The
    compiled one has no Euler check, so it is made here, with the physics' own error."""
    zero = (0.0, 0.0, 0.0)
    if compiled.enabled():
        fast = compiled.compile_module(phys, ["glider_derivatives"],
                                       stripped=["check_euler"])["glider_derivatives"]
        rec = compiled.as_record(c)
        cur = np.zeros(3)

        def deriv(x, db, vb, fin, rho):
            phys.check_euler(FLOAT, x[4], math.cos(x[4]))
            return fast(rec, x, db, vb, fin, 0.0, cur, rho)
        return deriv

    def deriv(x, db, vb, fin, rho):
        return phys.glider_derivatives(FLOAT, c, list(x), db, vb, fin, 0.0, zero, rho)
    return deriv


# A record that starts this deep starts in flight (a record cut out of a longer one, such as
# the second half of a calibration/validation split); shallower, the glider is at the surface.
GLIDE_START_MIN_DEPTH_M = 2.0


def _steady_glide_start(deriv, x0, inputs, settle_s=600.0):
    """x0 with the body velocities of the 6-DOF glider gliding steadily at x0's depth with
    the actuators and water of the first sample (the vertical plane, pitch, u, w, q,
    integrated with the depth held until it settles); the pitch stays x0's, the record's
    first. A glider that is flying when the record starts would otherwise be started
    at rest and spend its first minute accelerating, an error of the replay's start (the
    kinematic replay starts in its steady glide) and not of the model; if the spin-up fails
    (a trial vehicle that cannot glide there), it starts at rest as before."""
    db, vb, _, rho = inputs
    idx = np.array([4, 6, 8, 10])
    x = np.array(x0, dtype=float)

    def rhs(t, y):
        x[idx] = y
        return np.asarray(deriv(x, db, vb, 0.0, rho))[idx]
    try:
        sol = solve_ivp(rhs, (0.0, settle_s), x0[idx], rtol=1e-6, atol=1e-9, method="RK45")
    except (RuntimeError, ArithmeticError):
        return x0
    if not sol.success or abs(sol.y[0, -1]) >= 0.45 * math.pi:
        return x0
    # The velocities of the glide, the pitch the record starts at (as the kinematic replay).
    out = np.array(x0, dtype=float)
    out[[6, 8]] = sol.y[[1, 2], -1]
    return out


def replay_dynamic(s: Series, v: VehicleParams, rtol=1e-5, lateral=True,
                   input_step_s=None) -> dict:
    """6-DOF mode: glider_derivatives driven by the measured battery, ballast (= -pumped)
    and fin, with the measured density (times 1 - eps p for the hull compression, which the
    6-DOF model has no term for), started at rest at the first pitch at the surface, or in
    its steady glide for the first sample's actuators when the record starts submerged
    (_steady_glide_start).

    lateral=False integrates the exact vertical-plane subsystem (x, z, theta, u, w, q with
    the lateral states at zero and the fin neutral): the roll mode makes the full model stiff
    (~10x the cost) and the fin moves heading, not the vertical flight, so calibration uses it.
    """
    c = phys.GliderConstants.from_params(v)
    eps = v.flight_model.compressibility_per_pa
    ballast = -s.dV
    # Hull compression scales the displaced volume: the buoyancy rho g V0 (1 - eps p) is the
    # 6-DOF buoyancy at density rho (1 - eps p). (As ballast it would sit at the tank, ahead
    # of the CB, and pitch the glider nose-down with depth.) The 1e-4 relative change of
    # the water mass and the dynamic pressure this also implies is negligible.
    rho_eff = s.rho * (1.0 - eps * s.p)
    fin_series = s.fin if lateral else np.zeros_like(s.fin)
    if input_step_s:
        # Calibration speed-up: actuator histories resampled to a coarser step (fewer input
        # kinks for the error control); outputs stay on the data time base.
        tt = np.arange(s.t[0], s.t[-1] + input_step_s, input_step_s)
        inp = _Inputs(tt, *(np.interp(tt, s.t, c_) for c_ in (s.d_b, ballast, fin_series,
                                                                rho_eff)))
    else:
        inp = _Inputs(s.t, s.d_b, ballast, fin_series, rho_eff)
    th0 = float(s.theta[0]) if np.isfinite(s.theta[0]) else 0.0
    x0 = np.zeros(12)
    x0[2] = s.z[0]
    x0[4] = th0
    x0[5] = _start_heading(s)
    deriv = _derivatives(c)
    if s.z[0] > GLIDE_START_MIN_DEPTH_M:
        x0 = _steady_glide_start(deriv, x0, inp(s.t[0]))
    if lateral:
        def rhs(t, x):
            db, vb, fin, rho = inp(t)
            return deriv(x, db, vb, fin, rho)
        y0, method = x0, "LSODA"
    else:
        idx = np.array([0, 2, 4, 6, 8, 10])
        x = np.zeros(12)

        def rhs(t, y):
            db, vb, fin, rho = inp(t)
            x[idx] = y
            return np.asarray(deriv(x, db, vb, 0.0, rho))[idx]
        y0, method = x0[idx], "RK45"
    sol = solve_ivp(rhs, (s.t[0], s.t[-1]), y0, t_eval=s.t, rtol=rtol, atol=1e-7,
                    max_step=10.0, method=method)
    if not sol.success:
        raise RuntimeError(f"6-DOF replay failed: {sol.message}")
    # The integrator can step across theta = +-90 deg without an evaluation close enough
    # for check_euler; past it the Euler angles mean nothing.
    over = np.flatnonzero(np.abs(sol.y[4 if lateral else 2]) >= 0.5 * math.pi)
    if over.size:
        raise phys.EulerSingularityError(
            f"pitch passed +-90 deg at t = {s.t[over[0]] - s.t[0]:.0f} s into the record: "
            "Euler-angle kinematics are singular there (the glider flew vertically)")
    if lateral:
        X = sol.y
    else:
        X = np.zeros((12, sol.y.shape[1]))
        X[idx] = sol.y
        X[5] = x0[5]
    phi, th = X[3], X[4]
    u, vv, w = X[6], X[7], X[8]
    zdot = -np.sin(th) * u + np.cos(th) * np.sin(phi) * vv + np.cos(th) * np.cos(phi) * w
    return {"theta": th, "alpha": -np.arctan2(w, u), "U": np.sqrt(u * u + vv * vv + w * w),
            "w_up": -zdot, "psi": X[5], "roll": phi, "state": X}




def _slope(t, x):
    return float(np.polyfit(t - t[0], x, 1)[0])


def cast_turn_rates(s: Series, headings, casts, win, min_samples=30):
    """Per cast with at least min_samples in the window: (direction, window indices, then
    the mean turn rate, rad/s, of each unwrapped heading series in ``headings``)."""
    for t0, t1, direction in casts:
        sel = np.flatnonzero(win & (s.t >= t0) & (s.t < t1))
        if sel.size >= min_samples:
            yield (direction, sel, *(_slope(s.t[sel], h[sel]) for h in headings))


def find_casts(s: Series, min_range_m=8.0, reversal_m=3.0):
    """Monotonic dives/climbs from the pressure depth, ending where the depth reverses by
    more than reversal_m: list of (t_start, t_end, direction +1 dive / -1 climb)."""
    z = np.nan_to_num(s.z)
    turns, ext, dirn = [0], 0, 0
    for i in range(1, len(z)):
        if dirn == 0:
            if abs(z[i] - z[0]) > reversal_m:
                dirn, ext = (1 if z[i] > z[0] else -1), i
        elif dirn * (z[i] - z[ext]) > 0:
            ext = i
        elif dirn * (z[ext] - z[i]) > reversal_m:
            turns.append(ext)
            dirn, ext = -dirn, i
    turns.append(len(z) - 1)
    out = []
    for a, b in zip(turns[:-1], turns[1:]):
        if abs(z[b] - z[a]) >= min_range_m:
            out.append((float(s.t[a]), float(s.t[b]), 1 if z[b] > z[a] else -1))
    return out
