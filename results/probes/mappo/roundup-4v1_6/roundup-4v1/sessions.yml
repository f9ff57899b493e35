- steps_from: 0
  steps_to: 3072000
  wall_seconds: 1019.5
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
