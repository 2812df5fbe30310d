# Benchmark (d): ten gliders of benchmark (a) in one diagram, starting 500 m apart on an
# east-west line, each with its own seeds (derived from the scenario seed).
name: bench_d_ten_gliders
description: "benchmark (d): ten gliders of (a) in one diagram"
origin: {lat_deg: 39.82, lon_deg: -70.62}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 86400
seed: 8
vehicles:
  - name: glider1
    vehicle: field
    start: {north_m: 0.0, east_m: -2250.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider2
    vehicle: field
    start: {north_m: 0.0, east_m: -1750.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider3
    vehicle: field
    start: {north_m: 0.0, east_m: -1250.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider4
    vehicle: field
    start: {north_m: 0.0, east_m: -750.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider5
    vehicle: field
    start: {north_m: 0.0, east_m: -250.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider6
    vehicle: field
    start: {north_m: 0.0, east_m: 250.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider7
    vehicle: field
    start: {north_m: 0.0, east_m: 750.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider8
    vehicle: field
    start: {north_m: 0.0, east_m: 1250.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider9
    vehicle: field
    start: {north_m: 0.0, east_m: 1750.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: ../../missions/deep_1000/missions/deep.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
      dvl: {period_s: 4.0, max_range_m: 90.0}
  - name: glider10
    vehicle: field
    start: {north_m: 0.0, east_m: 2250.0, depth_m: 0.0, heading_deg: 0.0}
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
# The integrator is the product's choice (augdrake/simconfig.py: radau3 with 6-DOF plants).
# It was runge_kutta3 here (radau3's Newton iterations on the stacked 160 states failed often,
# each failure a finite-difference Jacobian of the whole diagram); with the plant's servos
# anchored per step (augdrake/physics/plant.py) radau3 needs 37 diagram evaluations per 4 s
# tick against runge_kutta3's 78 at its 0.157 s roll-mode stability cap.
outputs:
  sample_period_s: 4.0
  plots: false
