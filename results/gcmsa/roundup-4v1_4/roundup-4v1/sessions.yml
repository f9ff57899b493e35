- steps_from: 0
  steps_to: 200000
  wall_seconds: 1523.9
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
