- steps_from: 0
  steps_to: 100032
  wall_seconds: 222.0
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
