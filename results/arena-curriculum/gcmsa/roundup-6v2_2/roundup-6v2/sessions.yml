- steps_from: 0
  steps_to: 600000
  wall_seconds: 1796.2
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
