- steps_from: 0
  steps_to: 309168
  wall_seconds: 1912.6
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
