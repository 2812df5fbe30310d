# Batch target (issue 8): 100 runs of benchmark (c) (kinematic, 24 h, deep.mi) on 2 workers.
#   augdrake batch benchmarks/sweeps/c_monte_carlo_100.yaml --workers 2 --out /tmp/mc100
scenario: ../scenarios/c_deep_kinematic.yaml
mode: random
samples: 100
seed: 8
parameters:
  seed: {min: 1, max: 1000000}
  current_scale: {min: 0.5, max: 1.5}
  start_offset_s: {min: 0.0, max: 86400.0}
  vehicle.flight_model.cd0: {mean: 0.15, sd: 0.01}   # the kinematic polar's parasite drag
