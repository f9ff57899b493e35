- steps_from: 0
  steps_to: 428352
  wall_seconds: 1460.5
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
