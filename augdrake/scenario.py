"""Scenario: everything one run needs, as plain dataclasses loaded strictly from YAML.

Paths inside a scenario (vehicle files, mission folders, data) are relative to the scenario
file. The simulator section is Drake's SimulatorConfig (field names as in Drake), overlaid on
the glider defaults of ``augdrake.simconfig``.
"""

from __future__ import annotations

import datetime as dt
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from typing import Literal

from . import config
from .config import check
from .environment.currents import CurrentConfig, resolve_paths
from .environment.density import WaterConfig
from .environment.dem import DemConfig
from .errors import InputError
from .vehicles.ballast import Ballasting, pump_authority, reballast
from .vehicles.params import SHIPPED, VehicleParams, load_vehicle

def _missions_dir() -> Path:
    import augdrake.missions
    return Path(augdrake.missions.__file__).parent


MISSIONS_DIR = _missions_dir()
DEFAULT_SCENARIO = MISSIONS_DIR / "default.yaml"


@dataclass
class Origin:
    lat_deg: float = field(metadata=check(min=-89.9, max=89.9))
    lon_deg: float = field(metadata=check(min=-180.0, max=360.0))


@dataclass
class StartPose:
    """Where a vehicle starts: local north/east (m) or lat/lon (deg), not both."""
    # Bounds keep garbage (1e300) out of the geodesy and the integrator: a local frame is
    # meant for a few hundred km, the deepest sea is 11 km, and a heading is an angle.
    north_m: Optional[float] = field(default=None, metadata=check(min=-1e7, max=1e7))
    east_m: Optional[float] = field(default=None, metadata=check(min=-1e7, max=1e7))
    lat_deg: Optional[float] = field(default=None, metadata=check(min=-89.9, max=89.9))
    lon_deg: Optional[float] = field(default=None, metadata=check(min=-180.0, max=360.0))
    depth_m: float = field(default=0.0, metadata=check(min=0.0, max=11000.0))
    heading_deg: float = field(default=0.0, metadata=check(min=-360.0, max=360.0))

    def validate(self):
        local = self.north_m is not None or self.east_m is not None
        geo = self.lat_deg is not None or self.lon_deg is not None
        if local and geo:
            raise InputError("give north_m/east_m or lat_deg/lon_deg, not both", field="lat_deg")
        if geo and (self.lat_deg is None or self.lon_deg is None):
            raise InputError("give both lat_deg and lon_deg", field="lat_deg")

    def north_east(self, frame) -> tuple[float, float]:
        if self.lat_deg is not None:
            n, e = frame.to_ne(self.lat_deg, self.lon_deg)
            return float(n), float(e)
        return float(self.north_m or 0.0), float(self.east_m or 0.0)


@dataclass
class YoLeg:
    battery_position_m: float
    ballast_volume_m3: float


@dataclass
class YoMissionConfig:
    """Open-loop yo between two depths (the minimal mission before the Slocum controller)."""
    dive_to_m: float = field(metadata=check(gt=0))
    climb_to_m: float = field(metadata=check(min=0))
    dive: YoLeg
    climb: YoLeg
    fin_angle_rad: float = 0.0
    thruster_cmd: float = field(default=0.0, metadata=check(min=0))

    def validate(self):
        if self.climb_to_m >= self.dive_to_m:
            raise InputError(f"climb_to_m ({self.climb_to_m}) must be shallower than dive_to_m "
                             f"({self.dive_to_m})", field="climb_to_m")


@dataclass
class SlocumMissionConfig:
    """A real Slocum mission: the .mi file (relative to the scenario) and its .ma folder
    (default: the flight card's ``mafiles/`` beside ``missions/``). ``profile``: firmware
    profile (twr-10.5, bsd; slocum spec 8.2); ``masterdata``: the vendor's masterdata file,
    as shipped, whose table replaces the profile's. ``extctl_ini``: the backseat link's index
    map (default: found on the card, ``augdrake.backseat``)."""
    file: Path
    mafiles: Optional[Path] = None
    autoexec: Optional[Path] = None
    profile: str = "twr-10.5"
    masterdata: Optional[Path] = None
    extctl_ini: Optional[Path] = None


