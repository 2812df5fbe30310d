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
from .physics.glider import angle_of_attack, relative_velocity, rotation_body_to_ned
from .physics.plant import X_BALLAST_M3, X_BATTERY_M, X_FIN_RAD, X_POWER_W
from .physics.scalar import FLOAT
from .progress import Progress, process_age_s
from .physics.actuators import drawn_power_w
from .io.trajectory import TrajectoryWriter, read_trajectory_csv, write_trajectory_netcdf
from .scenario import Scenario
from .sensors import U_BEARING, U_DEPTH, U_EAST, U_NORTH, U_RANGE, U_VALID
from .simconfig import make_simulator, scenario_simulator_config


@dataclass
class RunResult:
    summary: dict
    out_dir: Path
    files: list[Path] = field(default_factory=list)
    meshcat: object = None      # the live view's server (it closes when this is dropped)


class _StopRequest:
    """Ctrl-C / SIGTERM during a run.

    The first signal asks the simulator to stop at the end of the step (the monitor ends the
    run; outputs and summary as usual). A second one raises KeyboardInterrupt in the run, and
    if the run has not come back within ``HARD_STOP_S`` (the integrator stuck inside a step, in
    compiled code where no Python signal handler can run), every log is flushed and closed and
    the process exits with status 130: what was written is kept.

    A Python signal handler runs only when the main thread executes bytecode, which a stuck
    step may never do; but CPython's C-level handler writes each signal's number to the
    wakeup fd at once, from whichever thread the signal lands on. A watcher thread reads it.
    """

    HARD_STOP_S = 3.0

    def __init__(self, on_hard_stop=None):
        self.requested = False
        self.on_hard_stop = on_hard_stop
        self._old = {}
        self._thread = None

    def _handler(self, signum, frame):
        self.requested = True      # the watcher has seen it too; this runs if bytecode does

    def __enter__(self):
        import signal
        import socket
        import threading
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handler)
        self._r, self._w = socket.socketpair()
        self._w.setblocking(False)
        self._old_fd = signal.set_wakeup_fd(self._w.fileno(), warn_on_full_buffer=False)
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="augdrake-stop", daemon=True)
        self._thread.start()
        return self

    def _watch(self):
        import _thread
        seen = 0
        while True:
            got = self._r.recv(64)
            if not got or self._done.is_set():
                return
            for _ in got:
                seen += 1
                self.requested = True
                if seen == 2:
                    _thread.interrupt_main()        # a second signal: stop now
                    if not self._done.wait(self.HARD_STOP_S):
                        self._hard_stop()

    def _hard_stop(self):
        import os
        import sys
        try:
            if self.on_hard_stop is not None:
                self.on_hard_stop()
            print("augdrake: the run did not stop within "
                  f"{self.HARD_STOP_S:g} s (stuck in a step); the logs written so far are "
                  "kept", file=sys.stderr, flush=True)
        finally:
            os._exit(130)

    def __exit__(self, *exc):
        import signal
        if self._thread is not None:
            self._done.set()
            signal.set_wakeup_fd(self._old_fd)
            self._w.send(b"\0")                # wakes the watcher, which sees _done and ends
            self._thread.join()
            self._r.close()
            self._w.close()
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


AFTER_MISSION = ("stop", "drift")


