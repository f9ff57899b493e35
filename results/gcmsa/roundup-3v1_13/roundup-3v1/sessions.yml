- steps_from: 0
  steps_to: 1200000
  wall_seconds: 2544.9
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
