- steps_from: 0
  steps_to: 400128
  wall_seconds: 926.5
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
