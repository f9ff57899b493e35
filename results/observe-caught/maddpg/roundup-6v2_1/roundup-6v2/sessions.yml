- steps_from: 0
  steps_to: 400128
  wall_seconds: 679.4
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 400128
  steps_to: 2400000
  wall_seconds: 2217.8
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
