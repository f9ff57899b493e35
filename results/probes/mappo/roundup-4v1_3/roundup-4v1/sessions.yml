- steps_from: 0
  steps_to: 3008000
  wall_seconds: 977.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
