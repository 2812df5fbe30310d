"""Vehicle parameters: typed dataclasses loaded strictly from YAML.

Conventions (see docs/glider-model.md): SI units, body frame FRD with origin at the
centre of buoyancy. Battery position d_b > 0 is forward (nose down). Ballast volume V_b > 0 is
water taken in (heavier, dive); Slocum's "pumped volume" (cc, + buoyant) is -V_b and appears only
at the mission boundary.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Optional

from .. import config
from ..config import check
from ..errors import InputError
from .flight_params import FlightModelParams


@dataclass
class MassProperties:
    hull_mass_kg: float = field(metadata=check(gt=0, doc="m_h, everything but battery and ballast"))
    battery_mass_kg: float = field(metadata=check(gt=0, doc="m_s, the moving battery pack"))
    battery_x0_m: float = field(metadata=check(doc="x_s0, battery centre at d_b = 0 (ahead of CB)"))
    cg_below_cb_m: float = field(metadata=check(gt=0, doc="z_cg > 0 gives static pitch/roll stability"))
    neutral_ballast_mass_kg: float = field(default=0.0, metadata=check(min=0))
    trim_offset_x_m: float = field(default=0.0, metadata=check(doc="delta_x_v, stationary trim error"))
    cg_lateral_m: float = field(default=0.0, metadata=check(
        doc="y_g, + to starboard: a static roll of about y_g / z_cg rad (6-DOF)"))
    # Explicit [Ixx, Iyy, Izz]; None = prolate-spheroid formula of the spec (4/15, 8/15 form).
    inertia_kg_m2: Optional[tuple[float, float, float]] = None

    @property
    def dry_mass_kg(self) -> float:
        """m_h + m_s + m_w0: the vehicle's mass with the pump at zero."""
        return self.hull_mass_kg + self.battery_mass_kg + self.neutral_ballast_mass_kg

    def validate(self):
        if self.inertia_kg_m2 is not None and min(self.inertia_kg_m2) <= 0:
            raise InputError("inertias must be > 0", field="inertia_kg_m2")
        # A list of atan(y_g / z_cg): past 45 deg the glider is on its side, not trimmed
        # (fitted Slocums: 0.2-0.3 mm against 7-8 mm).
        if abs(self.cg_lateral_m) >= self.cg_below_cb_m:
            raise InputError(f"cg_lateral_m {self.cg_lateral_m:g} m would list the glider past "
                             f"45 deg (|y_g| must be < cg_below_cb_m, {self.cg_below_cb_m:g} m)",
                             field="cg_lateral_m")


@dataclass
class Hull:
    length_m: float = field(metadata=check(gt=0))
    radius_m: float = field(metadata=check(gt=0))

    def validate(self):
        if self.radius_m >= self.length_m / 2:
            raise InputError("hull radius must be smaller than half the length (slender body)",
                             field="radius_m")


@dataclass
class BallastTank:
    x0_m: float = field(metadata=check(doc="x_w0, where the tank starts filling"))
    radius_m: float = field(metadata=check(gt=0, doc="r_w, tank cylinder radius"))


@dataclass
class AddedMassCoefficients:
    """Explicit added-mass derivatives (negative numbers, Fossen's sign convention)."""
    X_udot_kg: float = field(metadata=check(max=0))
    Y_vdot_kg: float = field(metadata=check(max=0))
    Z_wdot_kg: float = field(metadata=check(max=0))
    K_pdot_kg_m2: float = field(metadata=check(max=0))
    M_qdot_kg_m2: float = field(metadata=check(max=0))
    N_rdot_kg_m2: float = field(metadata=check(max=0))


@dataclass
class AddedMass:
    # "paper": e = 1 - (b/a)^2 as the reference code does (reproduces the verification figures);
    # "true": the spheroid's eccentricity sqrt(1 - (b/a)^2).
    eccentricity: Literal["paper", "true"] = "paper"
    explicit: Optional[AddedMassCoefficients] = None


@dataclass
class LinearDamping:
    """Linear damping derivatives (<= 0); tau_D = diag(...) nu_r damps."""
    X_u_n_s_m: float = field(default=0.0, metadata=check(max=0))
    Y_v_n_s_m: float = field(default=-50.0, metadata=check(max=0))
    Z_w_n_s_m: float = field(default=-14.0, metadata=check(max=0))
    K_p_n_m_s_rad: float = field(default=-5.0, metadata=check(max=0))
    M_q_n_m_s_rad: float = field(default=-12.0, metadata=check(max=0))
    N_r_n_m_s_rad: float = field(default=-12.0, metadata=check(max=0))


