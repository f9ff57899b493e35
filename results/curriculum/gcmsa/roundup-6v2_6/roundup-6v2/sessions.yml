- steps_from: 0
  steps_to: 749760
  wall_seconds: 1849.4
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
