- steps_from: 0
  steps_to: 206352
  wall_seconds: 502.1
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
