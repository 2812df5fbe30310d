"""Range-sensor and tile benchmarks (issue 3).

  python benchmarks/range_sensors.py ping     cost per ping: altimeter and DVL ray-cast and
                                             rendered, 128-beam multibeam (rendered)
  python benchmarks/range_sensors.py flight   10 km across 1500 m tiles: continuity, swaps, RSS
  python benchmarks/range_sensors.py mission  24 h yo mission in 1000 m water, altimeter at 4 s
  python benchmarks/range_sensors.py mission_plant   the same with the 6-DOF plant (with/without),
                                             the open-loop yo scenario's vehicle
  --json prints one JSON object; --plot PATH (flight) saves the altitude plot.

Each case runs in its own process when called from the command line, so peak RSS is the case's.
The vehicle is a ReplayedState (kinematic), so the realtime factor of "mission" is what the
bathymetry + altimeter cost on their own; the plant adds its own cost on top.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import tempfile
import time

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from augdrake.environment.dem import DEFAULT_ORIGIN, DemConfig, LocalDem, load_dem
from augdrake.geo import LocalFrame
from augdrake.systems.bathymetry import (ReplayedState, add_bathymetry, rotation_ned_body,
                                         straight_track)
from augdrake.systems.range_sensors import AltimeterConfig, DvlConfig, Multibeam, MultibeamConfig


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def current_rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def sine_dem(n_range, e_range, res, avg, delta, wavelength):
    n = np.arange(n_range[0], n_range[1] + res / 2, res)
    e = np.arange(e_range[0], e_range[1] + res / 2, res)
    N, E = np.meshgrid(n, e, indexing="ij")
    return LocalDem(n[0], e[0], res, avg - delta * np.sin(2 * np.pi * np.hypot(N, E) / wavelength))


def rig(dem, fn, cfg, max_range=150.0, suites=(), multibeam=None, state=None, builder=None):
    """SceneGraph tiles of ``dem`` around the vehicle ``fn(t) -> state`` (or the OutputPort
    ``state`` in ``builder``), one NavigationSuite per dict of ``suites`` (its altimeter / dvl
    configs, ranging, name) and a Multibeam for a ``multibeam`` config. Returns (simulator,
    bathymetry handles, suites, multibeam system or None, install seconds)."""
    from pydrake.systems.primitives import ConstantVectorSource

    from augdrake import layouts as L
    from augdrake.systems.navigation import NavigationConfig, NavigationSuite
    b = builder or DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    frame = LocalFrame(*DEFAULT_ORIGIN)
    h = add_bathymetry(b, sg, cfg, frame, dem=dem, max_sensor_range_m=max_range)
    if state is None:
        state = b.AddSystem(ReplayedState(fn)).get_output_port()
    b.Connect(state, h.tiles.get_input_port(0))
    b.Connect(state, h.poses["glider"].get_input_port())
    built = []
    act = b.AddSystem(ConstantVectorSource(np.zeros(L.ACTUATOR_STATE_SIZE)))
    for k, kw in enumerate(suites):
        kw = dict(kw)
        name = kw.pop("name", f"v{k}")
        s = b.AddNamedSystem(f"{name}/navigation", NavigationSuite(
            NavigationConfig(), frame, grid=h.grid, name=name, **kw))
        b.Connect(sg.get_query_output_port(), s.GetInputPort("query_object"))
        b.Connect(state, s.GetInputPort("state"))
        b.Connect(act.get_output_port(), s.GetInputPort("actuator_state"))
        built.append(s)
    mb = None
    if multibeam is not None:
        mb = b.AddSystem(Multibeam(multibeam, h.grid, name="mb"))
        b.Connect(sg.get_query_output_port(), mb.GetInputPort("query_object"))
        b.Connect(state, mb.GetInputPort("state"))
    if builder is not None:
        return h, built, mb
    sim = Simulator(b.Build())
    t0 = time.perf_counter()
    h.tiles.install(sim)
    sim.Initialize()
    return sim, h, built, mb, time.perf_counter() - t0


def case_ping(args):
    """Per-ping cost on the real Woods Hole DEM (1500 m tiles, 9 m mesh), vehicle at 3 m depth
    over ~15-25 m of water: the altimeter and the DVL ray-cast (default) and rendered
    (``ranging="render"``, the path before), the multibeam rendered; plus the skipped-ping
    cost in deep water. Times in microseconds; "ping" is the sensor object's whole ping (bound,
    measure, noise), without the system's port reads."""
    frame = LocalFrame(*DEFAULT_ORIGIN)
    cfg = DemConfig(cache_dir=args.cache)
    dem = load_dem(cfg, frame)
    x = np.zeros(12)
    x[0:3] = [1500.0, -1200.0, 3.0]        # Buzzards Bay side, ~20 m deep
    x[4] = math.radians(-26)
    x[6] = 0.5
    fn = lambda t: x
    pair = dict(altimeter=AltimeterConfig(dropout=0), dvl=DvlConfig())
    sim, h, (cast, ren), mb, t_install = rig(
        dem, fn, cfg, suites=[dict(pair, ranging="raycast"), dict(pair, ranging="render")],
        multibeam=MultibeamConfig(beams=128))
    sensors = {"altimeter_raycast": cast.altimeter, "altimeter_render": ren.altimeter,
               "dvl_raycast": cast.dvl, "dvl_render": ren.dvl, "multibeam128": mb.swath}
    root = sim.get_context()
    q = cast.GetInputPort("query_object").Eval(cast.GetMyContextFromRoot(root))
    res = {"dem": "woods_hole_buzzbay_9m", "tiles_loaded": len(h.tiles.loaded_keys),
           "install_s": round(t_install, 3)}
    N = args.n
    for key, s in sensors.items():
        measure = s.measure if hasattr(s, "measure") else s.measure_ranges
        r = measure(q, x)                       # warm the render pipeline / compile the cast
        n = max(N // 5, 1) * (20 if s.ranging == "raycast" else 1)
        # Blocks of n: the machine is shared, so the fastest block is the cost and the median
        # shows the contention.
        blocks, full = [], []
        for _ in range(5):
            t = time.perf_counter()
            for _ in range(n):
                measure(q, x)
            blocks.append((time.perf_counter() - t) / n * 1e6)
            # Whole ping (bound, measure, noise).
            t = time.perf_counter()
            for k in range(n):
                s.ping(4.0 * k, x, lambda: q)
            full.append((time.perf_counter() - t) / n * 1e6)
        res[key] = {"measure_us_min": round(min(blocks), 1),
                    "measure_us_median": round(float(np.median(blocks)), 1),
                    "ping_us_min": round(min(full), 1),
                    "ping_us_median": round(float(np.median(full)), 1),
                    "valid_beams": int(np.isfinite(np.atleast_1d(r)).sum())}
    for kind in ("altimeter", "dvl"):
        res[f"{kind}_render_over_raycast"] = round(
            res[f"{kind}_render"]["measure_us_min"] / res[f"{kind}_raycast"]["measure_us_min"], 1)
    alt = cast.altimeter
    # Skipped ping: deep water proves no bottom without rendering.
    deep = sine_dem((-3000, 3000), (-3000, 3000), 50.0, 1000.0, 20.0, 800.0)
    g = type(h.grid)(deep, 1500.0, 50.0, args.cache)
    alt.grid = g
    xd = x.copy()
    xd[2] = 500.0
    t = time.perf_counter()
    for _ in range(N * 20):
        alt.measure(q, xd)
    res["altimeter_skipped_us"] = round((time.perf_counter() - t) / (N * 20) * 1e6, 2)
    res["peak_rss_mb"] = round(peak_rss_mb(), 1)
    return res


def case_flight(args):
    """10 km east at 1 m/s, 20 m depth, over the vendor sine bottom (45 +- 8 m... deepened to
    60 +- 12 m), 1500 m tiles, altimeter at 4 s and DVL at 1 s, checked at every ping against
    the merged-grid ray cast."""
    dem = sine_dem((-1000, 1000), (-1000, 11500), 10.0, 60.0, 12.0, 900.0)
    cfg = DemConfig(cache_dir=args.cache, keep_tiles=args.keep)
    speed = 1.0
    fn = straight_track([0.0, -200.0, 20.0], math.radians(90), speed, math.radians(-26))
    rss0 = peak_rss_mb()
    sim, h, (suite,), _, t_install = rig(dem, fn, cfg, max_range=100.0, suites=[dict(
        altimeter=AltimeterConfig(sigma_m=0, sigma_fraction=0, dropout=0),
        dvl=DvlConfig(sigma_mps=0))])
    alt = suite.altimeter
    T = 10_000.0 / speed
    rows = []
    n_loaded, n_cached = [], []
    rss_by_km = {}
    t0 = time.perf_counter()
    t = 0.0
    while t < T:
        t = min(t + 4.0, T)
        sim.AdvanceTo(t + 1e-6)
        c = sim.get_context()
        x = fn(4.0 * math.floor((t + 1e-6) / 4.0))
        ctx = suite.GetMyContextFromRoot(c)
        a = suite.GetOutputPort("altitude_m").Eval(ctx)[0]
        da = suite.GetOutputPort("dvl_altitude_m").Eval(ctx)[0]
        rows.append((x[1], a, da))
        n_loaded.append(len(h.tiles.loaded_keys))
        n_cached.append(len(h.manager.cache))
        km = int(x[1] // 1000)
        if km not in rss_by_km:
            rss_by_km[km] = round(current_rss_mb(), 1)
    wall = time.perf_counter() - t0
    rows = np.array(rows)
    # Reference ranges from the merged grid (independent of tiles and rendering).
    ref = []
    for e in rows[:, 0]:
        x = fn((e + 200.0) / speed)
        R = rotation_ned_body(*x[3:6])
        ref.append(np.nanmin(dem.raycast(x[:3], (R @ alt.beams.dirs_b.T).T, 100.0)))
    ref = np.array(ref)
    err = np.abs(rows[:, 1] - ref)
    loads = sum(len(l) for _, l, _ in h.tiles.swap_log)
    evicts = sum(len(e) for _, _, e in h.tiles.swap_log)
    res = {"distance_m": 10_000, "pings": len(rows), "altimeter_valid": int(np.isfinite(rows[:, 1]).sum()),
           "dvl_valid": int(np.isfinite(rows[:, 2]).sum()),
           "max_altimeter_error_m": float(np.nanmax(err)),
           "max_error_over_tolerance": float(np.nanmax(err / (0.005 * ref + 0.1))),
           "max_ping_to_ping_jump_m": float(np.nanmax(np.abs(np.diff(rows[:, 1])))),
           "chunk_registrations": loads, "chunk_removals": evicts,
           "max_chunks_registered": max(n_loaded), "tile_cache_evictions": h.manager.evictions,
           "max_tiles_cached": max(n_cached),
           "keep_tiles": args.keep, "wall_s": round(wall, 2), "install_s": round(t_install, 2),
           "realtime_factor": round(T / wall, 1), "peak_rss_mb": round(peak_rss_mb(), 1),
           "rss_before_diagram_mb": round(rss0, 1), "current_rss_mb_by_km": rss_by_km}
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
        ax[0].plot(rows[:, 0] / 1000, rows[:, 1], ".", ms=2, label="altimeter (ray cast on the meshes)")
        ax[0].plot(rows[:, 0] / 1000, ref, "-", lw=0.8, label="grid ray cast")
        ax[0].plot(rows[:, 0] / 1000, rows[:, 2], ",", label="DVL altitude")
        for k in range(0, 8):
            ax[0].axvline(k * 1.5, color="0.8", lw=0.5)
            ax[1].axvline(k * 1.5, color="0.8", lw=0.5)
        ax[0].set_ylabel("range (m)")
        ax[0].legend(fontsize=7)
        ax[1].plot(rows[:, 0] / 1000, rows[:, 1] - ref, ".", ms=2)
        ax[1].set_ylabel("altimeter - ref (m)")
        ax[1].set_xlabel("east (km); grey lines = tile edges")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
    return res


def case_mission(args):
    """24 h of 0-950 m yos (0.2 m/s vertical, 0.35 m/s horizontal) over a 1000 +- 20 m bottom,
    altimeter every 4 s (in range only near the bottom of each yo)."""
    dem = sine_dem((-2000, 2000), (-1000, 32000), 50.0, 1000.0, 20.0, 2000.0)
    cfg = DemConfig(cache_dir=args.cache)
    w, top, bottom, vh = 0.2, 2.0, 950.0, 0.35
    period = 2 * (bottom - top) / w

    def fn(t):
        ph = (t % period) / period
        z = top + (bottom - top) * (2 * ph if ph < 0.5 else 2 - 2 * ph)
        x = np.zeros(12)
        x[0:3] = [0.0, vh * t, z]
        x[4] = math.radians(-26 if ph < 0.5 else 26)
        x[5] = math.radians(90)
        x[6] = 0.4
        return x

    sim, h, (suite,), _, t_install = rig(dem, fn, cfg, max_range=100.0,
                                         suites=[dict(altimeter=AltimeterConfig(period_s=4.0))])
    alt = suite.altimeter
    T = args.hours * 3600.0
    t0 = time.perf_counter()
    sim.AdvanceTo(T)
    wall = time.perf_counter() - t0
    return {"sim_hours": args.hours, "wall_s": round(wall, 2), "realtime_factor": round(T / wall),
            "pings": alt.renders + alt.skips, "measured": alt.renders, "skipped": alt.skips,
            "chunk_registrations": h.manager.loads, "install_s": round(t_install, 2),
            "peak_rss_mb": round(peak_rss_mb(), 1)}


def case_mission_plant(args):
    """The same 24 h / 1000 m / altimeter-at-4 s mission with the real 6-DOF plant (verification
    vehicle, open-loop yo 5-950 m, missions/yo_open_loop.yaml's simulator settings), run with and
    without the bathymetry + altimeter, so the sensor's share of the cost is visible."""
    from augdrake.diagrams.glider import add_glider
    from augdrake.diagrams.mission import add_yo_controller
    from augdrake.scenario import MISSIONS_DIR, load_scenario
    from augdrake.simconfig import make_simulator, simulator_config_from_dict

    # the open-loop yo scenario (the default one flies a Slocum mission)
    sc = load_scenario(MISSIONS_DIR / "yo_open_loop.yaml")
    entry = sc.vehicles[0]
    yo = entry.mission.yo
    yo.dive_to_m, yo.climb_to_m = 950.0, 5.0
    dem = sine_dem((-20000, 20000), (-20000, 20000), 100.0, 1000.0, 20.0, 2000.0)
    out = {"sim_hours": args.hours}
    for with_alt in (False, True):
        b = DiagramBuilder()
        from pydrake.systems.primitives import ConstantVectorSource
        cur = b.AddSystem(ConstantVectorSource([0.0, 0.0, 0.0]))
        g = add_glider(b, sc.vehicle_params(entry), "glider", current=cur.get_output_port())
        add_yo_controller(b, g, yo)
        alt = None
        if with_alt:
            h, (suite,), _ = rig(dem, None, DemConfig(cache_dir=args.cache), max_range=100.0,
                                 suites=[dict(altimeter=AltimeterConfig(period_s=4.0))],
                                 state=g.state, builder=b)
            alt = suite.altimeter
        sim = make_simulator(b.Build(), simulator_config_from_dict(dict(sc.simulator)))
        x0 = np.zeros(12)
        x0[2] = 0.5
        g.set_initial_state(sim.get_mutable_context(), x0)
        if with_alt:
            h.tiles.install(sim)
        sim.Initialize()
        t0 = time.perf_counter()
        sim.AdvanceTo(args.hours * 3600.0)
        wall = time.perf_counter() - t0
        key = "with_altimeter" if with_alt else "plant_only"
        x = g.state_at(sim.get_context())
        out[key] = {"wall_s": round(wall, 2), "realtime_factor": round(args.hours * 3600 / wall),
                    "steps": sim.get_num_steps_taken(), "final_depth_m": round(float(x[2]), 1),
                    "east_m": round(float(x[1]), 0)}
        if alt is not None:
            out[key].update(measured=alt.renders, skipped=alt.skips,
                            chunk_registrations=h.manager.loads)
    out["peak_rss_mb"] = round(peak_rss_mb(), 1)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case", choices=["ping", "flight", "mission", "mission_plant"])
    p.add_argument("--json", action="store_true")
    p.add_argument("--n", type=int, default=200, help="pings per sensor (ping case)")
    p.add_argument("--keep", type=int, default=16, help="keep_tiles (flight case)")
    p.add_argument("--hours", type=float, default=24.0)
    p.add_argument("--plot", default=None)
    p.add_argument("--cache", default=None, help="tile cache dir (default: a temporary one)")
    args = p.parse_args(argv)
    tmp = None
    if args.cache is None:
        tmp = tempfile.TemporaryDirectory()
        args.cache = tmp.name
    res = {"ping": case_ping, "flight": case_flight, "mission": case_mission,
           "mission_plant": case_mission_plant}[args.case](args)
    res["case"] = args.case
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:28s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
