- steps_from: 0
  steps_to: 3200000
  wall_seconds: 1371.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
