- steps_from: 0
  steps_to: 172416
  wall_seconds: 532.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 172416
  steps_to: 3200000
  wall_seconds: 8721.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
