"""The vectors that travel between one vehicle's systems, field by field, in SI units and NED.

Few ports carrying whole vectors (architecture.md): a port read is the expensive part of a
Python system in pydrake (~1 us of binding per ``Eval``), so the plant reads its commands and
the water around it as two vectors per derivative evaluation instead of seven scalars. Index
them by the constants below, never by a bare number; ``augdrake.status`` is the same contract
for the sensors' ``glider_status``.
"""

from __future__ import annotations

# ``actuator_commands``: what a controller asks of the actuators (plant input).
ACTUATOR_COMMAND_FIELDS: tuple[tuple[str, str], ...] = (
    ("battery_position_cmd_m", "m"),       # battery offset, + forward
    ("ballast_volume_cmd_m3", "m^3"),      # ballast V_b, + heavier
    ("fin_angle_cmd_rad", "rad"),          # rudder/fin angle
    ("thruster_cmd", "V or W"),            # as the vehicle file's thruster.command says
)
C_BATTERY_M, C_BALLAST_M3, C_FIN_RAD, C_THRUSTER = range(4)
ACTUATOR_COMMANDS_SIZE = len(ACTUATOR_COMMAND_FIELDS)

# ``actuator_state``: where the actuators are (plant output).
ACTUATOR_STATE_FIELDS: tuple[tuple[str, str], ...] = (
    ("battery_position_m", "m"),
    ("ballast_volume_m3", "m^3"),
    ("fin_angle_rad", "rad"),
    ("thrust_n", "N"),
    ("electrical_power_w", "W"),           # the thruster's
)
A_BATTERY_M, A_BALLAST_M3, A_FIN_RAD, A_THRUST_N, A_POWER_W = range(5)
ACTUATOR_STATE_SIZE = len(ACTUATOR_STATE_FIELDS)

# ``water_at_vehicle``: the ocean where the vehicle is (currents system output, plant input).
WATER_FIELDS: tuple[tuple[str, str], ...] = (
    ("current_north_m_s", "m/s"),
    ("current_east_m_s", "m/s"),
    ("current_down_m_s", "m/s"),
    ("density_kg_m3", "kg/m^3"),
    # the bottom under the vehicle, + down; none: augdrake.physics.glider.NO_BOTTOM (1e9 m)
    ("seafloor_depth_m", "m"),
)
W_CURRENT_NED = slice(0, 3)
W_DENSITY_KG_M3, W_SEAFLOOR_DEPTH_M = 3, 4
WATER_SIZE = len(WATER_FIELDS)