@dataclass
class MissionConfig:
    """Exactly one of: ``yo`` (open-loop depth switch) or ``slocum`` (a .mi mission)."""
    yo: Optional[YoMissionConfig] = None
    slocum: Optional[SlocumMissionConfig] = None

    def validate(self):
        if (self.yo is None) == (self.slocum is None):
            raise InputError("give exactly one of yo or slocum", field="yo")


# The sensor configs live beside their systems; the scenario only collects them.
from .sensors import UsblConfig  # noqa: E402
from .systems.navigation import NavigationConfig  # noqa: E402
from .vehicles.surface import SurfaceVehicleConfig  # noqa: E402
from .systems.range_sensors import AltimeterConfig, DvlConfig, MultibeamConfig  # noqa: E402


@dataclass
class SensorsConfig:
    """Range sensors (they need ``environment.bathymetry``); each off unless given."""
    altimeter: Optional[AltimeterConfig] = None
    dvl: Optional[DvlConfig] = None
    multibeam: Optional[MultibeamConfig] = None


# A vehicle's name becomes a folder and file names under --out (``<name>/bb_yo.dba``), a
# Drake system name prefix and a dba header field: letters, digits, '_', '-', '.', starting
# with a letter or digit, so no name (``..``, ``a/b``, a NUL byte) can leave the output folder.
_VEHICLE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def check_vehicle_name(name: str) -> None:
    if not _VEHICLE_NAME.fullmatch(name):
        raise InputError(f"{name!r} is not a vehicle name: 1-64 letters, digits, '_', '-' or "
                         "'.', starting with a letter or digit", field="name")


@dataclass
class SlocumState:
    """What a Slocum glider holds at launch, to resume a mission the way it was being flown
    (e.g. from the last surfacing's log): ``m_water_vx/vy``, its depth-averaged current
    estimate (LMC: x east, y magnetic north, m/s; the DR and waypoint aiming use it from the
    first cycle), and ``time_since_surface_s``, how long ago it last surfaced (the surfacing
    timers, no-comms and watchdog clocks run from then). A mission or autoexec.mi ``sensor:``
    line for m_water_vx/vy overrides this record, as it would on the glider."""
    m_water_vx: float = 0.0
    m_water_vy: float = 0.0
    time_since_surface_s: float = field(default=0.0, metadata=check(min=0))


@dataclass
class VehicleEntry:
    name: str
    vehicle: str  # shipped name (verification, field) or a YAML path relative to the scenario
    mission: MissionConfig
    start: StartPose = field(default_factory=StartPose)
    # Override the vehicle file's plant: dynamic (6-DOF) or kinematic (flight model).
    model: Optional[Literal["dynamic", "kinematic"]] = None
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    slocum_state: Optional[SlocumState] = None
    # Trim the vehicle for this deployment's water (lead added or removed, augdrake.vehicles.
    # ballast), e.g. {neutral_density_kg_m3: 1024} or {neutral_at_depth_m: 20}.
    ballast: Optional[Ballasting] = None

    def validate(self):
        if self.slocum_state is not None and self.mission.slocum is None:
            raise InputError("slocum_state needs a Slocum mission (mission.slocum)",
                             field="slocum_state")
        check_vehicle_name(self.name)


@dataclass
class SurfaceVehicleEntry:
    """A kinematic ASV (waypoints or following a glider) that may carry a USBL transceiver."""
    name: str
    vehicle: "SurfaceVehicleConfig"
    start: StartPose = field(default_factory=StartPose)
    # Gliders this ASV tracks with its USBL (each gets ``<glider>/usbl``).
    usbl_to: list[str] = field(default_factory=list)
    usbl: Optional["UsblConfig"] = None

    def validate(self):
        check_vehicle_name(self.name)


