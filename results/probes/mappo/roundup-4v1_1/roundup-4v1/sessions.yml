- steps_from: 0
  steps_to: 4006400
  wall_seconds: 1402.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
