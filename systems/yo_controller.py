"""YoController: the minimal open-loop dive/climb mission (until the Slocum controller runs).

Two modes, dive and climb, each with fixed battery/ballast commands; the glider inflects when
its depth crosses the target. The switch is a *witness function* on depth rather than a periodic
check, so it costs the integrator nothing between inflections (a periodic event would cap every
step at its period) and still inflects at the crossing to within Drake's witness localization.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import (BasicVector, EventStatus, LeafSystem,
                                       UnrestrictedUpdateEvent, WitnessFunctionDirection)

DIVE, CLIMB = 1.0, -1.0


@dataclass
class YoCommands:
    battery_position_m: float
    ballast_volume_m3: float


class YoController(LeafSystem):
    """Input ``state`` (12); outputs ``battery_position_cmd_m``, ``ballast_volume_cmd_m3``,
    ``fin_angle_cmd_rad``, ``thruster_cmd`` and ``mode`` (+1 dive, -1 climb); they depend on the
    discrete mode only (no feedthrough from the state)."""

    def __init__(self, *, dive_to_m: float, climb_to_m: float, dive: YoCommands,
                 climb: YoCommands, fin_angle_rad: float = 0.0, thruster_cmd: float = 0.0,
                 start_mode: float = DIVE):
        super().__init__()
        if not 0.0 <= climb_to_m < dive_to_m:
            raise ValueError("need 0 <= climb_to_m < dive_to_m")
        self._dive_to, self._climb_to = dive_to_m, climb_to_m
        self._cmds = {DIVE: dive, CLIMB: climb}
        self._state = self.DeclareVectorInputPort("state", 12)
        self._mode = self.DeclareDiscreteState(BasicVector([start_mode, 0.0]))  # mode, count
        deps = {self.discrete_state_ticket(self._mode)}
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
        self._witness = self.MakeWitnessFunction(
            "yo inflection", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._distance_to_inflection, UnrestrictedUpdateEvent(self._inflect))

    def _mode_of(self, context) -> float:
        return DIVE if context.get_discrete_state(self._mode).GetAtIndex(0) > 0 else CLIMB

    def _distance_to_inflection(self, context) -> float:
        z = self._state.Eval(context)[2]
        return self._dive_to - z if self._mode_of(context) == DIVE else z - self._climb_to

    def _inflect(self, context, event, state):
        v = context.get_discrete_state(self._mode).value()
        state.get_mutable_discrete_state(self._mode).SetFromVector([-v[0], v[1] + 1.0])
        return EventStatus.Succeeded()

    def DoGetWitnessFunctions(self, context):
        return [self._witness]


