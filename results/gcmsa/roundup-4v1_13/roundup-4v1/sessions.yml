- steps_from: 1200000
  steps_to: 1600000
  wall_seconds: 1022.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
