# Benchmark (c): benchmark (a) in kinematic mode (steady-glide flight model instead of 6-DOF).
name: bench_c_deep_kinematic
description: "benchmark (c): (a) with the kinematic flight model"
origin: {lat_deg: 39.82, lon_deg: -70.62}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 86400
seed: 8
vehicles:
  - name: glider1
    vehicle: field
    model: kinematic
    start: {north_m: 0.0, east_m: 0.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
environment:
  current:
    # Sampled every 4 s, at the Slocum cycle's instants (no extra step ends): measured on 1 h
    # of (a), 519x -> 937x real time, end point within 3 m of the continuous current.
    sample_period_s: 4.0
    layers:
      - type: profile
        name: stratified
        depth_m: [0, 50, 200, 500, 1000]
        east_mps: [0.15, 0.10, 0.05, 0.02, 0.0]
        north_mps: [-0.05, -0.03, 0.0, 0.01, 0.0]
      - type: tide_events
        name: ACT1951 Buzzards Bay
        file: ../../missions/buzzards_bay/data/ACT1951_1_Annual_2021.csv
        flood_toward_deg: 255.0
        ebb_toward_deg: 69.0
  bathymetry: {flat_depth_m: 1000}
# The kinematic plant is not stiff: explicit RK3 (error controlled) takes the 4 s event
# intervals in ~3 steps; measured on 1 h: radau3 554x (36,996 derivative evaluations),
# runge_kutta3 1,347x (10,455), end points within ~3 m of radau3 at accuracy 1e-4.
simulator: {integration_scheme: runge_kutta3}
outputs:
  sample_period_s: 4.0
  plots: false
