"""Run a scenario: simulate, log as it goes, and summarize."""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.framework import EventStatus

from .errors import InputError, stop_reason
from .io.trajectory import TrajectoryWriter, read_trajectory_csv, write_trajectory_netcdf
from .scenario import Scenario
from .sensors import U_BEARING, U_DEPTH, U_EAST, U_NORTH, U_RANGE, U_VALID
from .simconfig import make_simulator, scenario_simulator_config


@dataclass
class RunResult:
    summary: dict
    out_dir: Path
    files: list[Path] = field(default_factory=list)


class _StopRequest:
    """Ctrl-C / SIGTERM during a run: ask the simulator to stop at the end of the step."""

    def __init__(self):
        self.requested = False
        self._old = {}

    def _handler(self, signum, frame):
        if self.requested:  # a second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        import signal
        import threading
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        import signal
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


class _Progress:
    def __init__(self, duration, enabled, every_s=2.0):
        self.duration, self.enabled, self.every = duration, enabled, every_s
        self.t0 = time.perf_counter()
        self.last = self.t0

    def update(self, t_sim, force=False):
        now = time.perf_counter()
        if not self.enabled or (now - self.last < self.every and not force):
            return
        self.last = now
        wall = now - self.t0
        rtf = t_sim / wall if wall > 0 else float("inf")
        eta = (self.duration - t_sim) / rtf if rtf > 0 else float("nan")
        frac = t_sim / self.duration
        bar = "#" * int(30 * frac)
        print(f"\r[{bar:<30}] {t_sim / 3600:7.2f} h / {self.duration / 3600:.2f} h  "
              f"{rtf:9.0f}x real time  ETA {eta:5.0f} s", end="", file=sys.stderr, flush=True)


