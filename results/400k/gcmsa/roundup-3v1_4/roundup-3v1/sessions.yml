- steps_from: 0
  steps_to: 400008
  wall_seconds: 737.5
  machine: Intel(R) Xeon(R) Processor, 2 cores
  torch_threads: 1
  device: cpu
