- steps_from: 0
  steps_to: 400000
  wall_seconds: 1030.8
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
