- steps_from: 0
  steps_to: 172416
  wall_seconds: 532.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