@dataclass
class EnvironmentConfig:
    # Shorthand for one uniform current (NED, m/s); or the full ``current`` section.
    current_ned_m_s: Optional[tuple[float, float, float]] = None
    current: Optional[CurrentConfig] = None
    # Shorthand for a constant density; or the full ``water`` section.
    water_density_kg_m3: Optional[float] = field(default=None, metadata=check(gt=900, lt=1100))
    water: Optional[WaterConfig] = None
    bathymetry: Optional[DemConfig] = None

    def validate(self):
        if self.current_ned_m_s is not None and self.current is not None:
            raise InputError("give current_ned_m_s or current, not both", field="current")
        if self.water_density_kg_m3 is not None and self.water is not None:
            raise InputError("give water_density_kg_m3 or water, not both", field="water")


@dataclass
class OutputsConfig:
    # Rows are logged at integrator step ends no closer than this (s of simulated time).
    sample_period_s: float = field(default=5.0, metadata=check(gt=0))
    plots: bool = True
    netcdf: bool = True
    # Every altimeter / DVL / multibeam ping to <vehicle>/*.csv as the run goes.
    sensor_logs: bool = True
    # Global attributes of every OG1 file a data centre expects and only the user knows
    # (institution, project, contributor_name, contributor_email, ...); they override the
    # writer's placeholders. Values are strings.
    og1_attributes: dict[str, str] = field(default_factory=dict)


