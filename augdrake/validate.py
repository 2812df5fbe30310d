"""Validation of the flight models against real glider records (spec glider-model.md sec. 8).

Both modes are driven by the measured actuator histories (battery, pumped volume, fin) and
the measured in-situ density and pressure; nothing measured about the glider's own motion
(pitch, depth rate) goes in. Reported: vertical-velocity RMS raw and after a 60 s running
mean, speed through water against the DVL where present, pitch RMS, per-cast medians.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from scipy.integrate import solve_ivp

from .calibrate import Series, depth_window, modelled_pitch, prepare, running_mean, \
    steady_segments
from .physics import flight_model as fm
from .physics import glider as phys
from .physics.scalar import FLOAT
from .vehicles.params import VehicleParams


def replay_kinematic(s: Series, v: VehicleParams) -> dict:
    """Kinematic mode: pitch from the trim relation with its lag, speed from the steady glide
    at that pitch, then the short velocity lag of flight_derivatives (exact first-order
    filters between samples; the same model GliderFlightModel integrates)."""
    k = fm.FlightConstants.from_params(v.flight_model, v.gravity_m_s2)
    th = modelled_pitch(k, s)
    al, U, w, _ = fm.steady_glide(fm.NUMPY, k, th, s.dV, s.p, s.rho)
    a = np.exp(-np.diff(s.t) / k.tau_v)
    return {"theta": th, "alpha": al, "U": _lag(U, a), "w_up": _lag(w, a)}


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


def replay_dynamic(s: Series, v: VehicleParams, rtol=1e-5, lateral=True,
                   input_step_s=None) -> dict:
    """6-DOF mode: glider_derivatives driven by the measured battery, ballast (= -pumped)
    and fin, with the measured density (times 1 - eps p for the hull compression, which the
    6-DOF model has no term for), started at rest at the first pitch.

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
    zero = (0.0, 0.0, 0.0)
    th0 = float(s.theta[0]) if np.isfinite(s.theta[0]) else 0.0
    x0 = np.zeros(12)
    x0[2] = s.z[0]
    x0[4] = th0
    if lateral:
        def rhs(t, x):
            db, vb, fin, rho = inp(t)
            return phys.glider_derivatives(FLOAT, c, x.tolist(), db, vb, fin, 0.0, zero, rho)
        y0, method = x0, "LSODA"
    else:
        idx = (0, 2, 4, 6, 8, 10)

        def rhs(t, y):
            db, vb, fin, rho = inp(t)
            x = [y[0], 0.0, y[1], 0.0, y[2], 0.0, y[3], 0.0, y[4], 0.0, y[5], 0.0]
            d = phys.glider_derivatives(FLOAT, c, x, db, vb, 0.0, 0.0, zero, rho)
            return [d[i] for i in idx]
        y0, method = x0[list(idx)], "RK45"
    sol = solve_ivp(rhs, (s.t[0], s.t[-1]), y0, t_eval=s.t, rtol=rtol, atol=1e-7,
                    max_step=10.0, method=method)
    if not sol.success:
        raise RuntimeError(f"6-DOF replay failed: {sol.message}")
    if lateral:
        X = sol.y
    else:
        X = np.zeros((12, sol.y.shape[1]))
        X[list(idx)] = sol.y
    phi, th = X[3], X[4]
    u, vv, w = X[6], X[7], X[8]
    zdot = -np.sin(th) * u + np.cos(th) * np.sin(phi) * vv + np.cos(th) * np.cos(phi) * w
    return {"theta": th, "alpha": -np.arctan2(w, u), "U": np.sqrt(u * u + vv * vv + w * w),
            "w_up": -zdot, "state": X}


def replay(s: Series, v: VehicleParams, mode: str) -> dict:
    if mode == "kinematic":
        return replay_kinematic(s, v)
    if mode == "dynamic":
        return replay_dynamic(s, v)
    raise ValueError(mode)


