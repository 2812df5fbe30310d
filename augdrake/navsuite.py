"""One vehicle's navigation suite as plain Python (no Drake): the per-tick work of the pressure
sensor, attitude sensor (IMU), compass, GPS, dead reckoning with the current estimate, battery
and the ``glider_status`` vector, composed by :class:`NavigationSuiteModel`.

``augdrake.systems.navigation.NavigationSuite`` is the one LeafSystem around it (issue 24: one
system per concern; a Python system's cost in pydrake is per system and per port, not per
line). Each job is a small class over the sensor and navigation functions of
``augdrake.sensors`` and ``augdrake.navigation``, testable without a Context.

Timing (why it looks like this): the instantaneous sensors (pressure, attitude, compass) are
functions of the plant state with noise drawn once per sample period from (seed, stream,
sample index), so reading them at the controller's tick is a sample at that tick. The stateful
jobs (GPS acquisition, dead reckoning, energy) keep a flat float state; ``advance`` computes
the state their update at time t stores, and is idempotent at a fixed t, so the controller
reading the suite at its tick sees this cycle's values (no one-cycle lag, as on the glider,
where navigation runs before the behaviours in each cycle). A 1 Hz GPS check is not worth
86 400 integrator step breaks per day: the antenna's surfacing time is interpolated between
4 s samples, so the first fix comes at the first tick at or after surfacing + TTFF.

Noise defaults follow environment.md section 8 (pressure sigma 0.002 bar, resolution
0.0001 bar; attitude 0.1 deg; compass 0.5 deg; GPS 2.5 m per axis).
"""

from __future__ import annotations

import math

import numpy as np
from pyproj.enums import TransformDirection

from . import layouts as L
from . import navigation as N
from . import sensors as S
from . import status as ST
from .geo import LocalFrame
from .physics.actuators import drawn_power_w

STATE_SIZE = 12
# Layouts of the suite's per-sensor outputs (index by these names).
P_PRESSURE_PA, P_DEPTH_M, P_VALID = range(3)
PRESSURE_SIZE = 3
A_ROLL, A_PITCH, A_HEADING, A_P, A_Q, A_R = range(6)
ATTITUDE_SIZE = 6
F_VALID, F_LAT, F_LON, F_TIME, F_NORTH, F_EAST = range(6)
GPS_FIX_SIZE = 6
B_VOLTAGE, B_AMPHR, B_REMAINING_AH, B_POWER_W, B_ENERGY_J = range(5)
BATTERY_SIZE = 5

# A thruster drawing more than this is "on" for the dead-reckoning speed estimate.
THRUSTER_ON_W = 0.5
# Density the battery's pump work assumes when no water density is given.
DEFAULT_DENSITY_KG_M3 = 1025.0

_INVERSE = TransformDirection.INVERSE


def _floats(s) -> list:
    """A new list of Python floats (numpy scalars would carry their overhead into every
    operation of a job's step; the arithmetic is the same IEEE either way)."""
    return s.tolist() if type(s) is np.ndarray else list(s)


def _given(v):
    """None for a value that is not given (NaN marks it in a vector port)."""
    return None if v != v else v


class PressureModel:
    """m_pressure (Pa, gauge, noisy, quantized) and m_depth (the glider's 0.1 bar/m rule)."""

    def __init__(self, cfg: S.PressureSensorConfig, lat_deg: float):
        self.cfg, self.lat = cfg, float(lat_deg)
        self._noise = S.NoiseStream(cfg.seed, S.STREAM_PRESSURE, 1)
        self._table = S.Teos10Table(self.lat) if cfg.model == "teos10" else None

    def measure(self, t: float, depth_m: float, density_kg_m3: float | None = None):
        """(m_pressure, m_depth) at t; ``density_kg_m3`` None: the config's (hydrostatic)."""
        rho = self.cfg.density_kg_m3 if density_kg_m3 is None else density_kg_m3
        z = self._noise.normals(S.sample_index(t, self.cfg.sample_period_s))
        return S.measure_pressure(self.cfg, depth_m, self.lat, rho, z[0], self._table)