def run_scenario(scenario: Scenario, out_dir: Path | str = "augdrake-out",
                 duration_s: float | None = None, progress: bool | None = None,
                 plots: bool | None = None, on_sample=None, *, meshcat: bool = False,
                 record_html: Path | str | None = None,
                 realtime: float | None = None, backseat: dict | None = None,
                 after_mission: str | None = None) -> RunResult:
    """Build the scenario's diagram, simulate, and write outputs as the run goes.

    Per vehicle: ``<name>_trajectory.csv`` (flushed every few seconds), ``<name>/`` with the
    Slocum dba and behavior logs for mission vehicles, and at the end ``<name>_trajectory.nc``,
    PNG figures and ``summary.json``. Ctrl-C stops cleanly and keeps everything written.
    ``progress``: a progress line on stderr (default: when stderr is a terminal).
    ``on_sample(t)`` is called after each logged row. ``meshcat``: live 3-D view (published
    every 0.5 s of wall time; ``RunResult.meshcat`` keeps the server); ``record_html``: write
    the run as a self-contained Meshcat HTML animation; ``realtime``: pace the run at this
    multiple of real time. ``backseat``: keyword arguments of
    ``augdrake.backseat.attach_backseat`` (``vehicle``, ``transport``, ``lockstep``,
    ``timeout_s``, ``link``, ``extctl_ini``): an extctl link a real backseat program talks to
    while the mission runs. ``after_mission``: ``stop`` (the run ends once every vehicle's
    mission has ended) or ``drift`` (go on to the duration); default: the scenario's."""
    t_call = time.perf_counter()
    duration = float(duration_s if duration_s is not None else scenario.duration_s)
    if not (math.isfinite(duration) and duration > 0.0):
        raise InputError(f"the run's duration must be a finite number of seconds > 0, got "
                         f"{duration:g}", field="duration_s")
    after = after_mission or scenario.after_mission
    if after not in AFTER_MISSION:
        raise InputError(f"after_mission must be one of {', '.join(AFTER_MISSION)}, got "
                         f"{after!r}", field="after_mission")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for w in scenario.pump_authority_warnings() + scenario.actuator_limit_warnings():
        print(f"augdrake: warning: {w}", file=sys.stderr, flush=True)
    run = _Run(scenario, out, duration)
    run.on_sample = on_sample
    run.add_views(meshcat, record_html)
    if realtime:
        run.sim.set_target_realtime_rate(float(realtime))
    run.attach_backseat(backseat)
    loop = run.simulate(Progress(duration, progress), stop_at_mission_end=after == "stop",
                        setup_s=time.perf_counter() - t_call)
    t_outputs = time.perf_counter()
    files, vehicles, run_errors = _outputs(run, plots, record_html)
    loop["outputs_s"] = time.perf_counter() - t_outputs
    summary = _summary(run, loop, vehicles, run_errors, time.perf_counter() - t_call)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    files.append(out / "summary.json")
    return RunResult(summary, out, files,
                     meshcat=run.view.meshcat if (meshcat and run.view is not None) else None)