def run_scenario(scenario: Scenario, out_dir: Path | str = "augdrake-out",
                 duration_s: float | None = None, progress: bool | None = None,
                 plots: bool | None = None, on_sample=None, *, meshcat: bool = False,
                 record_html: Path | str | None = None,
                 realtime: float | None = None, backseat: dict | None = None) -> RunResult:
    """Build the scenario's diagram, simulate, and write outputs as the run goes.

    Per vehicle: ``<name>_trajectory.csv`` (flushed every few seconds), ``<name>/`` with the
    Slocum dba and behavior logs for mission vehicles, and at the end ``<name>_trajectory.nc``,
    PNG figures and ``summary.json``. Ctrl-C stops cleanly and keeps everything written.
    ``on_sample(t)`` is called after each logged row. ``meshcat``: live 3-D view (published
    every 0.5 s of wall time); ``record_html``: write the run as a self-contained Meshcat HTML
    animation; ``realtime``: pace the run at this multiple of real time. ``backseat``: keyword
    arguments of ``augdrake.backseat.attach_backseat`` (``vehicle``, ``transport``,
    ``lockstep``, ``timeout_s``, ``link``, ``extctl_ini``): an extctl link a real backseat
    program talks to while the mission runs."""
    from augdrake.diagrams.mission import build_mission_diagram

    duration = float(duration_s if duration_s is not None else scenario.duration_s)
    if not (math.isfinite(duration) and duration > 0.0):
        raise InputError(f"the run's duration must be a finite number of seconds > 0, got "
                         f"{duration:g}", field="duration_s")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    diagram, mh = build_mission_diagram(scenario, log_dir=out,
                                        sensor_logs=scenario.outputs.sensor_logs,
                                        duration_s=duration)
    frame = mh.frame
    handles = mh.vehicles
    sim_cfg = scenario_simulator_config(
        scenario, [h.glider.params.model for h in handles.values()],
        [h.glider.params for h in handles.values()])
    sim = make_simulator(diagram, sim_cfg)
    root = sim.get_mutable_context()

    writers, ctxs = {}, {}
    for name, h in handles.items():
        writers[name] = TrajectoryWriter(out / f"{name}_trajectory.csv", latlon=frame.to_latlon)
        g = h.glider
        ctxs[name] = (g.plant.GetMyContextFromRoot(root), g.servos.GetMyContextFromRoot(root),
                      g.thruster.GetMyContextFromRoot(root))
    surface_logs = {name: _SurfaceLog(out / f"{name}_trajectory.csv", sh, root, frame)
                     for name, sh in mh.surface_vehicles.items()}
    period = scenario.outputs.sample_period_s
    next_log = [0.0]
    prog = _Progress(duration, sys.stderr.isatty() if progress is None else progress)

    def log_all(t):
        for name, h in handles.items():
            g = h.glider
            cp, cs, ct = ctxs[name]
            x = g.state.Eval(cp)
            vned = g.velocity_ned.Eval(cp)
            writers[name].write((   # lat/lon: filled from north/east when the writer flushes
                t, x[0], x[1], x[2], 0.0, 0.0, math.degrees(x[3]),
                math.degrees(x[4]), math.degrees(x[5]) % 360.0, x[6], x[7], x[8], -vned[2],
                g.speed_through_water_m_s.Eval(cp)[0],
                math.degrees(g.angle_of_attack_rad.Eval(cp)[0]),
                g.battery_position_m.Eval(cs)[0], g.ballast_volume_m3.Eval(cs)[0],
                g.fin_angle_rad.Eval(cs)[0], g.thrust_n.Eval(ct)[0],
                g.electrical_power_w.Eval(ct)[0]))
        for slog in surface_logs.values():
            slog.write(t)

    stop = _StopRequest()

    succeeded = EventStatus.Succeeded()     # called after every step: no new object each time
    show = prog.update if prog.enabled else None

    def monitor(context):
        t = context.get_time()
        if t >= next_log[0]:
            log_all(t)
            next_log[0] = t + period
            if on_sample is not None:   # e.g. benchmarks/run.py: memory over simulated time
                on_sample(t)
        if show is not None:
            show(t)
        if stop.requested:
            # End the run between steps, so nothing unwinds through Drake mid-step.
            return EventStatus.ReachedTermination(diagram, "interrupted by the user")
        return succeeded

    view = None
    if meshcat or record_html:
        from augdrake.diagrams.visualization import add_meshcat_view, start_meshcat
        view = add_meshcat_view(mh, start_meshcat(None if meshcat else 0),
                                record=record_html is not None)
        if meshcat:
            print(f"Meshcat: {view.meshcat.web_url()}", file=sys.stderr)
        monitor = view.wrap(monitor)
    if realtime:
        sim.set_target_realtime_rate(float(realtime))
    mh.install(sim, monitor)
    endpoint = None
    if backseat:
        from .backseat import attach_backseat
        opts = dict(backseat)
        vname = opts.pop("vehicle", None) or next(
            (n for n, h in handles.items() if h.kind == "slocum"), None)
        if vname not in handles:
            raise InputError(f"no Slocum vehicle {vname!r} for the backseat", field="backseat")
        endpoint = attach_backseat(sim, mh, vname, opts.pop("transport", "pty"), **opts)
        print(f"backseat link for {vname}: {endpoint.address}", file=sys.stderr, flush=True)
    wall0 = time.perf_counter()
    error = None

    def close_logs():
        for w in list(writers.values()) + list(surface_logs.values()):
            w.close()
        for h in handles.values():
            if h.kind == "slocum":
                h.controller.close_log()
            for log in h.sensor_logs.values():
                log.close()

    with stop:
        try:
            sim.Initialize()
            sim.AdvanceTo(duration)
        except KeyboardInterrupt:
            stop.requested = True
        except (RuntimeError, InputError) as e:
            # The plant's Euler singularity, data the run has left (a current model's grid, a
            # profile's deepest row): a stop with its reason, and what was flown kept.
            error = stop_reason(e)
        except BaseException:
            close_logs()        # an unexpected failure still leaves every row written so far
            raise
        finally:
            if endpoint is not None:
                endpoint.close()
    interrupted = stop.requested
    wall = time.perf_counter() - wall0
    t_end = root.get_time()
    if not interrupted and error is None:
        log_all(t_end)
    prog.update(t_end, force=True)
    if prog.enabled:
        print(file=sys.stderr)
    close_logs()

    files = []
    vehicles = {}
    sensor_data = {}        # vehicle -> kind -> the ping log read back (summary and plots)
    for name, h in handles.items():
        csv_path = writers[name].path
        files.append(csv_path)
        d = read_trajectory_csv(csv_path)
        v = dict(
            model=h.glider.params.model, mission=h.kind,
            distance_m=float(np.sum(np.hypot(np.diff(d["north"]), np.diff(d["east"])))),
            max_depth_m=float(np.max(d["depth"])),
            final_north_m=float(d["north"][-1]), final_east_m=float(d["east"][-1]),
            final_depth_m=float(d["depth"][-1]),
            thruster_energy_wh=float(np.trapezoid(d["thruster_power"], d["time"]) / 3600.0)
            if len(d["time"]) > 1 else 0.0,
            mean_speed_through_water_m_s=float(np.mean(d["speed_through_water"])))
        v.update(_mission_summary(h, root))
        v.update(_seafloor_summary(h, mh, csv_path))
        vehicles[name] = v
        if scenario.outputs.netcdf:
            nc = out / f"{name}_trajectory.nc"
            attrs = dict(origin_lat=scenario.origin.lat_deg, origin_lon=scenario.origin.lon_deg)
            made = _derived(v, "netcdf_error", "no trajectory NetCDF",
                            lambda: write_trajectory_netcdf(
                                csv_path, nc, vehicle=name, scenario=scenario.name,
                                start_utc=scenario.start_utc, attrs=attrs))
            if made is not _FAILED:
                files.append(nc)
            if h.log_dir is not None:
                # The OG1.0 file of what the glider recorded (its dba), for glider tools
                from .io.og1 import dba_to_og1
                for dba in sorted(Path(h.log_dir).glob("*.dba")):
                    og1 = _derived(v, "og1_error", "no OG1 file", lambda: dba_to_og1(
                        dba, platform_name=name, attrs=dict(scenario=scenario.name)))
                    if og1 is not _FAILED:
                        files.append(og1)
        if h.log_dir is not None:     # the dba, behavior and ping logs (the OG1 file is listed)
            files.extend(p for p in sorted(h.log_dir.glob("*"))
                         if p.is_file() and p not in files)
        else:
            files.extend(log.path for log in h.sensor_logs.values())
        sensor_data[name] = {kind: read_trajectory_csv(log.path)
                             for kind, log in h.sensor_logs.items()}
        v.update(_sensor_summary(h, mh, sensor_data[name]))
    for name, slog in surface_logs.items():
        files.append(slog.path)
        vehicles[name] = slog.summary()
    run_errors = {}
    if view is not None:
        html = _derived(run_errors, "recording_error", "no Meshcat recording",
                        lambda: view.finish(root, record_html))
        if html and html is not _FAILED:
            files.append(Path(html))
    if (scenario.outputs.plots if plots is None else plots):
        pngs = _derived(run_errors, "plots_error", "no plots",
                        lambda: _plots(scenario, mh, out, sensor_data))
        if pngs is not _FAILED:
            files.extend(pngs)
    if endpoint is not None:
        st = endpoint.stats
        vehicles_bs = {k: getattr(st, k) for k in ("cycles", "timeouts", "connects")
                       if hasattr(st, k)}
        vehicles.setdefault("_backseat", {}).update(vehicles_bs)
    summary = dict(scenario=scenario.name, seed=scenario.seed,
                   integration_scheme=sim_cfg.integration_scheme, simulated_s=t_end, wall_s=wall,
                   realtime_factor=t_end / wall if wall > 0 else float("inf"),
                   steps=sim.get_num_steps_taken(),
                   derivative_evaluations=sim.get_integrator().get_num_derivative_evaluations(),
                   interrupted=interrupted, error=error,
                   vehicles=vehicles, **run_errors)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    files.append(out / "summary.json")
    return RunResult(summary, out, files)


