- steps_from: 0
  steps_to: 9369600
  wall_seconds: 3565.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