class _Run:
    """One scenario's diagram, simulator and logs: set up, then :meth:`simulate`."""

    def __init__(self, scenario: Scenario, out: Path, duration: float):
        from augdrake.diagrams.mission import build_mission_diagram
        self.scenario, self.out, self.duration = scenario, out, duration
        self.diagram, self.mh = build_mission_diagram(
            scenario, log_dir=out, sensor_logs=scenario.outputs.sensor_logs,
            duration_s=duration)
        self.handles = self.mh.vehicles
        self.sim_cfg = scenario_simulator_config(
            scenario, [h.glider.params.model for h in self.handles.values()],
            [h.glider.params for h in self.handles.values()])
        self.sim = make_simulator(self.diagram, self.sim_cfg)
        self.root = root = self.sim.get_mutable_context()
        frame = self.mh.frame
        self.writers, self._logged = {}, []
        for name, h in self.handles.items():
            self.writers[name] = w = TrajectoryWriter(out / f"{name}_trajectory.csv",
                                                      latlon=frame.to_latlon)
            g = h.glider
            self._logged.append((w.write, g.plant.GetMyContextFromRoot(root),
                                 g.plant.GetInputPort("water_at_vehicle"), g.plant.thrust_at))
        self.surface_logs = {name: _SurfaceLog(out / f"{name}_trajectory.csv", sh, root, frame)
                             for name, sh in self.mh.surface_vehicles.items()}
        # An open-loop yo has no end; a surface vehicle follows or sails its waypoints for
        # as long as the gliders fly, so only Slocum missions decide when a run is over.
        self.missions = [(h.controller, h.controller.GetMyContextFromRoot(root))
                         for h in self.handles.values() if h.kind == "slocum"]
        self.missions_can_end = bool(self.missions) and len(self.missions) == len(self.handles)
        self.on_sample = None
        self.last_logged = None
        self.view = None
        self.endpoint = None

    def missions_ended(self) -> bool:
        return all(not c.engine(cx).running for c, cx in self.missions)

    def log_all(self, t):
        self.last_logged = t
        # Two reads per row, the plant's 16 states straight from its context and the water
        # vector, and every other column computed here with the plant's own formulas (the same
        # float operations, so the same bits; tests/core/test_trajectory_row.py): a port
        # evaluation costs ~1 us of binding, ~6 us with a Python calc, and the row used to take
        # eleven (measured ~65 -> ~8 us per row).
        for write, cp, water_in, thrust_at in self._logged:
            x = cp.get_continuous_state_vector().CopyToVector().tolist()
            water = water_in.Eval(cp).tolist()
            phi, theta, psi = x[3], x[4], x[5]
            R = rotation_body_to_ned(FLOAT, phi, theta, psi)
            # surge/sway/heave through the water (what a DVL water track or a flow model
            # means by them); the state's nu is over ground and includes the current
            ur, vr, wr, _ = relative_velocity(FLOAT, x, (water[0], water[1], water[2]))
            write((  # lat/lon: filled from north/east when the writer flushes
                t, x[0], x[1], x[2], 0.0, 0.0, math.degrees(phi), math.degrees(theta),
                math.degrees(psi) % 360.0, ur, vr, wr,
                -(R[6] * x[6] + R[7] * x[7] + R[8] * x[8]),     # -velocity_ned[2]
                math.sqrt(ur * ur + vr * vr + wr * wr), math.degrees(angle_of_attack(FLOAT, ur, wr)),
                x[X_BATTERY_M], x[X_BALLAST_M3], math.degrees(x[X_FIN_RAD]),
                thrust_at(x, water), drawn_power_w(x[X_POWER_W])))
        for slog in self.surface_logs.values():
            slog.write(t)

    def add_views(self, meshcat: bool, record_html):
        if meshcat or record_html:
            from augdrake.diagrams.visualization import add_meshcat_view, start_meshcat
            self.view = add_meshcat_view(self.mh, start_meshcat(None if meshcat else 0),
                                         record=record_html is not None)
            if meshcat:
                print(f"Meshcat: {self.view.meshcat.web_url()}", file=sys.stderr)

    def attach_backseat(self, backseat: dict | None):
        if not backseat:
            return
        from .backseat import attach_backseat
        opts = dict(backseat)
        vname = opts.pop("vehicle", None) or next(
            (n for n, h in self.handles.items() if h.kind == "slocum"), None)
        if vname not in self.handles:
            raise InputError(f"no Slocum vehicle {vname!r} for the backseat", field="backseat")
        self.endpoint = attach_backseat(self.sim, self.mh, vname,
                                        opts.pop("transport", "pty"), **opts)
        print(f"backseat link for {vname}: {self.endpoint.address}", file=sys.stderr,
              flush=True)

    def close_logs(self):
        for w in list(self.writers.values()) + list(self.surface_logs.values()):
            w.close()
        for h in self.handles.values():
            if h.kind == "slocum":
                h.controller.close_log()
            for log in h.sensor_logs.values():
                log.close()

    def _monitor(self, prog: Progress, stop: _StopRequest, stop_at_mission_end: bool,
                 ended: list):
        """The Simulator monitor (after every step): log rows on the sample period, show
        progress, end the run on Ctrl-C or when every mission has ended. It only reads the
        context, so the step sequence is the same with or without any of it."""
        next_log = [0.0]
        period = self.scenario.outputs.sample_period_s
        succeeded = EventStatus.Succeeded()     # called after every step: no new object each time
        show = prog.update if prog.enabled else None
        check_end = self.missions_ended if stop_at_mission_end and self.missions_can_end \
            else None
        diagram, on_sample = self.diagram, self.on_sample

        def monitor(context):
            t = context.get_time()
            if t >= next_log[0]:
                self.log_all(t)
                next_log[0] = t + period
                if on_sample is not None:   # e.g. benchmarks/run.py: memory over simulated time
                    on_sample(t)
            if show is not None:
                show(t)
            if stop.requested:
                # End the run between steps, so nothing unwinds through Drake mid-step.
                return EventStatus.ReachedTermination(diagram, "interrupted by the user")
            if check_end is not None and check_end():
                ended.append(t)
                return EventStatus.ReachedTermination(diagram, "every mission has ended")
            return succeeded

        return monitor if self.view is None else self.view.wrap(monitor)

    def simulate(self, prog: Progress, *, stop_at_mission_end: bool, setup_s: float) -> dict:
        """Initialize and advance to the duration (or the missions' end); the loop's numbers."""
        stop = _StopRequest(on_hard_stop=self.close_logs)
        ended = []
        self.mh.install(self.sim, self._monitor(prog, stop, stop_at_mission_end, ended))
        error, wall0 = None, None
        with stop:
            try:
                t0 = time.perf_counter()
                self.sim.Initialize()
                # Initialize runs the t = 0 events (the first controller cycle, tiles): set-up
                setup_s += time.perf_counter() - t0
                wall0 = time.perf_counter()
                prog.t0 = prog.clock()
                self.sim.AdvanceTo(self.duration)
            except KeyboardInterrupt:
                stop.requested = True
            except (RuntimeError, InputError) as e:
                # The plant's Euler singularity, data the run has left (a current model's grid,
                # a profile's deepest row): a stop with its reason, and what was flown kept.
                error = stop_reason(e)
            except BaseException:
                self.close_logs()   # an unexpected failure still leaves every row written so far
                raise
            finally:
                if self.endpoint is not None:
                    self.endpoint.close()
        loop_s = time.perf_counter() - wall0 if wall0 is not None else 0.0
        t_end = self.root.get_time()
        if not stop.requested and error is None and self.last_logged != t_end:
            self.log_all(t_end)     # the end state (once: the monitor may have logged it)
        prog.close(t_end)
        self.close_logs()
        if stop.requested:
            end = "interrupted"
        elif error is not None:
            end = "error"
        elif ended:
            end = "missions ended"
        else:
            end = "duration"
        return dict(setup_s=setup_s, loop_s=loop_s, interrupted=stop.requested, error=error,
                    end=end)


