- steps_from: 100008
  steps_to: 1200000
  wall_seconds: 2178.6
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
