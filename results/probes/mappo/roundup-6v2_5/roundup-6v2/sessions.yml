- steps_from: 0
  steps_to: 0
  wall_seconds: 0.2
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
