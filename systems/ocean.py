"""Ocean environment systems: current and water density at a vehicle.

Thin wrappers around the Drake-free fields of ``augdrake.environment``: each output is a pure
function of the ``position_ned`` input and the context time (seconds since the scenario's UTC
epoch), declared with exactly those prerequisites, so the output has direct feedthrough from
position only and no state. One instance serves one vehicle (its Gauss-Markov streams are
chosen by ``stream``); several vehicles get several instances built from the same config.

Float-only: the environment is evaluated with Python floats. Linearization and AutoDiff
analyses treat the current and density as constant inputs (fix the port or use the plant alone).
"""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from augdrake.environment.currents import CurrentConfig, make_current_source
from augdrake.environment.density import WaterConfig, make_water_properties


class OceanCurrent(LeafSystem):
    """position_ned (3) -> current_velocity_ned (3, m/s, NED, + down).

    ``source`` is a ready field (``velocity_ned(t, n, e, d)``) or a :class:`CurrentConfig`,
    then ``frame`` (LocalFrame) and ``start_utc`` (the scenario epoch) are required."""

    def __init__(self, source, frame=None, start_utc=None, *, stream: int = 0):
        super().__init__()
        if isinstance(source, CurrentConfig):
            if frame is None or start_utc is None:
                raise ValueError("OceanCurrent(CurrentConfig) needs frame and start_utc")
            source = make_current_source(source, frame, start_utc, stream=stream)
        self.source = source
        self._pos = self.DeclareVectorInputPort("position_ned", 3)
        self.DeclareVectorOutputPort(
            "current_velocity_ned", 3, self._calc,
            prerequisites_of_calc={self.input_port_ticket(self._pos.get_index()),
                                   self.time_ticket()})

    def _calc(self, context, out: BasicVector):
        n, e, d = self._pos.Eval(context).tolist()
        out.SetFromVector(self.source.velocity_ned(context.get_time(), n, e, d))


class WaterProperties(LeafSystem):
    """position_ned (3) -> water_density_kg_m3 (1) [and sound_speed_m_s (1)]."""

    def __init__(self, water=None, frame=None):
        super().__init__()
        if water is None:
            water = WaterConfig()
        if isinstance(water, WaterConfig):
            water = make_water_properties(water, frame)
        self.water = water
        self._pos = self.DeclareVectorInputPort("position_ned", 3)
        deps = {self.input_port_ticket(self._pos.get_index()), self.time_ticket()}
        self.DeclareVectorOutputPort("water_density_kg_m3", 1, self._rho,
                                     prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("sound_speed_m_s", 1, self._c, prerequisites_of_calc=deps)

    def _rho(self, context, out: BasicVector):
        n, e, d = self._pos.Eval(context)
        out.SetAtIndex(0, self.water.density(context.get_time(), n, e, d))

    def _c(self, context, out: BasicVector):
        n, e, d = self._pos.Eval(context)
        out.SetAtIndex(0, self.water.sound_speed(context.get_time(), n, e, d))


__all__ = ["OceanCurrent", "WaterProperties"]