def _outputs(run: _Run, plots: bool | None, record_html):
    """Files after the run: NetCDF and OG1 per vehicle, the Meshcat recording, the plots;
    returns (files, per-vehicle summaries, errors of derived files)."""
    scenario, out, root, mh = run.scenario, run.out, run.root, run.mh
    files = []
    vehicles = {}
    sensor_data = {}        # vehicle -> kind -> the ping log read back (summary and plots)
    make_plots = scenario.outputs.plots if plots is None else plots
    tracks = {}             # vehicle -> its trajectory CSV read back, kept for the plots
    for name, h in run.handles.items():
        csv_path = run.writers[name].path
        files.append(csv_path)
        # read once for the summaries, the NetCDF file and the plots
        d = read_trajectory_csv(csv_path)
        if make_plots:
            tracks[name] = d
        v = _track_summary(h, d)
        v.update(_mission_summary(h, root))
        v.update(_seafloor_summary(h, mh, d))
        vehicles[name] = v
        if scenario.outputs.netcdf:
            files.extend(_netcdf_files(scenario, name, h, csv_path, out / f"{name}_trajectory.nc",
                                       v, d))
        del d
        if h.log_dir is not None:     # the dba, behavior and ping logs (the OG1 file is listed)
            files.extend(p for p in sorted(h.log_dir.glob("*"))
                         if p.is_file() and p not in files)
        else:
            files.extend(log.path for log in h.sensor_logs.values())
        sensor_data[name] = {kind: read_trajectory_csv(log.path)
                             for kind, log in h.sensor_logs.items()}
        v.update(_sensor_summary(h, mh, sensor_data[name]))
    for name, slog in run.surface_logs.items():
        files.append(slog.path)
        vehicles[name] = slog.summary()
    run_errors = {}
    if run.view is not None:
        html = _derived(run_errors, "recording_error", "no Meshcat recording",
                        lambda: run.view.finish(root, record_html))
        if html and html is not _FAILED:
            files.append(Path(html))
    if make_plots:
        pngs = _derived(run_errors, "plots_error", "no plots",
                        lambda: _plots(scenario, mh, out, sensor_data, tracks))
        if pngs is not _FAILED:
            files.extend(pngs)
    if run.endpoint is not None:
        st = run.endpoint.stats
        vehicles.setdefault("_backseat", {}).update(
            {k: getattr(st, k) for k in ("cycles", "timeouts", "connects") if hasattr(st, k)})
    return files, vehicles, run_errors


