- steps_from: 0
  steps_to: 2406400
  wall_seconds: 2393.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
