"""Plots of a current field at one place: speed and direction vs time, and the depth profile.

The library half of ``augdrake currents plot``: the CLI resolves SCENARIO|FILE into a field,
a LocalFrame and an epoch and calls :func:`plot_current`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .tidal import iso_utc, parse_utc


def sample_current(field, epoch_unix: float, t0_s: float, hours: float, north: float,
                   east: float, depth: float, step_s: float = 300.0):
    """(t_s, vn, ve, vd) arrays at one point; t_s relative to the epoch."""
    ts = np.arange(t0_s, t0_s + hours * 3600.0 + 0.5 * step_s, step_s)
    v = np.array([field.velocity_ned(float(t), north, east, depth) for t in ts])
    return ts, v[:, 0], v[:, 1], v[:, 2]


def plot_current(field, frame, epoch_utc, out_png, *, at_latlon=None, start_utc=None,
                 days: float = 1.0, depth_m: float = 0.0, max_depth_m: float = 100.0,
                 title: str = ""):
    """Speed and direction (toward, deg true) vs time at ``at_latlon`` and ``depth_m``, and
    the north/east profile over depth at the start time. Returns the PNG path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epoch = parse_utc(epoch_utc)
    t0 = (parse_utc(start_utc) - epoch) if start_utc is not None else 0.0
    if at_latlon is None:
        n, e = 0.0, 0.0
    else:
        n, e = (float(x) for x in frame.to_ne(*at_latlon))
    ts, vn, ve, _ = sample_current(field, epoch, t0, days * 24.0, n, e, depth_m)
    speed = np.hypot(vn, ve)
    direction = np.degrees(np.arctan2(ve, vn)) % 360.0
    hours = (ts - t0) / 3600.0
    depths = np.linspace(0.0, max_depth_m, 101)
    prof = np.array([field.velocity_ned(t0, n, e, float(d)) for d in depths])
    fig = plt.figure(figsize=(11, 6))
    ax1 = fig.add_subplot(2, 3, (1, 2))
    ax2 = fig.add_subplot(2, 3, (4, 5), sharex=ax1)
    ax3 = fig.add_subplot(1, 3, 3)
    ax1.plot(hours, speed)
    ax1.set_ylabel("speed (m/s)")
    ax1.set_title(title or f"current at {depth_m:g} m from {iso_utc(epoch + t0)}")
    ax2.plot(hours, direction, ".", ms=2)
    ax2.set_ylim(0, 360)
    ax2.set_yticks(range(0, 361, 90))
    ax2.set_ylabel("toward (deg true)")
    ax2.set_xlabel("hours")
    ax3.plot(prof[:, 0], depths, label="north")
    ax3.plot(prof[:, 1], depths, label="east")
    ax3.plot(-prof[:, 2], depths, label="up")
    ax3.invert_yaxis()
    ax3.set_xlabel("m/s")
    ax3.set_ylabel("depth (m)")
    ax3.set_title("profile at start")
    ax3.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out_png)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


__all__ = ["plot_current", "sample_current"]
