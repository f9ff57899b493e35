- steps_from: 0
  steps_to: 614400
  wall_seconds: 353.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
