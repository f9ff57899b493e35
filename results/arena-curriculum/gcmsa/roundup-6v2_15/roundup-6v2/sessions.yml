- steps_from: 600000
  steps_to: 1179072
  wall_seconds: 2480.6
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
