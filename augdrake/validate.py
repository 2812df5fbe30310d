"""Validation of the flight models against real glider records (spec glider-model.md sec. 8).

Both modes are driven by the measured actuator histories (battery, pumped volume, fin) and
the measured in-situ density and pressure; nothing measured about the glider's own motion
(pitch, depth rate) goes in. Reported: vertical-velocity RMS raw and after a 60 s running
mean, speed through water against the DVL where present, pitch RMS, per-cast medians, and
turning (turn-rate error on dives and climbs apart, heading RMS within casts).
"""

from __future__ import annotations


import math

import numpy as np

from .flightseries import Series, cast_turn_rates, depth_window, find_casts, prepare, \
    replay_dynamic, replay_kinematic, roll_per_fin, running_mean, steady_segments, \
    turn_on_fin, turn_rate
from .vehicles.params import VehicleParams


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
        out.update(turn_metrics(s, sim, casts, win))
    return out


def turn_metrics(s: Series, sim: dict, casts, win, min_samples=30) -> dict:
    """Turning, cast by cast in the window: the mean turn rate (slope of the unwrapped
    heading, deg/s, + to starboard) measured and modelled, the RMS of their difference on
    dives and on climbs apart, and the heading RMS with the model re-anchored to the measured
    heading at each cast's first window sample (the heading error a cast accrues; a whole
    record's integrated heading drifts without bound); and the median roll measured and
    modelled on dives and climbs in the window."""
    hd = s.data.heading
    keys = ("turn_rate_err_dive_deg_s", "turn_rate_err_climb_deg_s", "turn_rate_obs_dive_deg_s",
            "turn_rate_model_dive_deg_s", "turn_rate_obs_climb_deg_s",
            "turn_rate_model_climb_deg_s", "heading_rms_deg", "turn_casts", "roll_obs_dive_deg",
            "roll_model_dive_deg", "roll_obs_climb_deg", "roll_model_climb_deg",
            "roll_per_fin_obs_dive", "roll_per_fin_model_dive", "roll_per_fin_obs_climb",
            "roll_per_fin_model_climb") + tuple(
                k for d in ("dive", "climb") for w in ("obs", "model")
                for k in (f"turn_per_fin_{w}_{d}", f"turn_zero_fin_{w}_{d}_deg_s"))
    out = dict.fromkeys(keys)
    if "psi" not in sim or not np.isfinite(hd).any():
        return out
    psi_obs = np.unwrap(np.nan_to_num(hd))
    psi_mod = np.unwrap(sim["psi"])
    rates = {1: [], -1: []}
    herr = []
    for direction, sel, r_obs, r_mod in cast_turn_rates(s, (psi_obs, psi_mod), casts, win,
                                                       min_samples):
        rates[direction].append((r_obs, r_mod))
        herr.append((psi_mod[sel] - psi_mod[sel[0]]) - (psi_obs[sel] - psi_obs[sel[0]]))
    fin_s = running_mean(s.fin, s.t, 30.0)
    rate_obs, rate_mod = turn_rate(s.t, psi_obs), turn_rate(s.t, psi_mod)
    for d, name in ((1, "dive"), (-1, "climb")):
        # Roll: the fin's roll is what turns the lift (the kinematic model has none). Its
        # slope on the fin (30 s means, rad/rad) is the rudder's roll, which the real gliders
        # have of opposite signs on dives and climbs.
        sel = win & (np.sign(-s.theta) == d)
        if sel.any():
            out[f"roll_obs_{name}_deg"] = float(np.degrees(np.nanmedian(s.data.roll[sel])))
            if "roll" in sim:
                out[f"roll_model_{name}_deg"] = float(np.degrees(np.median(sim["roll"][sel])))
            if sel.sum() >= min_samples and np.nanstd(fin_s[sel]) > 0:
                out[f"roll_per_fin_obs_{name}"] = roll_per_fin(s.t, s.data.roll, fin_s, sel)
                if "roll" in sim:
                    out[f"roll_per_fin_model_{name}"] = roll_per_fin(s.t, sim["roll"],
                                                                     fin_s, sel)
                # The rudder's turn ((deg/s) per deg of fin): a waypoint turn at full fin is
                # set by it, not by the casts' mean rates (their fins are small); and the
                # turn at zero fin, which the heading autopilot's mean fin holds off
                for who, rate in (("obs", rate_obs), ("model", rate_mod)):
                    line = turn_on_fin(rate, fin_s, sel)
                    if line is not None:
                        out[f"turn_per_fin_{who}_{name}"] = line[0]
                        out[f"turn_zero_fin_{who}_{name}_deg_s"] = math.degrees(line[1])
        if rates[d]:
            r = np.degrees(np.array(rates[d]))
            out[f"turn_rate_err_{name}_deg_s"] = _rms(r[:, 1] - r[:, 0])
            out[f"turn_rate_obs_{name}_deg_s"] = float(np.mean(r[:, 0]))
            out[f"turn_rate_model_{name}_deg_s"] = float(np.mean(r[:, 1]))
    if herr:
        out["heading_rms_deg"] = math.degrees(_rms(np.concatenate(herr)))
    out["turn_casts"] = len(rates[1]) + len(rates[-1])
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
