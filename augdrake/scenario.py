"""Scenario: everything one run needs, as plain dataclasses loaded strictly from YAML.

Paths inside a scenario (vehicle files, mission folders, data) are relative to the scenario
file. The simulator section is Drake's SimulatorConfig (field names as in Drake), overlaid on
the glider defaults of ``augdrake.simconfig``.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from . import config
from .config import check
from .errors import InputError
from .vehicles.params import SHIPPED, VehicleParams, load_vehicle

PACKAGE_SCENARIOS = Path(__file__).parent / "scenarios"
DEFAULT_SCENARIO = PACKAGE_SCENARIOS / "default.yaml"


@dataclass
class Origin:
    lat_deg: float = field(metadata=check(min=-89.9, max=89.9))
    lon_deg: float = field(metadata=check(min=-180.0, max=360.0))


@dataclass
class StartPose:
    north_m: float = 0.0
    east_m: float = 0.0
    depth_m: float = field(default=0.0, metadata=check(min=0.0))
    heading_deg: float = 0.0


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
class MissionConfig:
    yo: YoMissionConfig


@dataclass
class VehicleEntry:
    name: str
    vehicle: str  # shipped name (verification, field) or a YAML path relative to the scenario
    mission: MissionConfig
    start: StartPose = field(default_factory=StartPose)


@dataclass
class EnvironmentConfig:
    current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    water_density_kg_m3: Optional[float] = field(default=None, metadata=check(gt=900, lt=1100))


@dataclass
class OutputsConfig:
    # Rows are logged at integrator step ends no closer than this (s of simulated time).
    sample_period_s: float = field(default=5.0, metadata=check(gt=0))
    plots: bool = True
    netcdf: bool = True


@dataclass
class Scenario:
    name: str
    origin: Origin
    start_utc: str
    duration_s: float = field(metadata=check(gt=0))
    vehicles: list[VehicleEntry]
    description: str = ""
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    simulator: dict[str, Any] = field(default_factory=dict)
    outputs: OutputsConfig = field(default_factory=OutputsConfig)
    # Set by the loader, not by users.
    source: Optional[str] = None
    seed: int = 0

    def validate(self):
        try:
            start_time(self.start_utc)
        except ValueError:
            raise InputError(f"not an ISO 8601 UTC time: {self.start_utc!r}",
                             field="start_utc") from None
        if not self.vehicles:
            raise InputError("a scenario needs at least one vehicle", field="vehicles")
        names = [v.name for v in self.vehicles]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise InputError(f"vehicle names must be unique: {', '.join(sorted(dup))}",
                             field="vehicles")

    @property
    def base_dir(self) -> Path:
        return Path(self.source).parent if self.source else Path.cwd()

    def vehicle_params(self, entry: VehicleEntry) -> VehicleParams:
        if entry.vehicle in SHIPPED:
            return load_vehicle(entry.vehicle)
        return load_vehicle(self.base_dir / entry.vehicle)


def start_time(text: str) -> dt.datetime:
    t = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.timezone.utc)
    return t.astimezone(dt.timezone.utc)


def load_scenario(path: str | Path | None = None) -> Scenario:
    path = Path(path) if path else DEFAULT_SCENARIO
    if not path.exists():
        raise InputError("no such scenario file", file=str(path))
    scn = config.load(Scenario, path)
    scn.source = str(path.resolve())
    # Catch vehicle-file problems before building anything.
    for i, v in enumerate(scn.vehicles):
        scn.vehicle_params(v)
    from .simconfig import simulator_config_from_dict
    data = config.load_yaml(path)
    simulator_config_from_dict(scn.simulator, file=str(path),
                               line=getattr(data, "key_lines", {}).get("simulator"))
    return scn
