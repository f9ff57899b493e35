- steps_from: 600000
  steps_to: 1080000
  wall_seconds: 1321.8
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
