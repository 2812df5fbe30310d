# Paper eq. 18 parameter set ("field validation"): a 1.5 m shallow Slocum-class hybrid glider.
# Added mass given explicitly from the paper's eq. 19 non-dimensional values
# (X_udot/m = -0.035, Z_wdot/m = -0.934, M_qdot/(m a^2) = -0.1686 with m = 52.0 kg, a = 0.75 m).
name: field
description: Slocum-class shallow hybrid glider of the paper's field validation (eq. 18/19).
model: dynamic
reference_density_kg_m3: 1025.0
gravity_m_s2: 9.81
mass:
  hull_mass_kg: 43.8
  battery_mass_kg: 7.8
  battery_x0_m: 0.4
  cg_below_cb_m: 0.008
  neutral_ballast_mass_kg: 0.4
  trim_offset_x_m: 0.0001
hull:
  length_m: 1.5
  radius_m: 0.105
ballast:
  x0_m: 0.75
  radius_m: 0.07
added_mass:
  explicit:
    X_udot_kg: -1.82
    Y_vdot_kg: -48.57
    Z_wdot_kg: -48.57
    K_pdot_kg_m2: 0.0
    M_qdot_kg_m2: -4.93
    N_rdot_kg_m2: -4.93
damping:
  X_u_n_s_m: 0.0
  Y_v_n_s_m: -50.0
  Z_w_n_s_m: -14.0
  K_p_n_m_s_rad: -5.0
  M_q_n_m_s_rad: -12.0
  N_r_n_m_s_rad: -12.0
fin:
  area_m2: 0.012
  lift_slope_per_rad: 3.0
  cd0: 0.01
  x_m: -0.7
  z_m: -0.1
actuators:
  # Slocum shallow: battery about +-1 in at ~0.034 in/s, pump +-230 cc at ~39 cc/s,
  # fin +-0.45 rad at ~0.015-0.026 rad/s (rates measured on comet-2016-174, tests/data/flight).
  battery_position_m: {min: -0.0254, max: 0.0254, rate_per_s: 0.00087, time_constant_s: 1.0}
  ballast_volume_m3: {min: -2.3e-4, max: 2.3e-4, rate_per_s: 3.9e-5, time_constant_s: 1.0}
  fin_angle_rad: {min: -0.45, max: 0.45, rate_per_s: 0.02, time_constant_s: 1.0}
  thruster:
    command: voltage
    # Electrical power from the command voltage (W); 0 V = off.
    power_poly_w: [0.08, 0.4, 0.0]
    command_max: 15.0
    efficiency: 0.3
    prop_diameter_m: 0.1
    spin_up_time_s: 1.0
# Slocum settings, what the glider's autoexec.mi carries (masterdata < this < autoexec.mi <
# mission): a shallow (200 m) glider; the battery limit follows actuators.battery_position_m.
slocum:
  glider_class: shallow
