- steps_from: 1000080
  steps_to: 1200000
  wall_seconds: 675.5
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
