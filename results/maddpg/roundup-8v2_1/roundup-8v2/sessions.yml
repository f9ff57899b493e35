- steps_from: 0
  steps_to: 219328
  wall_seconds: 697.6
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 219328
  steps_to: 682112
  wall_seconds: 1063.0
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 682112
  steps_to: 1732480
  wall_seconds: 4869.1
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 1732480
  steps_to: 3200000
  wall_seconds: 3268.5
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
