- steps_from: 0
  steps_to: 409600
  wall_seconds: 109.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
