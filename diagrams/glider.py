"""Builder for one glider: plant + actuators, wired and named ``<vehicle>/<system>``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.systems.actuators import SERVOS, Servos, Thruster
from augdrake.systems.glider_dynamics import GliderDynamics
from augdrake.vehicles.params import VehicleParams


@dataclass
class GliderPorts:
    """Handles to one glider's systems and the ports other builders connect to."""
    name: str
    params: VehicleParams
    plant: object
    servos: object      # the Diagram of the three servos (its context evaluates their ports)
    battery: object     # its leaves (set_servo_position, their state)
    pump: object
    fin: object
    thruster: object
    # Command inputs (connect a controller here).
    battery_position_cmd_m: InputPort
    ballast_volume_cmd_m3: InputPort
    fin_angle_cmd_rad: InputPort
    thruster_cmd: InputPort
    # Outputs.
    state: OutputPort
    position_ned: OutputPort
    velocity_ned: OutputPort
    angle_of_attack_rad: OutputPort
    speed_through_water_m_s: OutputPort
    battery_position_m: OutputPort
    ballast_volume_m3: OutputPort
    fin_angle_rad: OutputPort
    thrust_n: OutputPort
    electrical_power_w: OutputPort
    # Environment inputs of the plant, exposed only when the caller said it will connect them.
    current_velocity_ned: InputPort | None = None
    water_density_kg_m3: InputPort | None = None
    seafloor_depth_m: InputPort | None = None     # the plant's; unconnected = no bottom

    def set_initial_state(self, root_context, x0):
        """Set the plant's [eta, nu] in a root (diagram) context."""
        self.plant.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            np.asarray(x0, dtype=float))


def make_plant(params: VehicleParams):
    """The plant a vehicle file asks for (``model: dynamic | kinematic``)."""
    if params.model == "dynamic":
        return GliderDynamics(params)
    from augdrake.systems.flight_model import GliderFlightModel  # kinematic mode
    return GliderFlightModel(params)


def add_glider(builder: DiagramBuilder, params: VehicleParams, name: str | None = None, *,
               current: OutputPort | str = "still", density: OutputPort | str = "reference",
               ) -> GliderPorts:
    """Add a glider to ``builder``.

    ``current``: an OutputPort of NED water velocity (3), ``"still"`` to wire an explicit
    zero-current source (named ``<name>/still_water``), or ``"external"`` to leave the plant's
    input exposed in the returned ports for the caller to connect. ``density`` likewise: an
    OutputPort, ``"reference"`` (constant at the vehicle's reference density) or ``"external"``.
    """
    name = name or params.name
    act = params.actuators
    plant = builder.AddNamedSystem(f"{name}/plant", make_plant(params))
    servos = builder.AddNamedSystem(f"{name}/servos", Servos(act))
    battery, pump, fin = (servos.GetSubsystemByName(leaf) for leaf, *_ in SERVOS)
    thruster = builder.AddNamedSystem(
        f"{name}/thruster", Thruster(act.thruster, params.reference_density_kg_m3))

    for port in ("battery_position_m", "ballast_volume_m3", "fin_angle_rad"):
        builder.Connect(servos.GetOutputPort(port), plant.GetInputPort(port))
    builder.Connect(thruster.GetOutputPort("thrust_n"), plant.GetInputPort("thrust_n"))
    builder.Connect(plant.GetOutputPort("speed_through_water_m_s"),
                    thruster.GetInputPort("speed_through_water_m_s"))

    exposed = {}
    for port_name, source, default_value, default_label in (
            ("current_velocity_ned", current, [0.0, 0.0, 0.0], "still"),
            ("water_density_kg_m3", density, [params.reference_density_kg_m3], "reference")):
        port = plant.GetInputPort(port_name)
        if isinstance(source, OutputPort):
            builder.Connect(source, port)
        elif source == default_label:
            src = builder.AddNamedSystem(f"{name}/{default_label}_{port_name}",
                                         ConstantVectorSource(default_value))
            builder.Connect(src.get_output_port(), port)
        elif source == "external":
            exposed[port_name] = port
        else:
            raise ValueError(f"{port_name}: expected an OutputPort, '{default_label}' or "
                             f"'external', got {source!r}")

    return GliderPorts(
        name=name, params=params, plant=plant, servos=servos, battery=battery, pump=pump,
        fin=fin, thruster=thruster,
        battery_position_cmd_m=servos.GetInputPort("battery_position_cmd_m"),
        ballast_volume_cmd_m3=servos.GetInputPort("ballast_volume_cmd_m3"),
        fin_angle_cmd_rad=servos.GetInputPort("fin_angle_cmd_rad"),
        thruster_cmd=thruster.GetInputPort("thruster_cmd"),
        state=plant.GetOutputPort("state"),
        position_ned=plant.GetOutputPort("position_ned"),
        velocity_ned=plant.GetOutputPort("velocity_ned"),
        angle_of_attack_rad=plant.GetOutputPort("angle_of_attack_rad"),
        speed_through_water_m_s=plant.GetOutputPort("speed_through_water_m_s"),
        battery_position_m=servos.GetOutputPort("battery_position_m"),
        ballast_volume_m3=servos.GetOutputPort("ballast_volume_m3"),
        fin_angle_rad=servos.GetOutputPort("fin_angle_rad"),
        thrust_n=thruster.GetOutputPort("thrust_n"),
        electrical_power_w=thruster.GetOutputPort("electrical_power_w"),
        current_velocity_ned=exposed.get("current_velocity_ned"),
        water_density_kg_m3=exposed.get("water_density_kg_m3"),
        seafloor_depth_m=plant.GetInputPort("seafloor_depth_m"),
    )
