- steps_from: 600000
  steps_to: 1100208
  wall_seconds: 2012.7
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
