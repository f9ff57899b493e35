- steps_from: 0
  steps_to: 2400000
  wall_seconds: 1434.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
