"""Dead reckoning (+ depth-averaged current) and the ``glider_status`` assembler.

``DeadReckoning`` runs the firmware's navigation step (``augdrake.navigation.nav_advance``)
on a periodic event at ``u_cycle_time`` (default 4 s, offset 0: the same instants as the
controller, so it adds no integrator step breaks). Its output publishes the value the update
at the current time stores (the step is idempotent at a fixed time), so a controller ticking at
the same instant reads this cycle's navigation, as on the real glider where navigation runs
before the behaviours in each cycle.

``GliderStatus`` is pure feedthrough: it gathers the sensor, navigation, actuator and battery
outputs into the ``glider_status`` vector of ``augdrake.status``.

``add_navigation`` wires one vehicle's sensors, DR, battery and status into a builder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem
from pyproj.enums import TransformDirection

from augdrake import navigation as N
from augdrake import sensors as S
from augdrake import status as ST
from augdrake.geo import LocalFrame
from augdrake.physics.actuators import drawn_power_w

from .nav_sensors import (A_HEADING, A_P, A_PITCH, A_Q, A_R, A_ROLL, ATTITUDE_SIZE, B_AMPHR,
                          B_REMAINING_AH, B_VOLTAGE, BATTERY_SIZE, F_LAT, F_LON, F_NORTH, F_EAST,
                          F_TIME, F_VALID, GPS_FIX_SIZE, P_DEPTH_M, P_PRESSURE_PA, PRESSURE_SIZE,
                          STATE_SIZE, BatteryMonitor, Compass, Gps, Imu, PressureSensor,
                          _optional, _ticket)

# ``navigation`` output: the DR state, fields augdrake.navigation.NAV_FIELDS (N_* indices).
NAVIGATION_SIZE = N.NAV_SIZE

# A thruster drawing more than this is "on" for the speed estimate.
_THRUSTER_ON_W = 0.5

_INVERSE = TransformDirection.INVERSE


class DeadReckoning(LeafSystem):
    """Slocum dead reckoning and depth-averaged current estimate.

    Inputs: ``pressure`` (PressureSensor), ``attitude`` (Imu), ``magnetic_heading_rad``
    (Compass), ``gps_fix`` (Gps); optional ``electrical_power_w`` (thruster; > 0.5 W selects
    the thruster speed estimate) and ``current_velocity_ned`` (truth, only for the logged
    score ``true_avg_vn/ve``). Output ``navigation`` (``NAVIGATION_SIZE``): the fields of
    ``augdrake.navigation.NAV_FIELDS`` (x/y_lmc, m_water_vx/vy, x_dr_state, ...). The DR
    latitude/longitude are in ``glider_status`` (one geodesy call per tick for DR and truth)
    or from :meth:`dr_latlon`.
    """

    def __init__(self, cfg: N.NavConfig | None = None, frame: LocalFrame | None = None,
                 mag_var_rad: float = 0.0, initial_north_east=(0.0, 0.0),
                 initial_water_vxy=(0.0, 0.0)):
        super().__init__()
        self.cfg = cfg or N.NavConfig()
        self.frame = frame or LocalFrame(0.0, 0.0)
        self.mag_var = float(mag_var_rad)
        self.pressure_in = self.DeclareVectorInputPort("pressure", PRESSURE_SIZE)
        self.attitude_in = self.DeclareVectorInputPort("attitude", ATTITUDE_SIZE)
        self.heading_in = self.DeclareVectorInputPort("magnetic_heading_rad", 1)
        self.gps_in = self.DeclareVectorInputPort("gps_fix", GPS_FIX_SIZE)
        self.power_in = self.DeclareVectorInputPort("electrical_power_w", 1)
        self.current_in = self.DeclareVectorInputPort("current_velocity_ned", 3)
        x0, y0 = N.lmc_from_ne(initial_north_east[0], initial_north_east[1], self.mag_var)
        self._x0 = (x0, y0)
        self._water0 = (float(initial_water_vxy[0]), float(initial_water_vxy[1]))
        self._xd = self.DeclareDiscreteState(N.nav_initial_state(self.cfg, x0, y0,
                                                                 water_vxy=self._water0))
        self.DeclareInitializationDiscreteUpdateEvent(self._init)
        self.DeclarePeriodicDiscreteUpdateEvent(self.cfg.cycle_time_s, 0.0, self._update)
        self._nav_out = self.DeclareVectorOutputPort(
            "navigation", NAVIGATION_SIZE, self._calc,
            {self.time_ticket(), self.xd_ticket(), self.all_input_ports_ticket()})

    def _init(self, context, xd):
        depth = self.pressure_in.Eval(context)[P_DEPTH_M]
        s = N.nav_initial_state(self.cfg, *self._x0, depth_m=depth, t=context.get_time(),
                                water_vxy=self._water0)
        xd.get_mutable_vector(self._xd).SetFromVector(s)
        return EventStatus.Succeeded()

    def _advance(self, context):
        s = context.get_discrete_state(self._xd).get_value()
        # Python floats from the ports (numpy scalar arithmetic costs ~5x more).
        p = self.pressure_in.Eval(context).tolist()
        a = self.attitude_in.Eval(context).tolist()
        g = self.gps_in.Eval(context).tolist()
        valid = g[F_VALID] > 0.5
        gx = gy = math.nan
        if valid:
            gx, gy = N.lmc_from_ne(g[F_NORTH], g[F_EAST], self.mag_var)
        thr = _optional(self.power_in, context, (0.0,))[0] > _THRUSTER_ON_W
        cur = self.current_in.Eval(context).tolist() if self.current_in.HasValue(context) \
            else None
        return N.nav_advance(self.cfg, s, context.get_time(), p[P_DEPTH_M], a[A_PITCH],
                             self.heading_in.Eval(context).tolist()[0], valid, gx, gy, thr, cur)

    def _update(self, context, xd):
        # The output is the advanced state. At an update instant the controller has already
        # read it (its update runs first and does not change our inputs), so this Eval is a
        # cache hit instead of a second nav_advance; on a miss it computes the same value.
        xd.get_mutable_vector(self._xd).SetFromVector(self._nav_out.Eval(context))
        return EventStatus.Succeeded()

    def dr_latlon(self, x_lmc: float, y_lmc: float):
        """LMC -> (lat, lon) in degrees."""
        n, e = N.ne_from_lmc(x_lmc, y_lmc, self.mag_var)
        lat, lon = self.frame.to_latlon(n, e)
        return float(lat), float(lon)

    def _calc(self, context, out):
        out.SetFromVector(self._advance(context))


def vertical_speed_up(x) -> float:
    """-dz/dt over ground from the Euler angles and body velocities of ``state``."""
    phi, th = x[3], x[4]
    zdot = -math.sin(th) * x[6] + math.cos(th) * math.sin(phi) * x[7] \
        + math.cos(th) * math.cos(phi) * x[8]
    return -zdot


class GliderStatus(LeafSystem):
    """Assembles ``glider_status`` (augdrake.status) from the vehicle's own measurements.

    Inputs: ``state`` (truth, only for true lat/lon and the true-speed fields), ``pressure``,
    ``attitude``, ``magnetic_heading_rad``, ``gps_fix``, ``navigation``,
    ``battery_position_m``, ``ballast_volume_m3``, ``fin_angle_rad``; optional
    ``electrical_power_w`` (thruster), ``speed_through_water_m_s`` (plant),
    ``altitude`` ([altitude_m, valid], from an altimeter) and ``battery`` (BatteryMonitor).
    Unconnected optional inputs give NaN (altitude, battery, true speed) or 0 (thruster).
    """

    def __init__(self, frame: LocalFrame | None = None, mag_var_rad: float = 0.0):
        super().__init__()
        self.frame = frame or LocalFrame(0.0, 0.0)
        self.mag_var = float(mag_var_rad)  # LMC -> true axes for the DR lat/lon
        d = self.DeclareVectorInputPort
        self.state_in = d("state", STATE_SIZE)
        self.pressure_in = d("pressure", PRESSURE_SIZE)
        self.attitude_in = d("attitude", ATTITUDE_SIZE)
        self.heading_in = d("magnetic_heading_rad", 1)
        self.gps_in = d("gps_fix", GPS_FIX_SIZE)
        self.nav_in = d("navigation", NAVIGATION_SIZE)
        self.batt_in = d("battery_position_m", 1)
        self.ballast_in = d("ballast_volume_m3", 1)
        self.fin_in = d("fin_angle_rad", 1)
        self.power_in = d("electrical_power_w", 1)
        self.stw_in = d("speed_through_water_m_s", 1)
        self.alt_in = d("altitude", 2)
        self.battery_in = d("battery", BATTERY_SIZE)
        self.DeclareVectorOutputPort("glider_status", ST.STATUS_SIZE, self._calc,
                                     {self.time_ticket(), self.all_input_ports_ticket()})
        self._ll_key = None
        self._ll = (math.nan,) * 4

    def _latlons(self, n_true, e_true, x_lmc, y_lmc):
        """(true lat, true lon, DR lat, DR lon), memoized for repeated reads of one tick.
        Two scalar calls of the frame's transformer (pyproj's point path, ~1 us each; the
        same PROJ operation as LocalFrame.to_latlon, whose array path costs ~6 us here)."""
        key = (n_true, e_true, x_lmc, y_lmc)
        if key != self._ll_key:
            n_dr, e_dr = N.ne_from_lmc(x_lmc, y_lmc, self.mag_var)
            tf = self.frame._tf
            lon_t, lat_t = tf.transform(float(e_true), float(n_true), direction=_INVERSE)
            lon_d, lat_d = tf.transform(float(e_dr), float(n_dr), direction=_INVERSE)
            self._ll_key = key
            self._ll = (lat_t, lon_t, lat_d, lon_d)
        return self._ll

    def _calc(self, context, out):
        x = self.state_in.Eval(context).tolist()
        p = self.pressure_in.Eval(context).tolist()
        a = self.attitude_in.Eval(context).tolist()
        g = self.gps_in.Eval(context).tolist()
        nav = self.nav_in.Eval(context).tolist()
        alt = _optional(self.alt_in, context, (math.nan, 0.0))
        bat = _optional(self.battery_in, context, (math.nan,) * BATTERY_SIZE)
        v = [math.nan] * ST.STATUS_SIZE    # one SetFromVector: cheaper than numpy item writes
        v[ST.S_DEPTH_M] = p[P_DEPTH_M]
        v[ST.S_PRESSURE_PA] = p[P_PRESSURE_PA]
        v[ST.S_ALTITUDE_M] = alt[0]
        v[ST.S_ALTITUDE_VALID] = alt[1]
        v[ST.S_ROLL_RAD] = a[A_ROLL]
        v[ST.S_PITCH_RAD] = a[A_PITCH]
        v[ST.S_HEADING_RAD] = a[A_HEADING]
        v[ST.S_MAGNETIC_HEADING_RAD] = self.heading_in.Eval(context)[0]
        v[ST.S_ROLL_RATE_RAD_S] = a[A_P]
        v[ST.S_PITCH_RATE_RAD_S] = a[A_Q]
        v[ST.S_YAW_RATE_RAD_S] = a[A_R]
        v[ST.S_DEPTH_RATE_M_S] = nav[N.N_DEPTH_RATE]
        v[ST.S_SPEED_M_S] = nav[N.N_SPEED]
        v[ST.S_GPS_LAT_DEG] = g[F_LAT]
        v[ST.S_GPS_LON_DEG] = g[F_LON]
        v[ST.S_GPS_VALID] = g[F_VALID]
        v[ST.S_GPS_FIX_TIME_S] = g[F_TIME]
        v[ST.S_WATER_VX_M_S] = nav[N.N_WATER_VX]
        v[ST.S_WATER_VY_M_S] = nav[N.N_WATER_VY]
        (v[ST.S_TRUE_LAT_DEG], v[ST.S_TRUE_LON_DEG], v[ST.S_DR_LAT_DEG],
         v[ST.S_DR_LON_DEG]) = self._latlons(x[0], x[1], nav[N.N_X_LMC], nav[N.N_Y_LMC])
        v[ST.S_FIN_ANGLE_RAD] = self.fin_in.Eval(context)[0]
        v[ST.S_BATTERY_POSITION_M] = self.batt_in.Eval(context)[0]
        v[ST.S_BALLAST_VOLUME_M3] = self.ballast_in.Eval(context)[0]
        v[ST.S_THRUSTER_POWER_W] = drawn_power_w(_optional(self.power_in, context, (0.0,))[0])
        v[ST.S_VERTICAL_SPEED_M_S] = vertical_speed_up(x)
        v[ST.S_SPEED_THROUGH_WATER_M_S] = _optional(self.stw_in, context, (math.nan,))[0]
        v[ST.S_BATTERY_VOLTAGE_V] = bat[B_VOLTAGE]
        v[ST.S_COULOMB_AMPHR_TOTAL] = bat[B_AMPHR]
        v[ST.S_BATTERY_REMAINING_AH] = bat[B_REMAINING_AH]
        v[ST.S_X_LMC_M] = nav[N.N_X_LMC]
        v[ST.S_Y_LMC_M] = nav[N.N_Y_LMC]
        out.SetFromVector(v)


@dataclass
class NavigationConfig:
    """Everything one vehicle's navigation stack needs (a scenario section)."""
    pressure: S.PressureSensorConfig = field(default_factory=S.PressureSensorConfig)
    imu: S.ImuConfig = field(default_factory=S.ImuConfig)
    compass: S.CompassConfig = field(default_factory=S.CompassConfig)
    gps: S.GpsConfig = field(default_factory=S.GpsConfig)
    dead_reckoning: N.NavConfig = field(default_factory=N.NavConfig)
    energy: S.EnergyConfig | None = field(default_factory=S.EnergyConfig)

    def with_seed(self, seed: int) -> "NavigationConfig":
        """Derive distinct per-sensor seeds from one vehicle seed."""
        import copy
        c = copy.deepcopy(self)
        ss = np.random.SeedSequence(int(seed)).generate_state(4)
        c.pressure.seed, c.imu.seed, c.compass.seed, c.gps.seed = (int(v) for v in ss)
        return c


