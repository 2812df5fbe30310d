# The default Buzzards Bay scenario flown by the backseat-driven mission bsd_card/missions/bsd_yo.mi
# (profile bsd). Run it with a backseat:
#   augdrake console examples/bsd_scenario.yaml --backseat pty --lockstep
#   python examples/backseat_driver.py /dev/pts/N        (the device the console prints)
name: bsd_buzzards_bay
description: Backseat-driven yo and waypoint in Buzzards Bay (ACT1951 tide, Woods Hole DEM)
origin: {lat_deg: 41.545, lon_deg: -70.69}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 3600
seed: 1
vehicles:
  - name: glider1
    vehicle: field
    start: {north_m: 0.0, east_m: 0.0, depth_m: 0.0, heading_deg: 0.0}
    mission:
      slocum:
        file: bsd_card/missions/bsd_yo.mi
        profile: bsd
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 60.0}
environment:
  current:
    layers:
      - type: tide_events
        name: ACT1951 Buzzards Bay
        file: ../missions/buzzards_bay/data/ACT1951_1_Annual_2021.csv
        flood_toward_deg: 255.0
        ebb_toward_deg: 69.0
  bathymetry: {}
outputs:
  sample_period_s: 4.0
