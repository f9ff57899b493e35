- steps_from: 0
  steps_to: 1800000
  wall_seconds: 5741.1
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
