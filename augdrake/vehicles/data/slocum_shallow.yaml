# Slocum G2 shallow (200 m) glider: the class to pick for a new shallow deployment.
#
# Kinematic mode (model: kinematic, the validated one) uses the steady-glide flight model of
# Merckelbach et al. (2019, J. Atmos. Oceanic Technol. 36, 281; gliderflight):
#   * V_g 69.72 L, C_D0 0.1496, eps 5e-10 /Pa: the published steady-state fit of the HZG
#     Slocum G2 shallow glider "comet" (comet-2016-174, Bornholm Basin; gliderflight's fixed
#     V_g), reproduced by `augdrake calibrate` (comet.yaml);
#   * C_D1 10.5, a_w 3.734 (aspect ratio 7, 43 deg sweep), a_h 3.8, S 0.1 m2: gliderflight's
#     Slocum polar (docs/glider-model.md, "Kinematic mode");
#   * trim tan(theta) = T1 dV + T2 d_b + T3: comet's fit (T1 1345 /m3 with the published pitch
#     correction, T3 0.140; T2 -25 /m held, not identifiable there), lag 4.2 s, turn gain
#     0.151 (comet.yaml);
#   * m_g: ballasted, as a pilot does, to be neutral with the pump at zero in 1025 kg/m3 water
#     at the surface (m_g = 1025 V_g = 71.463 kg; comet itself was 70.10 kg for 1005 kg/m3).
#     Trim it for your water with the scenario's `ballast:` (augdrake/vehicles/ballast.py).
# 6-DOF mode (model: dynamic) uses the paper eq. 18 "field validation" glider of Choi, Bingham
# & Camilli (2022, J. Korean Soc. Mar. Environ. Saf. 28(3):441), a 1.5 m Slocum-class shallow
# hull (field.yaml), neutral in 1025 kg/m3.
# Actuators: pump +-230 cc at 39 cc/s, battery +-1 in at 0.034 in/s, fin +-0.45 rad at
# 0.02 rad/s: medians measured on comet-2016-174 (the shared data README); the Slocum
# spec's shallow-glider table (slocum.md 12.6) gives +-226-240 cc at 30-45 cc/s.
name: slocum_shallow
description: Slocum G2 shallow (200 m) glider, gliderflight/comet flight model, neutral at pump zero in 1025 kg/m3
model: kinematic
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
flight_model:
  glider_mass_kg: 71.463
  glider_volume_m3: 0.06972
  compressibility_per_pa: 5.0e-10
  cd0: 0.1496
  cd1_per_rad2: 10.5
  wing_lift_slope_per_rad: 3.734
  hull_lift_slope_per_rad: 3.8
  reference_area_m2: 0.1
  pitch_t1_per_m3: 1345.0
  pitch_t2_per_m: -25.0
  pitch_t3: 0.1404
  pitch_t4_per_pa: 0.0
  pitch_time_constant_s: 4.2
  turn_gain_per_m: 0.151
  fin_neutral_rad: 0.0
slocum:
  glider_class: shallow
