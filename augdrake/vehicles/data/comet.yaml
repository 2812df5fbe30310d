# augdrake calibrate comet-2016-174_ctd.csv --out comet.yaml --set glider_volume_m3=0.06972 --pitch-correction 0.86,-0.004 --depth-window 10,35 --rho0 1004
# fitted on comet-2016-174_ctd.csv: 13140 samples, in-situ density 1005.3 kg/m^3 (median; 1004.5-1007.0), depth rate from rho0 = 1004 kg/m^3
# kinematic: n=6185 C_D0=0.1496 m_g=70.101 kg V_g=69.72 L eps=5e-10/Pa rms_raw=3.92 cm/s
# trim: T1=1345/m3 T2=-25.00/m T3=0.1404 T4=0/Pa rms=0.53 deg (n=8712); lag tau=4.2 s (rms 1.01 deg)
# turn: K=0.184/m K_a=0.852/m/rad K_l=0.0937/m/rad fin0=-0.0062 rad r=0.83
# note: battery collinear with pump on steady segments (r = -1.000): T2 not identifiable, held at the base vehicle's -25 /m
# Fitted on: HZG Slocum G2 shallow glider comet, comet-2016-174 (Baltic, Bornholm Basin,
# 2016-06-23, 0-42 m), gliderflight's data via the shared data README; 10-35 m window, in-situ
# water 1005.1-1006.7 kg/m3 (median 1005.8). The fit leaves it neutral with the pump at zero
# in 1005.47 kg/m3: in ordinary sea water (1024-1028) it cannot dive (about 1 kg too
# buoyant at full pump). Fly it elsewhere re-ballasted: the scenario vehicle's
# ballast: {neutral_density_kg_m3: ...} or {neutral_at_depth_m: ...}; new users: slocum_shallow.
# Turn law refitted 2026-12-22 (augdrake 0.1.0, branch kinlist on f8752b6) by the command
# above with the list term K_l (flight_model.turn_list_per_m_rad: comet turns -0.06 deg/s
# on dives and +0.12 on climbs at zero fin, a list's opposite signs), all four turn
# parameters in one regression: K 0.150 -> 0.184, K_a 0.361 -> 0.852, fin0 0.0083 ->
# -0.0062 rad, K_l 0.094; on the whole record heading RMS 8.7 -> 5.9 deg, turn-rate error
# 0.068 / 0.114 -> 0.055 / 0.045 deg/s on dives / climbs. The rest is unchanged.
name: comet
mass:
  hull_mass_kg: 43.8
  battery_mass_kg: 7.8
  battery_x0_m: 0.4
  cg_below_cb_m: 0.008
  neutral_ballast_mass_kg: 0.4
  trim_offset_x_m: 0.0001
  inertia_kg_m2: null
hull:
  length_m: 1.5
  radius_m: 0.105
ballast:
  x0_m: 0.75
  radius_m: 0.07
actuators:
  battery_position_m:
    min: -0.0254
    max: 0.0254
    rate_per_s: 0.00087
    time_constant_s: 1.0
  ballast_volume_m3:
    min: -0.00023
    max: 0.00023
    rate_per_s: 3.9e-05
    time_constant_s: 1.0
  fin_angle_rad:
    min: -0.45
    max: 0.45
    rate_per_s: 0.02
    time_constant_s: 1.0
  thruster:
    command: voltage
    power_poly_w:
    - 0.08
    - 0.4
    - 0.0
    command_max: 15.0
    efficiency: 0.3
    prop_diameter_m: 0.1
    spin_up_time_s: 1.0
model: kinematic
added_mass:
  eccentricity: paper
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
hull_hydrodynamics:
  cd0: 0.214
  cd_alpha2_per_rad2: 32.3
  cl_per_rad: 11.76
  cl_per_rad2: 4.6
  cm_per_rad: 0.63
  drag_scale: 1.0
fin:
  area_m2: 0.012
  lift_slope_per_rad: 3.0
  cd0: 0.01
  x_m: -0.7
  z_m: -0.1
reference_density_kg_m3: 1005.47
gravity_m_s2: 9.81
free_surface: true
description: kinematic flight model calibrated on comet-2016-174_ctd.csv
flight_model:
  glider_mass_kg: 70.10149091548148
  glider_volume_m3: 0.06972
  compressibility_per_pa: 5.0e-10
  cd0: 0.1496448051385514
  cd1_per_rad2: 10.5
  wing_lift_slope_per_rad: 3.734
  hull_lift_slope_per_rad: 3.8
  reference_area_m2: 0.1
  pitch_t1_per_m3: 1345.1531416327916
  pitch_t2_per_m: -25.0
  pitch_t3: 0.14037325324464592
  pitch_t4_per_pa: 0.0
  pitch_time_constant_s: 4.237368002831184
  turn_gain_per_m: 0.18386428847345623
  turn_gain_alpha_per_m_rad: 0.8520113378703066
  turn_list_per_m_rad: 0.0936873338644094
  fin_neutral_rad: -0.006169457999894539
  turn_time_constant_s: 5.0
  velocity_time_constant_s: 2.0
  pitch_sensor:
    gain: 0.86
    offset_rad: -0.004
fitted_on:
  data: comet-2016-174_ctd.csv
  water_density_kg_m3: 1005.81
  neutral_density_kg_m3: 1005.47
  depth_window_m: [10.0, 35.0]
