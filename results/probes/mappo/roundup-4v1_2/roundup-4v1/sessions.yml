- steps_from: 0
  steps_to: 3284480
  wall_seconds: 1110.9
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