_FAILED = object()


def _derived(record: dict, key: str, what: str, make):
    """Make a derived output (NetCDF, OG1, plots) after the run. Its logs are already on disk
    and the summary is still to be written, so a failure here (a bad dba, a full disk, a path
    that is a directory) is a warning and ``record[key]``, never a lost run."""
    try:
        return make()
    except InputError as e:
        msg = e.one_line()
    except Exception as e:  # noqa: BLE001 - any failure of a derived file
        msg = f"{type(e).__name__}: {e}".splitlines()[0]
    record[key] = msg
    print(f"warning: {what}: {msg}", file=sys.stderr)
    return _FAILED


class _SurfaceLog:
    """An ASV's track and its USBL fixes of each tracked glider, written as the run goes."""

    def __init__(self, path: Path, sh, root, frame):
        self.sh = sh
        self.ctx = sh.ports.system.GetMyContextFromRoot(root)
        self.usbl = {g: (u, u.system.GetMyContextFromRoot(root)) for g, u in sh.usbl.items()}
        cols = ["time", "north", "east", "latitude", "longitude", "heading", "speed"]
        for g in self.usbl:
            cols += [f"{g}_usbl_valid", f"{g}_usbl_range_m", f"{g}_usbl_bearing_deg",
                     f"{g}_usbl_depth_m", f"{g}_usbl_north_m", f"{g}_usbl_east_m"]
        self._writer = TrajectoryWriter(path, cols, latlon=frame.to_latlon)
        self.path = self._writer.path
        self.rows = []

    def write(self, t):
        x = self.sh.ports.state.Eval(self.ctx)
        # lat/lon: filled from north/east when the writer flushes
        row = [t, x[0], x[1], 0.0, 0.0, math.degrees(x[5]) % 360.0,
               math.hypot(x[6], x[7])]
        for g, (u, uctx) in self.usbl.items():
            m = u.usbl.Eval(uctx)
            row += [m[U_VALID], m[U_RANGE], math.degrees(m[U_BEARING]), m[U_DEPTH],
                    m[U_NORTH], m[U_EAST]]
        self._writer.write(row)
        self.rows.append(row[:3])

    def close(self):
        self._writer.close()

    def summary(self) -> dict:
        r = np.array(self.rows) if self.rows else np.zeros((1, 3))
        return dict(model="surface_vehicle", mission=self.sh.ports.cfg.mode,
                    distance_m=float(np.sum(np.hypot(np.diff(r[:, 1]), np.diff(r[:, 2])))),
                    final_north_m=float(r[-1, 1]), final_east_m=float(r[-1, 2]),
                    usbl_targets=list(self.usbl))


