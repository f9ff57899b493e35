- steps_from: 600000
  steps_to: 800112
  wall_seconds: 689.2
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
