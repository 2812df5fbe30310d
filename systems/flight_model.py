"""GliderFlightModel: the kinematic (steady-glide flight-model) mode, spec section 6, with
the same actuators.

Same ports and states as GliderDynamics (both come from ``define_plant``), so a vehicle
file's ``model: kinematic`` swaps it into any diagram. The physics is
``augdrake.physics.plant.flight_plant_derivatives`` (scalar-generic; TemplateSystem gives
float, AutoDiffXd and Expression versions). ``fmp.steady_state`` gives a consistent initial
rigid-body state for ``set_initial_state``.
"""

from __future__ import annotations

from augdrake.physics import flight_model as fmp
from augdrake.physics import plant as pp
from augdrake.systems.glider_dynamics import PLANT_PORTS_DOC, RIGID_PORTS_DOC, define_plant

GliderFlightModel_ = define_plant(
    "GliderFlightModel_", "The kinematic flight-model plant with its actuators. "
    + PLANT_PORTS_DOC + "\n\n    " + RIGID_PORTS_DOC,
    lambda p: fmp.FlightConstants.from_params(p.flight_model, p.gravity_m_s2).replace(
        surface_band=p.hull.radius_m if p.free_surface else 0.0, belly=p.hull.radius_m),
    pp.flight_plant_derivatives, pp.flight_plant_at_thrust, pp.flight_plant_into,
    fmp.flight_derivatives, fmp)
GliderFlightModel = GliderFlightModel_[None]

__all__ = ["GliderFlightModel", "GliderFlightModel_"]
