- steps_from: 614400
  steps_to: 1824000
  wall_seconds: 494.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
