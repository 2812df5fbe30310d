"""Environment builders: the water each vehicle feels (current, density, the seafloor under it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import Demultiplexer

from augdrake.environment.density import WaterConfig, make_water_properties
from augdrake.layouts import W_CURRENT_NED, W_DENSITY_KG_M3, W_SEAFLOOR_DEPTH_M, WATER_SIZE
from augdrake.scenario import EnvironmentConfig


@dataclass
class VehicleEnvironment:
    current_velocity_ned: OutputPort
    water_density_kg_m3: OutputPort
    current_system: object             # the VehicleOcean (its ``source``: the current field)
    water_system: object               # the same VehicleOcean
    water_at_vehicle: OutputPort | None = None     # augdrake.layouts.WATER_FIELDS
    seafloor_depth_m: OutputPort | None = None     # with a DEM: the bottom under the vehicle

    def current_now(self, root_context) -> np.ndarray:
        """The current at the vehicle now, unsampled (before the first sample is held)."""
        ocean = self.current_system
        return ocean.current_now(ocean.GetMyContextFromRoot(root_context))


def add_vehicle_environment(builder: DiagramBuilder, env: EnvironmentConfig, frame, start_utc,
                            name: str, position_ned: OutputPort, *, state: OutputPort = None,
                            dem=None, stream: int = 0,
                            reference_density: float = 1025.0) -> VehicleEnvironment:
    """The water at one vehicle: one ``<name>/ocean`` VehicleOcean reading the vehicle's
    ``state`` (12) if given, else its ``position_ned`` (3); ``dem`` (a LocalDem, needs
    ``state``) adds the seafloor under it. The current is sampled every
    ``env.current.sample_period_s`` (0: evaluated at each use), and so is a varying density."""
    from augdrake.systems.ocean import VehicleOcean

    if env.current is not None:
        current, period = env.current, env.current.sample_period_s
    else:
        current, period = tuple(env.current_ned_m_s or (0.0, 0.0, 0.0)), 0.0
    if env.water is not None and not (env.water.type == "constant"
                                      and isinstance(env.water.density_kg_m3, float)):
        water = make_water_properties(env.water, frame)
    else:
        water = float(env.water.density_kg_m3 if isinstance(env.water, WaterConfig)
                      else env.water_density_kg_m3 or reference_density)
    reads = state if state is not None else position_ned
    ocean = builder.AddNamedSystem(f"{name}/ocean", VehicleOcean(
        current, water, dem=dem, sample_period_s=period, frame=frame, start_utc=start_utc,
        stream=stream, input_size=reads.size(), name=f"{name}/ocean"))
    builder.Connect(reads, ocean.get_input_port())
    # Consumers of single fields read them through a C++ Demultiplexer of water_at_vehicle:
    # the ocean's own slice outputs are Python calcs, each run again whenever a sample
    # changes the held vector (measured: 2 more Python calls per 4 s tick than the
    # ZeroOrderHold path had, slower than before; the Demultiplexer's are C++).
    assert (W_CURRENT_NED, W_DENSITY_KG_M3, W_SEAFLOOR_DEPTH_M, WATER_SIZE) == (slice(0, 3), 3, 4, 5)
    fields = builder.AddNamedSystem(f"{name}/water_fields", Demultiplexer([3, 1, 1]))
    builder.Connect(ocean.GetOutputPort("water_at_vehicle"), fields.get_input_port())
    return VehicleEnvironment(
        fields.get_output_port(0), fields.get_output_port(1), ocean, ocean,
        water_at_vehicle=ocean.GetOutputPort("water_at_vehicle"),
        seafloor_depth_m=fields.get_output_port(2) if dem is not None else None)
