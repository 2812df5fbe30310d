"""Builder: put a SlocumController on a glider (mission file -> actuator commands)."""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder, OutputPort

from augdrake.diagrams.glider import GliderPorts
from augdrake.slocum.mission import Mission
from augdrake.systems.slocum_controller import SlocumController

from augdrake.diagrams.glider import COMMAND_PORTS  # noqa: F401 (re-exported)


def add_slocum_controller(builder: DiagramBuilder, glider: GliderPorts, glider_status: OutputPort,
                          mission: Mission, *, origin_latlon=None, profile: str | None = None,
                          log_dir=None, **engine_options) -> SlocumController:
    """Add ``<glider>/slocum_controller`` reading ``glider_status`` and driving the glider's
    ``actuator_commands`` input. The thruster command is produced in the vehicle thruster's
    own units (``params.actuators.thruster.command``: volts or watts). The vehicle file's Slocum
    settings (``params.slocum``) are the engine's ``vehicle_sensors`` unless given."""
    thr = glider.params.actuators.thruster
    engine_options.setdefault("vehicle_sensors", glider.params.slocum_sensors())
    ctrl = builder.AddNamedSystem(f"{glider.name}/slocum_controller", SlocumController(
        mission, origin_latlon=origin_latlon, profile=profile, thruster_command=thr.command,
        thruster_command_max=thr.command_max, log_dir=log_dir, glider_name=glider.name,
        **engine_options))
    builder.Connect(glider_status, ctrl.GetInputPort("glider_status"))
    builder.Connect(ctrl.GetOutputPort("actuator_commands"), glider.actuator_commands)
    return ctrl
