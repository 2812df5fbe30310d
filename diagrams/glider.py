"""Builder for one glider: its plant (with the actuators), wired and named
``<vehicle>/<system>``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, Multiplexer

from augdrake.layouts import ACTUATOR_COMMANDS_SIZE
from augdrake.physics import plant as pp
from augdrake.physics.glider import NO_BOTTOM
from augdrake.systems.glider_dynamics import GliderDynamics, set_rigid_state
from augdrake.vehicles.params import VehicleParams

# GliderPorts' scalar command inputs, in augdrake.layouts.ACTUATOR_COMMAND_FIELDS order.
COMMAND_PORTS = ("battery_position_cmd_m", "ballast_volume_cmd_m3", "fin_angle_cmd_rad",
                 "thruster_cmd")


@dataclass
class GliderPorts:
    """Handles to one glider's systems and the ports other builders connect to.

    Commands: connect a controller's ``actuator_commands`` vector to ``actuator_commands``;
    or the four scalar inputs (``battery_position_cmd_m`` ...), which are the inputs of a
    C++ Multiplexer added the first time one of them is asked for (then
    ``actuator_commands`` is taken)."""
    name: str
    params: VehicleParams
    plant: object
    builder: DiagramBuilder
    actuator_commands: InputPort      # the plant's (4, augdrake.layouts)
    water_at_vehicle: InputPort       # the plant's (5); connected unless exposed
    # Outputs.
    state: OutputPort                 # [eta, nu] (12), sliced off the plant's state in C++
    actuator_state: OutputPort        # (5, augdrake.layouts.ACTUATOR_STATE_FIELDS)
    position_ned: OutputPort
    velocity_ned: OutputPort
    angle_of_attack_rad: OutputPort
    speed_through_water_m_s: OutputPort
    battery_position_m: OutputPort
    ballast_volume_m3: OutputPort
    fin_angle_rad: OutputPort
    thrust_n: OutputPort
    electrical_power_w: OutputPort
    # [battery_position_m, ballast_volume_m3, fin_angle_rad, electrical_power_w]: the plant's
    # actuator states, sliced off its state in C++ like ``state``
    actuator_positions: OutputPort
    # The pieces of the water vector, exposed only when the caller said it will connect them
    # (inputs of the water Multiplexer; None when the plant's own input is exposed whole).
    current_velocity_ned: InputPort | None = None
    water_density_kg_m3: InputPort | None = None
    seafloor_depth_m: InputPort | None = None
    _command_mux: object = field(default=None, repr=False)

    def _command_input(self, i: int) -> InputPort:
        if self._command_mux is None:
            self._command_mux = self.builder.AddNamedSystem(
                f"{self.name}/commands", Multiplexer([1] * ACTUATOR_COMMANDS_SIZE))
            self.builder.Connect(self._command_mux.get_output_port(0), self.actuator_commands)
        return self._command_mux.get_input_port(i)

    battery_position_cmd_m = property(lambda self: self._command_input(0))
    ballast_volume_cmd_m3 = property(lambda self: self._command_input(1))
    fin_angle_cmd_rad = property(lambda self: self._command_input(2))
    thruster_cmd = property(lambda self: self._command_input(3))

    def state_at(self, root_context) -> np.ndarray:
        """The plant's [eta, nu] (12) in a root context (``state`` is the output of the C++
        slice, so it is evaluated in that system's context, not the plant's)."""
        return self.state.Eval(self.state.get_system().GetMyContextFromRoot(root_context))

    def set_initial_state(self, root_context, x0):
        """Set the plant's [eta, nu] (12) in a root (diagram) context; the actuators keep
        theirs (0, or what ``set_actuator_state`` set)."""
        set_rigid_state(self.plant.GetMyMutableContextFromRoot(root_context), x0)

    def set_actuator_state(self, root_context, *, battery_position_m=None,
                           ballast_volume_m3=None, fin_angle_rad=None,
                           electrical_power_w=None):
        """Set actuator positions (e.g. to start a glider mid-mission or at a trim)."""
        ctx = self.plant.GetMyMutableContextFromRoot(root_context)
        x = ctx.get_continuous_state_vector().CopyToVector()
        for i, v in ((pp.X_BATTERY_M, battery_position_m), (pp.X_BALLAST_M3, ballast_volume_m3),
                     (pp.X_FIN_RAD, fin_angle_rad), (pp.X_POWER_W, electrical_power_w)):
            if v is not None:
                x[i] = v
        ctx.SetContinuousState(x)


def make_plant(params: VehicleParams):
    """The plant a vehicle file asks for (``model: dynamic | kinematic``)."""
    if params.model == "dynamic":
        return GliderDynamics(params)
    from augdrake.systems.flight_model import GliderFlightModel  # kinematic mode
    return GliderFlightModel(params)


def add_glider(builder: DiagramBuilder, params: VehicleParams, name: str | None = None, *,
               current: OutputPort | str = "still", density: OutputPort | str = "reference",
               seafloor: OutputPort | str | None = None) -> GliderPorts:
    """Add a glider to ``builder``.

    ``current``: an OutputPort of NED water velocity (3), ``"still"`` to wire an explicit
    zero-current source, or ``"external"`` to leave it to the caller. ``density`` likewise:
    an OutputPort, ``"reference"`` (constant at the vehicle's reference density) or
    ``"external"``; ``seafloor``: an OutputPort of the depth of the bottom under the glider,
    None (no bottom) or ``"external"``. The plant's ``water_at_vehicle`` vector is built from
    the pieces by a C++ Multiplexer (``<name>/water_at_vehicle``), whose ``"external"`` inputs the
    returned ports expose; with both ``current`` and ``density`` ``"external"`` the plant's
    own ``water_at_vehicle`` input is exposed instead (connect a vector, e.g. the ocean's).
    """
    name = name or params.name
    plant = builder.AddNamedSystem(f"{name}/plant", make_plant(params))
    # The rigid-body 12 of the 16 states for every other system, in C++ (a Python output
    # port would cost a trampoline and three binding calls at each derivative evaluation
    # that reads the pose, e.g. the seafloor under the glider).
    split = builder.AddNamedSystem(f"{name}/state", Demultiplexer(
        [pp.RIGID_STATES, pp.NUM_PLANT_STATES - pp.RIGID_STATES]))
    builder.Connect(plant.GetOutputPort("full_state"), split.get_input_port(0))
    water_in = plant.GetInputPort("water_at_vehicle")
    exposed = {}
    if not (current == "external" and density == "external"):
        exposed = _water_mux(builder, name, water_in, params, current, density, seafloor)
    elif seafloor is not None:
        raise ValueError("seafloor: with current and density 'external' the caller connects "
                         "the whole water_at_vehicle vector")
    out = plant.GetOutputPort
    return GliderPorts(
        name=name, params=params, plant=plant, builder=builder,
        actuator_commands=plant.GetInputPort("actuator_commands"), water_at_vehicle=water_in,
        state=split.get_output_port(0), actuator_state=out("actuator_state"),
        position_ned=out("position_ned"), velocity_ned=out("velocity_ned"),
        angle_of_attack_rad=out("angle_of_attack_rad"),
        speed_through_water_m_s=out("speed_through_water_m_s"),
        battery_position_m=out("battery_position_m"), ballast_volume_m3=out("ballast_volume_m3"),
        fin_angle_rad=out("fin_angle_rad"), thrust_n=out("thrust_n"),
        electrical_power_w=out("electrical_power_w"),
        actuator_positions=split.get_output_port(1), **exposed)


def _water_mux(builder, name, water_in, params, current, density, seafloor) -> dict:
    """The water vector from its pieces: current (3), density, seafloor depth."""
    mux = builder.AddNamedSystem(f"{name}/water_at_vehicle", Multiplexer([3, 1, 1]))
    builder.Connect(mux.get_output_port(0), water_in)
    exposed = {}
    for i, (port_name, source, default_value, default_label) in enumerate((
            ("current_velocity_ned", current, [0.0, 0.0, 0.0], "still"),
            ("water_density_kg_m3", density, [params.reference_density_kg_m3], "reference"),
            ("seafloor_depth_m", "none" if seafloor is None else seafloor, [NO_BOTTOM],
             "none"))):
        port = mux.get_input_port(i)
        if isinstance(source, OutputPort):
            builder.Connect(source, port)
        elif source == default_label:
            label = "no_bottom" if default_label == "none" else f"{default_label}_{port_name}"
            src = builder.AddNamedSystem(f"{name}/{label}", ConstantVectorSource(default_value))
            builder.Connect(src.get_output_port(), port)
        elif source == "external":
            exposed[port_name] = port
        else:
            raise ValueError(f"{port_name}: expected an OutputPort, "
                             f"{'None' if default_label == 'none' else repr(default_label)} "
                             f"or 'external', got {source!r}")
    return exposed


def multiplexed(builder: DiagramBuilder, parts, name: str | None = None) -> OutputPort:
    """A Drake Multiplexer (C++: no Python per evaluation) of ``parts``: OutputPorts, or
    numbers / tuples of numbers for the entries nobody gives (constant sources). ``name``
    names it (and its constants ``<name>/constant_<i>``); None leaves them unnamed."""
    def add(system, label):
        return builder.AddSystem(system) if name is None else builder.AddNamedSystem(
            label, system)

    given = [isinstance(p, OutputPort) for p in parts]
    sizes = [p.size() if g else np.atleast_1d(p).size for p, g in zip(parts, given)]
    mux = add(Multiplexer(sizes), name)
    for i, (p, g) in enumerate(zip(parts, given)):
        if not g:
            p = add(ConstantVectorSource(np.atleast_1d(np.asarray(p, float))),
                    f"{name}/constant_{i}").get_output_port()
        builder.Connect(p, mux.get_input_port(i))
    return mux.get_output_port(0)


def connect_rigid_inputs(builder: DiagramBuilder, plant, *, battery_position_m=0.0,
                         ballast_volume_m3=0.0, fin_angle_rad=0.0, thrust_n=0.0,
                         current_velocity_ned=(0.0, 0.0, 0.0), water_density_kg_m3,
                         seafloor_depth_m=NO_BOTTOM) -> None:
    """Feed a plant built with ``actuators=False`` (the rigid body with its actuators
    imposed): each argument an OutputPort or a constant value, gathered into its
    ``actuator_state`` and ``water_at_vehicle`` vectors by C++ Multiplexers."""
    builder.Connect(multiplexed(builder, (battery_position_m, ballast_volume_m3, fin_angle_rad,
                                          thrust_n, 0.0)),
                    plant.GetInputPort("actuator_state"))
    builder.Connect(multiplexed(builder, (current_velocity_ned, water_density_kg_m3,
                                          seafloor_depth_m)),
                    plant.GetInputPort("water_at_vehicle"))