class AttitudeModel:
    """[roll, pitch, true heading in [0, 2pi), p, q, r] with bias and noise held per period."""

    def __init__(self, cfg: S.ImuConfig):
        self.cfg = cfg
        self._noise = S.NoiseStream(cfg.seed, S.STREAM_ATTITUDE, 6)

    def measure(self, t: float, x) -> tuple:
        z = self._noise.normals(S.sample_index(t, self.cfg.sample_period_s))
        return S.measure_attitude(self.cfg, x[3], x[4], x[5], x[9], x[10], x[11], z)


class CompassModel:
    """m_heading = wrap(psi - D + deviation + noise), noise held per sample period."""

    def __init__(self, cfg: S.CompassConfig):
        self.cfg = cfg
        self._noise = S.NoiseStream(cfg.seed, S.STREAM_COMPASS, 1)

    def measure(self, t: float, psi_true: float) -> float:
        z = self._noise.normals(S.sample_index(t, self.cfg.sample_period_s))
        return S.magnetic_heading(self.cfg, psi_true, z[0])


class GpsModel:
    """Surface-only GPS: the acquisition state of ``augdrake.sensors`` (G_* fields) and the
    fix vector [valid, lat_deg, lon_deg, fix_time_s, north_m, east_m] (``valid`` 1 only while
    a current fix exists; the rest hold the last fix, NaN before the first)."""

    def __init__(self, cfg: S.GpsConfig, frame: LocalFrame):
        self.cfg, self.frame = cfg, frame
        self._noise = S.NoiseStream(cfg.seed, S.STREAM_GPS, 2)

    def initial(self, depth_m: float = 0.0, t: float = 0.0) -> np.ndarray:
        return S.gps_initial_state(depth_m, t)

    def advance(self, s, t: float, x) -> list:
        """The state at t (a new list of Python floats) from ``s`` (a list or an array)."""
        s = _floats(s)
        if S.gps_step(self.cfg, s, t, x[2]):
            k = S.sample_index(t, self.cfg.check_period_s)
            S.gps_take_fix(self.cfg, s, t, x[0], x[1], self._noise.normals(k), self.frame)
        return s

    @staticmethod
    def fix(s) -> list:
        return [s[S.G_VALID], s[S.G_LAST_LAT], s[S.G_LAST_LON], s[S.G_LAST_TIME],
                s[S.G_LAST_N], s[S.G_LAST_E]]


class DeadReckoningModel:
    """Slocum dead reckoning and depth-averaged current (``augdrake.navigation``) from the
    suite's own measurements: m_depth, m_pitch, m_heading and the GPS fixes in LMC."""

    def __init__(self, cfg: N.NavConfig, mag_var_rad: float = 0.0,
                 initial_north_east=(0.0, 0.0), initial_water_vxy=(0.0, 0.0)):
        self.cfg, self.mag_var = cfg, float(mag_var_rad)
        self.x0 = N.lmc_from_ne(initial_north_east[0], initial_north_east[1], self.mag_var)
        self.water0 = (float(initial_water_vxy[0]), float(initial_water_vxy[1]))

    def initial(self, depth_m: float = 0.0, t: float = 0.0) -> np.ndarray:
        return N.nav_initial_state(self.cfg, *self.x0, depth_m=depth_m, t=t,
                                   water_vxy=self.water0)

    def advance(self, s, t: float, depth_m: float, pitch_rad: float, heading_mag_rad: float,
                gps_state, thruster_w: float, current_ned=None) -> list:
        """The state at t (a new list of Python floats) from ``s`` (a list or an array)."""
        valid = gps_state[S.G_VALID] > 0.5
        gx = gy = math.nan
        if valid:
            gx, gy = N.lmc_from_ne(gps_state[S.G_LAST_N], gps_state[S.G_LAST_E], self.mag_var)
        s = _floats(s)
        N.nav_step(self.cfg, s, t, depth_m, pitch_rad, heading_mag_rad, valid, gx, gy,
                   thruster_w > THRUSTER_ON_W, current_ned)
        return s

    def latlon(self, frame: LocalFrame, x_lmc: float, y_lmc: float):
        """LMC -> (lat, lon) in degrees."""
        n, e = N.ne_from_lmc(x_lmc, y_lmc, self.mag_var)
        lat, lon = frame.to_latlon(n, e)
        return float(lat), float(lon)


