- steps_from: 0
  steps_to: 206352
  wall_seconds: 502.1
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 206352
  steps_to: 600000
  wall_seconds: 1239.0
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
