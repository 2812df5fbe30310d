# Benchmark (g): benchmark (f) in 6-DOF: 24 h of a 40 m shelf yo turned 3-4 m above the
# bottom by the altimeter, one field glider, 6-DOF dynamics (issue 24; radau3, the default
# for one 6-DOF glider). The mission is our own Slocum flight card
# (shelf/: autoexec.mi with the field glider's 230 cc pump and 1 in battery, shelf_yo_6dof.mi,
# yo41.ma: ~4 m down to d_target_altitude 5.5 m, higher than (f)'s 4 m because the 6-DOF
# glider dives twice as fast and overshoots ~2 m; c_alt_time left at -1 so the firmware runs the
# altimeter as on a flown mission); the seafloor is the synthetic shelf shelf/shelf_dem.nc
# (benchmarks/make_shelf_dem.py: 35 m in the north-west to 45 m in the south-east, seeded
# ~1 km / 200 m roughness of 0.6 / 0.15 m rms, 100 m lat/lon grid, 25 m local). Current: a
# shelf profile (sheared toward the bottom) plus the ACT1951 tidal current.
name: bench_g_shelf_dynamic
description: "benchmark (g): (f) in 6-DOF"
origin: {lat_deg: 41.05, lon_deg: -70.55}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 86400
seed: 8
vehicles:
  - name: glider1
    vehicle: field
    start: {north_m: 0.0, east_m: 0.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: shelf/missions/shelf_yo_6dof.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 100.0}
environment:
  current:
    # Sampled every 4 s, at the Slocum cycle's instants (no extra step ends), as in (a)-(e).
    sample_period_s: 4.0
    layers:
      - type: profile
        name: shelf
        depth_m: [0, 10, 20, 30, 45]
        east_mps: [0.10, 0.08, 0.06, 0.04, 0.02]
        north_mps: [-0.04, -0.03, -0.02, -0.01, 0.0]
      - type: tide_events
        name: ACT1951 Buzzards Bay
        file: ../../missions/buzzards_bay/data/ACT1951_1_Annual_2021.csv
        flood_toward_deg: 255.0
        ebb_toward_deg: 69.0
  bathymetry: {file: shelf/shelf_dem.nc}
outputs:
  sample_period_s: 4.0
  plots: false
