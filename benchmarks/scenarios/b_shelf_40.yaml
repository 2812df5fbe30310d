# Benchmark (b): benchmark (a) in 40 m of water: the yo turns 5 m off the bottom on the altimeter
name: bench_b_shelf_40
description: "benchmark (b): (a) in 40 m water with bottom tracking (altimeter and DVL in range)"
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
        file: flightcard/missions/shelf_40.mi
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
  bathymetry: {flat_depth_m: 40}
outputs:
  sample_period_s: 4.0
  plots: false