def _sensor_summary(h, mh, data: dict) -> dict:
    """Per range-sensor log (``data``: kind -> the log read back): pings, and how the
    measurements compare with the truth (DVL bottom track against the true velocity over
    ground, multibeam soundings against the DEM; the soundings get a ``residual_m`` column)."""
    out = {}
    for kind, log in h.sensor_logs.items():
        d = data[kind]
        if kind == "altimeter":
            ok = d["altitude_valid"] > 0.5
            out["altimeter"] = dict(pings=log.pings, valid=int(ok.sum()))
        elif kind == "dvl":
            bt = d["mode"] == 1.0
            s = dict(pings=log.pings, bottom_track=int(bt.sum()),
                     water_track=int((d["mode"] == 2.0).sum()))
            if bt.any():
                err = np.stack([d[f"v{a}_m_s"][bt] - d[f"true_{b}_m_s"][bt]
                                for a, b in (("x", "u"), ("y", "v"), ("z", "w"))])
                s["bottom_track_rms_error_m_s"] = [float(v) for v in
                                                   np.sqrt(np.mean(err ** 2, axis=1))]
            out["dvl"] = s
        elif kind == "multibeam":
            s = dict(pings=log.pings, soundings=int(len(d["time"])))
            dem = mh.bathymetry.dem if mh.bathymetry is not None else None
            if dem is not None and len(d["time"]):
                d["residual_m"] = d["depth"] - dem.depth_at(d["north"], d["east"])
                res = d["residual_m"][np.isfinite(d["residual_m"])]
                if len(res):
                    s.update(depth_minus_dem_mean_m=float(np.mean(res)),
                             depth_minus_dem_std_m=float(np.std(res)),
                             depth_minus_dem_p95_abs_m=float(np.percentile(np.abs(res), 95)))
            out["multibeam"] = s
    return {"sensors": out} if out else {}


# A logged row counts as on the seafloor when the hull's lowest point is within this of the
# bottom: a glider resting on it presses in ~1 mm (6-DOF) to ~2 cm (kinematic constraint).
SEAFLOOR_CONTACT_TOLERANCE_M = 0.03


def _seafloor_summary(h, mh, csv_path) -> dict:
    """Seafloor contacts along the logged track (``csv_path``, with a DEM or flat bottom):
    ``seafloor_contacts`` (times the hull came down onto the bottom), ``seconds_on_seafloor``
    and ``min_bottom_clearance_m`` (hull's lowest point to the bottom; < 0 pressed in)."""
    if mh.bathymetry is None:
        return {}
    d = read_trajectory_csv(csv_path)
    if len(d["time"]) == 0:
        return {}
    bottom = mh.bathymetry.dem.depth_at(d["north"], d["east"])
    clearance = bottom - d["depth"] - h.glider.params.hull.radius_m
    known = np.isfinite(clearance)
    on = known & (clearance <= SEAFLOOR_CONTACT_TOLERANCE_M)
    starts = int(on[0]) + int(np.count_nonzero(on[1:] & ~on[:-1]))
    dt = np.diff(d["time"], append=d["time"][-1])
    return dict(seafloor_contacts=starts, seconds_on_seafloor=float(np.sum(dt[on])),
                min_bottom_clearance_m=float(np.min(clearance[known])) if known.any()
                else None)


