- steps_from: 0
  steps_to: 371712
  wall_seconds: 2220.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
