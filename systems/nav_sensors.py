"""Navigation sensors as Drake systems: PressureSensor, Imu, Compass, Gps, Usbl, BatteryMonitor.

Timing model (why it looks like this): every periodic event ends an integrator step, so the
sensors do not add event times of their own. The instantaneous sensors (pressure, attitude,
compass) are *feedthrough* functions of the plant ``state`` with noise drawn once per sample
period from (seed, stream, sample index): read at the controller's tick they are exactly a
sensor sampled at that tick, with no one-cycle lag, and they cost nothing unless someone reads
them. The stateful ones (GPS acquisition, battery) hold discrete state updated on a periodic
event whose default period equals ``u_cycle_time`` (4 s) with offset 0, so their events
coincide with the controller's and add no integrator step breaks; their outputs publish the
value the update at the current time will store (the update function is idempotent at a fixed
time), so the controller again sees fresh values. A 1 Hz GPS check is not worth 86 400 step
breaks per day: the antenna's surfacing time is interpolated between 4 s samples, so the first
fix comes at the first tick at or after surfacing + TTFF (late by < 4 s). The USBL is an
acoustic fix of the past and keeps a plain sample-and-hold (period 8 s, a multiple of 4 s).

Noise defaults follow environment.md section 8 (pressure sigma 0.002 bar, resolution
0.0001 bar; attitude 0.1 deg; compass 0.5 deg; GPS 2.5 m per axis).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, ValueProducer

from augdrake import sensors as S
from augdrake.geo import LocalFrame

STATE_SIZE = 12
# Output layouts (indices exported for consumers).
P_PRESSURE_PA, P_DEPTH_M, P_VALID = range(3)
PRESSURE_SIZE = 3
A_ROLL, A_PITCH, A_HEADING, A_P, A_Q, A_R = range(6)
ATTITUDE_SIZE = 6
F_VALID, F_LAT, F_LON, F_TIME, F_NORTH, F_EAST = range(6)
GPS_FIX_SIZE = 6
B_VOLTAGE, B_AMPHR, B_REMAINING_AH, B_POWER_W, B_ENERGY_J = range(5)
BATTERY_SIZE = 5


def _ticket(system: LeafSystem, port):
    return system.input_port_ticket(port.get_index())


def _optional(port, context, default):
    return port.Eval(context) if port.HasValue(context) else default


def _advanced_state_cache(system: LeafSystem, prerequisites):
    """Cache entry holding ``system._advance(context)``, the discrete state the next update
    stores, read by both the output and the update. The update events at a tick see the
    context the controller has just read the outputs from (its update does not change these
    systems' inputs), so the update is a cache hit instead of a second ``_advance``; when
    it is not, it computes the same value."""
    def calc(context, value):
        value.set_value(system._advance(context))
    return system.DeclareCacheEntry(
        "advanced_state", ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(0)),
                                        calc=calc), prerequisites)


class PressureSensor(LeafSystem):
    """Gauge pressure from the true depth (TEOS-10 or hydrostatic) and the glider's m_depth.

    Input ``state`` (12); optional ``water_density_kg_m3`` (used by the hydrostatic model).
    Output ``pressure`` = [m_pressure (Pa, gauge, noisy, quantized), m_depth (m, the glider's
    0.1 bar/m rule, clipped at 0), valid]. Feedthrough; noise held per ``sample_period_s``.
    """

    def __init__(self, cfg: S.PressureSensorConfig | None = None, lat_deg: float = 45.0):
        super().__init__()
        self.cfg = cfg or S.PressureSensorConfig()
        self.lat = float(lat_deg)
        self._noise = S.NoiseStream(self.cfg.seed, S.STREAM_PRESSURE, 1)
        self._table = S.Teos10Table(self.lat) if self.cfg.model == "teos10" else None
        self.state_in = self.DeclareVectorInputPort("state", STATE_SIZE)
        self.rho_in = self.DeclareVectorInputPort("water_density_kg_m3", 1)
        self.DeclareVectorOutputPort(
            "pressure", PRESSURE_SIZE, self._calc,
            {self.time_ticket(), _ticket(self, self.state_in), _ticket(self, self.rho_in)})

    def _calc(self, context, out):
        # Python floats from the ports: numpy scalars would carry their overhead into every
        # operation downstream (and into round()).
        depth = self.state_in.Eval(context).tolist()[2]
        rho = self.cfg.density_kg_m3
        if self.rho_in.HasValue(context):
            rho = self.rho_in.Eval(context).tolist()[0]
        z = self._noise.normals(S.sample_index(context.get_time(), self.cfg.sample_period_s))
        p, d = S.measure_pressure(self.cfg, depth, self.lat, rho, z[0], self._table)
        out.SetFromVector([p, d, 1.0])


class Imu(LeafSystem):
    """Attitude and body rates: output ``attitude`` = [roll, pitch, true heading in [0, 2pi),
    p, q, r] with bias and white noise held per ``sample_period_s``. Feedthrough of ``state``.
    """

    def __init__(self, cfg: S.ImuConfig | None = None):
        super().__init__()
        self.cfg = cfg or S.ImuConfig()
        self._noise = S.NoiseStream(self.cfg.seed, S.STREAM_ATTITUDE, 6)
        self.state_in = self.DeclareVectorInputPort("state", STATE_SIZE)
        self.DeclareVectorOutputPort("attitude", ATTITUDE_SIZE, self._calc,
                                     {self.time_ticket(), _ticket(self, self.state_in)})

    def _calc(self, context, out):
        x = self.state_in.Eval(context).tolist()
        z = self._noise.normals(S.sample_index(context.get_time(), self.cfg.sample_period_s))
        out.SetFromVector(S.measure_attitude(self.cfg, x[3], x[4], x[5], x[9], x[10], x[11], z))


class Compass(LeafSystem):
    """Magnetic heading m_heading = wrap(psi - D + deviation + noise): output
    ``magnetic_heading_rad`` (1). Feedthrough of ``state``; noise held per sample period."""

    def __init__(self, cfg: S.CompassConfig | None = None):
        super().__init__()
        self.cfg = cfg or S.CompassConfig()
        self._noise = S.NoiseStream(self.cfg.seed, S.STREAM_COMPASS, 1)
        self.state_in = self.DeclareVectorInputPort("state", STATE_SIZE)
        self.DeclareVectorOutputPort("magnetic_heading_rad", 1, self._calc,
                                     {self.time_ticket(), _ticket(self, self.state_in)})

    def _calc(self, context, out):
        psi = self.state_in.Eval(context).tolist()[5]
        z = self._noise.normals(S.sample_index(context.get_time(), self.cfg.sample_period_s))
        out.SetAtIndex(0, S.magnetic_heading(self.cfg, psi, z[0]))


class Gps(LeafSystem):
    """Surface-only GPS.

    Input ``state`` (12). Output ``gps_fix`` = [valid, lat_deg, lon_deg, fix_time_s,
    north_m, east_m]: ``valid`` is 1 only while a current fix exists (antenna at plant depth
    <= ``max_depth_m`` for at least the acquisition delay); the other fields hold the last fix
    (NaN before the first). lat/lon go through the mission's LocalFrame; north/east are the
    same noisy fix in the mission frame. Discrete state: the acquisition logic
    (``augdrake.sensors.G_*``), updated every ``check_period_s``.
    """

    def __init__(self, cfg: S.GpsConfig | None = None, frame: LocalFrame | None = None,
                 initial_depth_m: float = 0.0):
        super().__init__()
        self.cfg = cfg or S.GpsConfig()
        self.frame = frame or LocalFrame(0.0, 0.0)
        self._noise = S.NoiseStream(self.cfg.seed, S.STREAM_GPS, 2)
        self.state_in = self.DeclareVectorInputPort("state", STATE_SIZE)
        self._xd = self.DeclareDiscreteState(S.gps_initial_state(initial_depth_m))
        self.DeclareInitializationDiscreteUpdateEvent(self._init)
        self.DeclarePeriodicDiscreteUpdateEvent(self.cfg.check_period_s, 0.0, self._update)
        self._advanced = _advanced_state_cache(
            self, {self.time_ticket(), self.xd_ticket(), _ticket(self, self.state_in)})
        self.DeclareVectorOutputPort("gps_fix", GPS_FIX_SIZE, self._calc,
                                     {self._advanced.ticket()})

    def _init(self, context, xd):
        # Start the surfacing interpolation from the true initial depth, not a guess.
        s = S.gps_initial_state(self.state_in.Eval(context)[2], context.get_time())
        xd.get_mutable_vector(self._xd).SetFromVector(s)
        return EventStatus.Succeeded()

    def _advance(self, context):
        x = self.state_in.Eval(context).tolist()
        t = context.get_time()
        s = context.get_discrete_state(self._xd).get_value()
        s, due = S.gps_advance(self.cfg, s, t, x[2])
        if due:
            k = S.sample_index(t, self.cfg.check_period_s)
            s = S.gps_take_fix(self.cfg, s, t, x[0], x[1], self._noise.normals(k), self.frame)
        return s

    def _update(self, context, xd):
        xd.get_mutable_vector(self._xd).SetFromVector(self._advanced.Eval(context))
        return EventStatus.Succeeded()

    def _calc(self, context, out):
        s = self._advanced.Eval(context)
        out.SetFromVector([s[S.G_VALID], s[S.G_LAST_LAT], s[S.G_LAST_LON], s[S.G_LAST_TIME],
                           s[S.G_LAST_N], s[S.G_LAST_E]])


class Usbl(LeafSystem):
    """USBL fix of the vehicle from a ship or fixed transceiver.

    Inputs ``state`` (12) and optional ``transceiver_ned`` (3, e.g. a SurfaceVehicle's
    position; default ``cfg.transceiver_ned``). Output ``usbl`` = ``augdrake.sensors.U_*``:
    [valid, slant range, true bearing from the transceiver, depth, north, east, ping time],
    sample-and-hold every ``period_s`` (no feedthrough: an acoustic fix is of the past).
    """

    def __init__(self, cfg: S.UsblConfig | None = None):
        super().__init__()
        self.cfg = cfg or S.UsblConfig()
        self.state_in = self.DeclareVectorInputPort("state", STATE_SIZE)
        self.xcvr_in = self.DeclareVectorInputPort("transceiver_ned", 3)
        init = np.full(S.USBL_SIZE, np.nan)
        init[S.U_VALID] = 0.0
        self._xd = self.DeclareDiscreteState(init)
        self.DeclarePeriodicDiscreteUpdateEvent(self.cfg.period_s, 0.0, self._update)
        self.DeclareStateOutputPort("usbl", self._xd)

    def _update(self, context, xd):
        x = self.state_in.Eval(context)
        xcvr = _optional(self.xcvr_in, context, self.cfg.transceiver_ned)
        t = context.get_time()
        m = S.usbl_measure(self.cfg, x[:3], xcvr, t, S.sample_index(t, self.cfg.period_s))
        xd.get_mutable_vector(self._xd).SetFromVector(m)
        return EventStatus.Succeeded()


class BatteryMonitor(LeafSystem):
    """Battery charge and voltage (m_coulomb_amphr_total, m_battery) from actuator work.

    Inputs ``state`` (depth -> ambient pressure for the pump), ``battery_position_m``,
    ``ballast_volume_m3``, ``fin_angle_rad``; optional ``electrical_power_w`` (thruster) and
    ``water_density_kg_m3``. Output ``battery`` = [voltage_v, amphr_total, remaining_ah,
    mean power over the last interval (W), energy_j]. Discrete state updated every
    ``update_period_s`` (actuator moves between samples are summed as net displacement).
    """

    def __init__(self, cfg: S.EnergyConfig | None = None, lat_deg: float = 45.0):
        super().__init__()
        self.cfg = cfg or S.EnergyConfig()
        self.g = S.gravity(lat_deg)
        self.state_in = self.DeclareVectorInputPort("state", STATE_SIZE)
        self.batt_in = self.DeclareVectorInputPort("battery_position_m", 1)
        self.ballast_in = self.DeclareVectorInputPort("ballast_volume_m3", 1)
        self.fin_in = self.DeclareVectorInputPort("fin_angle_rad", 1)
        self.power_in = self.DeclareVectorInputPort("electrical_power_w", 1)
        self.rho_in = self.DeclareVectorInputPort("water_density_kg_m3", 1)
        self._xd = self.DeclareDiscreteState(S.energy_initial_state())
        self.DeclareInitializationDiscreteUpdateEvent(self._init)
        # An unrestricted update, not a discrete one: Drake computes every unrestricted update
        # of an instant from the same context, the one the controller's tick (also unrestricted)
        # has just read ``battery`` from, so this is a cache hit. As a discrete update it ran
        # after the controller's state change had invalidated the servo positions' output caches
        # (their values unchanged), recomputing the same advance every tick (~7 % of benchmark
        # (c)). Same values either way: the inputs do not depend on the commands.
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.cfg.update_period_s, 0.0, self._update)
        self._advanced = _advanced_state_cache(
            self, {self.time_ticket(), self.xd_ticket(), self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort("battery", BATTERY_SIZE, self._calc,
                                     {self._advanced.ticket()})

    def _inputs(self, context):
        z = self.state_in.Eval(context).tolist()[2]
        rho = float(_optional(self.rho_in, context, (1025.0,))[0])
        thr = float(_optional(self.power_in, context, (0.0,))[0])
        return (self.ballast_in.Eval(context).tolist()[0], self.batt_in.Eval(context).tolist()[0],
                self.fin_in.Eval(context).tolist()[0], rho * self.g * max(z, 0.0), thr)

    def _init(self, context, xd):
        b, d, f, _, _ = self._inputs(context)
        xd.get_mutable_vector(self._xd).SetFromVector(
            S.energy_initial_state(b, d, f, context.get_time()))
        return EventStatus.Succeeded()

    def _advance(self, context):
        s = context.get_discrete_state(self._xd).get_value()
        return S.energy_advance(self.cfg, s, context.get_time(), *self._inputs(context))

    def _update(self, context, state):
        state.get_mutable_discrete_state(self._xd).SetFromVector(self._advanced.Eval(context))
        return EventStatus.Succeeded()

    def _calc(self, context, out):
        s = self._advanced.Eval(context)
        ah = s[S.E_CHARGE_AH]
        v = S.battery_voltage(self.cfg, ah, s[S.E_POWER_W])
        out.SetFromVector([v, ah, self.cfg.capacity_ah - ah, s[S.E_POWER_W], s[S.E_ENERGY_J]])
