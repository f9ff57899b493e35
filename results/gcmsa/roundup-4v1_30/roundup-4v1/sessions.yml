- steps_from: 0
  steps_to: 388864
  wall_seconds: 944.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 388864
  steps_to: 1600000
  wall_seconds: 3078.2
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
