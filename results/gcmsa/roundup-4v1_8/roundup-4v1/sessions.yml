- steps_from: 0
  steps_to: 511168
  wall_seconds: 2131.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
