# Paper eq. 20 parameter set ("verification cases"), Choi, Bingham & Camilli 2022.
# See docs/glider-model.md and tests/core/test_verification_table1.py. SI units throughout.
name: verification
description: >
  Hybrid glider of the paper's verification cases (Table 1). Hull length 2.0 m (a = 1.0 m).
  The reference curves were produced with m_w = rho V_b (zero at neutral) and no trim offset,
  so neutral_ballast_mass_kg and trim_offset_x_m are 0 here. The paper lists 0.4 kg and 1e-4 m:
  with this vehicle's small static pitch stiffness (z_g W ~ 3 N m/rad) they would move the
  steady pitch of Table 1 by about 0.6 and 0.7 deg (tests/core/test_verification_table1.py).
model: dynamic
reference_density_kg_m3: 1024.0
gravity_m_s2: 9.81
mass:
  hull_mass_kg: 48.2
  battery_mass_kg: 7.8
  battery_x0_m: 0.4
  cg_below_cb_m: 0.0054
  neutral_ballast_mass_kg: 0.0
  trim_offset_x_m: 0.0
hull:
  length_m: 2.0
  radius_m: 0.105
ballast:
  x0_m: 0.711
  radius_m: 0.07
added_mass:
  eccentricity: paper
damping:
  X_u_n_s_m: 0.0
  Y_v_n_s_m: -50.0
  Z_w_n_s_m: -14.0
  K_p_n_m_s_rad: -5.0
  M_q_n_m_s_rad: -12.0
  N_r_n_m_s_rad: -12.0
actuators:
  battery_position_m: {min: -0.03, max: 0.03, rate_per_s: 0.002, time_constant_s: 1.0}
  ballast_volume_m3: {min: -2.4e-4, max: 2.4e-4, rate_per_s: 4.0e-5, time_constant_s: 1.0}
  fin_angle_rad: {min: -0.45, max: 0.45, rate_per_s: 0.02, time_constant_s: 1.0}
  thruster:
    command: power
    power_poly_w: [0.0, 1.0, 0.0]
    command_max: 20.0
    efficiency: 0.3
    prop_diameter_m: 0.1
    spin_up_time_s: 1.0
# Slocum settings, what the glider's autoexec.mi carries (masterdata < this < autoexec.mi <
# mission): a shallow (200 m) glider; the battery limit follows actuators.battery_position_m.
slocum:
  glider_class: shallow
