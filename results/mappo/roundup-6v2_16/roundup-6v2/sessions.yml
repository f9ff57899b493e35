- steps_from: 0
  steps_to: 1804800
  wall_seconds: 741.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
