- steps_from: 0
  steps_to: 1228224
  wall_seconds: 7299.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
