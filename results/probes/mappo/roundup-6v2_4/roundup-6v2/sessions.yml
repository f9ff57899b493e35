- steps_from: 0
  steps_to: 998400
  wall_seconds: 438.2
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
