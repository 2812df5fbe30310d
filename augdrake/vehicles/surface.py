"""Kinematic surface vehicle (ASV): config, guidance and kinematics, Drake-free.

The ASV is the USBL platform of a multi-vehicle run, so what matters is where it is, not how
its hull responds to waves: a unicycle on the sea surface whose speed through the water and
heading follow their commands with first-order lags and rate limits, drifting with the surface
current. The Drake system (``augdrake.systems.surface_vehicle``) holds the state and calls
these functions.

Continuous state ``[north, east, heading, speed]`` (m, m, rad, m/s through the water).

Guidance runs at a fixed period (an autopilot tick, default 4 s = the glider's
``u_cycle_time``, so its events coincide with the controllers' and add no integrator step
breaks). Both modes ask for a *ground* velocity and then steer the *water* velocity
``v_ground - current``, which crabs into a cross current instead of being swept off the line:

- ``waypoints``: head for the next waypoint at ``cruise_speed_m_s`` over ground; a waypoint
  within ``acceptance_radius_m`` is reached; after the last one hold station on it
  (``at_end: hold``) or start again from the first (``at_end: loop``).
- ``follow``: keep station at a fixed NED offset from a target (a glider's ``state``): the
  target's ground velocity plus a proportional closing velocity ``gain * error``, capped at the
  maximum speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from augdrake.config import check
from augdrake.errors import InputError

# Continuous state layout.
S_NORTH, S_EAST, S_HEADING, S_SPEED = range(4)
NUM_STATES = 4
# Discrete (guidance) state layout: the commands held between guidance ticks.
G_WAYPOINT, G_HEADING_CMD, G_SPEED_CMD = range(3)
NUM_GUIDANCE = 3


@dataclass
class SurfaceWaypoint:
    lat_deg: float = field(metadata=check(min=-89.9, max=89.9))
    lon_deg: float = field(metadata=check(min=-180.0, max=360.0))


@dataclass
class FollowConfig:
    """Station keeping at ``(offset_north_m, offset_east_m)`` from a target vehicle."""
    target: str = field(default="", metadata=check(doc="name of the vehicle to follow "
                                                       "(used by the scenario wiring)"))
    offset_north_m: float = 0.0
    offset_east_m: float = 0.0
    gain_1_s: float = field(default=0.02, metadata=check(
        gt=0, doc="closing velocity per metre of station error (1/s)"))


@dataclass
class SurfaceVehicleConfig:
    max_speed_m_s: float = field(default=2.0, metadata=check(gt=0))
    cruise_speed_m_s: float = field(default=1.5, metadata=check(gt=0))
    speed_time_constant_s: float = field(default=10.0, metadata=check(gt=0))
    max_accel_m_s2: float = field(default=0.2, metadata=check(gt=0))
    heading_time_constant_s: float = field(default=5.0, metadata=check(gt=0))
    max_turn_rate_deg_s: float = field(default=10.0, metadata=check(gt=0))
    guidance_period_s: float = field(default=4.0, metadata=check(
        gt=0, doc="autopilot tick; a multiple of u_cycle_time adds no step breaks"))
    waypoints: list[SurfaceWaypoint] = field(default_factory=list)
    acceptance_radius_m: float = field(default=20.0, metadata=check(gt=0))
    at_end: Literal["hold", "loop"] = "hold"
    follow: FollowConfig | None = None
    transducer_depth_m: float = field(default=1.0, metadata=check(
        min=0, doc="depth of the USBL transceiver below the hull"))
    min_steer_speed_m_s: float = field(default=0.05, metadata=check(
        min=0, doc="below this commanded speed the heading is held (no spinning on station)"))

    @property
    def mode(self) -> str:
        return "follow" if self.follow is not None else "waypoints"

    def validate(self):
        if self.follow is not None and self.waypoints:
            raise InputError("give waypoints or follow, not both", field="follow")
        if self.follow is None and not self.waypoints:
            raise InputError("a surface vehicle needs waypoints or follow", field="waypoints")
        if self.cruise_speed_m_s > self.max_speed_m_s:
            raise InputError(f"must be <= max_speed_m_s ({self.max_speed_m_s})",
                             field="cruise_speed_m_s")


def wrap_pi(a: float) -> float:
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def waypoints_ne(cfg: SurfaceVehicleConfig, frame) -> np.ndarray:
    """The waypoints in the local frame, [k, 2] (north, east)."""
    if not cfg.waypoints:
        return np.zeros((0, 2))
    n, e = frame.to_ne([w.lat_deg for w in cfg.waypoints], [w.lon_deg for w in cfg.waypoints])
    return np.column_stack([np.atleast_1d(n), np.atleast_1d(e)]).astype(float)


def target_ground_velocity_ne(x12) -> tuple[float, float]:
    """North/east ground velocity of a plant ``state`` (body velocities rotated to NED)."""
    phi, theta, psi = x12[3], x12[4], x12[5]
    u, v, w = x12[6], x12[7], x12[8]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    vn = cp * ct * u + (-sp * cf + cp * st * sf) * v + (sp * sf + cp * cf * st) * w
    ve = sp * ct * u + (cp * cf + sf * st * sp) * v + (-cp * sf + st * sp * cf) * w
    return vn, ve


def station_velocity(cfg: SurfaceVehicleConfig, pos, station, target_vel, gain) -> tuple:
    """Ground velocity that holds ``station`` moving at ``target_vel``: feed-forward plus a
    proportional closing speed capped at the maximum speed."""
    dn, de = station[0] - pos[0], station[1] - pos[1]
    d = math.hypot(dn, de)
    if d < 1e-9:
        return target_vel[0], target_vel[1]
    close = min(gain * d, cfg.max_speed_m_s) / d
    return target_vel[0] + close * dn, target_vel[1] + close * de


def guidance(cfg: SurfaceVehicleConfig, pos, heading: float, wp_index: int,
             waypoints: np.ndarray, current_ne, target_state=None) -> tuple[int, float, float]:
    """One autopilot tick -> (waypoint index, heading command, speed command through water).

    ``wp_index == len(waypoints)`` means the list is done (holding on the last one)."""
    if cfg.follow is not None:
        if target_state is None:
            raise RuntimeError("follow mode needs the target_state input connected")
        f = cfg.follow
        station = (target_state[0] + f.offset_north_m, target_state[1] + f.offset_east_m)
        vg = station_velocity(cfg, pos, station, target_ground_velocity_ne(target_state),
                              f.gain_1_s)
    else:
        k = len(waypoints)
        i = int(wp_index)
        # Several waypoints may lie inside the acceptance circle: pass them all this tick
        # (bounded by k so a looping list of coincident points cannot spin forever).
        for _ in range(k):
            if i >= k:
                break
            if math.hypot(waypoints[i, 0] - pos[0], waypoints[i, 1] - pos[1]) \
                    >= cfg.acceptance_radius_m:
                break
            i += 1
            if i == k and cfg.at_end == "loop" and k > 1:
                i = 0
        if i >= k:
            # Hold on the last waypoint; the same gain as follow's default keeps it gentle.
            vg = station_velocity(cfg, pos, waypoints[-1], (0.0, 0.0), FollowConfig().gain_1_s)
        else:
            dn, de = waypoints[i, 0] - pos[0], waypoints[i, 1] - pos[1]
            d = math.hypot(dn, de)
            s = cfg.cruise_speed_m_s / d
            vg = (s * dn, s * de)
        wp_index = i
    wn, we = vg[0] - current_ne[0], vg[1] - current_ne[1]
    speed = math.hypot(wn, we)
    if speed < cfg.min_steer_speed_m_s:
        return int(wp_index), float(heading), float(speed)
    return int(wp_index), math.atan2(we, wn), min(speed, cfg.max_speed_m_s)


def derivatives(cfg: SurfaceVehicleConfig, s, heading_cmd: float, speed_cmd: float,
                current_ne) -> tuple[float, float, float, float]:
    """d/dt [north, east, heading, speed]: rate-limited first-order heading and speed
    responses (heading along the shorter way round), position = speed along the heading plus
    the surface current."""
    psi, u = s[S_HEADING], s[S_SPEED]
    r_max = math.radians(cfg.max_turn_rate_deg_s)
    r = min(max(wrap_pi(heading_cmd - psi) / cfg.heading_time_constant_s, -r_max), r_max)
    a = min(max((speed_cmd - u) / cfg.speed_time_constant_s, -cfg.max_accel_m_s2),
            cfg.max_accel_m_s2)
    return (u * math.cos(psi) + current_ne[0], u * math.sin(psi) + current_ne[1], r, a)


def state12(s, current_ne, yaw_rate: float, out=None) -> np.ndarray:
    """The glider plant's ``state`` layout for the ASV: NED position with z = 0, level
    attitude, body velocities over ground (speed through water plus the current in body axes,
    as the glider's nu is over ground)."""
    x = np.zeros(12) if out is None else out
    psi, u = s[S_HEADING], s[S_SPEED]
    c, sn = math.cos(psi), math.sin(psi)
    x[0], x[1] = s[S_NORTH], s[S_EAST]
    x[5] = psi
    x[6] = u + c * current_ne[0] + sn * current_ne[1]
    x[7] = -sn * current_ne[0] + c * current_ne[1]
    x[11] = yaw_rate
    return x
