"""NavigationSuite: one vehicle's sensors (navigation sensors, dead reckoning, battery,
``glider_status`` and the altimeter and DVL) in one LeafSystem, and ``add_navigation`` wiring
it into a builder.

The pressure sensor, attitude sensor, compass, GPS, dead reckoning (+ depth-averaged current),
battery monitor, status assembler, altimeter and DVL were nine Python systems; pydrake's cost
per Python system and per port (trampolines, ~1 us per port Eval, event dispatch) outweighed
their work (issue 24: one system per concern). Now the work is the plain classes of
``augdrake.navsuite`` and ``augdrake.systems.range_sensors`` and this system only moves data:
input ports carrying whole vectors, one cache entry holding the navigation tick
(``NavigationSuiteModel.advance``: what the update at the current time stores, idempotent at a
fixed time), outputs read from it, one periodic update per distinct job period (by default
one, at u_cycle_time = 4 s, offset 0: the controller's instants, so no step breaks of its own),
and one periodic discrete update per distinct range-sensor period. A suite is built with or
without each range sensor (``altimeter`` / ``dvl`` configs or None); the multibeam, an
image-like sensor, renders in its own system (``range_sensors.Multibeam``).

The navigation update is an *unrestricted* update, not a discrete one: Drake computes every
unrestricted update of an instant from the same context, the one the SlocumController's tick
(also unrestricted) has just read ``glider_status`` from, so the update reads the tick from the
cache instead of advancing a second time. The stored values are the same either way: none of
the inputs depends on the controller's state at the tick (plant and servo positions are
continuous states, the thruster power its spin-up state, the current a held sample). The
range sensors ping in *discrete* updates, which Drake applies after the unrestricted ones: a
ping at t sees the altimeter spacing the controller has just commanded, as when they were
systems of their own.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, ValueProducer

from augdrake import layouts as L
from augdrake import navigation as N
from augdrake import sensors as S
from augdrake import status as ST
from augdrake.geo import LocalFrame
from augdrake.navsuite import (A_HEADING, A_P, A_PITCH, A_Q, A_R, A_ROLL,  # noqa: F401
                               ATTITUDE_SIZE, B_AMPHR, B_ENERGY_J, B_POWER_W, B_REMAINING_AH,
                               B_VOLTAGE, BATTERY_SIZE, F_EAST, F_LAT, F_LON, F_NORTH, F_TIME,
                               F_VALID, GPS_FIX_SIZE, P_DEPTH_M, P_PRESSURE_PA, P_VALID,
                               PRESSURE_SIZE, STATE_SIZE, NavigationSuiteModel,
                               vertical_speed_up)
from augdrake.physics import plant
from augdrake.physics.scalar import FLOAT
from augdrake.systems.inputs import ConnectedInputs

# ``navigation`` output: the DR state, fields augdrake.navigation.NAV_FIELDS (N_* indices).
NAVIGATION_SIZE = N.NAV_SIZE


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
    """The output ports of one vehicle's navigation suite (``systems``: its systems by the
    names of the old per-sensor systems, all the one NavigationSuite, and ``suite``)."""
    glider_status: object
    navigation: object
    gps_fix: object
    pressure: object
    attitude: object
    magnetic_heading: object
    battery: object | None
    systems: dict


class NavigationSuite(ConnectedInputs, LeafSystem):
    """One vehicle's navigation suite (``augdrake.navsuite.NavigationSuiteModel``).

    Inputs: ``state`` (12, the plant's); ``actuator_state`` (``augdrake.layouts``:
    battery_position_m, ballast_volume_m3, fin_angle_rad, thrust_n, electrical_power_w);
    optional ``water_at_vehicle`` (layouts: current NED, density, seafloor depth; NaN entries
    or unconnected: no density -> the pressure config's / 1025 kg/m^3 for the pump work, no
    current -> no logged truth score ``true_avg_vn/ve``, no DVL water track) and
    ``speed_through_water_m_s`` (with ``speed_from_water``, not read: the suite computes it
    from ``state`` and the water's current with the glider plant's formula,
    ``augdrake.physics.plant.speed_through_water``); with a range sensor ``query_object``
    (SceneGraph's query output; unconnected: the ray cast of ``grid``'s DEM) and with the altimeter
    ``ping_interval_s`` (1, s: the Slocum c_alt_time spacing, ``range_sensors.Altimeter``;
    unconnected: every period).

    Outputs: ``glider_status`` (augdrake.status; its altitude fields the altimeter's last ping,
    NaN and 0 without an altimeter), ``navigation`` (NAV_FIELDS), ``gps_fix`` (F_*),
    ``pressure`` (P_*), ``attitude`` (A_*), ``magnetic_heading_rad`` (1) and, with an energy
    config, ``battery`` (B_*). With ``altimeter`` (an AltimeterConfig), held between pings:
    ``altitude_m`` (1, m), ``altitude_valid`` (1), ``altitude`` (both) and
    ``altimeter_reading`` ([altitude_m, valid, time of the ping (s), -inf before the first]).
    With ``dvl`` (a DvlConfig): ``dvl_velocity_body`` (3, m/s body FRD), ``dvl_valid`` (1),
    ``dvl_mode`` (1: 0 none, 1 bottom track, 2 water track), ``dvl_altitude_m`` (1, m) and
    ``dvl_ranges_m`` (4, m). The sensors' plain objects are ``altimeter`` and ``dvl`` (None
    when not configured); ``grid`` is the bathymetry's TileGrid, ``ranging`` "raycast" or
    "render", ``name`` the vehicle's (the sensors are named ``<name>/altimeter``, ...).
    ``start_utc`` (a datetime) is needed when the compass declination comes from the World
    Magnetic Model. ``initial_water_vxy``: the current estimate (m_water_vx/vy, LMC m/s)
    held at launch.
    """

    def __init__(self, cfg: "NavigationConfig | None" = None, frame: LocalFrame | None = None,
                 *, initial_north_east=(0.0, 0.0), initial_water_vxy=(0.0, 0.0),
                 start_utc=None, altimeter: "AltimeterConfig | None" = None,
                 dvl: "DvlConfig | None" = None, grid=None, ranging: str = "raycast",
                 name: str = "glider", speed_from_water: bool = False):
        super().__init__()
        self.speed_from_water = speed_from_water
        cfg = cfg or NavigationConfig()
        self.frame = frame or LocalFrame(0.0, 0.0)
        self.cfg = dataclasses.replace(cfg, compass=S.resolve_declination(
            cfg.compass, self.frame.lat0_deg, self.frame.lon0_deg, start_utc))
        c = self.cfg
        self.model = m = NavigationSuiteModel(
            c.pressure, c.imu, c.compass, c.gps, c.dead_reckoning, c.energy, self.frame,
            initial_north_east=initial_north_east, initial_water_vxy=initial_water_vxy)
        d = self.DeclareVectorInputPort
        self.state_in = d("state", STATE_SIZE)
        self.actuators_in = d("actuator_state", L.ACTUATOR_STATE_SIZE)
        self.water_in = d("water_at_vehicle", L.WATER_SIZE)
        self.stw_in = d("speed_through_water_m_s", 1)
        self._xd = self.DeclareDiscreteState(m.initial_state())
        self.DeclareInitializationDiscreteUpdateEvent(self._init)
        for period, slices in m.periods().items():
            self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._updater(slices))
        # The tick depends on the navigation state only: a range-sensor ping (its own discrete
        # groups) leaves it valid.
        tick = {self.time_ticket(), self.discrete_state_ticket(self._xd)} | {
            self.input_port_ticket(p.get_index())
            for p in (self.state_in, self.actuators_in, self.water_in)}
        self._tick = self.DeclareCacheEntry("tick", ValueProducer(
            allocate=lambda: AbstractValue.Make(object()), calc=self._calc_tick), tick)
        on_tick = {self._tick.ticket()}
        out = self.DeclareVectorOutputPort
        self.altimeter = self.dvl = None
        status_deps = on_tick if speed_from_water else \
            on_tick | {self.input_port_ticket(self.stw_in.get_index())}
        if altimeter is not None or dvl is not None:
            self._declare_range_sensors(altimeter, dvl, grid, ranging, name)
            if self.altimeter is not None:
                status_deps.add(self.discrete_state_ticket(self._xa))
        out("glider_status", ST.STATUS_SIZE, self._calc_status, status_deps)
        out("navigation", NAVIGATION_SIZE,
            lambda ctx, o: o.SetFromVector(self._tick.Eval(ctx).nav), on_tick)
        out("gps_fix", GPS_FIX_SIZE,
            lambda ctx, o: o.SetFromVector(m.gps.fix(self._tick.Eval(ctx).gps)), on_tick)
        out("pressure", PRESSURE_SIZE,
            lambda ctx, o: o.SetFromVector(self._tick.Eval(ctx).pressure + (1.0,)), on_tick)
        out("attitude", ATTITUDE_SIZE,
            lambda ctx, o: o.SetFromVector(self._tick.Eval(ctx).attitude), on_tick)
        out("magnetic_heading_rad", 1,
            lambda ctx, o: o.SetAtIndex(0, self._tick.Eval(ctx).heading), on_tick)
        if m.energy is not None:
            out("battery", BATTERY_SIZE,
                lambda ctx, o: o.SetFromVector(m.battery(self._tick.Eval(ctx))), on_tick)

    def _declare_range_sensors(self, altimeter, dvl, grid, ranging, name):
        """The altimeter and the DVL: plain objects (``systems.range_sensors``) pinging in
        periodic *discrete* updates, one per distinct period. Drake applies an instant's
        unrestricted updates (this suite's navigation tick, the Slocum controller's) before its
        discrete ones, so a ping at t sees the spacing the controller commanded at t, and the
        controller and ``glider_status`` at t see the previous ping, held."""
        from augdrake.systems.range_sensors import Altimeter, Dvl
        self.query_in = self.DeclareAbstractInputPort("query_object",
                                                      AbstractValue.Make(QueryObject()))
        out = self.DeclareVectorOutputPort
        jobs = []
        if altimeter is not None:
            self.altimeter = a = Altimeter(altimeter, grid, name=f"{name}/altimeter",
                                           ranging=ranging)
            self.interval_in = self.DeclareVectorInputPort("ping_interval_s", 1)
            self._xa = self.DeclareDiscreteState(BasicVector(list(a.INITIAL)))
            dep = {self.discrete_state_ticket(self._xa)}
            xa = self._xa
            out("altitude_m", 1, lambda c, o: o.SetAtIndex(
                0, c.get_discrete_state(xa).GetAtIndex(0)), dep)
            out("altitude_valid", 1, lambda c, o: o.SetAtIndex(
                0, c.get_discrete_state(xa).GetAtIndex(1)), dep)
            out("altitude", 2, lambda c, o: o.SetFromVector(
                c.get_discrete_state(xa).value()[:2]), dep)
            # [altitude, valid, time of the ping] for the Slocum controller's altimeter rule,
            # which must tell a new ping from a held one: the state itself (a C++ output, no
            # Python call per read).
            self.DeclareStateOutputPort("altimeter_reading", xa)
            jobs.append((a.period, self._ping_altimeter))
        if dvl is not None:
            self.dvl = v = Dvl(dvl, grid, name=f"{name}/dvl", ranging=ranging)
            self._xv = self.DeclareDiscreteState(BasicVector(v.initial))
            self._xr = self.DeclareDiscreteState(BasicVector(np.full(4, np.nan)))
            xv, xr = self._xv, self._xr
            dep = {self.discrete_state_ticket(xv)}
            for port, i0, n in (("dvl_velocity_body", 0, 3), ("dvl_valid", 3, 1),
                                ("dvl_mode", 4, 1), ("dvl_altitude_m", 5, 1)):
                out(port, n, lambda c, o, i0=i0, n=n: o.SetFromVector(
                    c.get_discrete_state(xv).value()[i0:i0 + n]), dep)
            self.DeclareStateOutputPort("dvl_ranges_m", xr)
            jobs.append((v.period, self._ping_dvl))
        periods = {}
        for period, job in jobs:
            periods.setdefault(period, []).append(job)
        for period, ping in periods.items():
            if len(ping) == 1:
                self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, ping[0])
            else:
                self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._pings(ping))

    def _pings(self, jobs):
        # sensors of one period ping in one event: one callback from Drake per instant, and
        # one read of the plant state for all of them
        def ping(context, discrete_state):
            x = self.state_in.Eval(context)
            for job in jobs:
                job(context, discrete_state, x)
        return ping

    def _query(self, context):
        return self.query_in.Eval(context) if self.query_in.HasValue(context) else None

    def _ping_altimeter(self, context, discrete_state, x=None):
        t = context.get_time()
        last = context.get_discrete_state(self._xa).GetAtIndex(2)
        interval = (self.interval_in.Eval(context)[0]
                    if self.holds_value("ping_interval_s", self.interval_in, context) else None)
        job = self.altimeter.schedule(t, last, interval)
        if job == self.altimeter.HOLD:
            return
        xa = discrete_state.get_mutable_vector(self._xa)
        if job == self.altimeter.OFF:
            xa.SetFromVector([math.nan, 0.0, last])
            return
        xa.SetFromVector(self.altimeter.ping(t, self.state_in.Eval(context) if x is None else x,
                                             lambda: self._query(context)))

    def _ping_dvl(self, context, discrete_state, x=None):
        water = self._water(context)
        current = water[0:3] if water is not None and water[0] == water[0] else None
        v, r = self.dvl.ping(context.get_time(),
                             self.state_in.Eval(context) if x is None else x,
                             lambda: self._query(context), current)
        discrete_state.get_mutable_vector(self._xv).SetFromVector(v)
        discrete_state.get_mutable_vector(self._xr).SetFromVector(r)

    def _water(self, context):
        if self.holds_value("water_at_vehicle", self.water_in, context):
            return self.water_in.Eval(context).tolist()
        return None

    def _init(self, context, xd):
        # Start the GPS surfacing interpolation, DR and battery from the true initial inputs.
        xd.get_mutable_vector(self._xd).SetFromVector(self.model.initial_state(
            context.get_time(), self.state_in.Eval(context).tolist(),
            self.actuators_in.Eval(context).tolist(), self._water(context)))
        return EventStatus.Succeeded()

    def _calc_tick(self, context, value):
        # Python floats from the ports: numpy scalars would carry their overhead into every
        # operation downstream (and into round()).
        value.set_value(self.model.advance(
            context.get_discrete_state(self._xd).get_value(), context.get_time(),
            self.state_in.Eval(context).tolist(), self.actuators_in.Eval(context).tolist(),
            self._water(context)))

    def _updater(self, slices):
        whole = sum(s.stop - s.start for s in slices) == self.model.size

        def update(context, state):
            new = self._tick.Eval(context).state
            xd = state.get_mutable_discrete_state(self._xd)
            if whole:
                xd.SetFromVector(new)
            else:       # jobs of other periods keep their stored state
                v = xd.get_mutable_value()
                for sl in slices:
                    v[sl] = new[sl]
            return EventStatus.Succeeded()
        return update

    def _calc_status(self, context, out):
        tick = self._tick.Eval(context)
        if self.speed_from_water:
            # The plant's own float operations on the same state and water: the same number as
            # its speed_through_water_m_s port, without that port's Python evaluation (~10 us
            # a tick, measured)
            w = tick.water
            stw = plant.speed_through_water(FLOAT, tick.x, w) if w is not None else None
        else:
            stw = self.stw_in.Eval(context)[0] if self.stw_in.HasValue(context) else None
        alt = (context.get_discrete_state(self._xa).value()
               if self.altimeter is not None else None)
        out.SetFromVector(self.model.status(tick, stw, alt))

    def dr_latlon(self, x_lmc: float, y_lmc: float):
        """LMC -> (lat, lon) in degrees."""
        return self.model.dr.latlon(self.frame, x_lmc, y_lmc)


def add_navigation(builder, cfg: NavigationConfig, frame: LocalFrame, *, state,
                   actuator_positions=None, battery_position=None, ballast_volume=None,
                   fin_angle=None, thruster_power=None, speed_through_water=None,
                   water_density=None, current_velocity=None, actuator_state=None, water=None,
                   initial_north_east=(0.0, 0.0), start_utc=None,
                   initial_water_vxy=(0.0, 0.0), altimeter=None, dvl=None, grid=None,
                   query_object=None, ranging: str = "raycast",
                   name: str = "glider") -> NavigationPorts:
    """Add ``<name>/navigation`` (a NavigationSuite) for one vehicle and wire it. Port
    arguments are OutputPorts of the plant, actuators and environment (None: not connected).
    ``speed_through_water="water"``: computed in the suite from ``state`` and ``water`` with
    the glider plant's formula (the number of its ``speed_through_water_m_s`` port, for a
    glider plant whose water input is ``water``).

    The actuators come as the ``actuator_state`` vector port, as ``actuator_positions``
    (the glider's ``GliderPorts.actuator_positions``: battery, ballast, fin, electrical power)
    or as the scalar ports ``battery_position``, ``ballast_volume``, ``fin_angle`` and
    (optional, else 0 W) ``thruster_power``, gathered into that vector by C++ systems; the
    water likewise as the ``water`` vector port (``water_at_vehicle``) or from
    ``current_velocity`` and ``water_density`` (either may be None: NaN, i.e. not given).
    ``start_utc`` (a datetime) is needed when the compass declination comes from the World
    Magnetic Model.
    ``initial_water_vxy``: the current estimate (m_water_vx/vy, LMC m/s) held at launch.

    Range sensors: ``altimeter`` / ``dvl`` (an AltimeterConfig / DvlConfig, or None: none)
    measure against the seafloor chunks of ``grid`` (the bathymetry's TileGrid) registered in
    SceneGraph (``query_object``: its query output port; None: the DEM grid's own ray cast).
    The altimeter pings every period unless its ``ping_interval_s`` input is connected (the
    Slocum controller's ``altimeter_ping_interval_s``, made after this suite)."""
    from augdrake.diagrams.glider import multiplexed   # here: diagrams import systems
    from augdrake.physics.glider import NO_BOTTOM
    if actuator_state is None and actuator_positions is None and \
            None in (battery_position, ballast_volume, fin_angle):
        raise ValueError("add_navigation needs actuator_state or battery_position, "
                         "ballast_volume and fin_angle (or actuator_positions)")
    from_water = isinstance(speed_through_water, str)
    if from_water and (speed_through_water != "water" or water is None):
        raise ValueError('speed_through_water is an OutputPort, None or "water" (with the '
                         'water vector port given as water)')
    suite = builder.AddNamedSystem(f"{name}/navigation", NavigationSuite(
        cfg, frame, initial_north_east=initial_north_east,
        initial_water_vxy=initial_water_vxy, start_utc=start_utc, altimeter=altimeter,
        dvl=dvl, grid=grid, ranging=ranging, name=name, speed_from_water=from_water))
    c = builder.Connect
    c(state, suite.GetInputPort("state"))
    if actuator_state is None and actuator_positions is not None:
        # The same four numbers as the plant's actuator_state port, copied in C++ instead of
        # that port's Python calc (~9 us a tick, measured); thrust_n: no navigation job reads it
        from pydrake.systems.primitives import Demultiplexer
        split = builder.AddNamedSystem(f"{name}/navigation_actuator_states", Demultiplexer(4))
        c(actuator_positions, split.get_input_port(0))
        battery_position, ballast_volume, fin_angle, thruster_power = (
            split.get_output_port(i) for i in range(4))
    if actuator_state is None:
        # thrust_n: no navigation job reads it
        actuator_state = multiplexed(builder, name=f"{name}/navigation_actuators", parts=[
            battery_position, ballast_volume, fin_angle, math.nan,
            thruster_power if thruster_power is not None else 0.0])
    c(actuator_state, suite.GetInputPort("actuator_state"))
    if water is None and (current_velocity is not None or water_density is not None):
        water = multiplexed(builder, name=f"{name}/navigation_water", parts=[
            current_velocity if current_velocity is not None else (math.nan,) * 3,
            water_density if water_density is not None else math.nan, NO_BOTTOM])
    if water is not None:
        c(water, suite.GetInputPort("water_at_vehicle"))
        suite.mark_connected("water_at_vehicle")
    if speed_through_water is not None and not from_water:
        c(speed_through_water, suite.GetInputPort("speed_through_water_m_s"))
    if query_object is not None and (altimeter is not None or dvl is not None):
        c(query_object, suite.GetInputPort("query_object"))
    out = suite.GetOutputPort
    battery = out("battery") if suite.model.energy is not None else None
    return NavigationPorts(
        glider_status=out("glider_status"), navigation=out("navigation"),
        gps_fix=out("gps_fix"), pressure=out("pressure"), attitude=out("attitude"),
        magnetic_heading=out("magnetic_heading_rad"), battery=battery,
        systems=dict(suite=suite, pressure=suite, imu=suite, compass=suite, gps=suite,
                     dead_reckoning=suite, glider_status=suite,
                     battery_monitor=suite if battery is not None else None))
