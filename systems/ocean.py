"""Ocean environment systems: the water at a vehicle (current, density, the seafloor under it).

:class:`VehicleOcean` is the design card's "currents" system, one per vehicle: it reads the
vehicle's ``state`` once per sample and holds what the plant needs in its discrete state,
output as one ``water_at_vehicle`` vector (``augdrake.layouts.WATER_FIELDS``).

:class:`OceanCurrent` and :class:`WaterProperties` are the unsampled one-field systems (thin
wrappers around the Drake-free fields of ``augdrake.environment``: each output is a pure
function of the ``position_ned`` input and the context time (seconds since the scenario's UTC
epoch), declared with exactly those prerequisites, so the output has direct feedthrough from
position only and no state. One instance serves one vehicle (its Gauss-Markov streams are
chosen by ``stream``); several vehicles get several instances built from the same config.

Float-only: the environment is evaluated with Python floats. Linearization and AutoDiff
analyses treat the current and density as constant inputs (fix the port or use the plant alone).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from augdrake.environment.currents import CurrentConfig, make_current_source
from augdrake.environment.density import WaterConfig, make_water_properties
from augdrake.layouts import W_CURRENT_NED, W_DENSITY_KG_M3, W_SEAFLOOR_DEPTH_M, WATER_SIZE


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


class VehicleOcean(LeafSystem):
    """The water at one vehicle: ``state`` (12; or ``position_ned`` (3), then no seafloor) ->
    ``water_at_vehicle`` (WATER_SIZE), ``current_velocity_ned`` (3), ``water_density_kg_m3``
    (1) and ``seafloor_depth_m`` (1).

    ``current``: a :class:`CurrentConfig` (with ``frame``, ``start_utc`` and ``stream``), a
    ready field (``velocity_ned(t, n, e, d)``) or a constant NED vector. A field is sampled
    every ``sample_period_s`` (> 0) at ``k * sample_period_s`` and held, the ZeroOrderHold
    that used to sit behind ``OceanCurrent`` (same instants, same values); with 0 it is a
    function of the position and time of each evaluation. ``water``: a density (kg/m3) or an
    object with ``density(t, n, e, d)``, sampled with the current (same period; unsampled
    with 0). ``dem``: a LocalDem; the bottom under the vehicle is refreshed every
    ``seafloor_period_s`` and at initialization (``systems.bathymetry.seafloor_depth_ahead``);
    none: ``NO_BOTTOM``. A sampled current is zero until its first sample at t = 0 (the
    Simulator's first step), as the ZeroOrderHold's was.

    Held values are one discrete state vector laid out as ``water_at_vehicle``, so that port
    is a state output (copied in C++); the other outputs are cached slices of it, computed
    again only when a sample changes it. ``source`` is the current field (a console may swap
    it; the next sample uses it); a constant current has none and is changed, like a
    ConstantVectorSource's, through :meth:`get_mutable_source_value`.
    """

    def __init__(self, current, water=1025.0, *, dem=None, sample_period_s: float = 0.0,
                 seafloor_period_s: float = 4.0, frame=None, start_utc=None, stream: int = 0,
                 input_size: int = 12, name: str = "glider/ocean"):
        super().__init__()
        from augdrake.physics.glider import NO_BOTTOM
        self.set_name(name)
        if isinstance(current, CurrentConfig):
            if frame is None or start_utc is None:
                raise ValueError("VehicleOcean(CurrentConfig) needs frame and start_utc")
            current = make_current_source(current, frame, start_utc, stream=stream)
        if input_size not in (3, 12) or (dem is not None and input_size != 12):
            raise ValueError("VehicleOcean reads a state (12) or, without a DEM, a position (3)")
        x0 = np.zeros(WATER_SIZE)
        x0[W_SEAFLOOR_DEPTH_M] = NO_BOTTOM
        self._field = hasattr(current, "velocity_ned")    # else a constant, held as given
        if self._field:
            self.source = current
        else:
            x0[W_CURRENT_NED] = np.asarray(current, dtype=float)
        self._varying_water = hasattr(water, "density")
        if self._varying_water:
            self.water = water
        else:
            x0[W_DENSITY_KG_M3] = float(water)
        self.dem = dem
        self.sample_period = float(sample_period_s)
        self.seafloor_period = float(seafloor_period_s)
        self._in = self.DeclareVectorInputPort("state" if input_size == 12 else "position_ned",
                                               input_size)
        self._xd = self.DeclareDiscreteState(x0)
        sampled = self.sample_period > 0
        self._live_current = self._field and not sampled
        self._live_density = self._varying_water and not sampled
        self._declare_events(sampled)
        held = {self.discrete_state_ticket(self._xd)}
        live = held | {self._in.ticket(), self.time_ticket()}
        if self._live_current or self._live_density:
            self.DeclareVectorOutputPort("water_at_vehicle", WATER_SIZE, self._calc_water,
                                         prerequisites_of_calc=live)
        else:
            self.DeclareStateOutputPort("water_at_vehicle", self._xd)
        self.DeclareVectorOutputPort(
            "current_velocity_ned", 3, self._calc_current,
            prerequisites_of_calc=live if self._live_current else held)
        self.DeclareVectorOutputPort(
            "water_density_kg_m3", 1, self._calc_density,
            prerequisites_of_calc=live if self._live_density else held)
        self.DeclareVectorOutputPort(
            "seafloor_depth_m", 1,
            lambda c, o: o.SetAtIndex(0, self._held(c)[W_SEAFLOOR_DEPTH_M]),
            prerequisites_of_calc=held)

    def _declare_events(self, sampled: bool):
        """One callback per instant: the water samples and the seafloor refresh share one when
        their periods are equal (the scenarios' 4 s)."""
        current, density = sampled and self._field, sampled and self._varying_water
        floor = self.dem is not None
        if (current or density) and floor and self.sample_period == self.seafloor_period:
            self.DeclarePeriodicDiscreteUpdateEvent(
                self.sample_period, 0.0, self._sampler(current, density, floor))
        else:
            if current or density:
                self.DeclarePeriodicDiscreteUpdateEvent(
                    self.sample_period, 0.0, self._sampler(current, density, False))
            if floor:
                self.DeclarePeriodicDiscreteUpdateEvent(
                    self.seafloor_period, 0.0, self._sampler(False, False, True))
        if floor or density:
            # The current's first sample is the periodic one at t = 0, as the ZeroOrderHold's
            # was (zeros before it, what the logger's t = 0 row has always shown).
            self.DeclareInitializationDiscreteUpdateEvent(self._sampler(False, density, floor))

    def _sampler(self, current: bool, density: bool, floor: bool):
        """A discrete update that refreshes those held fields from the vehicle's state now."""
        from augdrake.systems.bathymetry import seafloor_depth_ahead

        def update(context, discrete_state):
            # the update starts from the held values: write the refreshed fields in place
            # (a numpy view of the group), no copy of the vector and no SetFromVector
            xd = discrete_state.get_mutable_value(self._xd)
            x = self._in.Eval(context)
            t, (n, e, d) = context.get_time(), x[:3].tolist()
            if current:
                xd[W_CURRENT_NED] = self.source.velocity_ned(t, n, e, d)
            if density:
                xd[W_DENSITY_KG_M3] = self.water.density(t, n, e, d)
            if floor:
                xd[W_SEAFLOOR_DEPTH_M] = seafloor_depth_ahead(self.dem, x, self.seafloor_period)
        return update

    # -- the fields at the vehicle -------------------------------------------------------------
    def current_now(self, context) -> np.ndarray:
        """The current at the vehicle's position and time in ``context``, unsampled (a 6-DOF
        vehicle's initial drift is set from it before the first sample)."""
        if not self._field:
            return np.array(self._held(context)[W_CURRENT_NED])
        return np.array(self._current_here(context))

    def _held(self, context):
        return context.get_discrete_state(self._xd).get_value()

    # -- outputs -------------------------------------------------------------------------------
    def _calc_water(self, context, out: BasicVector):
        xd = np.array(self._held(context))
        if self._live_current:
            xd[W_CURRENT_NED] = self._current_here(context)
        if self._live_density:
            xd[W_DENSITY_KG_M3] = self._density_here(context)
        out.SetFromVector(xd)

    def _calc_current(self, context, out: BasicVector):
        out.SetFromVector(self._current_here(context) if self._live_current
                          else self._held(context)[W_CURRENT_NED])

    def _calc_density(self, context, out: BasicVector):
        out.SetAtIndex(0, self._density_here(context) if self._live_density
                       else self._held(context)[W_DENSITY_KG_M3])

    def _current_here(self, context):
        n, e, d = self._in.Eval(context)[:3].tolist()
        return self.source.velocity_ned(context.get_time(), n, e, d)

    def _density_here(self, context) -> float:
        n, e, d = self._in.Eval(context)[:3].tolist()
        return self.water.density(context.get_time(), n, e, d)

    # -- a constant current changed from outside (the console) --------------------------------
    def get_mutable_source_value(self, context):
        """The held current of a constant-current ocean, as a ConstantVectorSource's value:
        ``get_value()`` and ``SetFromVector(v)`` (3)."""
        if self._field:
            raise TypeError("this ocean's current is a field: change its source")
        return _HeldCurrent(context.get_mutable_discrete_state(self._xd))


class _HeldCurrent:
    """The current entries of a VehicleOcean's discrete state, as a vector value."""

    def __init__(self, xd):
        self._xd = xd

    def get_value(self) -> np.ndarray:
        return np.array(self._xd.get_value()[W_CURRENT_NED])

    def SetFromVector(self, v):
        x = np.array(self._xd.get_value())
        x[W_CURRENT_NED] = np.asarray(v, dtype=float)
        self._xd.SetFromVector(x)


__all__ = ["OceanCurrent", "VehicleOcean", "WaterProperties"]
