"""Matplotlib figures written as PNG (headless: the Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


def _figure(figsize) -> Figure:
    """A figure on its own Agg canvas. Not pyplot's: its figure manager and the garbage
    collection ``plt.close`` runs cost ~35 ms a figure (measured), for the same pixels."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path):
    """Lay the figure out (tight_layout) and write it."""
    fig.tight_layout()
    # tight_layout leaves a placeholder layout engine behind, and with any engine set savefig
    # draws the whole figure once more (without rendering) before the real draw: ~40 % of a
    # figure's time (measured) for the same pixels. No engine: the one draw that renders.
    fig.set_layout_engine(None)
    fig.savefig(path, dpi=110)


def verification_case_figure(case_id, t, x, summary, reference, path: Path):
    fig = _figure((7, 8))
    axes = fig.subplots(3, 1, sharex=True)
    pitch = np.degrees(x[:, 4])
    axes[0].plot(t, pitch, label="augdrake")
    axes[0].set_ylabel("pitch (deg, + nose up)")
    axes[1].plot(t, x[:, 0])
    axes[1].set_ylabel("x north (m)")
    axes[2].plot(t, x[:, 2])
    axes[2].set_ylabel("z depth (m, + down)")
    axes[2].invert_yaxis()
    axes[2].set_xlabel("time (s)")
    for ax, key in ((axes[1], "x_60_m"), (axes[2], "z_60_m")):
        ax.plot([t[-1]], [reference[key]], "rx", ms=10, label="reference (spec Table 1)")
        ax.legend(loc="best")
    if "pitch_60_deg" in reference and case_id != "6":
        axes[0].plot([t[-1]], [reference["pitch_60_deg"]], "rx", ms=10)
        axes[0].plot([summary["pitch_peak_time_s"]], [reference["pitch_peak_deg"]], "r+", ms=12)
    axes[0].set_title(f"Verification case {case_id}")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    _save(fig, path)


def depth_profile_figure(t, depth, path: Path, *, title="", seafloor=None, extra=None):
    """Depth-time profile (and optional actuator/pitch panels from ``extra``: name -> series)."""
    n = 1 + len(extra or {})
    fig = _figure((9, 2.6 * n + 1))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    axes = axes[:, 0]
    th = np.asarray(t) / 60.0
    axes[0].plot(th, depth, lw=1.2, label="depth")
    if seafloor is not None:
        axes[0].plot(th, seafloor, color="saddlebrown", lw=1, label="seafloor")
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth (m)")
    axes[0].legend(loc="best")
    axes[0].set_title(title)
    for ax, (name, series) in zip(axes[1:], (extra or {}).items()):
        ax.plot(th, series, lw=1)
        ax.set_ylabel(name)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (min)")
    _save(fig, path)


def track_figure(tracks: dict, path: Path, *, dem=None, waypoints=None, title="",
                 currents=None):
    """Tracks (north/east) over the bathymetry map with waypoints; ``currents``: optional
    (north, east, v_north, v_east) arrays of the current met along the tracks (arrows)."""
    fig = _figure((8, 7))
    ax = fig.subplots()
    if dem is not None:
        pad = 300.0
        n_all = np.concatenate([d["north"] for d in tracks.values()])
        e_all = np.concatenate([d["east"] for d in tracks.values()])
        for pts in (waypoints or {}).values():
            if pts:
                n_all = np.r_[n_all, [p[0] for p in pts]]
                e_all = np.r_[e_all, [p[1] for p in pts]]
        n0, n1 = n_all.min() - pad, n_all.max() + pad
        e0, e1 = e_all.min() - pad, e_all.max() + pad
        N, E = dem.north, dem.east
        i = (N >= n0) & (N <= n1)
        j = (E >= e0) & (E <= e1)
        if i.any() and j.any():
            depth = dem.depth[np.ix_(i, j)]
            land = np.ma.masked_where(~(depth <= 0), np.ones_like(depth))
            water = np.ma.masked_where(~(depth > 0), depth)
            if land.count():
                ax.pcolormesh(E[j], N[i], land, cmap="copper_r", vmin=0, vmax=3,
                              shading="auto")
            im = ax.pcolormesh(E[j], N[i], water, cmap="Blues", shading="auto")
            fig.colorbar(im, ax=ax, label="water depth (m); land brown")
            finite = np.isfinite(depth)
            if finite.sum() > 4 and np.nanmax(depth) > np.nanmin(depth):
                ax.contour(E[j], N[i], depth, levels=8, colors="k", linewidths=0.4, alpha=0.5)
    for k, (name, d) in enumerate(tracks.items()):
        ax.plot(d["east"], d["north"], lw=1.2, label=name)
        # the start and end markers in the legend once, in words
        ax.plot(d["east"][0], d["north"][0], "o", color="green", ms=6,
                label="start" if k == 0 else None)
        ax.plot(d["east"][-1], d["north"][-1], "s", color="red", ms=6,
                label="end" if k == 0 else None)
    for name, pts in (waypoints or {}).items():
        if pts:
            ax.plot([p[1] for p in pts], [p[0] for p in pts], "k^--", ms=8, lw=0.8,
                    label=f"{name} waypoints")
    if currents is not None and len(currents[0]):
        n, e, vn, ve = currents
        q = ax.quiver(e, n, ve, vn, color="crimson", alpha=0.8, width=0.004,
                      scale_units="inches", scale=0.5)
        ax.quiverkey(q, 0.12, 0.04, 0.25, "current 0.25 m/s", labelpos="E",
                     coordinates="axes", fontproperties={"size": 8})
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal")
    # Below the map, never over the track. loc="best" scores every position against every
    # artist's paths, the depth contours' too: ~2 s of a one-minute `simulate` (measured).
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=4, fontsize=8)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def soundings_figure(d: dict, path: Path, *, residual=None, title="", max_points: int = 200_000):
    """Multibeam soundings (``augdrake.io.sensor_logs`` columns): the map coloured by depth,
    and with ``residual`` (sounding depth minus the DEM's, per sounding) its histogram: the
    survey's error."""
    n, e, z = d["north"], d["east"], d["depth"]
    step = max(1, len(n) // max_points)
    fig = _figure((12 if residual is not None else 7, 5.5))
    axes = fig.subplots(1, 2 if residual is not None else 1)
    axes = np.atleast_1d(axes)
    ax = axes[0]
    sc = ax.scatter(e[::step], n[::step], c=z[::step], s=0.5, cmap="viridis_r")
    fig.colorbar(sc, ax=ax, label="sounding depth (m)")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal")
    ax.set_title(f"{title}: {len(n):,} soundings")
    ax.grid(True, alpha=0.3)
    if residual is not None:
        res = residual[np.isfinite(residual)]
        ax = axes[1]
        if len(res):
            ax.hist(res, bins=100, color="steelblue")
            ax.set_title(f"depth - DEM: mean {np.mean(res):+.3f} m, std {np.std(res):.3f} m")
        ax.set_xlabel("sounding depth - DEM depth (m)")
        ax.set_ylabel("soundings")
        ax.grid(True, alpha=0.3)
    _save(fig, path)
