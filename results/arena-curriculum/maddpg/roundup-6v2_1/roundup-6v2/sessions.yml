- steps_from: 0
  steps_to: 200064
  wall_seconds: 306.1
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
