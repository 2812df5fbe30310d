"""Ballasting a glider for the water it flies in, and what it can do at full pump there.

A glider is neutral with the pump at zero in one water density only. Before a deployment the
pilot trims it for the density expected where it will fly by adding or removing lead weights
(which is why a flight-model fit gives a new glider mass m_g for every deployment: Merckelbach
et al. 2019, J. Atmos. Oceanic Technol. 36, 281). Lead changes the mass; the hull, and so the
displaced volume, stays the same. ``reballast`` does exactly that, for both plants a vehicle
file carries:

* kinematic (flight model): m_g = rho_n V_g (1 - eps p_n), V_g unchanged;
* 6-DOF: the displaced volume V = (m_h + m_s + m_w0) / rho_ref is kept, the lead goes into the
  hull mass m_h (the hull's mass centre is recomputed so the trim at d_b = 0, V_b = 0 is
  unchanged: the pilot places lead to keep the pitch trim), and rho_ref becomes rho_n.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Optional

from ..config import check
from ..errors import InputError
from .params import FitRecord, VehicleParams

GRAVITY = 9.81


@dataclass
class Ballasting:
    """A scenario vehicle's ``ballast:``: trim the vehicle as a pilot would for this
    deployment. ``neutral_density_kg_m3``: neutral with the pump at zero in water of this
    density; ``neutral_at_depth_m``: neutral with the pump at zero at this depth in the
    scenario's own water (its density there, and for the flight model the hull compressed by
    the pressure there)."""
    neutral_density_kg_m3: Optional[float] = field(default=None, metadata=check(gt=900, lt=1100))
    neutral_at_depth_m: Optional[float] = field(default=None, metadata=check(min=0, max=11000))

    def validate(self):
        if (self.neutral_density_kg_m3 is None) == (self.neutral_at_depth_m is None):
            raise InputError("give exactly one of neutral_density_kg_m3 or neutral_at_depth_m",
                             field="neutral_density_kg_m3")


def neutral_density(p: VehicleParams) -> float:
    """Density (kg/m3) in which the vehicle's plant is neutral at the surface, pump at zero."""
    if p.model == "kinematic":
        return p.flight_model.glider_mass_kg / p.flight_model.glider_volume_m3
    return p.reference_density_kg_m3


def reballast(p: VehicleParams, rho_n: float, depth_m: float = 0.0) -> VehicleParams:
    """The vehicle with lead added or removed (mass changes, volume does not) so that it is
    neutral with the pump at zero in water of density ``rho_n`` at ``depth_m``."""
    fm = p.flight_model
    p_n = rho_n * p.gravity_m_s2 * depth_m
    m_g = rho_n * fm.glider_volume_m3 * (1.0 - fm.compressibility_per_pa * p_n)
    mp = p.mass
    m_dry = mp.dry_mass_kg
    lead = m_dry * (rho_n / p.reference_density_kg_m3 - 1.0)
    if mp.hull_mass_kg + lead <= 0:
        raise InputError(f"cannot ballast {p.name} for {rho_n:g} kg/m3: it would need "
                         f"{-lead:.1f} kg less hull mass than it has", field="ballast")
    return dataclasses.replace(
        p, reference_density_kg_m3=rho_n,
        mass=dataclasses.replace(mp, hull_mass_kg=mp.hull_mass_kg + lead),
        flight_model=dataclasses.replace(fm, glider_mass_kg=m_g),
        description=(p.description + f" (re-ballasted: neutral at pump zero in "
                     f"{rho_n:.1f} kg/m3 at {depth_m:g} m)").strip())


def net_buoyancy_kg(p: VehicleParams, rho: float, depth_m: float, ballast_m3: float) -> float:
    """Buoyancy minus weight (kg, + up) of the vehicle's plant, fully submerged at ``depth_m``
    in water of density ``rho`` with the pump at V_b = ``ballast_m3`` (> 0 water in)."""
    if p.model == "kinematic":
        fm = p.flight_model
        pa = rho * p.gravity_m_s2 * depth_m
        return rho * (fm.glider_volume_m3 * (1.0 - fm.compressibility_per_pa * pa)
                      - ballast_m3) - fm.glider_mass_kg
    m_dry = p.mass.dry_mass_kg
    # glider.py: buoyancy m_dry g rho / rho_ref, weight (m_dry + rho V_b) g
    return m_dry * (rho / p.reference_density_kg_m3 - 1.0) - rho * ballast_m3


def _depths(max_depth_m: float, n: int = 50) -> list[float]:
    return [max_depth_m * k / n for k in range(n + 1)]


def pump_authority(p: VehicleParams, density_at: Callable[[float], float],
                   max_depth_m: float) -> list[str]:
    """What the glider cannot do at full pump in this water between the surface and
    ``max_depth_m``: one line each for 'cannot dive' and 'cannot climb', empty when it can
    do both. ``density_at(depth_m)`` is the scenario's water there."""
    bv = p.actuators.ballast_volume_m3
    out = []
    for what, vb, bad in (("dive", bv.max, lambda nb: nb >= 0.0),
                          ("climb", bv.min, lambda nb: nb <= 0.0)):
        for d in _depths(max_depth_m):
            rho = density_at(d)
            nb = net_buoyancy_kg(p, rho, d, vb)
            if bad(nb):
                where = "at the surface" if d == 0.0 else f"below {d:.0f} m"
                side = "buoyant" if what == "dive" else "heavy"
                fix = "add" if what == "dive" else "remove"
                out.append(f"cannot {what} {where}: at full pump ({abs(vb) * 1e6:.0f} cc "
                           f"{'in' if vb > 0 else 'out'}) it is still {abs(nb) * 1e3:.0f} g "
                           f"{side} in {rho:.1f} kg/m3 water (neutral at pump zero in "
                           f"{neutral_density(p):.1f} kg/m3); {fix} at least "
                           f"{abs(nb) * 1e3:.0f} g of lead or give the vehicle entry "
                           f"ballast: {{neutral_density_kg_m3: {density_at(0.0):.1f}}}")
                break
    return out


def fit_record(p: VehicleParams, data, name: str, zmin: float, zmax) -> FitRecord:
    """The record a calibrated vehicle file keeps of the water it was fitted in: the median
    in-situ density of ``data`` (a FlightData) between ``zmin`` and ``zmax`` m (None: 5 m
    above the deepest point, as augdrake.calibrate.depth_window)."""
    import numpy as np
    if zmax is None:
        zmax = float(np.nanmax(data.depth)) - 5.0
    sel = (data.depth >= zmin) & (data.depth <= zmax)
    rho = float(np.median(data.density[sel] if sel.any() else data.density))
    return FitRecord(data=name, water_density_kg_m3=round(rho, 2),
                     neutral_density_kg_m3=round(neutral_density(p), 2),
                     depth_window_m=(float(zmin), float(zmax)))
