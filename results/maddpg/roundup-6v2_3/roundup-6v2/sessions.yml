- steps_from: 0
  steps_to: 741408
  wall_seconds: 1899.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 741408
  steps_to: 2400000
  wall_seconds: 2431.6
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
