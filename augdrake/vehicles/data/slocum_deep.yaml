# Slocum G2 deep (1000 m) glider: the class to pick for a new deep deployment.
#
# Kinematic mode (model: kinematic) uses the steady-glide flight model of Merckelbach et al.
# (2019, J. Atmos. Oceanic Technol. 36, 281; gliderflight) with the NOC deep Slocum "ammonite"
# fit (ammonite-2008-028, NW Mediterranean, 0-608 m; Merckelbach, Smeed & Griffiths 2010,
# J. Atmos. Oceanic Technol. 27, 547; the shared data README):
#   * V_g 58.34 L and m_g 60 kg assumed there (rho_g 1028.4 kg/m3), hull compressibility
#     eps 5.28e-10 /Pa (fitted), C_D0 0.095 (weakly constrained, one yo);
#   * trim tan(theta) = T1 dV + T2 d_b + T3 + T4 p: T1 1878 /m3, T2 -30.2 /m, T3 0.082,
#     T4 1.89 /kbar = 1.89e-8 /Pa (ammonite, RMS 0.23 deg);
#   * C_D1 10.5, a_w 3.734, a_h 3.8, S 0.1 m2: gliderflight's Slocum polar;
#   * m_g 59.64 kg: ballasted, as a pilot does, to be neutral with the pump at zero at 500 m in
#     1025 kg/m3 water (m_g = 1025 V_g (1 - eps p(500 m))), so the +-270 cc pump can leave the
#     surface and climb from 1000 m although the hull shrinks 308 cc there. Trim it for your
#     water with the scenario's `ballast:` (augdrake/vehicles/ballast.py).
# 6-DOF mode (model: dynamic): the 1.5 m Slocum-class hull of Choi, Bingham & Camilli (2022,
# eq. 18; field.yaml) with the deep pump below; it has no hull compressibility.
name: slocum_deep
description: Slocum G2 deep (1000 m) glider, gliderflight/ammonite flight model, neutral at pump zero at 500 m in 1025 kg/m3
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
  # Slocum deep: oil pump +-270 cc at ~2 cc/s (ammonite-2008-028: -266/+269 cc, median
  # 1.85 cc/s, p90 4.1; slocum.md 12.6: +-260-290 cc at 2-5 cc/s); battery +-1 in and fin as
  # the shallow glider (slocum.md 12.6: "similar").
  battery_position_m: {min: -0.0254, max: 0.0254, rate_per_s: 0.00087, time_constant_s: 1.0}
  ballast_volume_m3: {min: -2.7e-4, max: 2.7e-4, rate_per_s: 2.0e-6, time_constant_s: 1.0}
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
  glider_mass_kg: 59.64
  glider_volume_m3: 0.05834
  compressibility_per_pa: 5.28e-10
  cd0: 0.095
  cd1_per_rad2: 10.5
  wing_lift_slope_per_rad: 3.734
  hull_lift_slope_per_rad: 3.8
  reference_area_m2: 0.1
  pitch_t1_per_m3: 1878.0
  pitch_t2_per_m: -30.2
  pitch_t3: 0.082
  pitch_t4_per_pa: 1.89e-8
slocum:
  glider_class: deep