def _track_summary(h, d: dict) -> dict:
    return dict(
        model=h.glider.params.model, mission=h.kind,
        distance_m=float(np.sum(np.hypot(np.diff(d["north"]), np.diff(d["east"])))),
        max_depth_m=float(np.max(d["depth"])),
        final_north_m=float(d["north"][-1]), final_east_m=float(d["east"][-1]),
        final_depth_m=float(d["depth"][-1]),
        thruster_energy_wh=float(_trapezoid(d["thruster_power"], d["time"]) / 3600.0)
        if len(d["time"]) > 1 else 0.0,
        mean_speed_through_water_m_s=float(np.mean(d["speed_through_water"])))


def _netcdf_files(scenario, name, h, csv_path, nc, v, data=None) -> list[Path]:
    """The trajectory NetCDF and, for a Slocum vehicle, the OG1.0 file of its dba; ``data``:
    the trajectory CSV already read."""
    files = []
    attrs = dict(origin_lat=scenario.origin.lat_deg, origin_lon=scenario.origin.lon_deg)
    made = _derived(v, "netcdf_error", "no trajectory NetCDF",
                    lambda: write_trajectory_netcdf(
                        csv_path, nc, vehicle=name, scenario=scenario.name,
                        start_utc=scenario.start_utc, attrs=attrs, data=data))
    if made is not _FAILED:
        files.append(nc)
    if h.log_dir is not None:
        # The OG1.0 file of what the glider recorded (its dba), for glider tools
        from .io.og1 import dba_to_og1
        for dba in sorted(Path(h.log_dir).glob("*.dba")):
            # named from the dba header (the vehicle's name), as `augdrake og1` does
            og1 = _derived(v, "og1_error", "no OG1 file", lambda: dba_to_og1(
                dba, attrs={"scenario": scenario.name, **scenario.outputs.og1_attributes}))
            if og1 is not _FAILED:
                files.append(og1)
    return files


def _summary(run: _Run, loop: dict, vehicles: dict, run_errors: dict, run_s: float) -> dict:
    """summary.json: the run's numbers. ``realtime_factor`` is the simulation loop's (simulated
    time over ``loop_s``); ``realtime_factor_run`` counts the set-up and the outputs too,
    ``realtime_factor_process`` everything since the process started (imports included)."""
    t_end = run.root.get_time()
    process_s = process_age_s()

    def rtf(wall):
        return t_end / wall if wall and wall > 0 else None

    return dict(scenario=run.scenario.name, seed=run.scenario.seed,
                integration_scheme=run.sim_cfg.integration_scheme, simulated_s=t_end,
                duration_s=run.duration, end=loop["end"],
                setup_s=loop["setup_s"], loop_s=loop["loop_s"], outputs_s=loop["outputs_s"],
                run_s=run_s, process_s=process_s,
                wall_s=loop["loop_s"], realtime_factor=rtf(loop["loop_s"]),
                realtime_factor_run=rtf(run_s), realtime_factor_process=rtf(process_s),
                steps=run.sim.get_num_steps_taken(),
                derivative_evaluations=run.sim.get_integrator().get_num_derivative_evaluations(),
                interrupted=loop["interrupted"], error=loop["error"],
                vehicles=vehicles, **run_errors)


