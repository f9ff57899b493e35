- steps_from: 0
  steps_to: 100032
  wall_seconds: 418.5
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 100032
  steps_to: 659280
  wall_seconds: 1634.7
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 659280
  steps_to: 959376
  wall_seconds: 1024.2
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 959376
  steps_to: 1560768
  wall_seconds: 1988.0
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
