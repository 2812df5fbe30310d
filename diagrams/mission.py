"""build_mission_diagram(scenario): every vehicle of a scenario, its mission and environment."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.diagrams.glider import GliderPorts, add_glider
from augdrake.scenario import Scenario, VehicleEntry
from augdrake.systems.yo_controller import YoCommands, YoController


@dataclass
class VehicleHandles:
    entry: VehicleEntry
    glider: GliderPorts
    controller: YoController

    def initial_state(self) -> np.ndarray:
        s = self.entry.start
        x = np.zeros(12)
        x[0], x[1], x[2], x[5] = s.north_m, s.east_m, s.depth_m, math.radians(s.heading_deg)
        return x


def add_yo_controller(builder: DiagramBuilder, glider: GliderPorts, yo) -> YoController:
    ctrl = builder.AddNamedSystem(f"{glider.name}/controller", YoController(
        dive_to_m=yo.dive_to_m, climb_to_m=yo.climb_to_m,
        dive=YoCommands(yo.dive.battery_position_m, yo.dive.ballast_volume_m3),
        climb=YoCommands(yo.climb.battery_position_m, yo.climb.ballast_volume_m3),
        fin_angle_rad=yo.fin_angle_rad, thruster_cmd=yo.thruster_cmd))
    builder.Connect(glider.state, ctrl.GetInputPort("state"))
    for port in ("battery_position_cmd_m", "ballast_volume_cmd_m3", "fin_angle_cmd_rad",
                 "thruster_cmd"):
        builder.Connect(ctrl.GetOutputPort(port), getattr(glider, port))
    return ctrl


def build_mission_diagram(scenario: Scenario):
    """Returns (diagram, {vehicle name: VehicleHandles})."""
    builder = DiagramBuilder()
    env = scenario.environment
    current = builder.AddNamedSystem("environment/uniform_current",
                                     ConstantVectorSource(list(env.current_ned_m_s)))
    handles = {}
    for entry in scenario.vehicles:
        params = scenario.vehicle_params(entry)
        density = "reference"
        if env.water_density_kg_m3 is not None:
            density = builder.AddNamedSystem(
                f"{entry.name}/water_density",
                ConstantVectorSource([env.water_density_kg_m3])).get_output_port()
        glider = add_glider(builder, params, entry.name, current=current.get_output_port(),
                            density=density)
        ctrl = add_yo_controller(builder, glider, entry.mission.yo)
        handles[entry.name] = VehicleHandles(entry, glider, ctrl)
    diagram = builder.Build()
    diagram.set_name(f"scenario:{scenario.name}")
    return diagram, handles
