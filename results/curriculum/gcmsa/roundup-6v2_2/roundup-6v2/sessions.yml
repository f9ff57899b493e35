- steps_from: 0
  steps_to: 592320
  wall_seconds: 1558.8
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
