"""SlocumController: the glider's onboard controller running a real .mi/.ma mission.

A thin LeafSystem around ``augdrake.slocum.engine.SlocumEngine``: one periodic unrestricted
update every ``u_cycle_time`` (default 4 s) reads ``glider_status``, converts it to the m_*
sensors the firmware sees, steps the engine, and stores the SI actuator commands in discrete
state that the ``actuator_commands`` vector output exposes (so the outputs never depend on
the input: no direct feedthrough, and the actuator targets are held between cycles). One
discrete group published by a state output port: no Python call when the plant reads it. The
whole engine (behavior stack, autopilot integrators, sequencing, clocks) is an abstract state
value in the Context, cloned with the Context; the parsed mission and geodetic frame are
shared, not copied.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from augdrake.layouts import ACTUATOR_COMMANDS_SIZE
from augdrake.slocum import altimeter
from augdrake.slocum.engine import (DEFAULT_EPOCH, SlocumEngine, actuator_commands,
                                    sensors_from_status)
from augdrake.slocum.mission import Mission
from augdrake.status import STATUS_SIZE
from augdrake.systems.inputs import ConnectedInputs

_OUTPUTS = ("battery_position_cmd_m", "ballast_volume_cmd_m3", "fin_angle_cmd_rad",
            "thruster_cmd")


class SlocumController(ConnectedInputs, LeafSystem):
    """Input ``glider_status`` (augdrake/status.py layout). Outputs ``actuator_commands`` (4,
    augdrake.layouts.ACTUATOR_COMMAND_FIELDS), the same as size-1 outputs
    ``battery_position_cmd_m`` (+ forward), ``ballast_volume_cmd_m3`` (V_b, + heavier),
    ``fin_angle_cmd_rad`` (+ starboard), ``thruster_cmd`` (volts or watts, see
    ``augdrake.slocum.engine.actuator_commands``), ``mission_status`` (size 2: x_mission_status, 1 while the
    mission runs / 0 once it has ended) and ``altimeter_ping_interval_s`` (the firmware's
    x_alt_time, or the mission's c_alt_time when it sets one >= 0: < 0 off, 0 every ping
    period, N: at most one ping per N s; for the Altimeter's ``ping_interval_s`` input; see
    augdrake/slocum/altimeter.py).

    Optional input ``altimeter_reading`` (3: the Altimeter's ``reading``, [altitude, valid,
    time of the ping]): the raw pings the firmware's altimeter rule filters into m_altitude.
    Unconnected, m_altitude is the ``glider_status`` altitude as given.

    ``engine_options``: the SlocumEngine switches (stack_idle, initial_wpt_rule, lmc_rotation,
    device_check, comms_delay_s).

    ``log_dir``: write the dba mission log and the behavior-transition log as the mission runs
    (a side channel of this system instance; use it with one Context at a time).
    """

    def __init__(self, mission: Mission, *, origin_latlon=None, profile: str | None = None,
                 epoch: float = DEFAULT_EPOCH, thruster_command: str = "voltage",
                 thruster_command_max: float = 20.0, log_dir=None,
                 glider_name: str | None = None, **engine_options):
        super().__init__()
        self._engine_args = dict(origin_latlon=origin_latlon, profile=profile, epoch=epoch,
                                 **engine_options)
        engine = SlocumEngine(mission, **self._engine_args)
        self._thr = (thruster_command, float(thruster_command_max))
        self.cycle_time = float(engine.s["u_cycle_time"])
        self._status = self.DeclareVectorInputPort("glider_status", STATUS_SIZE)
        self._alt_reading = self.DeclareVectorInputPort("altimeter_reading", 3)
        self._engine = self.DeclareAbstractState(AbstractValue.Make(engine))
        # the four SI commands, then [x_mission_status, running]; the glider starts on the
        # surface, neutral
        self._cmds = self.DeclareDiscreteState(BasicVector([0.0] * ACTUATOR_COMMANDS_SIZE))
        self._mission = self.DeclareDiscreteState(BasicVector([0.0, 1.0]))
        self._alt_time = self.DeclareDiscreteState(BasicVector([altimeter.ping_interval(engine)]))
        self.DeclareStateOutputPort("actuator_commands", self._cmds)
        # The scalar outputs cost nothing unless connected (Python, once per cycle then).
        deps = {self.discrete_state_ticket(self._cmds)}
        for i, name in enumerate(_OUTPUTS):
            self.DeclareVectorOutputPort(
                name, 1, lambda c, o, i=i: o.SetAtIndex(0, c.get_discrete_state(
                    self._cmds).GetAtIndex(i)), prerequisites_of_calc=deps)
        self.DeclareStateOutputPort("mission_status", self._mission)
        self.DeclareStateOutputPort("altimeter_ping_interval_s", self._alt_time)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.cycle_time, 0.0, self._cycle)
        self._log_dir = log_dir
        self._glider_name = glider_name
        self._log = None
        self._hooks = []

    def add_cycle_hook(self, hook) -> None:
        """Run ``hook.before_cycle(engine, t)`` just before and ``hook.after_cycle(engine, t)``
        just after every control cycle of a running mission (inside the update event, on the
        engine of the Context being updated). Before: queue inputs with ``engine.put`` /
        ``engine.keystroke`` (applied at step 3 of this cycle, i.e. "received during the last
        cycle"); after: read the new values (extctl ``$SD``, console reports); events added then
        reach this cycle's mission log. A side channel like the log: one Context at a time."""
        self._hooks.append(hook)

    def engine(self, context) -> SlocumEngine:
        """The engine in this Context (read-only use: inspect s, events, status)."""
        return context.get_abstract_state(self._engine).get_value()

    def _cycle(self, context, state):
        eng = state.get_mutable_abstract_state(self._engine).get_mutable_value()
        if eng.running:
            sensors = sensors_from_status(self._status.Eval(context))
            if self.holds_value("altimeter_reading", self._alt_reading, context):
                self._raw_altitude(sensors, self._alt_reading.Eval(context))
            t = context.get_time()
            for h in self._hooks:
                h.before_cycle(eng, t)
            eng.step(t, sensors)
            for h in self._hooks:
                h.after_cycle(eng, t)
            if self._log_dir is not None:
                if self._log is None:
                    from augdrake.slocum.mlog import MissionLog
                    self._log = MissionLog(self._log_dir, eng, glider=self._glider_name)
                self._log.record(eng)
            bat, vb, fin, thr = actuator_commands(eng, thruster_command=self._thr[0],
                                                  thruster_command_max=self._thr[1])
            # numpy views of the groups: one binding call per write (measured 1.0 -> 0.64 us)
            xd = state.get_mutable_discrete_state()
            xd.get_mutable_value(self._cmds)[:] = (bat, vb, fin, thr)
            m = xd.get_mutable_value(self._mission)
            m[0] = eng.s["x_mission_status"]
            m[1] = 1.0 if eng.running else 0.0
            xd.get_mutable_value(self._alt_time)[0] = altimeter.ping_interval(eng)
        return EventStatus.Succeeded()

    def start_mission(self, context, mission: Mission) -> SlocumEngine:
        """GliderDOS ``run`` / ``sequence`` after the previous mission ended: a new engine for
        ``mission`` in this Context (same profile, LMC origin, epoch and switches; spec 16),
        with its own logs. ``context``: this system's mutable Context."""
        prev = context.get_abstract_state(self._engine).get_value()
        # The surfacing clock goes on from the mission that ended, not from the launch: the
        # surfacing timers, the comms tickle and abend's no_cop_tickle_for count from the
        # glider's last surfacing. (The current estimate m_water_vx/vy lives in the
        # navigation suite, which carries it on by itself; spec 15.3.)
        launch = dict(self._engine_args.get("launch_state") or {},
                      time_since_surface_s=max(0.0, prev.t - prev.t_last_surface)
                      if prev.t0 is not None else 0.0)
        args = dict(self._engine_args, profile=mission.profile.name, launch_state=launch)
        eng = SlocumEngine(mission, **args)
        if float(eng.s["u_cycle_time"]) != self.cycle_time:
            raise ValueError(f"{mission.name}: u_cycle_time {eng.s['u_cycle_time']:g} s differs "
                             f"from the running controller's {self.cycle_time:g} s")
        context.get_mutable_abstract_state(self._engine).set_value(eng)
        context.get_mutable_discrete_state(self._mission).SetFromVector([0.0, 1.0])
        self.close_log()
        return eng

    @staticmethod
    def _raw_altitude(sensors, reading) -> None:
        """The altimeter's last ping as raw sensors: the firmware's rule, not the status
        vector, makes m_altitude and m_altimeter_status of it."""
        alt, valid, t_ping = reading.tolist()
        del sensors["m_altitude"], sensors["m_altimeter_status"]
        sensors["m_raw_altitude"] = alt if valid > 0.5 and alt == alt else -1.0
        sensors[altimeter.PING_TIME] = t_ping

    def close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None
