- steps_from: 600000
  steps_to: 989616
  wall_seconds: 1177.9
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