_FAILED = object()


def _trapezoid(y, x) -> float:
    """Trapezoidal integral (np.trapezoid is NumPy >= 2 only; pyproject allows 1.24)."""
    y, x = np.asarray(y, float), np.asarray(x, float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def _derived(record: dict, key: str, what: str, make):
    """Make a derived output (NetCDF, OG1, plots) after the run. Its logs are already on disk
    and the summary is still to be written, so a failure here (a bad dba, a full disk, a path
    that is a directory) is ``record[key]`` and a message, never a lost run; the commands
    exit non-zero on it (``derived_errors``) after writing every other output."""
    try:
        return make()
    except InputError as e:
        msg = e.one_line()
    except OSError as e:
        msg = f"{e.filename}: {e.strerror}" if e.filename and e.strerror else \
            f"{type(e).__name__}: {e}".splitlines()[0]
    except Exception as e:  # noqa: BLE001 - any failure of a derived file
        msg = f"{type(e).__name__}: {e}".splitlines()[0]
    record[key] = msg
    print(f"error: {what}: {msg}", file=sys.stderr)
    return _FAILED


DERIVED_ERRORS = ("netcdf_error", "og1_error", "plots_error", "recording_error")


def derived_errors(summary: dict) -> list[str]:
    """The messages of the end-of-run files a run's summary says could not be made."""
    out = [summary[k] for k in DERIVED_ERRORS if k in summary]
    for v in summary.get("vehicles", {}).values():
        out += [v[k] for k in DERIVED_ERRORS if isinstance(v, dict) and k in v]
    return out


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


def _seafloor_summary(h, mh, d: dict) -> dict:
    """Seafloor contacts along the logged track (``d``, the trajectory CSV read back; with a
    DEM or flat bottom): ``seafloor_contacts`` (times the hull came down onto the bottom),
    ``seconds_on_seafloor`` and ``min_bottom_clearance_m`` (hull's lowest point to the
    bottom; < 0 pressed in)."""
    if mh.bathymetry is None:
        return {}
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
        out.update(behavior_log_counts(log[0].read_text().splitlines()))
    return out


def behavior_log_counts(lines) -> dict:
    """Counts from the behavior-transition log (``<epoch> <t> <event>`` lines, mlog.py):
    ``surfacings``, the surface behaviors that climbed to the surface (their ``SUBSTATE 1 ->
    2``: a climb that sank back and came up again is one surfacing, a surface that starts
    again at once from the surface is none); ``aborts``, the ``ABORT``
    events (the ``MISSION ENDED`` line that follows an abort is the same abort);
    ``waypoints_reached``."""
    surfacings = aborts = waypoints = 0
    up: set[str] = set()                 # surface behaviors at the surface now
    for ln in lines:
        parts = ln.split(None, 2)
        text = parts[2] if len(parts) == 3 else ""
        if text.startswith("ABORT "):
            aborts += 1
            continue
        if not text.startswith("behavior "):
            continue
        who, _, what = text[len("behavior "):].partition(": ")
        if "reached waypoint" in what:
            waypoints += 1
        elif what.startswith("SUBSTATE 1 -> 2"):
            if who not in up:
                surfacings += 1
            up.add(who)
        elif what.startswith("STATE Active ->"):
            up.discard(who)              # the surfacing is over; the next one counts again
        elif what.startswith("start condition still true"):
            up.add(who)                  # re-armed at the surface: still the same surfacing
    return dict(waypoints_reached=waypoints, surfacings=surfacings, aborts=aborts)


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


def _plots(scenario, mh, out: Path, sensor_data: dict, logged: dict) -> list[Path]:
    """The PNG figures; ``logged``: each glider's trajectory CSV as read back."""
    from .io.plots import depth_profile_figure, track_figure
    files = []
    tracks = {}
    for name, h in mh.vehicles.items():
        d = logged[name]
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
                                    "fin (deg)": d["fin_angle"]})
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
