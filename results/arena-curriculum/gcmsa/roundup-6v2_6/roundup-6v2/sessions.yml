- steps_from: 600000
  steps_to: 946512
  wall_seconds: 1155.6
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 946512
  steps_to: 974496
  wall_seconds: 76.6
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 974496
  steps_to: 1800000
  wall_seconds: 2593.4
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
