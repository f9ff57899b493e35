- steps_from: 0
  steps_to: 1600000
  wall_seconds: 2171.6
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
