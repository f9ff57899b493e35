- steps_from: 0
  steps_to: 3020800
  wall_seconds: 966.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
