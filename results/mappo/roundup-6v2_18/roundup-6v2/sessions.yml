- steps_from: 0
  steps_to: 3609600
  wall_seconds: 3019.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
