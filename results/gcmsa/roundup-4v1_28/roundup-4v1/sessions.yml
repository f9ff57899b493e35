- steps_from: 0
  steps_to: 1600000
  wall_seconds: 3563.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
