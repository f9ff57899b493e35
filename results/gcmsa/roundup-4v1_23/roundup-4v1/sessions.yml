- steps_from: 0
  steps_to: 1202336
  wall_seconds: 7299.9
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