@dataclass
class HullHydrodynamics:
    """Hull polar on A_h = pi b^2: C_D = cd0 + cd2 a^2, C_L = cl1 a + cl2 a^2, C_M = cm1 a."""
    cd0: float = field(default=0.214, metadata=check(min=0))
    cd_alpha2_per_rad2: float = field(default=32.3, metadata=check(min=0))
    cl_per_rad: float = 11.76
    cl_per_rad2: float = 4.6
    # Pitching-moment coefficient; multiplies 1/2 rho A_h U^2 directly (N m), as in the paper.
    cm_per_rad: float = 0.63
    # Calibration scale on hull drag (1 = the polar as given).
    drag_scale: float = field(default=1.0, metadata=check(gt=0))
    # Roll moment of hull and wings in sideslip, C_l,beta (m/rad, multiplies 1/2 rho A_h U^2
    # beta; physics.glider.sideslip_roll_moment). 0: none (the paper's model has no such term).
    roll_sideslip_per_rad: float = field(default=0.0, metadata=check(max=0))


@dataclass
class Fin:
    """Tail fin/rudder: a lifting surface at (x_m, z_m) from the CB; + angle turns to starboard."""
    area_m2: float = field(default=0.012, metadata=check(min=0))
    lift_slope_per_rad: float = field(default=3.0, metadata=check(min=0))
    cd0: float = field(default=0.01, metadata=check(min=0))
    x_m: float = field(default=-0.9, metadata=check(lt=0))
    z_m: float = field(default=-0.1)
    # The fin angle (rad) at which the rudder makes no side force: a fin servo's zero off by
    # a few degrees turns dives and climbs the same way (the kinematic turn law's fin0, from
    # which calibrate takes it).
    neutral_rad: float = field(default=0.0, metadata=check(min=-0.5, max=0.5))


@dataclass
class ServoLimits:
    """A rate-limited first-order actuator: x' = clip((clip(cmd) - x)/tau, -rate, rate)."""
    min: float
    max: float
    rate_per_s: float = field(metadata=check(gt=0))
    time_constant_s: float = field(default=1.0, metadata=check(gt=0))

    def validate(self):
        if not self.min < self.max:
            raise InputError(f"min ({self.min}) must be < max ({self.max})", field="min")


@dataclass
class ThrusterParams:
    """Thruster: electrical power P = a x^2 + b x + c of the command x (volts or watts), shaft
    power eta * P, thrust from momentum (actuator-disk) theory at the inflow speed u_r."""
    command: Literal["voltage", "power"] = "power"
    power_poly_w: tuple[float, float, float] = (0.0, 1.0, 0.0)
    command_max: float = field(default=20.0, metadata=check(gt=0))
    efficiency: float = field(default=0.3, metadata=check(gt=0, max=1))
    prop_diameter_m: float = field(default=0.1, metadata=check(gt=0))
    spin_up_time_s: float = field(default=1.0, metadata=check(gt=0))


@dataclass
class Actuators:
    battery_position_m: ServoLimits
    ballast_volume_m3: ServoLimits
    fin_angle_rad: ServoLimits
    thruster: ThrusterParams = field(default_factory=ThrusterParams)


# The Slocum firmware settings of a glider class: what its autoexec.mi sets so the firmware
# knows its hull. The R10.5 masterdata ships f_max_working_depth 30 m ("Clips the overdepth
# abort to this value", masterdata line 481), which would abort any deeper mission; f_crush_depth
# 225 m there is the 200 m glider's (masterdata line 1739).
GLIDER_CLASSES = {
    "shallow": {"f_max_working_depth": 200.0, "f_crush_depth": 225.0},
    "deep": {"f_max_working_depth": 1000.0, "f_crush_depth": 1200.0},
}
INCH_M = 0.0254


@dataclass
class SlocumSettings:
    """The glider's own Slocum settings, as its ``autoexec.mi`` carries them. Layers (lowest
    first): masterdata / augdrake defaults < this section < ``autoexec.mi`` < the mission's
    sensor lines. From ``glider_class``: ``f_max_working_depth`` and ``f_crush_depth``; from the
    battery actuator: ``f_battpos_safety_max`` (its travel in inches) and
    ``f_battpos_deadzone_width`` 0.05 in, so the firmware's battery limit ``x_battpos_max`` is
    the hardware's (the surface posture puts the battery there); from the pump,
    ``f_ballast_pumped_safety_max`` / ``f_de_oil_vol_safety_max`` lowered where masterdata's
    would put ``x_ballast_pumped_max`` / ``x_de_oil_vol_max`` (safety max - dead zone,
    "sets x_ limit", lines 1804 and 2054), which clip every pump command, beyond the pump's
    travel; ``sensors``: any other ``f_``/``u_`` setting, or one of those, by its firmware
    name and in its Slocum unit."""
    glider_class: Literal["shallow", "deep"] = "shallow"
    sensors: dict[str, float] = field(default_factory=dict)

    def validate(self):
        for name in self.sensors:
            if not name.startswith(("f_", "u_")) or name != name.lower():
                raise InputError(f"{name!r} is not a glider setting (f_* or u_* sensor, lower "
                                 "case)", field=f"sensors.{name}")

    def values(self, battery: "ServoLimits", pump: "ServoLimits | None" = None
               ) -> dict[str, float]:
        travel_in = min(-battery.min, battery.max) / INCH_M
        out = dict(GLIDER_CLASSES[self.glider_class])
        out.update(f_battpos_safety_max=round(travel_in, 4), f_battpos_deadzone_width=0.05)
        if pump is not None:
            # Masterdata's limits (268 - 42 = 226 cc shallow, 290 - 30 = 260 cc deep;
            # masterdata lines 1803-1804, 2050-2054) are one hull's. A pump command beyond the
            # vehicle's own travel is never reached, so an inflection would wait out its 900 s
            # pump timeout with x_inflecting set, blind to the altimeter (measured: a 260 cc
            # dive on the 230 cc field glider went to the bottom of 40 m water). Only then is
            # the safety maximum lowered, to travel + dead zone (x_ limit = the travel); the
            # dead zone stays masterdata's, since it is also the firmware's deadband
            # (x_*_deadband = deadz_width * db_frac_dz, lines 1777-1778) that decides when
            # the pump has arrived.
            from ..slocum.defaults import SENSORS
            travel_cc = round(min(-pump.min, pump.max) * 1e6, 3)
            for pumped in ("ballast_pumped", "de_oil_vol"):
                safety = SENSORS[f"f_{pumped}_safety_max"].default
                deadz = SENSORS[f"f_{pumped}_deadz_width"].default
                if safety - deadz > travel_cc:
                    out[f"f_{pumped}_safety_max"] = travel_cc + deadz
        out.update({k: float(v) for k, v in self.sensors.items()})
        return out


