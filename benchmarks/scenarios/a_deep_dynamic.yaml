# Benchmark (a): one field glider, 6-DOF dynamics, default sensors (pressure, IMU, compass, GPS
# in the navigation stack; altimeter and DVL against the seafloor in SceneGraph), flying the
# stock-like 24 h deep mission (missions/deep_1000: yo 10-950 m, two waypoints looped) in
# 1000 m of flat-bottomed water, in a stratified profile plus the ACT1951 tidal current.
name: bench_a_deep_dynamic
description: "benchmark (a): 6-DOF, default sensors, deep.mi, 24 h, 1000 m water, stratified + tide"
origin: {lat_deg: 39.82, lon_deg: -70.62}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 86400
seed: 8
vehicles:
  - name: glider1
    vehicle: field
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
outputs:
  sample_period_s: 4.0
  plots: false
