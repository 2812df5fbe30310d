# The built-in default scenario (`augdrake simulate` with no arguments).
#
# One Slocum-class glider (the paper's eq. 18 "field" vehicle, 6-DOF dynamics) flies the
# stock-like bb_yo.mi mission in Buzzards Bay off Woods Hole: a 1.5 km waypoint triangle,
# yo 2-11 m with a 3 m altimeter bottom check, surfacing for GPS at each waypoint. The
# seafloor is the shipped 9 m Woods Hole DEM (in SceneGraph; the altimeter renders against it)
# and the current is the NOAA ACT1951 tidal-current prediction for Buzzards Bay, starting at
# AUG Sim's start time (between an ebb of -29 cm/s and slack).
name: default
description: Field glider flies bb_yo.mi in Buzzards Bay with the ACT1951 tide and the Woods Hole DEM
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
        file: buzzards_bay/missions/bb_yo.mi
    sensors:
      altimeter: {period_s: 4.0, max_range_m: 60.0}
environment:
  current:
    layers:
      - type: tide_events
        name: ACT1951 Buzzards Bay
        file: buzzards_bay/data/ACT1951_1_Annual_2021.csv
        flood_toward_deg: 255.0
        ebb_toward_deg: 69.0
  bathymetry: {}        # the shipped Woods Hole / Buzzards Bay 9 m grid
outputs:
  sample_period_s: 4.0
