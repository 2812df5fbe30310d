"""Parameters of the kinematic (steady-glide flight-model) mode, spec glider-model.md section 6.

Values are those of the published gliderflight steady-state model (Merckelbach et al. 2019) by
default; ``augdrake calibrate`` fits C_D0, m_g, V_g, eps and the trim relation to field data and
writes them into a vehicle file's ``flight_model:`` section.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..config import check
from ..errors import InputError


@dataclass
class PitchSensor:
    """Measured pitch -> true pitch: theta = gain * m_pitch + offset_rad (comet's published
    correction is gain 0.86, offset -0.004 rad). Used only when reading field data."""
    gain: float = field(default=1.0, metadata=check(gt=0))
    offset_rad: float = 0.0


@dataclass
class FlightModelParams:
    # Force balance (section 6): F_B = g rho (V_g (1 - eps p) + dV), F_g = m_g g.
    glider_mass_kg: float = field(default=60.0, metadata=check(gt=0, doc="m_g"))
    glider_volume_m3: float = field(default=0.0587, metadata=check(gt=0, doc="V_g at p = 0"))
    compressibility_per_pa: float = field(default=5e-10, metadata=check(min=0, lt=1e-8))
    # Lift/drag polar on the reference area S.
    cd0: float = field(default=0.15, metadata=check(gt=0, doc="C_D0 parasite drag"))
    cd1_per_rad2: float = field(default=10.5, metadata=check(min=0, doc="C_D1 induced drag"))
    wing_lift_slope_per_rad: float = field(default=3.734, metadata=check(min=0, doc="a_w"))
    hull_lift_slope_per_rad: float = field(default=3.8, metadata=check(min=0, doc="a_h"))
    reference_area_m2: float = field(default=0.1, metadata=check(gt=0, doc="S"))
    # Trim: tan(theta_trim) = T1 dV + T2 d_b + T3 + T4 p, dV = pumped volume (m^3, + buoyant)
    # = -V_b, d_b battery offset (m, + forward), p pressure (Pa; T4 for deep gliders).
    pitch_t1_per_m3: float = 2000.0
    pitch_t2_per_m: float = -25.0
    pitch_t3: float = 0.0
    pitch_t4_per_pa: float = 0.0
    # Pitch follows the trim value through this first-order lag.
    pitch_time_constant_s: float = field(default=10.0, metadata=check(gt=0))
    # Turn rate psi' = (K + K_a alpha) U (fin - fin0), first order with its own lag; K_a is
    # the roll-induced turn (lift tilted by the fin's roll), which gives dives and climbs
    # different turn rates (alpha changes sign). physics.flight_model.turn_rate.
    turn_gain_per_m: float = field(default=1.0, metadata=check(doc="K, rad/s per (m/s * rad)"))
    turn_gain_alpha_per_m_rad: float = field(default=0.0, metadata=check(
        doc="K_a, rad/s per (m/s * rad * rad of angle of attack)"))
    fin_neutral_rad: float = field(default=0.0, metadata=check(min=-0.5, max=0.5))
    # A list (lateral CG offset) tilts the lift at any fin: psi' += K_l alpha U, opposite on
    # dives and climbs (the 6-DOF model's mass.cg_lateral_m).
    turn_list_per_m_rad: float = field(default=0.0, metadata=check(
        doc="K_l, rad/s per (m/s * rad of angle of attack)"))
    turn_time_constant_s: float = field(default=5.0, metadata=check(gt=0))
    # The imposed velocities and body rates relax toward the steady-glide values with this
    # time constant; it keeps the state output free of input feedthrough (seconds, small).
    velocity_time_constant_s: float = field(default=2.0, metadata=check(gt=0))
    pitch_sensor: PitchSensor = field(default_factory=PitchSensor)

    def validate(self):
        if self.hull_lift_slope_per_rad + self.wing_lift_slope_per_rad <= 0:
            raise InputError("a_h + a_w must be > 0 (no lift, no glide)",
                             field="hull_lift_slope_per_rad")
        if self.glider_volume_m3 > 1.0:
            raise InputError(f"glider volume {self.glider_volume_m3} m^3 is not a glider "
                             "(give m^3, not litres)", field="glider_volume_m3")
