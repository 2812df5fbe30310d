# The built-in default scenario: one hybrid glider (the paper's verification vehicle) flying an
# open-loop yo between 3 m and 18 m for one simulated hour in Buzzards Bay, off Woods Hole
# (the AUG Sim "BuzzBay" area; the seafloor there is ~20-28 m deep).
name: yo_open_loop
description: One glider, open-loop yo 3-18 m, 1 h, Buzzards Bay (Woods Hole, MA)
origin: {lat_deg: 41.535, lon_deg: -70.685}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 3600
vehicles:
  - name: glider1
    vehicle: verification
    start: {north_m: 0.0, east_m: 0.0, depth_m: 0.5, heading_deg: 255.0}
    mission:
      yo:
        dive_to_m: 18.0
        climb_to_m: 3.0
        # Trim for about -26 deg / +26 deg pitch (augdrake linearize --pitch -26).
        dive: {battery_position_m: 0.0091, ballast_volume_m3: 1.576e-4}
        climb: {battery_position_m: -0.0095, ballast_volume_m3: -1.576e-4}
        fin_angle_rad: 0.0
        thruster_cmd: 0.0
environment:
  current_ned_m_s: [0.0, 0.0, 0.0]
simulator:
  integration_scheme: radau3
  accuracy: 1.0e-3
  max_step_size: 10.0
outputs:
  sample_period_s: 5.0
