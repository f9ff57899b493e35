- steps_from: 0
  steps_to: 806400
  wall_seconds: 658.5
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
