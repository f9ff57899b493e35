- steps_from: 0
  steps_to: 1084160
  wall_seconds: 4870.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 1084160
  steps_to: 2779200
  wall_seconds: 3873.0
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 2779200
  steps_to: 3200000
  wall_seconds: 1706.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
