- steps_from: 0
  steps_to: 2406400
  wall_seconds: 2361.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
