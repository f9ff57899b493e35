- steps_from: 0
  steps_to: 400000
  wall_seconds: 2333.6
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
