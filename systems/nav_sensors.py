"""Usbl: an acoustic fix of a vehicle from a ship or fixed transceiver.

The vehicle's own navigation sensors (pressure, attitude, compass, GPS) and battery are jobs of
the one ``NavigationSuite`` in ``augdrake.systems.navigation`` (issue 24). The USBL is not the
vehicle's: it is a surface vehicle's (``augdrake.systems.surface_vehicle.add_usbl``), so it
stays a system of its own, a plain sample-and-hold (period 8 s, a multiple of 4 s).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from augdrake import sensors as S

STATE_SIZE = 12


def _optional(port, context, default):
    return port.Eval(context) if port.HasValue(context) else default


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