class EnergyModel:
    """Battery charge and voltage (m_coulomb_amphr_total, m_battery) from actuator work: the
    E_* state of ``augdrake.sensors`` and the output [voltage_v, amphr_total, remaining_ah,
    mean power over the last interval (W), energy_j]."""

    def __init__(self, cfg: S.EnergyConfig, lat_deg: float):
        self.cfg = cfg
        self.g = S.gravity(lat_deg)

    def initial(self, act=None, t: float = 0.0) -> np.ndarray:
        if act is None:
            return S.energy_initial_state(t=t)
        return S.energy_initial_state(act[L.A_BALLAST_M3], act[L.A_BATTERY_M], act[L.A_FIN_RAD],
                                      t)

    def advance(self, s, t: float, depth_m: float, act, density_kg_m3: float | None
                ) -> list:
        """The state at t (a new list of Python floats) from ``s`` (a list or an array)."""
        rho = DEFAULT_DENSITY_KG_M3 if density_kg_m3 is None else density_kg_m3
        s = _floats(s)
        S.energy_step(self.cfg, s, t, act[L.A_BALLAST_M3], act[L.A_BATTERY_M],
                      act[L.A_FIN_RAD], rho * self.g * max(depth_m, 0.0), act[L.A_POWER_W])
        return s

    def battery(self, s) -> list:
        ah = s[S.E_CHARGE_AH]
        v = S.battery_voltage(self.cfg, ah, s[S.E_POWER_W])
        return [v, ah, self.cfg.capacity_ah - ah, s[S.E_POWER_W], s[S.E_ENERGY_J]]


def vertical_speed_up(x) -> float:
    """-dz/dt over ground from the Euler angles and body velocities of ``state``."""
    phi, th = x[3], x[4]
    zdot = -math.sin(th) * x[6] + math.cos(th) * math.sin(phi) * x[7] \
        + math.cos(th) * math.cos(phi) * x[8]
    return -zdot


class LatLons:
    """(true lat, true lon, DR lat, DR lon), memoized for repeated reads of one tick. Two
    scalar calls of the frame's transformer (pyproj's point path, ~1 us each; the same PROJ
    operation as LocalFrame.to_latlon, whose array path costs ~6 us here)."""

    def __init__(self, frame: LocalFrame, mag_var_rad: float):
        self.frame, self.mag_var = frame, float(mag_var_rad)
        # navigation.ne_from_lmc's rotation, its cosine and sine taken once
        self._c, self._s = math.cos(self.mag_var), math.sin(self.mag_var)
        self._key = None
        self._ll = (math.nan,) * 4

    def __call__(self, n_true, e_true, x_lmc, y_lmc):
        key = (n_true, e_true, x_lmc, y_lmc)
        if key != self._key:
            c, s = self._c, self._s
            n_dr, e_dr = x_lmc * s + y_lmc * c, x_lmc * c - y_lmc * s
            tf = self.frame._tf
            lon_t, lat_t = tf.transform(float(e_true), float(n_true), direction=_INVERSE)
            lon_d, lat_d = tf.transform(float(e_dr), float(n_dr), direction=_INVERSE)
            self._key = key
            self._ll = (lat_t, lon_t, lat_d, lon_d)
        return self._ll


class Tick:
    """What the suite measures and stores at one time: the sensor readings and the advanced
    states (``state``: the flat discrete state the update stores), and the plant state ``x``,
    actuators ``act`` and water (or None) they came from."""
    __slots__ = ("t", "pressure", "attitude", "heading", "gps", "nav", "energy", "state", "x",
                 "act", "water")

    def __init__(self, t, pressure, attitude, heading, gps, nav, energy, state, x, act,
                 water=None):
        self.t, self.pressure, self.attitude, self.heading = t, pressure, attitude, heading
        self.gps, self.nav, self.energy, self.state = gps, nav, energy, state
        self.x, self.act, self.water = x, act, water


