"""The per-vehicle ``glider_status`` vector: what the vehicle's own sensors and navigation
report (what the Slocum firmware sees as m_* values), in SI units.

It is the contract between the sensor/navigation systems (which write it) and the controller,
backseat interface and logs (which read it). Index it by name with ``STATUS_INDEX`` (or the
``S_*`` constants); never by a bare number. NaN marks a value that is not available (e.g. the
altitude with no bottom lock); the ``*_valid`` flags are 1.0 or 0.0.
"""

from __future__ import annotations

# (name, unit, meaning). Order is the vector layout.
STATUS_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("depth_m", "m", "depth from the pressure sensor (m_depth)"),
    ("pressure_pa", "Pa", "gauge water pressure (m_pressure, without the atmosphere)"),
    ("altitude_m", "m", "height above the seafloor from the altimeter (m_altitude); NaN if none"),
    ("altitude_valid", "1", "1 when the altimeter has a good return"),
    ("roll_rad", "rad", "roll, + starboard down (m_roll)"),
    ("pitch_rad", "rad", "pitch, + nose up (m_pitch)"),
    ("heading_rad", "rad", "true heading, 0 = north, clockwise (from the attitude sensor)"),
    ("magnetic_heading_rad", "rad", "compass heading = true - declination (m_heading)"),
    ("roll_rate_rad_s", "rad/s", "body rate p"),
    ("pitch_rate_rad_s", "rad/s", "body rate q"),
    ("yaw_rate_rad_s", "rad/s", "body rate r"),
    ("depth_rate_m_s", "m/s", "d(depth)/dt, + descending (m_depth_rate)"),
    ("speed_m_s", "m/s", "horizontal speed estimate (m_speed)"),
    ("dr_lat_deg", "deg", "dead-reckoned latitude (m_lat)"),
    ("dr_lon_deg", "deg", "dead-reckoned longitude (m_lon)"),
    ("gps_lat_deg", "deg", "last GPS fix latitude (m_gps_lat); NaN before the first fix"),
    ("gps_lon_deg", "deg", "last GPS fix longitude (m_gps_lon)"),
    ("gps_valid", "1", "1 while the GPS has a current fix (antenna out of the water)"),
    ("gps_fix_time_s", "s", "simulation time of the last fix; NaN before the first"),
    ("water_vx_m_s", "m/s", "estimated depth-averaged current, east (m_water_vx)"),
    ("water_vy_m_s", "m/s", "estimated depth-averaged current, north (m_water_vy)"),
    ("true_lat_deg", "deg", "true latitude (simulation truth, for logs only)"),
    ("true_lon_deg", "deg", "true longitude (simulation truth, for logs only)"),
    ("fin_angle_rad", "rad", "measured fin angle (m_fin)"),
    ("battery_position_m", "m", "measured battery offset, + forward (m_battpos in SI)"),
    ("ballast_volume_m3", "m^3", "measured ballast V_b, + heavier (Slocum pumped cc = -1e6 V_b)"),
    ("thruster_power_w", "W", "thruster electrical power"),
    ("vertical_speed_m_s", "m/s", "true vertical speed, + up"),
    ("speed_through_water_m_s", "m/s", "true speed through the water"),
    # Appended by navigation/energy (issue 4): abend needs the battery state, and waypoint
    # logic needs the LMC position without re-deriving the LMC convention (magnetic rotation).
    ("battery_voltage_v", "V", "battery terminal voltage (m_battery); NaN without a battery model"),
    ("coulomb_amphr_total", "A h", "charge drawn since the start (m_coulomb_amphr_total)"),
    ("battery_remaining_ah", "A h", "usable charge left (capacity - drawn)"),
    ("x_lmc_m", "m", "dead-reckoned LMC x, east of the LMC origin rotated to magnetic (m_x_lmc)"),
    ("y_lmc_m", "m", "dead-reckoned LMC y, magnetic north (m_y_lmc)"),
)

STATUS_NAMES = tuple(f[0] for f in STATUS_FIELDS)
STATUS_INDEX = {name: i for i, name in enumerate(STATUS_NAMES)}
STATUS_SIZE = len(STATUS_FIELDS)

globals().update({f"S_{name.upper()}": i for name, i in STATUS_INDEX.items()})