def _rms(x):
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def metrics(s: Series, sim: dict, *, zmin=10.0, zmax=None, casts=None) -> dict:
    """The validation numbers (cm/s, deg). The headline w numbers are over the steady
    calibration window (zmin..zmax, |pitch| > 10 deg); *_all_gt3m over all depths > 3 m."""
    win = depth_window(s, zmin, zmax)
    r = sim["w_up"] - s.w_obs
    r60 = running_mean(r, s.t, 60.0)
    deep = (s.z > 3.0) & np.isfinite(s.w_obs)
    out = {
        "n": int(win.sum()),
        "w_rms_cm_s": 100 * _rms(r[win]),
        "w_rms60_cm_s": 100 * _rms(r60[win]),
        "w_rms60_all_gt3m_cm_s": 100 * _rms(r60[deep]),
        "w_bias_cm_s": 100 * float(np.nanmean(r[win])),
    }
    dvl = s.data.speed_dvl
    if dvl is not None:
        sel = win & np.isfinite(dvl) & (s.theta < 0)
        d = sim["U"][sel] - dvl[sel]
        out.update(speed_rms_cm_s=100 * _rms(d), speed_bias_cm_s=100 * float(np.mean(d)),
                   speed_n=int(sel.sum()))
    else:
        out.update(speed_rms_cm_s=None, speed_bias_cm_s=None, speed_n=0)
    steady = steady_segments(s)
    dth = np.degrees(sim["theta"] - s.theta)
    out["pitch_rms_deg"] = _rms(dth[steady])
    out["pitch_rms_all_gt3m_deg"] = _rms(dth[deep & np.isfinite(dth)])
    out["pitch_n"] = int(steady.sum())
    if casts is not None:
        out["casts"] = per_cast(s, sim, casts, win)
    return out


def per_cast(s: Series, sim: dict, casts, win) -> list:
    rows = []
    for t0, t1, direction in casts:
        sel = win & (s.t >= t0) & (s.t < t1)
        if sel.sum() < 10:
            continue
        rows.append({
            "t_start": float(t0), "direction": int(direction), "n": int(sel.sum()),
            "w_obs_median_cm_s": 100 * float(np.median(s.w_obs[sel])),
            "w_model_median_cm_s": 100 * float(np.median(sim["w_up"][sel])),
            "pitch_obs_median_deg": float(np.degrees(np.median(s.theta[sel]))),
            "pitch_model_median_deg": float(np.degrees(np.median(sim["theta"][sel]))),
            "U_model_median_cm_s": 100 * float(np.median(sim["U"][sel])),
        })
    return rows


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


def validate(data, v: VehicleParams, mode: str, *, zmin=10.0, zmax=None, rho0=None):
    s = prepare(data, v.flight_model.pitch_sensor, rho0)
    sim = replay(s, v, mode)
    return metrics(s, sim, zmin=zmin, zmax=zmax, casts=find_casts(s)), s, sim


__all__ = ["replay_kinematic", "replay_dynamic", "metrics", "validate", "find_casts"]


def plot_validation(s: Series, sim: dict, outdir, mode: str) -> list:
    """PNGs of measured vs modelled vertical speed (60 s means) and pitch."""
    from pathlib import Path

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    th = (s.t - s.t[0]) / 3600.0
    paths = []
    fig, ax = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    ax[0].plot(th, 100 * running_mean(s.w_obs, s.t), lw=0.8, label="measured (60 s mean)")
    ax[0].plot(th, 100 * running_mean(sim["w_up"], s.t), lw=0.8, label=f"{mode} (60 s mean)")
    ax[0].set_ylabel("w up (cm/s)")
    ax[0].legend(loc="upper right")
    ax[1].plot(th, 100 * running_mean(sim["w_up"] - s.w_obs, s.t), lw=0.8)
    ax[1].set_ylabel("model - measured (cm/s)")
    ax[1].set_xlabel("time (h)")
    p = out / f"vertical_speed_{mode}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    fig, ax = plt.subplots(figsize=(11, 4))
    ax.plot(th, np.degrees(s.theta), lw=0.8, label="measured (corrected)")
    ax.plot(th, np.degrees(sim["theta"]), lw=0.8, label=mode)
    ax.set_ylabel("pitch (deg)")
    ax.set_xlabel("time (h)")
    ax.legend(loc="upper right")
    p = out / f"pitch_{mode}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
