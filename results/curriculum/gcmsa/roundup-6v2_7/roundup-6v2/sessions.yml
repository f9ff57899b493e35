- steps_from: 0
  steps_to: 751152
  wall_seconds: 1847.1
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
