- steps_from: 0
  steps_to: 9369600
  wall_seconds: 3565.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 9369600
  steps_to: 11635200
  wall_seconds: 889.2
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 11635200
  steps_to: 13445760
  wall_seconds: 1536.0
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
