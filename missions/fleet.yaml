# Three gliders and a surface vehicle in one run over the Woods Hole DEM in the ACT1951 tide:
# two 6-DOF field gliders and one kinematic (flight-model) glider, each flying bb_yo.mi from
# its own start, each with an altimeter against the shared bathymetry tiles, each feeling the
# current at its own position and depth; an ASV follows glider1 and tracks all three with
# its USBL transceiver.
name: fleet
description: Three gliders (2 dynamic, 1 kinematic) fly bb_yo.mi in Buzzards Bay; an ASV follows with a USBL
origin: {lat_deg: 41.545, lon_deg: -70.69}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 7200
seed: 7
vehicles:
  - name: glider1
    vehicle: field
    start: {north_m: 0.0, east_m: 0.0, heading_deg: 0.0}
    mission: {slocum: {file: buzzards_bay/missions/bb_yo.mi}}
    sensors: {altimeter: {max_range_m: 60.0}}
  - name: glider2
    vehicle: field
    start: {north_m: -300.0, east_m: 300.0, heading_deg: 0.0}
    mission: {slocum: {file: buzzards_bay/missions/bb_yo.mi}}
    sensors: {altimeter: {max_range_m: 60.0}}
  - name: glider3
    vehicle: field
    model: kinematic
    start: {north_m: 200.0, east_m: -300.0, heading_deg: 90.0}
    mission: {slocum: {file: buzzards_bay/missions/bb_yo.mi}}
    sensors: {altimeter: {max_range_m: 60.0}}
surface_vehicles:
  - name: asv1
    start: {north_m: -100.0, east_m: 0.0, heading_deg: 0.0}
    vehicle:
      cruise_speed_m_s: 1.5
      follow: {target: glider1, offset_north_m: -50.0, offset_east_m: 0.0}
      transducer_depth_m: 1.0
    usbl_to: [glider1, glider2, glider3]
environment:
  current:
    layers:
      - type: tide_events
        name: ACT1951 Buzzards Bay
        file: buzzards_bay/data/ACT1951_1_Annual_2021.csv
        flood_toward_deg: 255.0
        ebb_toward_deg: 69.0
  bathymetry: {}
outputs:
  sample_period_s: 4.0
# Four vehicles in one diagram: radau3 (the default for up to three 6-DOF gliders) pays for
# its finite-difference Jacobian once per continuous state of the whole diagram (52 here), and
# the shallow yo's inflections every minute keep asking for new ones. Measured over 1 h of this
# scenario: radau3 245x, runge_kutta3 300x. (In deep water, with long steady glides, three
# 6-DOF gliders go the other way: radau3 1,012x, runge_kutta3 535x over 2 h.)
simulator: {integration_scheme: runge_kutta3}
