# augdrake calibrate comet-2016-174_ctd.csv --out comet_dynamic.yaml --mode dynamic --set glider_volume_m3=0.06972 --pitch-correction 0.86,-0.004 --depth-window 10,35 --rho0 1004
# fitted on comet-2016-174_ctd.csv: 13140 samples, in-situ density 1005.3 kg/m^3 (median; 1004.5-1007.0), depth rate from rho0 = 1004 kg/m^3
# kinematic: n=6185 C_D0=0.1496 m_g=70.101 kg V_g=69.72 L eps=5e-10/Pa rms_raw=3.92 cm/s
# trim: T1=1345/m3 T2=-25.00/m T3=0.1404 T4=0/Pa rms=0.53 deg (n=8712); lag tau=4.2 s (rms 1.01 deg)
# turn: K=0.184/m K_a=0.852/m/rad K_l=0.0937/m/rad fin0=-0.0062 rad r=0.83
# note: battery collinear with pump on steady segments (r = -1.000): T2 not identifiable, held at the base vehicle's -25 /m
# dynamic: drag_scale=2.0314 cd_alpha2_per_rad2=15.016 cl_per_rad=19.072 cm_per_rad=-4.1238 reference_density_kg_m3=1005.4 cg_below_cb_m=0.0076834 battery_mass_kg=7.8 trim_offset_x_m=-0.00066138 cg_lateral_m=0.00017869 yaw_damping_n_m_s_rad=-15.095 roll_damping_n_m_s_rad=-4.5347 roll_sideslip_per_rad=-0.3767 fin_lift_slope_per_rad=1 fin_neutral_rad=-0.0061695 trim_pitch_rms_deg=0.40463 trim_steps=5 trim_lsq_nfev=2 nfev=3 replays=25 rms_raw=3.91 cm/s
# note: 6-DOF turn: fin lift slope at its bound (1 /rad, FIN_LIFT_SLOPE_RANGE): the roll on dives asks for less (the sideslip roll carries the rest)
# note: drag/density fit: Both `ftol` and `xtol` termination conditions are satisfied.
# Fitted on: HZG Slocum G2 shallow glider comet, comet-2016-174 (Baltic, Bornholm Basin,
# 2016-06-23, 0-42 m), gliderflight's data via the shared data README; 10-35 m window, in-situ
# water 1005.1-1006.7 kg/m3 (median 1005.8). The fit leaves it neutral with the pump at zero
# in 1005.44 kg/m3: in ordinary sea water (1024-1028) it cannot dive (about 1 kg too
# buoyant at full pump). Fly it elsewhere re-ballasted: the scenario vehicle's
# ballast: {neutral_density_kg_m3: ...} or {neutral_at_depth_m: ...}; new users: slocum_shallow.
# Refitted 2026-12-22 with augdrake 0.1.0 (git branch finneutral, on 7fd380c) by the command
# above on the whole record (tests/data/flight/comet-2016-174_ctd.csv, identical to the
# shared data's), 84 s of CPU. Against the file it replaces (same day, branch turning): the
# yaw damping is fitted to the rudder's turn (slope of the 30 s mean turn rate on the fin)
# instead of the casts' mean turn rates, -34.5 -> -15.1 N m s/rad (that file turned 0.021 /
# 0.024 (deg/s)/deg of fin on dives / climbs against 0.056 / 0.068 measured); the lateral CG
# offset 0 -> 0.18 mm (mass.cg_lateral_m) to the turn at zero fin, -0.04 / +0.07 deg/s,
# a list's; the fin's neutral 0 -> -0.0062 rad (fin.neutral_rad, the kinematic law's fin0);
# roll damping K_p -12.3 -> -4.5 N m s/rad and sideslip roll C_l,beta -0.736 -> -0.377
# m/rad refitted to the roll per fin with them. Fin lift slope (1.0, its lower bound)
# and the vertical-plane parameters unchanged.
name: comet_dynamic
mass:
  hull_mass_kg: 62.30149091548148
  battery_mass_kg: 7.8
  battery_x0_m: 0.4
  cg_below_cb_m: 0.007683369894960274
  neutral_ballast_mass_kg: 0.0
  trim_offset_x_m: -0.0006613795056181019
  cg_lateral_m: 0.0001786905046665334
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
model: dynamic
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
  K_p_n_m_s_rad: -4.5347016798534945
  M_q_n_m_s_rad: -12.0
  N_r_n_m_s_rad: -15.094589523327395
hull_hydrodynamics:
  cd0: 0.214
  cd_alpha2_per_rad2: 15.015556322984775
  cl_per_rad: 19.071874912042315
  cl_per_rad2: 0.0
  cm_per_rad: -4.123840904943353
  drag_scale: 2.0313881509677993
  roll_sideslip_per_rad: -0.37670481614919143
fin:
  area_m2: 0.012
  lift_slope_per_rad: 1.0
  cd0: 0.01
  x_m: -0.7
  z_m: -0.1
  neutral_rad: -0.006169457999894539
reference_density_kg_m3: 1005.4363944286714
gravity_m_s2: 9.81
free_surface: true
description: dynamic flight model calibrated on comet-2016-174_ctd.csv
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
# Slocum settings, what the glider's autoexec.mi carries (masterdata < this < autoexec.mi <
# mission): a shallow (200 m) glider; the battery limit follows actuators.battery_position_m.
slocum:
  glider_class: shallow
fitted_on:
  data: comet-2016-174_ctd.csv
  water_density_kg_m3: 1005.81
  neutral_density_kg_m3: 1005.44
  depth_window_m: [10.0, 35.0]
