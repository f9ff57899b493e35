- steps_from: 600000
  steps_to: 600048
  wall_seconds: 3.2
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
