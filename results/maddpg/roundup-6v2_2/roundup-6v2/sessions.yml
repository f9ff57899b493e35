- steps_from: 0
  steps_to: 668160
  wall_seconds: 1736.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 668160
  steps_to: 2400000
  wall_seconds: 2453.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