@dataclass
class Scenario:
    name: str
    origin: Origin
    start_utc: str
    # At most a century: simulated time is carried as UTC datetimes and dba timestamps.
    duration_s: float = field(metadata=check(gt=0, max=100 * 365.25 * 86400))
    vehicles: list[VehicleEntry]
    description: str = ""
    surface_vehicles: list[SurfaceVehicleEntry] = field(default_factory=list)
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    simulator: dict[str, Any] = field(default_factory=dict)
    outputs: OutputsConfig = field(default_factory=OutputsConfig)
    # Every random process derives its seed from this one (per vehicle, per sensor).
    seed: int = field(default=0, metadata=check(min=0))
    # When every vehicle's mission has ended (Slocum missions; an open-loop yo never ends):
    # stop the run there, or drift on to duration_s.
    after_mission: Literal["stop", "drift"] = "stop"
    # Set by the loader, not by users.
    source: Optional[str] = None

    def validate(self):
        try:
            start_time(self.start_utc)
        except ValueError:
            raise InputError(f"not an ISO 8601 UTC time: {self.start_utc!r}",
                             field="start_utc") from None
        if not self.vehicles:
            raise InputError("a scenario needs at least one vehicle", field="vehicles")
        names = [v.name for v in self.vehicles] + [v.name for v in self.surface_vehicles]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise InputError(f"vehicle names must be unique: {', '.join(sorted(dup))}",
                             field="vehicles")
        gliders = {v.name for v in self.vehicles}
        for i, sv in enumerate(self.surface_vehicles):
            for g in sv.usbl_to:
                if g not in gliders:
                    raise InputError(f"usbl_to names an unknown glider {g!r}",
                                     field=f"surface_vehicles[{i}].usbl_to")
            follow = sv.vehicle.follow
            if follow is not None and follow.target not in gliders:
                raise InputError(f"follow.target {follow.target!r} is not a glider of this "
                                 "scenario", field=f"surface_vehicles[{i}].vehicle.follow.target")

    @property
    def base_dir(self) -> Path:
        return Path(self.source).parent if self.source else Path.cwd()

    def vehicle_params(self, entry: VehicleEntry) -> VehicleParams:
        import dataclasses
        p = load_vehicle(entry.vehicle if entry.vehicle in SHIPPED else
                         self.base_dir / entry.vehicle)
        p = dataclasses.replace(p, model=entry.model) if entry.model else p
        b = entry.ballast
        if b is None:
            return p
        if b.neutral_density_kg_m3 is not None:
            return reballast(p, b.neutral_density_kg_m3)
        rho = self.water_density_at(p.reference_density_kg_m3)(b.neutral_at_depth_m)
        return reballast(p, rho, b.neutral_at_depth_m)

    def water_density_at(self, reference_density: float):
        """depth (m) -> the scenario's water density (kg/m3) at the origin and start time, for
        a vehicle of this reference density (the water when the scenario gives none)."""
        env = self.environment
        if env.water is None:
            rho = env.water_density_kg_m3 or reference_density
            return lambda depth_m: rho
        from .environment.density import make_water_properties
        from .geo import LocalFrame
        water = make_water_properties(env.water, LocalFrame(self.origin.lat_deg,
                                                            self.origin.lon_deg))
        return lambda depth_m: float(water.density(0.0, 0.0, 0.0, depth_m))

    def pump_authority_warnings(self) -> list[str]:
        """'vehicle NAME cannot dive/climb ...' for every glider whose pump cannot take it
        down to its mission's deepest dive target, or back up, in this scenario's water."""
        out = []
        for entry in self.vehicles:
            p = self.vehicle_params(entry)
            depth = mission_dive_depth(entry)
            for msg in pump_authority(p, self.water_density_at(p.reference_density_kg_m3),
                                      depth):
                out.append(f"vehicle {entry.name} ({p.name}, {p.model}, dive target "
                           f"{depth:g} m) {msg}")
        return out

    def actuator_limit_warnings(self) -> list[str]:
        """A Slocum glider whose own settings (autoexec.mi, the mission) let the firmware
        command its pump beyond the vehicle's pump travel: it never reaches that position, so
        each inflection waits out the pump's 900 s timeout with ``x_inflecting`` set, when the
        firmware reads no altimeter (docs/slocum-firmware-rules.md)."""
        from .slocum.engine import _initial_sensors, pump_limit_cc, pump_name
        out = []
        for entry in self.vehicles:
            if entry.mission.slocum is None:
                continue
            p = self.vehicle_params(entry)
            mission = load_slocum_mission(entry.mission.slocum)
            s = _initial_sensors(mission, p.slocum_sensors())
            pumped = pump_name(mission.deep_pump)
            limit = pump_limit_cc(s, pumped)
            pump = p.actuators.ballast_volume_m3
            travel = min(-pump.min, pump.max) * 1e6
            if limit > travel + 1e-6:
                wheres = [mission.sensors[k].where() for k in
                          (f"f_{pumped}_safety_max", f"f_{pumped}_deadz_width")
                          if k in mission.sensors]
                out.append(f"vehicle {entry.name}: its Slocum settings let the pump go to "
                           f"x_{pumped}_max {limit:g} cc (f_{pumped}_safety_max - "
                           f"f_{pumped}_deadz_width{', ' + ', '.join(wheres) if wheres else ''}) "
                           f"but {p.name}'s pump travels {travel:g} cc: a command beyond it "
                           "is never reached and each inflection waits up to 900 s for it")
        return out

    def path(self, p) -> Path:
        """A path from the scenario file, resolved against the scenario's folder."""
        p = Path(p)
        return p if p.is_absolute() else self.base_dir / p

    def vehicle_seed(self, index: int) -> int:
        import numpy as np
        return int(np.random.SeedSequence([self.seed, index]).generate_state(1)[0])


# Slocum yo defaults (spec slocum.md 11.5 d_target_depth 12 m, 11.6 dive_to target_depth 10 m).
_DIVE_TARGET_ARGS = {"yo": ("d_target_depth", 12.0), "dive_to": ("target_depth", 10.0)}


def mission_dive_depth(entry: VehicleEntry) -> float:
    """The deepest dive target of a vehicle's mission (m): the open-loop yo's dive_to_m, or
    the deepest yo / dive_to target of a Slocum mission (u_mission_param references, >= 1e6,
    are skipped: the value is only known in flight)."""
    if entry.mission.yo is not None:
        return entry.mission.yo.dive_to_m
    depths = []
    for b in load_slocum_mission(entry.mission.slocum).behaviors:
        if b.name in _DIVE_TARGET_ARGS:
            arg, default = _DIVE_TARGET_ARGS[b.name]
            v = b.value(arg) if arg in b.args else default
            if 0.0 < v < 11000.0:
                depths.append(v)
    return max(depths, default=_DIVE_TARGET_ARGS["yo"][1])


