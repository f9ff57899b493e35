- steps_from: 0
  steps_to: 153600
  wall_seconds: 62.5
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
