- steps_from: 0
  steps_to: 508640
  wall_seconds: 2129.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
