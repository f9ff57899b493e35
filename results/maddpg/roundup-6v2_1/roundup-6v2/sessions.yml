- steps_from: 0
  steps_to: 285696
  wall_seconds: 750.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 285696
  steps_to: 2400000
  wall_seconds: 4302.8
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
