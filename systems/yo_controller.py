"""YoController: the minimal open-loop dive/climb mission (until the Slocum controller runs).

Two modes, dive and climb, each with fixed battery/ballast commands; the glider inflects when
its depth is past the target at a control cycle, as the Slocum firmware does (every
``cycle_s``, 4 s by default). A witness function on depth was tried first: Drake's witness
isolation re-integrates ~130 bisection sub-steps per inflection, which made the whole run 3x
slower than this periodic check (measured on the default scenario).
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from augdrake.layouts import ACTUATOR_COMMANDS_SIZE

DIVE, CLIMB = 1.0, -1.0


@dataclass
class YoCommands:
    battery_position_m: float
    ballast_volume_m3: float


class YoController(LeafSystem):
    """Input ``state`` (12); outputs ``actuator_commands`` (4, augdrake.layouts
    ACTUATOR_COMMAND_FIELDS), the same as ``battery_position_cmd_m``, ``ballast_volume_cmd_m3``,
    ``fin_angle_cmd_rad``, ``thruster_cmd``, and ``mode`` (+1 dive, -1 climb); they depend on
    the discrete mode only (no feedthrough from the state)."""

    def __init__(self, *, dive_to_m: float, climb_to_m: float, dive: YoCommands,
                 climb: YoCommands, fin_angle_rad: float = 0.0, thruster_cmd: float = 0.0,
                 start_mode: float = DIVE, cycle_s: float = 4.0):
        super().__init__()
        if not 0.0 <= climb_to_m < dive_to_m:
            raise ValueError("need 0 <= climb_to_m < dive_to_m")
        self._dive_to, self._climb_to = dive_to_m, climb_to_m
        self._cmds = {DIVE: dive, CLIMB: climb}
        self._state = self.DeclareVectorInputPort("state", 12)
        self._mode = self.DeclareDiscreteState(BasicVector([start_mode, 0.0]))  # mode, count
        deps = {self.discrete_state_ticket(self._mode)}
        self._fin, self._thruster = fin_angle_rad, thruster_cmd
        self.DeclareVectorOutputPort("actuator_commands", ACTUATOR_COMMANDS_SIZE,
                                     self._calc_commands, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort(
            "battery_position_cmd_m", 1,
            lambda c, o: o.SetAtIndex(0, self._cmds[self._mode_of(c)].battery_position_m),
            prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort(
            "ballast_volume_cmd_m3", 1,
            lambda c, o: o.SetAtIndex(0, self._cmds[self._mode_of(c)].ballast_volume_m3),
            prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("fin_angle_cmd_rad", 1,
                                     lambda c, o: o.SetAtIndex(0, fin_angle_rad),
                                     prerequisites_of_calc={self.nothing_ticket()})
        self.DeclareVectorOutputPort("thruster_cmd", 1,
                                     lambda c, o: o.SetAtIndex(0, thruster_cmd),
                                     prerequisites_of_calc={self.nothing_ticket()})
        self.DeclareVectorOutputPort(
            "mode", 2, lambda c, o: o.SetFromVector(c.get_discrete_state(self._mode).value()),
            prerequisites_of_calc=deps)
        self.DeclarePeriodicUnrestrictedUpdateEvent(cycle_s, 0.0, self._cycle)

    def _calc_commands(self, context, output):
        c = self._cmds[self._mode_of(context)]
        output.SetFromVector([c.battery_position_m, c.ballast_volume_m3, self._fin,
                              self._thruster])

    def _mode_of(self, context) -> float:
        return DIVE if context.get_discrete_state(self._mode).GetAtIndex(0) > 0 else CLIMB

    def _cycle(self, context, state):
        z = self._state.Eval(context)[2]
        mode = self._mode_of(context)
        if (mode == DIVE and z >= self._dive_to) or (mode == CLIMB and z <= self._climb_to):
            count = context.get_discrete_state(self._mode).GetAtIndex(1)
            state.get_mutable_discrete_state(self._mode).SetFromVector([-mode, count + 1.0])
        return EventStatus.Succeeded()
