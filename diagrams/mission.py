"""build_mission_diagram(scenario): every vehicle of a scenario, its mission and environment.

Per vehicle: plant + actuators (``add_glider``), the current and density at its position
(``add_vehicle_environment``), range sensors against the shared bathymetry in SceneGraph, and
either the open-loop yo switch or the navigation stack + SlocumController flying a .mi file.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.systems.framework import DiagramBuilder

from augdrake.diagrams.glider import GliderPorts, add_glider
from augdrake.diagrams.world import add_vehicle_environment
from augdrake.errors import InputError
from augdrake.geo import LocalFrame
from augdrake.scenario import Scenario, VehicleEntry, load_slocum_mission, start_time
from augdrake.systems.yo_controller import YoCommands, YoController


@dataclass
class VehicleHandles:
    entry: VehicleEntry
    glider: GliderPorts
    start_ne: tuple[float, float]
    controller: object = None          # YoController or SlocumController
    navigation: object = None          # NavigationPorts (Slocum missions; a yo with range sensors)
    sensors: dict = field(default_factory=dict)   # kind -> Altimeter, Dvl (in the suite), Multibeam
    environment: object = None
    log_dir: Path | None = None        # the Slocum mission log (dba + behavior log)
    seafloor: object = None            # the VehicleOcean holding the bottom (with a DEM)
    sensor_logs: dict = field(default_factory=dict)   # kind -> augdrake.io.sensor_logs log

    @property
    def name(self) -> str:
        return self.entry.name

    @property
    def kind(self) -> str:
        return "slocum" if self.entry.mission.slocum is not None else "yo"

    def initial_state(self) -> np.ndarray:
        s = self.entry.start
        x = np.zeros(12)
        x[0], x[1] = self.start_ne
        x[2], x[5] = s.depth_m, math.radians(s.heading_deg)
        return x


@dataclass
class SurfaceHandles:
    entry: object                      # SurfaceVehicleEntry
    ports: object                      # SurfaceVehiclePorts
    start_ne: tuple[float, float]
    usbl: dict = field(default_factory=dict)   # glider name -> UsblPorts


@dataclass
class MissionHandles:
    frame: LocalFrame
    vehicles: dict                     # name -> VehicleHandles
    scene_graph: SceneGraph | None = None
    bathymetry: object = None          # BathymetryHandles
    surface_vehicles: dict = field(default_factory=dict)   # name -> SurfaceHandles

    def install(self, simulator, monitor=None):
        """Set initial states and hook the run-time helpers (tile swaps) into the simulator;
        ``monitor`` (e.g. the logger) is chained in front of them."""
        root = simulator.get_mutable_context()
        for h in self.vehicles.values():
            h.glider.set_initial_state(root, h.initial_state())
            if h.glider.params.model == "dynamic":
                # Deployed gliders drift with the water. Starting at rest in a current is an
                # impulsive cross-flow that can roll the 6-DOF vehicle over (measured: 0.4 m/s
                # capsized the field glider and cost 88,000 integrator steps in its first 20 s).
                x = h.initial_state()
                vc = h.environment.current_now(root)   # unsampled: before the first sample
                c, s = math.cos(x[5]), math.sin(x[5])
                x[6:9] = (c * vc[0] + s * vc[1], -s * vc[0] + c * vc[1], vc[2])
                h.glider.set_initial_state(root, x)
        for sh in self.surface_vehicles.values():
            sh.ports.set_initial_state(root, *sh.start_ne,
                                       heading_rad=math.radians(sh.entry.start.heading_deg))
        if self.bathymetry is not None:
            self.bathymetry.tiles.install(simulator, chain=monitor)
        elif monitor is not None:
            simulator.set_monitor(monitor)


def _check_current_coverage(scenario: Scenario, points, current_system,
                            duration_s: float) -> None:
    """InputError naming the scenario's line when the run would ask a current layer for a time
    outside its data (``start_utc``, ``duration_s``) or a model for a mission point
    (:func:`labelled_mission_points`) outside its grid: before the run, not hours into it."""
    from augdrake.environment.currents import check_position_coverage, check_time_coverage
    from augdrake.environment.tidal import parse_utc
    field = getattr(current_system, "source", None)
    if field is None:                                    # a constant current
        return
    # A run length from elsewhere (simulate/console --duration) is not the scenario's
    # duration_s line to change.
    own = duration_s == scenario.duration_s
    try:
        check_time_coverage(field, parse_utc(scenario.start_utc), duration_s,
                            duration_field="duration_s" if own else "duration")
        if any(hasattr(L.source, "covers") for L in field.layers):
            check_position_coverage(field, points, duration_s)
    except InputError as e:
        if e.field == "duration":       # no scenario line of its own: in_scenario gives none
            e = InputError(f"{e.message} (this run: {duration_s:g} s, not the scenario's "
                           f"duration_s of {scenario.duration_s:g} s)", field="duration")
        raise in_scenario(scenario, e) from None


def in_scenario(scenario: Scenario, e):
    """``e`` (an InputError about a scenario field) located in the scenario file: its file and
    the line of the field's top-level key (``environment`` for the sections under it, which
    their own loaders name from below: ``current.layers[0]...``)."""
    line = None
    if scenario.source:
        from augdrake.config import load_yaml
        data = load_yaml(scenario.source)
        lines = getattr(data, "key_lines", {})
        head, _, key = (e.field or "").partition(".")
        line = lines.get("environment" if head in ("current", "water", "bathymetry") else head)
        if head == "bathymetry":        # a flat section: the line of the key itself
            section = (data.get("environment") or {}).get("bathymetry")
            line = getattr(section, "key_lines", {}).get(key, line)
        elif "[" in head:               # a vehicle's field, vehicles[1].start: its own line
            from augdrake.scenario import key_line
            path = []
            for part in e.field.split("."):
                name, _, index = part.partition("[")
                path += [name] + ([int(index.rstrip("]"))] if index else [])
            line = key_line(data, *path) or line
    return InputError(e.message, file=scenario.source, line=line, field=e.field)


def add_yo_controller(builder: DiagramBuilder, glider: GliderPorts, yo) -> YoController:
    ctrl = builder.AddNamedSystem(f"{glider.name}/controller", YoController(
        dive_to_m=yo.dive_to_m, climb_to_m=yo.climb_to_m,
        dive=YoCommands(yo.dive.battery_position_m, yo.dive.ballast_volume_m3),
        climb=YoCommands(yo.climb.battery_position_m, yo.climb.ballast_volume_m3),
        fin_angle_rad=yo.fin_angle_rad, thruster_cmd=yo.thruster_cmd))
    builder.Connect(glider.state, ctrl.GetInputPort("state"))
    builder.Connect(ctrl.GetOutputPort("actuator_commands"), glider.actuator_commands)
    return ctrl


def labelled_mission_points(scenario: Scenario, frame: LocalFrame, starts: dict) -> list:
    """(what, north, east) of every start position and lat/lon waypoint: what the seafloor and
    a current model must cover."""
    pts = [(f"the start of {name}", float(n), float(e)) for name, (n, e) in starts.items()]
    for v in scenario.vehicles:
        if v.mission.slocum is None:
            continue
        for b in load_slocum_mission(v.mission.slocum).behaviors:
            for w in b.waypoints:
                if w.units == 2:
                    n, e = frame.to_ne(w.lat_deg, w.lon_deg)
                    pts.append((f"{v.name}'s waypoint {w.lat_deg:.5f}, {w.lon_deg:.5f} of "
                                f"{b.instance} in {v.mission.slocum.file.name}",
                                float(n), float(e)))
    return pts


def seafloor_warnings(scenario: Scenario, mh: "MissionHandles") -> list[str]:
    """Dives that will end on the seafloor: a yo / dive_to / drift_at_depth whose target depth
    (plus the hull radius) lies below the shallowest bottom along the vehicle's track (its start
    and lat/lon waypoints, in order, sampled at the DEM's resolution) while no altitude target
    could stop it (none given, or no altimeter on the vehicle to measure it)."""
    from augdrake.slocum.altimeter import ALTITUDE_TARGETS
    if mh.bathymetry is None:
        return []
    dem = mh.bathymetry.dem
    out = []
    for v in scenario.vehicles:
        if v.mission.slocum is None:
            continue
        h = mh.vehicles[v.name]
        mission = load_slocum_mission(v.mission.slocum)
        track = [h.start_ne] + [mh.frame.to_ne(w.lat_deg, w.lon_deg) for b in mission.behaviors
                                for w in b.waypoints if w.units == 2]
        shallowest = _shallowest_along(dem, track)
        if not math.isfinite(shallowest):
            continue
        belly = h.glider.params.hull.radius_m
        for b in mission.behaviors:
            names = ALTITUDE_TARGETS.get(b.name)
            if names is None or names[1] not in b.args:
                continue
            dv, av = b.args[names[1]], b.args.get(names[0])
            if dv.ref or dv.value + belly <= shallowest:
                continue
            stops = av is not None and (av.ref or av.value > 0) and "altimeter" in h.sensors
            if stops:
                continue
            why = ("no altimeter is configured for the vehicle to measure its altitude target"
                   if av is not None and (av.ref or av.value > 0) else "no altitude target")
            out.append(f"{v.name}: {b.instance} dives to {dv.value:g} m ({dv.where()}) but the "
                       f"seafloor along its track is as shallow as {shallowest:.1f} m and "
                       f"{why} stops it: the glider will come down on the bottom")
    return out


def _shallowest_along(dem, points_ne) -> float:
    """The shallowest DEM depth on the polyline through ``points_ne`` (NaN if none known)."""
    samples = [np.asarray(points_ne[0], float)[None, :]]
    for a, b in zip(points_ne[:-1], points_ne[1:]):
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(np.hypot(*(b - a)) / dem.res) + 2)
        samples.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    p = np.concatenate(samples)
    d = dem.depth_at(p[:, 0], p[:, 1])
    return float(np.nanmin(d)) if np.isfinite(d).any() else math.nan


def _seeded(cfg, seed: int):
    """The sensor's own seed mixed with the vehicle's (itself from the scenario seed): the same
    scenario and seed give the same noise; changing either changes it."""
    import dataclasses
    mixed = int(np.random.SeedSequence([int(seed), int(cfg.seed)]).generate_state(1)[0])
    return dataclasses.replace(cfg, seed=mixed)


def build_mission_diagram(scenario: Scenario, *, log_dir: Path | None = None,
                          sensor_logs: bool = True, duration_s: float | None = None):
    """Returns (diagram, MissionHandles). ``log_dir``: where Slocum controllers write their
    dba/behavior logs and (with ``sensor_logs``) the range sensors their ping logs
    (``augdrake.io.sensor_logs``) as they run, one sub-folder per vehicle. ``duration_s``: the
    run that will follow; its whole span is checked against the current layers' data (tide
    tables, prediction windows, model records) before any log file is opened."""
    from augdrake.systems.range_sensors import Multibeam

    builder = DiagramBuilder()
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    epoch = start_time(scenario.start_utc)
    env = scenario.environment
    starts = {v.name: v.start.north_east(frame) for v in scenario.vehicles}

    # Starts and waypoints, for what must cover them: the seafloor and a current model's grid.
    gridded = env.current is not None and any(lc.type == "gridded" for lc in env.current.layers)
    points = labelled_mission_points(scenario, frame, starts) \
        if env.bathymetry is not None or gridded else []
    scene_graph = bathy = None
    if env.bathymetry is not None:
        from augdrake.systems.bathymetry import add_bathymetry
        scene_graph = builder.AddSystem(SceneGraph())
        ranges = [s.max_range_m for v in scenario.vehicles
                  for s in (v.sensors.altimeter, v.sensors.dvl, v.sensors.multibeam) if s]
        try:
            bathy = add_bathymetry(builder, scene_graph, env.bathymetry, frame,
                                   vehicles=tuple(starts),
                                   max_sensor_range_m=max(ranges, default=0.0),
                                   mission_points_ne=[(n, e) for _, n, e in points])
        except InputError as e:
            if e.file is not None:       # the DEM file's own problem names the DEM file
                raise
            raise in_scenario(scenario, e) from None    # e.g. it does not cover the mission
        from augdrake.environment.dem import check_start_in_water
        for i, v in enumerate(scenario.vehicles):
            try:
                check_start_in_water(bathy.dem, f"the start of {v.name}", *starts[v.name],
                                     v.start.depth_m)
            except InputError as e:
                raise in_scenario(scenario, InputError(
                    e.message, field=f"vehicles[{i}].start")) from None

    handles = {}
    for i, entry in enumerate(scenario.vehicles):
        name = entry.name
        params = scenario.vehicle_params(entry)
        seed = scenario.vehicle_seed(i)
        glider = add_glider(builder, params, name, current="external", density="external")
        # The VehicleOcean reads the state and, with a DEM, holds the bottom too: one vector
        # into the plant (current, density, and the bottom for contact_force_ned / the
        # kinematic plant's contact constraint).
        venv = add_vehicle_environment(builder, env, frame, epoch, name, glider.position_ned,
                                       state=glider.state,
                                       dem=bathy.dem if bathy is not None else None,
                                       stream=i, reference_density=params.reference_density_kg_m3)
        builder.Connect(venv.water_at_vehicle, glider.water_at_vehicle)
        if i == 0 and duration_s is not None:
            # Every vehicle's field comes from the same layers (only random streams differ).
            _check_current_coverage(scenario, points, venv.current_system, duration_s)
        h = VehicleHandles(entry, glider, starts[name], environment=venv)

        if bathy is not None:
            builder.Connect(glider.state, bathy.tiles.GetInputPort(f"{name}_state"))
            builder.Connect(glider.state, bathy.poses[name].get_input_port())
            h.seafloor = venv.current_system
        sens = entry.sensors
        sensor_seeds = np.random.SeedSequence(seed).generate_state(3)
        alt_cfg = _seeded(sens.altimeter, int(sensor_seeds[0])) if sens.altimeter else None
        dvl_cfg = _seeded(sens.dvl, int(sensor_seeds[1])) if sens.dvl else None
        if sens.multibeam is not None:
            mb = builder.AddSystem(Multibeam(_seeded(sens.multibeam, int(sensor_seeds[2])),
                                             bathy.grid, name=f"{name}/multibeam"))
            builder.Connect(scene_graph.get_query_output_port(), mb.GetInputPort("query_object"))
            builder.Connect(glider.state, mb.GetInputPort("state"))
            h.sensors["multibeam"] = mb

        mission = launch = None
        if entry.mission.slocum is not None:
            from augdrake.slocum.engine import launch_state_sensors
            mission = load_slocum_mission(entry.mission.slocum)
            launch = launch_state_sensors(mission, asdict(entry.slocum_state)
                                          if entry.slocum_state is not None else None)
        if mission is not None or alt_cfg is not None or dvl_cfg is not None:
            # The sensors concern (issue 24): one NavigationSuite with the altimeter and DVL
            # (a yo vehicle gets one for its range sensors too).
            from augdrake.systems.navigation import add_navigation
            water_v = (launch["m_water_vx"], launch["m_water_vy"]) if launch else (0.0, 0.0)
            h.navigation = add_navigation(
                builder, entry.navigation.with_seed(seed), frame, state=glider.state,
                actuator_positions=glider.actuator_positions, water=venv.water_at_vehicle,
                speed_through_water="water",      # the plant's formula, in the suite
                initial_north_east=starts[name], start_utc=epoch, initial_water_vxy=water_v,
                altimeter=alt_cfg, dvl=dvl_cfg, grid=bathy.grid if bathy is not None else None,
                query_object=scene_graph.get_query_output_port() if scene_graph else None,
                name=name)
            suite = h.navigation.systems["suite"]
            for kind, model in (("altimeter", suite.altimeter), ("dvl", suite.dvl)):
                if model is not None:
                    h.sensors[kind] = model
        if log_dir is not None and sensor_logs and h.sensors:
            from augdrake.io.sensor_logs import attach_sensor_logs
            h.sensor_logs = attach_sensor_logs(h.sensors, Path(log_dir) / name, frame)

        if mission is None:
            h.controller = add_yo_controller(builder, glider, entry.mission.yo)
        else:
            from augdrake.diagrams.slocum import add_slocum_controller
            h.log_dir = (Path(log_dir) / name) if log_dir is not None else None
            if h.log_dir is not None:
                h.log_dir.mkdir(parents=True, exist_ok=True)
            h.controller = add_slocum_controller(
                builder, glider, h.navigation.glider_status, mission,
                origin_latlon=(frame.lat0_deg, frame.lon0_deg),
                profile=entry.mission.slocum.profile, log_dir=h.log_dir,
                epoch=epoch.timestamp(), launch_state=launch)
            if suite.altimeter is not None:
                # The firmware runs the altimeter (its x_alt_time, or the mission's
                # c_alt_time >= 0) and filters the pings (augdrake/slocum/altimeter.py).
                builder.Connect(h.controller.GetOutputPort("altimeter_ping_interval_s"),
                                suite.GetInputPort("ping_interval_s"))
                builder.Connect(suite.GetOutputPort("altimeter_reading"),
                                h.controller.GetInputPort("altimeter_reading"))
                suite.mark_connected("ping_interval_s")
                h.controller.mark_connected("altimeter_reading")
        handles[name] = h

    surface = {}
    if scenario.surface_vehicles:
        from augdrake.systems.surface_vehicle import add_surface_vehicle, add_usbl
        for k, sv in enumerate(scenario.surface_vehicles):
            follow = sv.vehicle.follow
            target = handles[follow.target].glider.state if follow is not None else None
            ports = add_surface_vehicle(builder, sv.vehicle, frame, sv.name, target_state=target)
            venv = add_vehicle_environment(builder, env, frame, epoch, sv.name,
                                           ports.position_ned,
                                           stream=len(scenario.vehicles) + k)
            builder.Connect(venv.current_velocity_ned, ports.current_velocity_ned)
            sh = SurfaceHandles(sv, ports, sv.start.north_east(frame))
            for j, gname in enumerate(sv.usbl_to):
                from augdrake.sensors import UsblConfig
                ucfg = _seeded(sv.usbl or UsblConfig(), scenario.vehicle_seed(1000 + 31 * k + j))
                sh.usbl[gname] = add_usbl(builder, ports, handles[gname].glider.state, gname,
                                          ucfg)
            surface[sv.name] = sh
    diagram = builder.Build()
    diagram.set_name(f"scenario:{scenario.name}")
    return diagram, MissionHandles(frame, handles, scene_graph, bathy, surface)
