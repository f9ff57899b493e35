- steps_from: 600000
  steps_to: 1241376
  wall_seconds: 2228.6
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
