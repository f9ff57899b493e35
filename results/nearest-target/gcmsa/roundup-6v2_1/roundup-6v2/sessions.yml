- steps_from: 0
  steps_to: 723504
  wall_seconds: 4650.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 723504
  steps_to: 1200000
  wall_seconds: 3285.6
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
