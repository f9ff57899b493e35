- steps_from: 0
  steps_to: 400000
  wall_seconds: 3275.2
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 400000
  steps_to: 1236448
  wall_seconds: 4773.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 1236448
  steps_to: 1313568
  wall_seconds: 449.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 1313568
  steps_to: 1600000
  wall_seconds: 1473.9
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
