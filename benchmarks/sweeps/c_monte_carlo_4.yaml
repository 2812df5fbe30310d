# Four runs of the 100-run sweep's kind, to time the batch path (extrapolate x25).
#   augdrake batch benchmarks/sweeps/c_monte_carlo_4.yaml --workers 2 --out /tmp/mc4
scenario: ../scenarios/c_deep_kinematic.yaml
mode: random
samples: 4
seed: 8
parameters:
  seed: {min: 1, max: 1000000}
  current_scale: {min: 0.5, max: 1.5}
  start_offset_s: {min: 0.0, max: 86400.0}
  vehicle.flight_model.cd0: {mean: 0.15, sd: 0.01}   # the kinematic polar's parasite drag
