- steps_from: 0
  steps_to: 1200000
  wall_seconds: 424.7
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