def _mission_summary(h, root) -> dict:
    ctx = h.controller.GetMyContextFromRoot(root)
    if h.kind == "yo":
        mode = h.controller.GetOutputPort("mode").Eval(ctx)
        return dict(inflections=int(mode[1]), dives=(int(mode[1]) + 1) // 2)
    eng = h.controller.engine(ctx)
    out = dict(mission_status=eng.status, mission_result=eng.result,
               abort_code=eng.abort_code,
               inflections=int(eng.s.get("m_tot_num_inflections", 0)))
    log = sorted(h.log_dir.glob("*.log")) if h.log_dir is not None else []
    if log:
        lines = log[0].read_text().splitlines()
        out["waypoints_reached"] = sum("reached waypoint" in ln for ln in lines)
        out["surfacings"] = sum("STATE" not in ln and "surface" in ln and "active" in ln
                                for ln in lines)
        out["aborts"] = sum("abort" in ln.lower() for ln in lines if "ABORT" in ln)
    return out


def _currents_along(scenario, mh, tracks, arrows_per_track: int = 12):
    """The current each vehicle met, sampled along its track, for the track plot."""
    from .environment.currents import make_current_source
    from .scenario import start_time
    env = scenario.environment
    if env.current is None:
        if not any(env.current_ned_m_s or ()):
            return None
        vn0, ve0 = env.current_ned_m_s[0], env.current_ned_m_s[1]
        field = None
    else:
        field = make_current_source(env.current, mh.frame, start_time(scenario.start_utc))
    rows = []
    for d in tracks.values():
        idx = np.linspace(0, len(d["time"]) - 1, arrows_per_track).astype(int)
        for i in idx:
            n, e = d["north"][i], d["east"][i]
            z = d["depth"][i] if "depth" in d else 0.0
            if field is None:
                rows.append((n, e, vn0, ve0))
            else:
                v = field.velocity_ned(d["time"][i], n, e, z)
                rows.append((n, e, v[0], v[1]))
    r = np.array(rows)
    return r[:, 0], r[:, 1], r[:, 2], r[:, 3]


def _plots(scenario, mh, out: Path, sensor_data: dict) -> list[Path]:
    from .io.plots import depth_profile_figure, track_figure
    files = []
    tracks = {}
    for name, h in mh.vehicles.items():
        d = read_trajectory_csv(out / f"{name}_trajectory.csv")
        if len(d["time"]) < 2:
            continue
        tracks[name] = d
        seafloor = None
        if mh.bathymetry is not None:
            seafloor = mh.bathymetry.dem.depth_at(d["north"], d["east"])
        png = out / f"{name}_depth.png"
        depth_profile_figure(d["time"], d["depth"], png, title=f"{scenario.name}: {name}",
                             seafloor=seafloor,
                             extra={"pitch (deg)": d["pitch"],
                                    "battery (mm)": 1e3 * d["battery_position"],
                                    "ballast V_b (cc)": 1e6 * d["ballast_volume"],
                                    "fin (deg)": np.degrees(d["fin_angle"])})
        files.append(png)
        s = sensor_data.get(name, {}).get("multibeam")
        if s is not None and len(s["time"]):
            from .io.plots import soundings_figure
            png = out / f"{name}_soundings.png"
            soundings_figure(s, png, residual=s.get("residual_m"),
                             title=f"{scenario.name}: {name}")
            files.append(png)
    for name in mh.surface_vehicles:
        d = read_trajectory_csv(out / f"{name}_trajectory.csv")
        if len(d["time"]) >= 2:
            tracks[name] = d
    if tracks:
        png = out / "track.png"
        waypoints = {}
        for name, h in mh.vehicles.items():
            if h.kind == "slocum":
                from .scenario import load_slocum_mission
                pts = [mh.frame.to_ne(w.lat_deg, w.lon_deg)
                       for b in load_slocum_mission(h.entry.mission.slocum).behaviors
                       for w in b.waypoints if w.units == 2]
                pts = [(float(n), float(e)) for n, e in pts]
                if pts not in waypoints.values():  # several vehicles flying one mission
                    waypoints[name] = pts
        track_figure(tracks, png, dem=mh.bathymetry.dem if mh.bathymetry else None,
                     waypoints=waypoints, title=scenario.name,
                     currents=_currents_along(scenario, mh, tracks))
        files.append(png)
    return files
