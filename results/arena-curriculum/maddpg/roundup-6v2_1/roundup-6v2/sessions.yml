- steps_from: 0
  steps_to: 242208
  wall_seconds: 365.4
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
