"""Environment builders: the current and water density each vehicle feels, and the seafloor."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, ZeroOrderHold

from augdrake.environment.density import WaterConfig
from augdrake.scenario import EnvironmentConfig


@dataclass
class VehicleEnvironment:
    current_velocity_ned: OutputPort
    water_density_kg_m3: OutputPort
    current_system: object
    water_system: object


def add_vehicle_environment(builder: DiagramBuilder, env: EnvironmentConfig, frame, start_utc,
                            name: str, position_ned: OutputPort, *, stream: int = 0,
                            reference_density: float = 1025.0) -> VehicleEnvironment:
    """Current and density at one vehicle (``<name>/ocean_current``, ``<name>/water``).

    Constant fields are C++ ConstantVectorSources (no Python in the derivative loop); spatial or
    time-varying ones are OceanCurrent / WaterProperties reading the vehicle's position."""
    from augdrake.systems.ocean import OceanCurrent, WaterProperties

    if env.current is not None:
        cur = builder.AddNamedSystem(f"{name}/ocean_current",
                                     OceanCurrent(env.current, frame, start_utc, stream=stream))
        builder.Connect(position_ned, cur.GetInputPort("position_ned"))
        current = cur.GetOutputPort("current_velocity_ned")
        if env.current.sample_period_s > 0:
            hold = builder.AddNamedSystem(f"{name}/current_hold",
                                          ZeroOrderHold(env.current.sample_period_s, 3))
            builder.Connect(current, hold.get_input_port())
            current = hold.get_output_port()
    else:
        cur = builder.AddNamedSystem(f"{name}/ocean_current", ConstantVectorSource(
            list(env.current_ned_m_s or (0.0, 0.0, 0.0))))
        current = cur.get_output_port()

    if env.water is not None and not (env.water.type == "constant"
                                      and isinstance(env.water.density_kg_m3, float)):
        water = builder.AddNamedSystem(f"{name}/water", WaterProperties(env.water, frame))
        builder.Connect(position_ned, water.GetInputPort("position_ned"))
        density = water.GetOutputPort("water_density_kg_m3")
    else:
        rho = (env.water.density_kg_m3 if isinstance(env.water, WaterConfig)
               else env.water_density_kg_m3 or reference_density)
        water = builder.AddNamedSystem(f"{name}/water", ConstantVectorSource([float(rho)]))
        density = water.get_output_port()
    return VehicleEnvironment(current, density, cur, water)