class NavigationSuiteModel:
    """The whole suite: one ``advance`` per tick from the plant state ``x`` (12), the
    actuators (``augdrake.layouts`` actuator_state) and the water (water_at_vehicle, or None;
    NaN entries: not given), and the ``glider_status`` vector from it.

    Flat state: GPS (``S.GPS_STATE_SIZE``), then DR (``N.NAV_SIZE``), then energy
    (``S.ENERGY_STATE_SIZE``, only with an energy config); slices ``gps_slice``, ``nav_slice``,
    ``energy_slice``.
    """

    def __init__(self, pressure: S.PressureSensorConfig, imu: S.ImuConfig,
                 compass: S.CompassConfig, gps: S.GpsConfig, dead_reckoning: N.NavConfig,
                 energy: S.EnergyConfig | None, frame: LocalFrame, *,
                 initial_north_east=(0.0, 0.0), initial_water_vxy=(0.0, 0.0)):
        if compass.declination_model != "fixed":
            raise ValueError("resolve the compass declination first "
                             "(augdrake.sensors.resolve_declination)")
        self.frame = frame
        lat0 = frame.lat0_deg
        self.pressure = PressureModel(pressure, lat0)
        self.attitude = AttitudeModel(imu)
        self.compass = CompassModel(compass)
        self.gps = GpsModel(gps, frame)
        self.dr = DeadReckoningModel(dead_reckoning, compass.mag_var_rad, initial_north_east,
                                     initial_water_vxy)
        self.energy = EnergyModel(energy, lat0) if energy is not None else None
        self.latlons = LatLons(frame, compass.mag_var_rad)
        g, n = S.GPS_STATE_SIZE, N.NAV_SIZE
        self.gps_slice = slice(0, g)
        self.nav_slice = slice(g, g + n)
        e = S.ENERGY_STATE_SIZE if self.energy is not None else 0
        self.energy_slice = slice(g + n, g + n + e) if e else None
        self.size = g + n + e

    def periods(self) -> dict:
        """{update period (s): the state slices it stores}; the jobs' own periods, all at
        offset 0 (by default all u_cycle_time, one update)."""
        jobs = [(self.gps.cfg.check_period_s, self.gps_slice),
                (self.dr.cfg.cycle_time_s, self.nav_slice)]
        if self.energy is not None:
            jobs.append((self.energy.cfg.update_period_s, self.energy_slice))
        out = {}
        for period, sl in jobs:
            out.setdefault(float(period), []).append(sl)
        return out

    def _split(self, xd):
        # one conversion of the stored state to Python floats; the jobs advance list slices
        xd = xd.tolist() if type(xd) is np.ndarray else xd
        return (xd[self.gps_slice], xd[self.nav_slice],
                xd[self.energy_slice] if self.energy is not None else None)

    def initial_state(self, t: float = 0.0, x=None, act=None, water=None) -> np.ndarray:
        """The flat state at the start, from the inputs at ``t`` (None: defaults)."""
        if x is None:
            parts = [self.gps.initial(), self.dr.initial()]
        else:
            rho = _given(water[L.W_DENSITY_KG_M3]) if water is not None else None
            depth = self.pressure.measure(t, x[2], rho)[1]
            parts = [self.gps.initial(x[2], t), self.dr.initial(depth, t)]
        if self.energy is not None:
            parts.append(self.energy.initial(act, t))
        return np.concatenate(parts)

    def advance(self, xd, t: float, x, act, water=None) -> Tick:
        """Everything at time t from the stored flat state ``xd`` (an array or a list; the
        other inputs lists of floats). The tick's gps, nav, energy and state are lists."""
        rho = cur = None
        if water is not None:
            rho = _given(water[L.W_DENSITY_KG_M3])
            if water[0] == water[0]:
                cur = water[0:3]
        s_gps, s_nav, s_en = self._split(xd)
        p = self.pressure.measure(t, x[2], rho)
        att = self.attitude.measure(t, x)
        hdg = self.compass.measure(t, x[5])
        gps = self.gps.advance(s_gps, t, x)
        nav = self.dr.advance(s_nav, t, p[1], att[A_PITCH], hdg, gps, act[L.A_POWER_W], cur)
        state = gps + nav
        en = None
        if self.energy is not None:
            en = self.energy.advance(s_en, t, x[2], act, rho)
            state += en
        return Tick(t, p, att, hdg, gps, nav, en, state, x, act, water)

    def battery(self, tick: Tick):
        return self.energy.battery(tick.energy) if self.energy is not None else None

    def status(self, tick: Tick, speed_through_water=None, altitude=None) -> list:
        """``glider_status`` (augdrake.status) of this tick: the vehicle's measurements, the
        actuators, truth for the log-only fields; ``altitude`` [altitude_m, valid] or None."""
        p, a, g, nav, x, act = tick.pressure, tick.attitude, tick.gps, tick.nav, tick.x, tick.act
        alt = altitude if altitude is not None else (math.nan, 0.0)
        bat = self.battery(tick) or (math.nan,) * BATTERY_SIZE
        x_lmc, y_lmc = nav[_N_X_LMC], nav[_N_Y_LMC]
        lat_t, lon_t, lat_d, lon_d = self.latlons(x[0], x[1], x_lmc, y_lmc)
        # one list display in the layout order (_STATUS_ORDER): no indexed store per field
        return [
            p[1], p[0], alt[0], alt[1], a[A_ROLL], a[A_PITCH], a[A_HEADING], tick.heading,
            a[A_P], a[A_Q], a[A_R], nav[_N_DEPTH_RATE], nav[_N_SPEED], lat_d, lon_d,
            g[_G_LAST_LAT], g[_G_LAST_LON], g[_G_VALID], g[_G_LAST_TIME], nav[_N_WATER_VX],
            nav[_N_WATER_VY], lat_t, lon_t, act[_A_FIN_RAD], act[_A_BATTERY_M],
            act[_A_BALLAST_M3], drawn_power_w(act[_A_POWER_W]), vertical_speed_up(x),
            speed_through_water if speed_through_water is not None else math.nan,
            bat[B_VOLTAGE], bat[B_AMPHR], bat[B_REMAINING_AH], x_lmc, y_lmc]


