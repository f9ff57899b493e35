- steps_from: 600000
  steps_to: 702432
  wall_seconds: 326.9
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
