- steps_from: 100008
  steps_to: 1200000
  wall_seconds: 1350.1
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
