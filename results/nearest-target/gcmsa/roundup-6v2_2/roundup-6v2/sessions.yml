- steps_from: 0
  steps_to: 767712
  wall_seconds: 4641.5
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 767712
  steps_to: 1200000
  wall_seconds: 3052.0
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
