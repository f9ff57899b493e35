- steps_from: 0
  steps_to: 1209600
  wall_seconds: 1120.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