@dataclass
class NavigationPorts:
    glider_status: object
    navigation: object
    gps_fix: object
    pressure: object
    attitude: object
    magnetic_heading: object
    battery: object | None
    systems: dict


def add_navigation(builder, cfg: NavigationConfig, frame: LocalFrame, *, state, battery_position,
                   ballast_volume, fin_angle, thruster_power=None, speed_through_water=None,
                   water_density=None, current_velocity=None, altitude=None,
                   initial_north_east=(0.0, 0.0), start_utc=None,
                   initial_water_vxy=(0.0, 0.0), name: str = "glider") -> NavigationPorts:
    """Add and wire Gps, Imu, Compass, PressureSensor, DeadReckoning, BatteryMonitor and
    GliderStatus for one vehicle. Port arguments are OutputPorts of the plant, actuators and
    environment (None leaves an optional input unconnected). ``start_utc`` (a datetime) is
    needed when the compass declination comes from the World Magnetic Model.
    ``initial_water_vxy``: the current estimate (m_water_vx/vy, LMC m/s) held at launch."""
    lat0 = frame.lat0_deg
    import dataclasses
    cfg = dataclasses.replace(cfg, compass=S.resolve_declination(
        cfg.compass, frame.lat0_deg, frame.lon0_deg, start_utc))
    add = builder.AddNamedSystem
    ps = add(f"{name}/pressure_sensor", PressureSensor(cfg.pressure, lat0))
    imu = add(f"{name}/imu", Imu(cfg.imu))
    comp = add(f"{name}/compass", Compass(cfg.compass))
    gps = add(f"{name}/gps", Gps(cfg.gps, frame))
    dr = add(f"{name}/dead_reckoning", DeadReckoning(cfg.dead_reckoning, frame,
                                                     cfg.compass.mag_var_rad, initial_north_east,
                                                     initial_water_vxy))
    st = add(f"{name}/glider_status", GliderStatus(frame, cfg.compass.mag_var_rad))
    c = builder.Connect
    for sys in (ps, imu, comp, gps, st):
        c(state, sys.GetInputPort("state"))
    if water_density is not None:
        c(water_density, ps.GetInputPort("water_density_kg_m3"))
    for port in ("pressure", "attitude", "magnetic_heading_rad", "gps_fix"):
        src = {"pressure": ps, "attitude": imu, "magnetic_heading_rad": comp, "gps_fix": gps}[port]
        c(src.GetOutputPort(port), dr.GetInputPort(port))
        c(src.GetOutputPort(port), st.GetInputPort(port))
    c(dr.GetOutputPort("navigation"), st.GetInputPort("navigation"))
    c(battery_position, st.GetInputPort("battery_position_m"))
    c(ballast_volume, st.GetInputPort("ballast_volume_m3"))
    c(fin_angle, st.GetInputPort("fin_angle_rad"))
    if thruster_power is not None:
        c(thruster_power, dr.GetInputPort("electrical_power_w"))
        c(thruster_power, st.GetInputPort("electrical_power_w"))
    if current_velocity is not None:
        c(current_velocity, dr.GetInputPort("current_velocity_ned"))
    if speed_through_water is not None:
        c(speed_through_water, st.GetInputPort("speed_through_water_m_s"))
    if altitude is not None:
        c(altitude, st.GetInputPort("altitude"))
    bm = None
    if cfg.energy is not None:
        bm = add(f"{name}/battery_monitor", BatteryMonitor(cfg.energy, lat0))
        c(state, bm.GetInputPort("state"))
        c(battery_position, bm.GetInputPort("battery_position_m"))
        c(ballast_volume, bm.GetInputPort("ballast_volume_m3"))
        c(fin_angle, bm.GetInputPort("fin_angle_rad"))
        if thruster_power is not None:
            c(thruster_power, bm.GetInputPort("electrical_power_w"))
        if water_density is not None:
            c(water_density, bm.GetInputPort("water_density_kg_m3"))
        c(bm.GetOutputPort("battery"), st.GetInputPort("battery"))
    return NavigationPorts(
        glider_status=st.GetOutputPort("glider_status"), navigation=dr.GetOutputPort("navigation"),
        gps_fix=gps.GetOutputPort("gps_fix"), pressure=ps.GetOutputPort("pressure"),
        attitude=imu.GetOutputPort("attitude"), magnetic_heading=comp.GetOutputPort("magnetic_heading_rad"),
        battery=bm.GetOutputPort("battery") if bm else None,
        systems=dict(pressure=ps, imu=imu, compass=comp, gps=gps, dead_reckoning=dr,
                     glider_status=st, battery_monitor=bm))
