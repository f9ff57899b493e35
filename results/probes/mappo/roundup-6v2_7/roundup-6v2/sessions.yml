- steps_from: 0
  steps_to: 2457600
  wall_seconds: 1678.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
