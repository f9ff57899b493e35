- steps_from: 0
  steps_to: 600000
  wall_seconds: 2768.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
