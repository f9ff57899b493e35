- steps_from: 0
  steps_to: 600000
  wall_seconds: 2138.0
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
