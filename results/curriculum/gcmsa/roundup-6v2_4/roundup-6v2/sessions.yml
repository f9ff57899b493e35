- steps_from: 0
  steps_to: 469920
  wall_seconds: 1147.7
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