# The fields NavigationSuiteModel.status lists, in its order: must be the glider_status layout.
_STATUS_ORDER = (
    "depth_m", "pressure_pa", "altitude_m", "altitude_valid", "roll_rad", "pitch_rad",
    "heading_rad", "magnetic_heading_rad", "roll_rate_rad_s", "pitch_rate_rad_s",
    "yaw_rate_rad_s", "depth_rate_m_s", "speed_m_s", "dr_lat_deg", "dr_lon_deg", "gps_lat_deg",
    "gps_lon_deg", "gps_valid", "gps_fix_time_s", "water_vx_m_s", "water_vy_m_s",
    "true_lat_deg", "true_lon_deg", "fin_angle_rad", "battery_position_m", "ballast_volume_m3",
    "thruster_power_w", "vertical_speed_m_s", "speed_through_water_m_s", "battery_voltage_v",
    "coulomb_amphr_total", "battery_remaining_ah", "x_lmc_m", "y_lmc_m")
if _STATUS_ORDER != ST.STATUS_NAMES:
    raise ImportError("NavigationSuiteModel.status lists the glider_status fields in another "
                      "order than augdrake/status.py: update both")
# module constants for the per-tick reads (a global, not a global and an attribute)
_N_X_LMC, _N_Y_LMC, _N_DEPTH_RATE, _N_SPEED, _N_WATER_VX, _N_WATER_VY = (
    N.N_X_LMC, N.N_Y_LMC, N.N_DEPTH_RATE, N.N_SPEED, N.N_WATER_VX, N.N_WATER_VY)
_G_LAST_LAT, _G_LAST_LON, _G_VALID, _G_LAST_TIME = (
    S.G_LAST_LAT, S.G_LAST_LON, S.G_VALID, S.G_LAST_TIME)
_A_FIN_RAD, _A_BATTERY_M, _A_BALLAST_M3, _A_POWER_W = (
    L.A_FIN_RAD, L.A_BATTERY_M, L.A_BALLAST_M3, L.A_POWER_W)