def start_time(text: str) -> dt.datetime:
    t = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.timezone.utc)
    return t.astimezone(dt.timezone.utc)


def load_scenario(path: str | Path | None = None) -> Scenario:
    path = Path(path) if path else DEFAULT_SCENARIO
    if not path.exists():
        raise InputError("no such scenario file", file=str(path))
    data = config.load_yaml(path)
    scn = config.from_dict(Scenario, data, file=str(path))
    scn.source = str(path.resolve())
    lines = getattr(data, "key_lines", {})
    env = scn.environment
    if env.current is not None:
        resolve_paths(env.current, scn.base_dir)
    for section in (env.water, env.bathymetry):
        if section is not None and getattr(section, "file", None) is not None:
            section.file = scn.path(section.file)
    # Catch vehicle-file and mission-file problems before building anything.
    for i, v in enumerate(scn.vehicles):
        try:
            scn.vehicle_params(v)
        except InputError as e:
            if e.file is None or Path(e.file).exists():
                raise                   # a problem inside the vehicle file names that file
            # no such file: the scenario line that named it
            entry = data["vehicles"][i] if isinstance(data, dict) else None
            raise InputError(f"{e.message}: {e.file}", file=str(path),
                             line=getattr(entry, "key_lines", {}).get("vehicle"),
                             field=f"vehicles[{i}].vehicle") from None
        sl = v.mission.slocum
        if sl is not None:
            sl.file = scn.path(sl.file)
            if not sl.file.exists():
                raise InputError(f"mission file not found: {sl.file}", file=str(path),
                                 line=key_line(data, "vehicles", i, "mission", "slocum",
                                                "file"),
                                 field=f"vehicles[{i}].mission.slocum.file")
            for k in ("mafiles", "autoexec", "masterdata", "extctl_ini"):
                if getattr(sl, k) is not None:
                    setattr(sl, k, scn.path(getattr(sl, k)))
            from .slocum.defaults import PROFILE_NAMES
            if sl.profile not in PROFILE_NAMES:
                raise InputError(f"unknown firmware profile '{sl.profile}' (one of "
                                 f"{', '.join(PROFILE_NAMES)})", file=str(path),
                                 line=key_line(data, "vehicles", i, "mission", "slocum",
                                                "profile"),
                                 field=f"vehicles[{i}].mission.slocum.profile")
            if sl.extctl_ini is not None and not sl.extctl_ini.is_file():
                raise InputError(f"extctl.ini not found: {sl.extctl_ini}", file=str(path),
                                 line=key_line(data, "vehicles", i, "mission", "slocum",
                                                "extctl_ini"),
                                 field=f"vehicles[{i}].mission.slocum.extctl_ini")
            load_slocum_mission(sl)
        if (v.sensors.altimeter or v.sensors.dvl or v.sensors.multibeam) and \
                env.bathymetry is None:
            raise InputError("range sensors need environment.bathymetry", file=str(path),
                             line=key_line(data, "vehicles", i, "sensors"),
                             field=f"vehicles[{i}].sensors")
    from .simconfig import simulator_config_from_dict
    simulator_config_from_dict(scn.simulator, file=str(path), line=lines.get("simulator"))
    return scn


def key_line(data, *keys) -> int | None:
    """The line of the last key of a path through the loaded YAML (names and list indices):
    the deepest line known when a level is missing or has no lines."""
    line = None
    node = data
    for k in keys:
        try:
            if isinstance(k, str):
                line = getattr(node, "key_lines", {}).get(k, line)
            node = node[k]
        except (KeyError, IndexError, TypeError):
            break
    return line


def load_slocum_mission(cfg: SlocumMissionConfig):
    """Parse (and lint) the mission now, under the scenario's firmware profile: errors name
    the .mi/.ma file and line. A loadmission file (no behaviors) has nothing to fly."""
    from .slocum.mission import load_mission
    m = load_mission(cfg.file, cfg.mafiles, cfg.autoexec, profile=cfg.profile,
                     masterdata=cfg.masterdata)
    m.require_behaviors()
    return m