@dataclass
class FitRecord:
    """What a calibrated vehicle was fitted on: the data file, the water it flew in there
    (median in-situ density of the fitted depth window) and the density in which the fit made it
    neutral with the pump at zero. Flying it in other water needs re-ballasting (a scenario
    vehicle's ``ballast:``, augdrake/vehicles/ballast.py)."""
    data: str
    water_density_kg_m3: float = field(metadata=check(gt=900, lt=1100))
    neutral_density_kg_m3: float = field(metadata=check(gt=900, lt=1100))
    depth_window_m: Optional[tuple[float, float]] = None


@dataclass
class VehicleParams:
    name: str
    mass: MassProperties
    hull: Hull
    ballast: BallastTank
    actuators: Actuators
    model: Literal["dynamic", "kinematic"] = "dynamic"
    added_mass: AddedMass = field(default_factory=AddedMass)
    damping: LinearDamping = field(default_factory=LinearDamping)
    hull_hydrodynamics: HullHydrodynamics = field(default_factory=HullHydrodynamics)
    fin: Fin = field(default_factory=Fin)
    # Density at which the glider is neutral with V_b = 0; buoyancy scales with rho/this.
    reference_density_kg_m3: float = field(default=1025.0, metadata=check(gt=900, lt=1100))
    gravity_m_s2: float = field(default=9.81, metadata=check(gt=0))
    # The hull leaves the water near the surface: buoyancy fades smoothly from full at a depth
    # of one hull radius to zero one radius above the surface, so the glider floats at the
    # surface instead of flying out of the water.
    free_surface: bool = True
    description: str = ""
    flight_model: FlightModelParams = field(default_factory=FlightModelParams)
    slocum: SlocumSettings = field(default_factory=SlocumSettings)
    # Set by ``augdrake calibrate``: the data and water the vehicle was fitted in.
    fitted_on: Optional[FitRecord] = None

    def slocum_sensors(self) -> dict[str, float]:
        """This glider's Slocum settings (``SlocumSettings``) by firmware sensor name."""
        return self.slocum.values(self.actuators.battery_position_m,
                                  self.actuators.ballast_volume_m3)


DATA_DIR = Path(__file__).parent / "data"
SHIPPED = {"verification": "verification.yaml", "field": "field.yaml",
           # The glider classes a new user picks (sources cited in each file).
           "slocum_shallow": "slocum_shallow.yaml", "slocum_deep": "slocum_deep.yaml",
           # Calibrated on the real comet-2016-174 Slocum data (augdrake calibrate), in the
           # Bornholm Basin's 1005-1007 kg/m3 water: re-ballast them for other water.
           "comet": "comet.yaml", "comet_dynamic": "comet_dynamic.yaml"}


def vehicle_path(name_or_path: str | Path) -> Path:
    """A shipped vehicle name ('verification', 'field') or a path to a YAML file."""
    s = str(name_or_path)
    if s in SHIPPED:
        return DATA_DIR / SHIPPED[s]
    return Path(s)


def load_vehicle(name_or_path: str | Path = "verification") -> VehicleParams:
    """The vehicle file's parameters, a new object each call. A run asks for them several
    times (the scenario's checks and warnings, the diagram): each content of a file is parsed
    once (~7 ms a parse, measured) and a copy given out."""
    path = vehicle_path(name_or_path)
    if not path.exists():
        raise InputError(f"no such vehicle file (shipped vehicles: {', '.join(SHIPPED)})",
                         file=str(path))
    try:
        key = (str(path.resolve()), path.read_bytes())
    except OSError:
        return config.load(VehicleParams, path)     # its error names the file
    params = _LOADED.get(key)
    if params is None:
        params = config.load(VehicleParams, path)
        if len(_LOADED) >= 16:
            _LOADED.pop(next(iter(_LOADED)))
        _LOADED[key] = params
    return copy.deepcopy(params)


_LOADED: dict = {}
