- steps_from: 600000
  steps_to: 1800000
  wall_seconds: 4271.9
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
